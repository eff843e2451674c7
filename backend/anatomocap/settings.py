"""Deployment settings of the service (api, workers, commands), from ``ANATOMOCAP_*`` environment variables.

One class, :class:`Settings`, behind the cached :func:`get_settings`. Everything that depends on where the
service runs lives here; the core never reads settings. Derived defaults follow ``data_dir``: the embedded
SQLite database ``<data_dir>/anatomocap.db`` and the embedded Celery broker ``<data_dir>/broker.db``.

The secret key that signs session cookies is never a hard-coded default: when ``ANATOMOCAP_SECRET_KEY`` is
not set, :func:`resolve_secret_key` generates one on first start and keeps it in ``<data_dir>/secret_key``
(owner-only permissions), so sessions survive restarts.
"""

from __future__ import annotations

import functools
import ipaddress
import os
import secrets
import tempfile
from pathlib import Path
from typing import Literal

from pydantic import Field, SecretStr, field_validator, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from anatomocap.io._archive import DEFAULT_MAX_CHECKPOINT_BYTES, DEFAULT_MAX_UNPACKED_BYTES

SECRET_KEY_FILE = "secret_key"
_MIN_SECRET_BYTES = 32


class Settings(BaseSettings):
    """Deployment settings. Every field can be set as ``ANATOMOCAP_<FIELD>`` (case-insensitive)."""

    model_config = SettingsConfigDict(env_prefix="ANATOMOCAP_", frozen=True, extra="ignore")

    data_dir: Path = Field(Path("./anatomocap-data"), description="Root of the service's files.")
    database_url: str = Field("", description="SQLAlchemy URL; default sqlite:///<data_dir>/anatomocap.db.")
    broker_url: str = Field("", description="Celery broker; default sqla+sqlite:///<data_dir>/broker.db.")
    secret_key: SecretStr | None = Field(None, description="Signs session cookies; generated if unset.")
    database_pool_size: int = Field(20, ge=1, le=200, description=(
        "Pooled database connections per process (10 more may open beyond them). An API process lets at most "
        "this many requests hold a database session at once; the others wait for one without taking a "
        "worker thread (api/request_sessions.py)."))

    max_request_bytes: int = Field(4 << 20, gt=0, description=(
        "Largest JSON or form request body, calibration files included (videos and detections are streamed "
        "and have their own limits)."))
    max_calibration_bytes: int = Field(1 << 20, gt=0, description="Largest calibration file accepted.")
    max_detections_bytes: int = Field(1 << 30, gt=0, description="Largest 2D detections .npz accepted.")
    max_wand_bytes: int = Field(256 << 20, gt=0, description="Largest wand recording .npz accepted.")
    max_video_bytes: int = Field(50 << 30, gt=0, description="Largest video accepted (per camera).")
    max_unpacked_bytes: int = Field(DEFAULT_MAX_UNPACKED_BYTES, gt=0, description=(
        "Largest decompressed size of an uploaded .npz (detections, wand recording): the sizes its zip "
        "directory and .npy headers declare are checked before anything is decompressed."))
    max_checkpoint_bytes: int = Field(DEFAULT_MAX_CHECKPOINT_BYTES, gt=0, description=(
        "Largest detector checkpoint accepted, as uploaded and as unpacked (a ResNet-50 FPN Keypoint R-CNN "
        "is about 240 MB)."))
    max_ground_truth_bytes: int = Field(1 << 30, gt=0, description="Largest ground-truth recording accepted.")
    upload_chunk_bytes: int = Field(8 << 20, gt=0, description="Largest chunk of a resumable upload.")
    upload_lifetime_s: int = Field(7 * 24 * 3600, gt=0, description=(
        "An unfinished resumable upload is discarded this long after it was opened."))

    detect_queue: Literal["gpu", "cpu"] = Field("gpu", description=(
        "Queue of detection from video: gpu when a worker consumes the gpu queue (the embedded worker consumes "
        "both), cpu in a deployment without a GPU worker."))
    job_heartbeat_s: float = Field(5.0, gt=0, description="How often a worker writes its job's heartbeat.")
    job_progress_interval_s: float = Field(1.0, gt=0, description=(
        "While a stage's progress changes, a worker writes it (overall and, for detection, per camera) at most "
        "this often; else only with the heartbeat."))
    job_heartbeat_timeout_s: float = Field(60.0, gt=0, description=(
        "A running job whose heartbeat is older than this has lost its worker; the sweeper starts its stage "
        "again (up to job_max_attempts starts per stage) or fails it."))
    job_dispatch_timeout_s: float = Field(300.0, gt=0, description=(
        "A job stage sent to the queue and not picked up for this long is sent again (the message may have "
        "been lost with a broker or a worker); duplicates are ignored by the workers."))
    job_max_attempts: int = Field(3, ge=1, description="Starts of one stage before a job whose worker keeps "
                                  "dying is failed.")
    sweep_interval_s: float = Field(30.0, gt=0, description="How often each worker runs the sweeper.")
    task_soft_time_limit_s: int = Field(3600, gt=0, description=(
        "A message's stages running longer fail their job (a worker runs a job's next stage in the same message "
        "only while at most half of this has passed)."))
    task_time_limit_s: int = Field(3900, gt=0, description="A message (its stages) running longer is killed.")
    task_retry_max: int = Field(8, ge=0, description="Retries of a stage after a database or broker error.")
    task_retry_backoff_s: float = Field(1.0, gt=0, description="First retry delay; doubles on each retry.")
    task_retry_backoff_max_s: float = Field(60.0, gt=0, description="Longest retry delay.")
    broker_polling_interval_s: float = Field(0.05, gt=0, le=5, description=(
        "Embedded SQLite broker: how long a worker waits before looking into empty queues again (each look "
        "is one small query per queue); a stage hand-off waits at most this long."))
    broker_visibility_timeout_s: int = Field(6 * 3600, gt=0, description=(
        "Redis broker: an unacknowledged message (its worker died) is delivered again after this long."))

    viewer_port: int | None = Field(None, ge=1, le=65535, description=(
        "Port of the 3D review viewer (`anatomocap viewer`), which browsers reach at the API's host name; "
        "unset: GET /trials/{id}/viewer answers 503 viewer-unavailable (`anatomocap serve` sets it)."))
    viewer_poll_s: float = Field(0.02, gt=0, le=5, description=(
        "How often the viewer reads the state the review page wrote through the API (one small query "
        "while a 3D view is open): the longest wait from a PUT to the scene's update."))

    token_lifetime_s: int = Field(24 * 3600, gt=0, description="Lifetime of tokens from POST /auth/token.")
    personal_token_max_days: int = Field(365, gt=0, description="Longest lifetime of a personal API token.")
    session_lifetime_s: int = Field(12 * 3600, gt=0, description="Lifetime of a browser session.")
    cookie_name: str = Field("anatomocap_session", pattern=r"^[A-Za-z0-9_\-]+$")
    cookie_secure: bool = Field(False, description="Send the session cookie over HTTPS only (behind TLS).")
    cookie_domain: str | None = None
    cookie_samesite: Literal["lax", "strict"] = "lax"
    csrf_header: str = "X-CSRF-Token"

    login_pair_attempts: int = Field(5, ge=1, description=(
        "Login attempts per account from one client address within login_window_s (a success clears them); "
        "more answer 429."))
    login_account_attempts: int = Field(30, ge=1, description=(
        "Login attempts per account within login_window_s from addresses it has not signed in from lately; "
        "more answer 429 (its addresses of the last login_known_address_s are not refused by this limit)."))
    login_address_attempts: int = Field(20, ge=1, description=(
        "Failed login attempts per client address within login_window_s; more answer 429."))
    login_known_address_s: float = Field(30 * 24 * 3600.0, gt=0, description=(
        "How long an address an account signed in from is exempt from the account's limit."))
    trusted_proxies: str = Field("", description=(
        "Comma-separated addresses or networks (CIDR) of the reverse proxies in front of the API, whose "
        "X-Forwarded-For and X-Forwarded-Proto are believed; empty (the default): the client is the peer."))
    login_window_s: float = Field(300.0, gt=0, description="The sliding window of the login attempt limits.")
    login_hash_concurrency: int = Field(2, ge=1, description=(
        "Password verifications running at once per API process (each takes argon2_memory_kib)."))
    login_hash_wait_s: float = Field(2.0, gt=0, description=(
        "Longest wait for a verification slot before a login answers 429 login-busy."))
    argon2_time_cost: int = Field(3, ge=1, description="Argon2id passes (RFC 9106 second recommendation).")
    argon2_memory_kib: int = Field(64 * 1024, ge=8, description="Argon2id memory in KiB.")
    argon2_parallelism: int = Field(4, ge=1)

    @field_validator("trusted_proxies")
    @classmethod
    def _proxy_networks(cls, value: str) -> str:
        """Each entry an IP address or a CIDR network, written as ``ipaddress`` writes it (a network with
        host bits, ``10.0.0.7/24``, becomes ``10.0.0.0/24``); no wildcard."""
        entries = []
        for entry in (entry.strip() for entry in value.split(",")):
            if not entry:
                continue
            try:
                entries.append(str(ipaddress.ip_network(entry, strict=False)) if "/" in entry
                               else str(ipaddress.ip_address(entry)))
            except ValueError:
                raise ValueError(f"trusted_proxies: {entry!r} is not an IP address or network (CIDR); list "
                                 "the proxies' addresses, e.g. 10.0.0.5,172.18.0.0/16") from None
        return ",".join(entries)

    @property
    def trusted_proxy_networks(self) -> list[str]:
        """The ``trusted_proxies`` entries (addresses or CIDR networks); empty when no proxy is trusted."""
        return self.trusted_proxies.split(",") if self.trusted_proxies else []

    @model_validator(mode="after")
    def _derived_defaults(self) -> Settings:
        # Absolute, so that the api and the worker it starts agree whatever their working directories.
        object.__setattr__(self, "data_dir", self.data_dir.expanduser().resolve())
        if not self.database_url:
            object.__setattr__(self, "database_url", f"sqlite:///{self.data_dir / 'anatomocap.db'}")
        if not self.broker_url:
            object.__setattr__(self, "broker_url", f"sqla+sqlite:///{self.data_dir / 'broker.db'}")
        if self.task_time_limit_s <= self.task_soft_time_limit_s:
            raise ValueError(f"task_time_limit_s ({self.task_time_limit_s}) must exceed "
                             f"task_soft_time_limit_s ({self.task_soft_time_limit_s}): the soft limit fails "
                             "the job cleanly first")
        return self

    @property
    def storage_dir(self) -> Path:
        """Root of the local file storage (uploads and results)."""
        return self.data_dir / "storage"


def private_file(path: Path) -> Path:
    """``path`` created empty if missing, in an owner-only folder, and made owner-only (0600): SQLite files
    (their -wal, -shm and -journal files take the same mode)."""
    private_folder(path.parent)
    os.close(os.open(path, os.O_CREAT | os.O_RDWR, 0o600))
    os.chmod(path, 0o600)
    return path


def private_folder(path: Path) -> Path:
    """``path`` created owner-only (0700) with its missing parents; an existing folder keeps its mode."""
    if not path.is_dir():
        path.mkdir(mode=0o700, parents=True, exist_ok=True)
    return path


def resolve_secret_key(settings: Settings) -> bytes:
    """The key that signs session cookies: the configured one, else the one kept in ``data_dir``.

    The data folder is made owner-only (0700) on the way: it holds the SQLite database and broker (password
    hashes, tokens' digests), the storage and the key, which no other local user may read.

    On first start (no key configured, no key file) a 256-bit key is generated and written to
    ``<data_dir>/secret_key`` with owner-only permissions (mkstemp's 0600). The complete file is hard-linked
    into place, which fails if the name exists, so two processes starting together end up with the same key
    and neither ever reads a half-written one.

    Raises:
        ValueError: a configured or stored key shorter than 32 bytes.
    """
    private_folder(settings.data_dir)
    os.chmod(settings.data_dir, 0o700)
    if settings.secret_key is not None:
        key = settings.secret_key.get_secret_value().encode()
        source = "ANATOMOCAP_SECRET_KEY"
    else:
        path = settings.data_dir / SECRET_KEY_FILE
        if not path.exists():
            fd, tmp = tempfile.mkstemp(prefix=".secret_key.", dir=settings.data_dir)
            try:
                with os.fdopen(fd, "w") as handle:
                    handle.write(secrets.token_urlsafe(_MIN_SECRET_BYTES))
                os.link(tmp, path)
            except FileExistsError:
                pass
            finally:
                os.unlink(tmp)
        key = path.read_text().strip().encode()
        source = str(path)
    if len(key) < _MIN_SECRET_BYTES:
        raise ValueError(f"the secret key from {source} has {len(key)} bytes, fewer than {_MIN_SECRET_BYTES}")
    return key


@functools.cache
def get_settings() -> Settings:
    """The process's settings, read once from the environment."""
    return Settings()
