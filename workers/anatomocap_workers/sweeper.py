"""The sweeper, run by every worker in its main process: finds jobs whose worker or message was lost and
sends their stage again, fails jobs whose worker keeps dying, and discards expired resumable uploads
(``anatomocap.services.sweeps.sweep``). Several workers may sweep at once: every change is conditional."""

from __future__ import annotations

import logging
import threading

from celery import Celery

from anatomocap.db.base import utcnow
from anatomocap.db.session import Database
from anatomocap.services import sweeps
from anatomocap.services.queue import WORKER_PUBLISH_RETRY, Dispatcher
from anatomocap.services.storage import LocalStorage
from anatomocap.settings import Settings

logger = logging.getLogger(__name__)


class Sweeper:
    """A thread that sweeps every ``sweep_interval_s``, the first time at once."""

    def __init__(self, app: Celery, settings: Settings) -> None:
        self._settings = settings
        self._dispatcher = Dispatcher(app, WORKER_PUBLISH_RETRY)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="anatomocap-sweeper", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=10)

    def _sweep(self, database: Database, storage: LocalStorage) -> None:
        with database.sessions() as db:
            report = sweeps.sweep_and_send(db, storage, self._dispatcher, self._settings, utcnow())
        if report.dispatches or report.failed or report.expired_uploads:
            logger.warning("sweep: sent again %s (released from lost workers: %s), failed %s, discarded %d "
                           "expired uploads", [(d.job_id, d.stage) for d in report.dispatches],
                           list(report.released), list(report.failed), len(report.expired_uploads))

    def _run(self) -> None:
        database = Database.from_settings(self._settings)
        storage = LocalStorage(self._settings.storage_dir)
        try:
            while True:
                try:
                    self._sweep(database, storage)
                except Exception:  # the database or broker may be down; the next sweep tries again
                    logger.exception("sweep failed")
                if self._stop.wait(self._settings.sweep_interval_s):
                    return
        finally:
            database.dispose()
