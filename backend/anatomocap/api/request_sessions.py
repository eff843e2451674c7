"""The requests' database sessions: each holds one of the API process's permits while it is open, and a
request waits for its permit before it has a session, without taking one of the worker threads.

Why: FastAPI runs blocking routes, their dependencies and the serialisation of their answers on one pool of
worker threads, and a session keeps its connection from its first query until it is closed. Under load, every
worker thread could be blocked in the connection pool waiting for a connection held by a request that was
itself waiting for a worker thread to go on (its route after its dependencies, its answer after its route):
the API stood still until the pool's 30 s timeout and then answered 500 — 50 review pages at once on the lab
deployment (issue #34; FastAPI issue 3205 describes the same deadlock). With no more permits than pooled
connections, a request that has a session always finds a connection, and one that waits does so in a thread
of its own, outside the worker pool.

Closing a session gives its permit back, so a route that closes its session early (an upload streaming its
body, server-sent events) does not hold one while it streams; a session used again after that (it may be:
SQLAlchemy begins anew) takes one of the pool's overflow connections.
"""

from __future__ import annotations

import threading

from anyio import CancelScope, CapacityLimiter, to_thread
from sqlalchemy.orm import Session, sessionmaker

from anatomocap.db.session import Database

_RELEASE = "anatomocap.release_permit"


class _PermittedSession(Session):
    """A session that gives its request's permit back when it is first closed."""

    def close(self) -> None:
        try:
            super().close()
        finally:
            release = self.info.pop(_RELEASE, None)
            if release is not None:
                release()


class RequestSessions:
    """Sessions of ``database`` for requests, at most ``permits`` open at once (the pool's size)."""

    def __init__(self, database: Database, permits: int) -> None:
        self._permits = threading.BoundedSemaphore(permits)
        self._sessions = sessionmaker(database.engine, class_=_PermittedSession, expire_on_commit=False)

    async def open(self) -> Session:
        """A new session once a permit is free; close it (``Session.close``) to give the permit back.

        The wait is not cancelled halfway (a permit taken is always handed to a session)."""
        if not self._permits.acquire(blocking=False):
            with CancelScope(shield=True):
                await to_thread.run_sync(self._permits.acquire, limiter=CapacityLimiter(1))
        session = self._sessions()
        session.info[_RELEASE] = self._permits.release
        return session
