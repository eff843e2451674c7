"""The job queue: Celery's configuration from the settings, and the dispatcher that sends job stages.

The api and the workers build their Celery apps from :func:`celery_config`, so both agree on the broker,
serialisation and queues. The broker is Redis in production (``ANATOMOCAP_BROKER_URL=redis://…``) and, by
default, a SQLite file through kombu's SQLAlchemy transport (``sqla+sqlite:///<data_dir>/broker.db``), which
needs no server.

Messages carry JSON only: ``[job_id]``; everything else is read from the ``jobs`` table. Queues: ``cpu``
(default) and ``gpu`` (detection from video). Tasks are acknowledged late and rejected back to the queue if
their worker process is lost; the sweeper (``services.sweeps.sweep``) covers what the broker cannot (a whole
worker killed on the SQLite broker, a message lost with a broker).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from celery import Celery
from kombu import Exchange, Queue
from sqlalchemy import make_url
from sqlalchemy.pool import NullPool

from anatomocap.settings import Settings, private_file

logger = logging.getLogger(__name__)

CPU_QUEUE = "cpu"
GPU_QUEUE = "gpu"
TASK_PREFIX = "anatomocap."

#: Publishing from a request: a couple of quick tries, then the sweeper sends the stage later.
REQUEST_PUBLISH_RETRY = {"max_retries": 2, "interval_start": 0.1, "interval_step": 0.2, "interval_max": 0.5}
#: Publishing from a worker or the sweeper: ride out a broker restart of a minute or two.
WORKER_PUBLISH_RETRY = {"max_retries": 40, "interval_start": 0.5, "interval_step": 0.5, "interval_max": 3.0}


def task_name(stage: str) -> str:
    """The Celery task of a pipeline stage."""
    return TASK_PREFIX + stage


def _transport_options(broker_url: str, settings: Settings) -> dict[str, Any]:
    scheme = broker_url.split("://", 1)[0]
    if scheme.startswith(("sqla+", "sqlalchemy+")):
        # kombu caches one engine per URL for the whole process; without a pool, a worker's forked child
        # never inherits an open broker connection from its parent.
        options: dict[str, Any] = {"poolclass": NullPool}
        database = make_url(broker_url.split("+", 1)[1])
        if database.get_backend_name() == "sqlite":
            # The api publishes while the worker polls the same file: wait for the lock instead of failing.
            options["connect_args"] = {"timeout": 30}
            if database.database and database.database != ":memory:":
                private_file(Path(database.database))  # owner-only, like the database: messages name jobs
        return options
    if scheme in ("redis", "rediss"):
        return {"visibility_timeout": settings.broker_visibility_timeout_s}
    return {}


def poll_embedded_broker_every(interval_s: float) -> None:
    """Make this process look into the embedded SQLite broker's empty queues every ``interval_s`` seconds.

    kombu's SQLAlchemy transport looks once a second by default, so each stage hand-off waited up to a
    second. The interval is its transport class's ``polling_interval``: it cannot go in the transport options,
    which that transport hands, every one, to SQLAlchemy's ``create_engine``. Called by the workers (they
    consume; the api only publishes).
    """
    from kombu.transport.sqlalchemy import Transport

    Transport.polling_interval = interval_s


def celery_config(settings: Settings) -> dict[str, Any]:
    """Celery's settings for this deployment (shared by the api's producer and the workers)."""
    return {
        "broker_url": settings.broker_url,
        "broker_transport_options": _transport_options(settings.broker_url, settings),
        "broker_connection_retry_on_startup": True,
        "broker_connection_max_retries": None,
        "task_serializer": "json",
        "accept_content": ["json"],
        "task_ignore_result": True,
        "task_default_queue": CPU_QUEUE,
        "task_queues": tuple(Queue(name, Exchange(name, type="direct"), routing_key=name)
                             for name in (CPU_QUEUE, GPU_QUEUE)),
        "task_default_exchange": CPU_QUEUE,
        "task_default_routing_key": CPU_QUEUE,
        "task_acks_late": True,
        "task_reject_on_worker_lost": True,
        "task_soft_time_limit": settings.task_soft_time_limit_s,
        "task_time_limit": settings.task_time_limit_s,
        "task_publish_retry": True,
        "task_publish_retry_policy": WORKER_PUBLISH_RETRY,
        "worker_prefetch_multiplier": 1,
        "worker_hijack_root_logger": False,
        "worker_send_task_events": False,
        "enable_utc": True,
    }


def celery_app(settings: Settings, *, include: tuple[str, ...] = ()) -> Celery:
    """A Celery app for ``settings``; the workers pass their task modules as ``include``."""
    app = Celery("anatomocap", set_as_current=False, include=list(include))
    app.conf.update(celery_config(settings))
    return app


@dataclass(frozen=True)
class Dispatch:
    """One stage of a job to send: the message ``task_id`` on ``queue`` runs ``stage`` of ``job_id``."""

    job_id: int
    stage: str
    task_id: str
    queue: str


class Dispatcher:
    """Sends job stages to the broker. A failed send is logged and reported, never raised: the job is in
    the database already, and the sweeper sends it again later."""

    def __init__(self, app: Celery, retry_policy: dict[str, float]) -> None:
        self.app = app
        self.retry_policy = retry_policy

    def send(self, dispatch: Dispatch, *, countdown_s: float | None = None) -> bool:
        """Publish the message (to be run ``countdown_s`` from now, if given); False if the broker could not
        be reached within the retry policy."""
        try:
            self.app.send_task(task_name(dispatch.stage), args=[dispatch.job_id], task_id=dispatch.task_id,
                               queue=dispatch.queue, countdown=countdown_s, retry=True,
                               retry_policy=self.retry_policy)
        except Exception as exc:  # kombu and the transports raise many kinds; the sweeper covers every one
            logger.warning("could not send stage %s of job %d to the broker (%s); the sweeper will send it",
                           dispatch.stage, dispatch.job_id, exc)
            return False
        return True

    def close(self) -> None:
        self.app.close()
