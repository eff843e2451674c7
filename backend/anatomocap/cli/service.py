"""Commands that run and administer the service: ``serve`` (``serve_app``), ``viewer`` (``viewer_app``),
``users`` (``users_app``), ``db`` (``db_app``) and ``jobs`` (``jobs_app``), mounted into the ``anatomocap``
command.

There are no default users or passwords: the first admin is created with
``anatomocap users create NAME --role admin``, the password read from standard input (asked twice on a
terminal, read as one line when piped). Both commands work on the database the settings name and bring it
to the current schema first.
"""

from __future__ import annotations

import getpass
import sys
from pathlib import Path
from typing import Annotated

import typer

from anatomocap.cli.groups import command_group
from anatomocap.db.enums import Role

users_app = command_group(no_args_is_help=True)
db_app = command_group(no_args_is_help=True)
jobs_app = command_group(no_args_is_help=True)
serve_app = command_group(add_completion=False)
viewer_app = command_group(add_completion=False)


@users_app.callback()
def users_group() -> None:
    """Users of the service (there are no default users)."""


@db_app.callback()
def db_group() -> None:
    """The service's database."""


@jobs_app.callback()
def jobs_group() -> None:
    """Processing jobs (run by the Celery workers)."""


def _fail(message: str) -> typer.Exit:
    typer.echo(f"error: {message}", err=True)
    return typer.Exit(code=1)


def _read_password() -> str:
    if sys.stdin.isatty():
        password = getpass.getpass("Password: ")
        if getpass.getpass("Repeat the password: ") != password:
            raise _fail("the two passwords differ")
        return password
    return sys.stdin.readline().rstrip("\r\n")


@users_app.command("create")
def create_user(
    name: Annotated[str, typer.Argument(help="Username (2-64 of a-z 0-9 _ . @ -).")],
    role: Annotated[Role, typer.Option("--role", help="What the user may do.")],
    lab: Annotated[str | None, typer.Option("--lab", help="Lab name, created if new; required unless admin.")]
    = None,
) -> None:
    """Create a user; the password comes from standard input (at least 8 characters, not guessable)."""
    from sqlalchemy import select

    from anatomocap.db.migrate import upgrade_database
    from anatomocap.db.models import User
    from anatomocap.db.session import Database
    from anatomocap.services import labs, users
    from anatomocap.services.auth import Passwords, validate_password, validate_username
    from anatomocap.services.errors import ServiceError
    from anatomocap.settings import get_settings

    settings = get_settings()
    try:
        username = validate_username(name)
        if role is not Role.admin and lab is None:
            raise _fail(f"a {role.value} belongs to a lab: give --lab")
        password = _read_password()
        validate_password(password, [username])
    except ServiceError as exc:
        raise _fail(exc.detail) from exc
    upgrade_database(settings.database_url)
    passwords = Passwords(settings.argon2_time_cost, settings.argon2_memory_kib, settings.argon2_parallelism)
    database = Database.from_settings(settings)
    try:
        with database.sessions() as db:
            if db.scalar(select(User.id).where(User.username == username)) is not None:
                raise _fail(f"the username {username!r} is taken")
            lab_id = None
            if lab is not None:
                lab_id = (labs.lab_by_name(db, lab) or labs.create_lab(db, None, lab)).id
            user = users.create_user(db, passwords, None, username=username, password=password, role=role,
                                     lab_id=lab_id)
    except ServiceError as exc:
        raise _fail(exc.detail) from exc
    finally:
        database.dispose()
    typer.echo(f"created {role.value} {user.username!r} (id {user.id}" + (f", lab {lab!r})" if lab else ")"))


@db_app.command("upgrade")
def upgrade(revision: Annotated[str, typer.Argument(help="Target revision.")] = "head") -> None:
    """Migrate the database the settings name (ANATOMOCAP_DATABASE_URL) to the current schema."""
    from anatomocap.db.migrate import upgrade_database
    from anatomocap.settings import get_settings

    upgrade_database(get_settings().database_url, revision)
    typer.echo(f"database at revision {revision}")


@jobs_app.command("sweep")
def sweep_jobs() -> None:
    """Recover lost jobs once (every worker also does this periodically).

    Sends again the stage of a job whose worker stopped beating or whose message was not picked up, fails a
    job whose worker died job_max_attempts times, and discards expired resumable uploads.
    """
    from anatomocap.db.base import utcnow
    from anatomocap.db.session import Database
    from anatomocap.services import sweeps
    from anatomocap.services.queue import WORKER_PUBLISH_RETRY, Dispatcher, celery_app
    from anatomocap.services.storage import LocalStorage
    from anatomocap.settings import get_settings

    settings = get_settings()
    database = Database.from_settings(settings)
    dispatcher = Dispatcher(celery_app(settings), WORKER_PUBLISH_RETRY)
    try:
        with database.sessions() as db:
            storage = LocalStorage(settings.storage_dir)
            report = sweeps.sweep_and_send(db, storage, dispatcher, settings, utcnow())
    finally:
        dispatcher.close()
        database.dispose()
    sent = ", ".join(f"job {d.job_id} ({d.stage})" for d in report.dispatches) or "none"
    failed = ", ".join(f"job {job_id}" for job_id in report.failed) or "none"
    typer.echo(f"sent again: {sent}; failed (worker lost): {failed}; expired uploads discarded: "
               f"{len(report.expired_uploads)}")


@serve_app.callback(invoke_without_command=True)
def serve_command(
    host: Annotated[str, typer.Option("--host", help="Address to listen on.")] = "127.0.0.1",
    port: Annotated[int, typer.Option("--port", help="Port to listen on.")] = 8000,
    data_dir: Annotated[Path | None, typer.Option("--data-dir", help="The service's files (default "
                                                  "ANATOMOCAP_DATA_DIR, else ./anatomocap-data).")] = None,
    example: Annotated[bool, typer.Option("--example/--no-example", help="On a fresh data folder, create an "
                                          "admin (random password, printed once) and a SIMULATED example "
                                          "trial, processed at once.")] = True,
    viewer_port: Annotated[int, typer.Option("--viewer-port", help="Port of the 3D review viewer (0: a free "
                                                "one).")] = 8001,
) -> None:
    """Start the API, the 3D viewer and a worker on the embedded database and broker (or those the
    settings name)."""
    from anatomocap.cli.serve import serve

    serve(host, port, data_dir, example=example, viewer_port=viewer_port)


@viewer_app.callback(invoke_without_command=True)
def viewer_command(
    host: Annotated[str, typer.Option("--host", help="Address to listen on.")] = "127.0.0.1",
    port: Annotated[int, typer.Option("--port", help="Port to listen on (it must be free); the API's "
                                      "ANATOMOCAP_VIEWER_PORT names it.")] = 8001,
    data_dir: Annotated[Path | None, typer.Option("--data-dir", help="The service's files (default "
                                                  "ANATOMOCAP_DATA_DIR, else ./anatomocap-data).")] = None,
) -> None:
    """Run the 3D review viewer for the database the settings name, until SIGTERM or Ctrl-C: the review
    pages of every API process of the deployment drive it through the database."""
    import signal
    import threading

    from anatomocap.db.session import Database
    from anatomocap.services.storage import LocalStorage
    from anatomocap.settings import Settings, get_settings, resolve_secret_key
    from anatomocap.viewer.server import ReviewViewer

    settings = Settings(data_dir=data_dir) if data_dir is not None else get_settings()
    stop = threading.Event()
    previous = signal.signal(signal.SIGTERM, lambda _signum, _frame: stop.set())
    database = Database.from_settings(settings)
    try:
        try:
            viewer = ReviewViewer(database, LocalStorage(settings.storage_dir), resolve_secret_key(settings),
                                  settings.cookie_name, host=host, port=port, poll_s=settings.viewer_poll_s)
        except OSError as exc:
            typer.echo(f"anatomocap viewer: {exc}", err=True)
            raise typer.Exit(1) from exc
        typer.echo(f"anatomocap viewer: listening on {host}:{viewer.port}")
        try:
            # Timed waits: a signal delivered to one of viser's threads runs its handler only when this (main)
            # thread wakes up; an endless wait would never see SIGTERM then.
            while not stop.wait(0.5):
                pass
        except KeyboardInterrupt:
            pass
        finally:
            viewer.stop()
    finally:
        database.dispose()
        signal.signal(signal.SIGTERM, previous)
