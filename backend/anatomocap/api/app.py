"""The FastAPI application: ``create_app(settings)``, everything under ``/api/v1``."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI
from uvicorn.middleware.proxy_headers import ProxyHeadersMiddleware

from anatomocap import __version__
from anatomocap.api.access_log import install_access_log_filter
from anatomocap.api.problems import install_problem_handlers
from anatomocap.api.request_sessions import RequestSessions
from anatomocap.api.routes import (
    agents,
    audit,
    augmenter_models,
    auth,
    calibrations,
    datasets,
    detector_models,
    health,
    jobs,
    kinematics,
    reports,
    results,
    review,
    rigs,
    sessions,
    subjects,
    trials,
    uploads,
    users,
)
from anatomocap.api.routes.frontend import install_frontend
from anatomocap.api.security_headers import SecurityHeaders
from anatomocap.db.session import Database
from anatomocap.services.auth import Passwords
from anatomocap.services.login_throttle import LoginThrottle, ThrottleLimits
from anatomocap.services.queue import REQUEST_PUBLISH_RETRY, Dispatcher, celery_app
from anatomocap.services.storage import LocalStorage
from anatomocap.settings import Settings, get_settings, resolve_secret_key

API_PREFIX = "/api/v1"
#: uvicorn's options for every API server (``anatomocap serve``, the Dockerfile and docker-compose.yml's
#: ``--no-server-header --no-proxy-headers``): no ``Server`` header, and no belief in ``X-Forwarded-For``
#: from any peer (uvicorn's default believes 127.0.0.1's); trusted proxies are the app's setting.
API_SERVER_OPTIONS = {"server_header": False, "proxy_headers": False}
ROUTERS = (health.router, auth.router, users.router, subjects.router, sessions.router, rigs.router,
           calibrations.router, calibrations.rig_router, trials.router, uploads.router, jobs.router,
           results.router, audit.router, agents.router, agents.trial_router, review.router,
           detector_models.router, augmenter_models.router, datasets.router, kinematics.router,
           reports.router)


def create_app(settings: Settings) -> FastAPI:
    """The API for one deployment. The database must be migrated (``anatomocap db upgrade``).

    The client's address (the login limits') is the TCP peer: the servers run with uvicorn's proxy headers
    off (``API_SERVER_OPTIONS``); only when ``settings.trusted_proxies`` names the reverse proxies does the
    app take the client from their ``X-Forwarded-For`` (the rightmost address that is not a trusted proxy)
    and the scheme from ``X-Forwarded-Proto``.

    ``app.state`` holds the settings, the ``Database`` (engine and sessions), the password hasher, the key
    that signs session cookies (generated into ``data_dir`` on first start if not configured), the file
    ``storage`` and the ``dispatcher`` that sends job stages to the broker.
    """
    database = Database.from_settings(settings)
    dispatcher = Dispatcher(celery_app(settings), REQUEST_PUBLISH_RETRY)

    @asynccontextmanager
    async def lifespan(_app: FastAPI) -> AsyncIterator[None]:
        yield
        dispatcher.close()
        database.dispose()

    app = FastAPI(
        title="anatomocap",
        version=__version__,
        summary="Markerless motion capture of 40 surface anatomical landmarks from calibrated cameras.",
        openapi_url=f"{API_PREFIX}/openapi.json",
        docs_url=f"{API_PREFIX}/docs",
        redoc_url=None,
        lifespan=lifespan,
    )
    app.state.settings = settings
    app.state.database = database
    app.state.request_sessions = RequestSessions(database, settings.database_pool_size)
    app.state.passwords = Passwords(settings.argon2_time_cost, settings.argon2_memory_kib,
                                    settings.argon2_parallelism, workers=settings.login_hash_concurrency)
    app.state.login_throttle = LoginThrottle(ThrottleLimits(
        pair_attempts=settings.login_pair_attempts, account_attempts=settings.login_account_attempts,
        address_attempts=settings.login_address_attempts, window_s=settings.login_window_s,
        known_address_s=settings.login_known_address_s, hash_concurrency=settings.login_hash_concurrency,
        hash_wait_s=settings.login_hash_wait_s))
    app.state.secret_key = resolve_secret_key(settings)
    app.state.storage = LocalStorage(settings.storage_dir)
    app.state.dispatcher = dispatcher
    install_problem_handlers(app)
    install_access_log_filter()
    for router in ROUTERS:
        app.include_router(router, prefix=API_PREFIX)
    install_frontend(app)
    app.add_middleware(SecurityHeaders, viewer_port=settings.viewer_port, docs_path=app.docs_url)
    if settings.trusted_proxy_networks:
        app.add_middleware(ProxyHeadersMiddleware, trusted_hosts=settings.trusted_proxy_networks)
    return app


def ready_to_serve(app: FastAPI) -> FastAPI:
    """``app`` with every route's state built now, at the server's start: FastAPI builds an included route's
    dependencies and handler at its first request otherwise, about 0.5 s of CPU per process spent on the first
    requests (issue #34: 50 review pages opening at once on fresh processes). Building the OpenAPI document
    builds them all, and serves ``/openapi.json`` from then on."""
    app.openapi()
    return app


def asgi_app() -> FastAPI:
    """The API for the settings in the environment (``uvicorn --factory anatomocap.api.app:asgi_app``), ready
    to serve."""
    return ready_to_serve(create_app(get_settings()))
