"""Credentials: argon2id passwords, bearer API tokens and browser sessions.

Secrets are never stored: API tokens and session ids are 256-bit random strings of which only the SHA-256
is kept (a database leak gives nothing to log in with); they are looked up by that digest and compared in
constant time. The session cookie carries the id with an HMAC-SHA256 signature under the deployment's
secret key, so a forged cookie is refused before any lookup and changing the key ends every session.
"""

from __future__ import annotations

import base64
import contextlib
import hashlib
import hmac
import os
import re
import secrets
import threading
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from datetime import datetime, timedelta

from argon2 import PasswordHasher, Type
from argon2.exceptions import InvalidHashError, VerificationError
from sqlalchemy import delete, select
from sqlalchemy.orm import Session
from zxcvbn import zxcvbn

from anatomocap.db.enums import TokenKind
from anatomocap.db.models import ApiToken, BrowserSession, User
from anatomocap.services import audit
from anatomocap.services.common import Actor, Page, paginate
from anatomocap.services.errors import AuthenticationFailed, InvalidInput, NotFound

TOKEN_PREFIX = "amc_"
USERNAME_PATTERN = r"^[a-z0-9][a-z0-9_.@-]{1,63}$"
MIN_PASSWORD_LENGTH = 8
MAX_PASSWORD_LENGTH = 1024
#: zxcvbn's score (0-4) a password needs: 3 is "safely unguessable", about 10⁸ guesses.
MIN_PASSWORD_SCORE = 3
ESTIMATED_LENGTH = 72
#: ``last_used_at`` / ``last_seen_at`` are written at most this often per credential.
_TOUCH_INTERVAL = timedelta(seconds=60)


def validate_password(password: str, user_inputs: Sequence[str] = ()) -> None:
    """Refuse empty, too short, absurdly long, common or trivial passwords (NIST SP 800-63B: at least 8
    characters, and none from lists of common or expected values).

    Strength is zxcvbn's estimate (Wheeler 2016: dictionaries of common passwords, names and words, keyboard
    patterns, repeats, sequences, dates, and ``user_inputs`` such as the username): at least
    ``MIN_PASSWORD_SCORE``, i.e. about 10⁸ guesses. It is estimated on the first ``ESTIMATED_LENGTH``
    characters, the estimator's limit (its cost grows steeply with length); a longer password is at least as
    strong as its beginning.

    Raises:
        InvalidInput: with type ``weak-password`` and, for a guessable password, the estimator's ``warning``
            and ``suggestions``.
    """
    if len(password) < MIN_PASSWORD_LENGTH or not password.strip():
        raise InvalidInput(f"a password needs at least {MIN_PASSWORD_LENGTH} characters, not all blank",
                           problem_type="weak-password", min_length=MIN_PASSWORD_LENGTH)
    if len(password) > MAX_PASSWORD_LENGTH:
        raise InvalidInput(f"a password has at most {MAX_PASSWORD_LENGTH} characters",
                           problem_type="weak-password", max_length=MAX_PASSWORD_LENGTH)
    estimate = zxcvbn(password[:ESTIMATED_LENGTH], user_inputs=list(user_inputs), max_length=ESTIMATED_LENGTH)
    if estimate["score"] < MIN_PASSWORD_SCORE:
        feedback = estimate["feedback"]
        reasons = " ".join(filter(None, [feedback["warning"], *feedback["suggestions"]]))
        raise InvalidInput(f"this password is too easy to guess{': ' + reasons if reasons else ''}",
                           problem_type="weak-password", warning=feedback["warning"],
                           suggestions=feedback["suggestions"])


def _background_priority() -> None:
    """Lower the calling thread to the lowest CPU priority (Linux: nice is per thread, and the lanes argon2
    starts inherit it), so that hashing never takes the cores from the requests being answered."""
    with contextlib.suppress(AttributeError, OSError):
        os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), 19)


class Passwords:
    """argon2id hashing with the deployment's cost parameters (time passes, memory KiB, lanes).

    Hashes are computed by ``workers`` threads of the lowest CPU priority (at most that many at once, each
    taking ``memory_kib``); the caller waits for its result.
    """

    def __init__(self, time_cost: int, memory_kib: int, parallelism: int, *, workers: int = 2) -> None:
        self._hasher = PasswordHasher(time_cost=time_cost, memory_cost=memory_kib, parallelism=parallelism,
                                      type=Type.ID)
        self._pool = ThreadPoolExecutor(workers, thread_name_prefix="argon2", initializer=_background_priority)
        # Verified against when the user does not exist, so that the answer takes as long either way.
        self._absent_user_hash = self._pool.submit(self._hasher.hash, secrets.token_urlsafe(16)).result()

    def hash(self, password: str, user_inputs: Sequence[str] = ()) -> str:
        """The PHC string of an acceptable password. Raises ``InvalidInput`` (see ``validate_password``)."""
        validate_password(password, user_inputs)
        return self._pool.submit(self._hasher.hash, password).result()

    def rehash(self, password: str) -> str:
        """The PHC string, under the current cost parameters, of a password that was accepted when it was set
        (a login's): not checked again, so that a rule made stricter since does not lock its owner out."""
        return self._pool.submit(self._hasher.hash, password).result()

    def verify(self, password_hash: str | None, password: str) -> bool:
        """Whether ``password`` matches; ``None`` (no such user) costs a full verification and is False."""
        try:
            matches = self._pool.submit(self._hasher.verify, password_hash or self._absent_user_hash,
                                        password).result()
        except (VerificationError, InvalidHashError):
            return False
        return matches and password_hash is not None

    def needs_rehash(self, password_hash: str) -> bool:
        return self._hasher.check_needs_rehash(password_hash)


def normalise_username(username: str) -> str:
    return username.strip().lower()


def validate_username(username: str) -> str:
    """The normalised username (trimmed, lower case) if it follows ``USERNAME_PATTERN``.

    Raises:
        InvalidInput: with type ``invalid-username``.
    """
    normalised = normalise_username(username)
    if not re.fullmatch(USERNAME_PATTERN, normalised):
        raise InvalidInput(f"username {username!r}: 2 to 64 of a-z 0-9 _ . @ -, first a letter or digit",
                           problem_type="invalid-username", pattern=USERNAME_PATTERN)
    return normalised


def authenticate(db: Session, passwords: Passwords, username: str, password: str, now: datetime) -> User:
    """The active user with these credentials; upgrades the stored hash if the cost parameters changed.

    Raises:
        AuthenticationFailed: unknown user, wrong password or deactivated account (one answer for all).
    """
    user = db.scalar(select(User).where(User.username == normalise_username(username)))
    if not passwords.verify(user.password_hash if user else None, password) or not user or not user.is_active:
        raise AuthenticationFailed("wrong username or password, or the account is deactivated",
                                   problem_type="invalid-credentials")
    if passwords.needs_rehash(user.password_hash):
        user.password_hash = passwords.rehash(password)
    user.last_login_at = now
    return user


def _digest(secret: str) -> str:
    return hashlib.sha256(secret.encode()).hexdigest()


def issue_token(db: Session, user: User, kind: TokenKind, name: str, lifetime: timedelta,
                now: datetime) -> tuple[ApiToken, str]:
    """Add a token for ``user`` (caller commits); returns the row and the secret, to show exactly once.

    The user's expired tokens are deleted on the way.
    """
    db.execute(delete(ApiToken).where(ApiToken.user_id == user.id, ApiToken.expires_at <= now))
    secret = TOKEN_PREFIX + secrets.token_urlsafe(32)
    token = ApiToken(user_id=user.id, kind=kind, name=name, token_hash=_digest(secret),
                     prefix=secret[: len(TOKEN_PREFIX) + 6], expires_at=now + lifetime)
    db.add(token)
    db.flush()
    return token, secret


def resolve_token(db: Session, secret: str, now: datetime) -> ApiToken:
    """The live token whose secret this is (its user loaded); notes when it was last used.

    Raises:
        AuthenticationFailed: ``invalid-token`` (unknown, revoked, malformed, user deactivated) or
            ``token-expired``.
    """
    digest = _digest(secret)
    token = None
    if secret.startswith(TOKEN_PREFIX):
        token = db.scalar(select(ApiToken).where(ApiToken.token_hash == digest))
    if token is None or not hmac.compare_digest(token.token_hash, digest) or not token.user.is_active:
        raise AuthenticationFailed("the API token is not valid (unknown or revoked)",
                                   problem_type="invalid-token")
    if token.expires_at <= now:
        raise AuthenticationFailed(f"the API token {token.prefix}… expired at {token.expires_at.isoformat()}",
                                   problem_type="token-expired", expired_at=token.expires_at.isoformat())
    if token.last_used_at is None or now - token.last_used_at >= _TOUCH_INTERVAL:
        token.last_used_at = now
        db.commit()
    return token


def _sign(key: bytes, session_id: str) -> str:
    mac = hmac.new(key, b"anatomocap-session:" + session_id.encode(), hashlib.sha256).digest()
    return base64.urlsafe_b64encode(mac).rstrip(b"=").decode()


def start_browser_session(db: Session, user: User, lifetime: timedelta, key: bytes,
                          now: datetime) -> tuple[BrowserSession, str]:
    """Add a browser session (caller commits); returns it and the cookie value ``<id>.<signature>``.

    The user's expired sessions are deleted on the way.
    """
    db.execute(delete(BrowserSession).where(BrowserSession.user_id == user.id,
                                            BrowserSession.expires_at <= now))
    session_id = secrets.token_urlsafe(32)
    session = BrowserSession(user_id=user.id, session_hash=_digest(session_id),
                             csrf_token=secrets.token_urlsafe(32), expires_at=now + lifetime)
    db.add(session)
    db.flush()
    return session, f"{session_id}.{_sign(key, session_id)}"


def resolve_browser_session(db: Session, cookie: str, key: bytes, now: datetime) -> BrowserSession:
    """The live session a cookie names (its user loaded).

    Raises:
        AuthenticationFailed: ``invalid-session`` (bad signature, unknown, ended, user deactivated) or
            ``session-expired``.
    """
    session_id, _, signature = cookie.rpartition(".")
    session = None
    if session_id and hmac.compare_digest(signature.encode(), _sign(key, session_id).encode()):
        session = db.scalar(select(BrowserSession).where(BrowserSession.session_hash == _digest(session_id)))
    if session is None or not session.user.is_active:
        raise AuthenticationFailed("the session cookie is not valid; log in again",
                                   problem_type="invalid-session")
    if session.expires_at <= now:
        raise AuthenticationFailed(f"the session expired at {session.expires_at.isoformat()}; log in again",
                                   problem_type="session-expired", expired_at=session.expires_at.isoformat())
    if session.last_seen_at is None or now - session.last_seen_at >= _TOUCH_INTERVAL:
        session.last_seen_at = now
        db.commit()
    return session


def end_browser_session(db: Session, session: BrowserSession) -> None:
    db.delete(session)
    db.commit()


def revoke_token(db: Session, token: ApiToken) -> None:
    db.delete(token)
    db.commit()


def list_tokens(db: Session, actor: Actor, *, limit: int, offset: int) -> Page[ApiToken]:
    """The actor's own tokens, newest first."""
    statement = select(ApiToken).where(ApiToken.user_id == actor.user_id).order_by(ApiToken.id.desc())
    return paginate(db, statement, limit, offset)


def get_token(db: Session, actor: Actor, token_id: int) -> ApiToken:
    """One of the actor's own tokens (another user's is not found)."""
    token = db.get(ApiToken, token_id)
    if token is None or token.user_id != actor.user_id:
        raise NotFound("API token", token_id)
    return token


def create_personal_token(db: Session, actor: Actor, name: str, *, days: int, max_days: int,
                          now: datetime) -> tuple[ApiToken, str]:
    """A personal token for the actor, valid ``days``; returns the row and the secret (shown once).

    Raises:
        InvalidInput: ``days`` beyond the deployment's ``max_days`` (type ``token-lifetime``).
    """
    if not 1 <= days <= max_days:
        raise InvalidInput(f"a personal token lives 1 to {max_days} days, not {days}",
                           problem_type="token-lifetime", max_days=max_days)
    user = db.get_one(User, actor.user_id)
    token, secret = issue_token(db, user, TokenKind.personal, name, timedelta(days=days), now)
    audit.record(db, actor, "create", "api_token", token.id, user.lab_id, name=name,
                 expires_at=token.expires_at.isoformat())
    db.commit()
    return token, secret


def delete_token(db: Session, actor: Actor, token_id: int) -> None:
    token = get_token(db, actor, token_id)
    audit.record(db, actor, "delete", "api_token", token.id, token.user.lab_id, name=token.name)
    db.delete(token)
    db.commit()
