"""The workers' Celery app, configured from the settings (``ANATOMOCAP_*``; Redis in production with
``ANATOMOCAP_BROKER_URL=redis://…``, else the embedded SQLite broker in the data folder)::

    celery -A anatomocap_workers.app worker -Q cpu,gpu --pool prefork --concurrency 1

Each worker also runs the sweeper (``anatomocap_workers.sweeper``) in its main process; each of its pool's
processes starts the fork server of its detection processes (``anatomocap.pipeline.detect``) as it starts.
"""

from __future__ import annotations

from celery.signals import worker_process_init, worker_ready, worker_shutdown

from anatomocap.services.queue import celery_app, poll_embedded_broker_every
from anatomocap.settings import get_settings

app = celery_app(get_settings(), include=("anatomocap_workers.tasks",))
poll_embedded_broker_every(get_settings().broker_polling_interval_s)

_sweepers = []


@worker_process_init.connect
def _start_detection_server(**_kwargs) -> None:
    # In each of the pool's processes as it starts: the fork server of its detection processes imports
    # MediaPipe while the worker waits for its first job, not during it.
    from anatomocap.pipeline.detect import start_detection_server

    start_detection_server()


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
