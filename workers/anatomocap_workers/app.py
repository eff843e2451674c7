"""The workers' Celery app, configured from the settings (``ANATOMOCAP_*``; Redis in production with
``ANATOMOCAP_BROKER_URL=redis://…``, else the embedded SQLite broker in the data folder)::

    celery -A anatomocap_workers.app worker -Q cpu,gpu --pool prefork --concurrency 1

Each worker also runs the sweeper (``anatomocap_workers.sweeper``) in its main process, and loads MediaPipe
there before its pool starts.
"""

from __future__ import annotations

from celery.signals import worker_init, worker_ready, worker_shutdown

from anatomocap.services.calibration_jobs import STAGE as CALIBRATION_STAGE
from anatomocap.services.datasets import STAGE as TRAINING_STAGE
from anatomocap.services.processing import STAGES
from anatomocap.services.queue import celery_app, poll_embedded_broker_every
from anatomocap.settings import get_settings

TASK_MODULES = tuple(f"anatomocap_workers.tasks.{stage}"
                     for stage in (*STAGES, CALIBRATION_STAGE, TRAINING_STAGE))

app = celery_app(get_settings(), include=TASK_MODULES)
poll_embedded_broker_every(get_settings().broker_polling_interval_s)

_sweepers = []


@worker_init.connect
def _preload_detector(**_kwargs) -> None:
    # In the main process, before the pool's processes are forked: they, and the detection processes they
    # fork, start with MediaPipe loaded instead of importing it for every job.
    from anatomocap.detect import DetectorSpec

    DetectorSpec("mediapipe").preload()


@worker_ready.connect
def _start_sweeper(sender, **_kwargs) -> None:
    from anatomocap_workers.sweeper import Sweeper

    sweeper = Sweeper(sender.app, get_settings())
    sweeper.start()
    _sweepers.append(sweeper)


@worker_shutdown.connect
def _stop_sweeper(**_kwargs) -> None:
    while _sweepers:
        _sweepers.pop().stop()
