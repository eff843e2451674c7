"""Login throttling: a bound on concurrent password hashing, and attempt limits per account and per address.

Each argon2id verification costs its memory (64 MiB by default) and lanes for a fraction of a second, so
unbounded concurrent logins take the machine's memory and cores from every other request (issue 16,
finding 3). :class:`LoginThrottle` gives every login attempt, before any hashing or database work:

- a sliding window of attempts per account (normalised username) and per client address; an attempt over
  either limit is refused at once with the seconds until the window lets one through (``Retry-After``);
  a successful login clears its account's attempts and gives its address attempt back;
- a bounded semaphore around the verification: at most ``hash_concurrency`` run at once, and an attempt
  that cannot start within ``hash_wait_s`` is refused as busy instead of queueing without end.

The counts live in the process (each API process throttles what it receives). OWASP's Authentication
Cheat Sheet ("Login Throttling") and RFC 6585 §4 (429, ``Retry-After``) are the sources of the behaviour.
"""

from __future__ import annotations

import contextlib
import math
import threading
import time
from collections import defaultdict, deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass

from anatomocap.services.auth import normalise_username
from anatomocap.services.errors import TooManyRequests

#: Windows kept before the empty ones are dropped (many accounts or addresses tried once).
_PRUNE_ABOVE = 10_000


@dataclass(frozen=True)
class ThrottleLimits:
    """Attempts allowed per ``window_s`` for one account and for one address; concurrent verifications."""

    account_attempts: int = 5
    address_attempts: int = 20
    window_s: float = 300.0
    hash_concurrency: int = 2
    hash_wait_s: float = 2.0


class LoginThrottle:
    """Thread-safe attempt windows and the hashing semaphore of one API process."""

    def __init__(self, limits: ThrottleLimits, clock: Callable[[], float] = time.monotonic) -> None:
        self.limits = limits
        self._clock = clock
        self._lock = threading.Lock()
        self._attempts: dict[tuple[str, str], deque[float]] = defaultdict(deque)
        self._hashing = threading.BoundedSemaphore(limits.hash_concurrency)

    def _window(self, key: tuple[str, str], now: float) -> deque[float]:
        window = self._attempts[key]
        while window and window[0] <= now - self.limits.window_s:
            window.popleft()
        return window

    def _refuse_if_full(self, key: tuple[str, str], limit: int, now: float, what: str) -> None:
        window = self._window(key, now)
        if len(window) >= limit:
            retry_after_s = max(1, math.ceil(window[0] + self.limits.window_s - now))
            raise TooManyRequests(f"too many login attempts for this {what}; retry in {retry_after_s} s",
                                  problem_type="login-throttled", retry_after_s=retry_after_s, limit=limit,
                                  window_s=self.limits.window_s, scope=what)

    @contextlib.contextmanager
    def attempt(self, username: str, address: str | None) -> Iterator[None]:
        """Count one login attempt and hold a hashing slot for the block; the block raising (wrong password)
        keeps the attempt counted, a block that returns (success) clears the account's attempts.

        Raises:
            TooManyRequests: ``login-throttled`` over a limit, ``login-busy`` when no hashing slot frees up
                within ``hash_wait_s``; both carry ``retry_after_s``.
        """
        account, place = ("account", normalise_username(username)), ("address", address or "unknown")
        now = self._clock()
        with self._lock:
            if len(self._attempts) > _PRUNE_ABOVE:
                for key in [key for key in self._attempts if not self._window(key, now)]:
                    del self._attempts[key]
            self._refuse_if_full(account, self.limits.account_attempts, now, "account")
            self._refuse_if_full(place, self.limits.address_attempts, now, "address")
            self._attempts[account].append(now)
            self._attempts[place].append(now)
        if not self._hashing.acquire(timeout=self.limits.hash_wait_s):
            raise TooManyRequests("the server is busy checking other logins; retry shortly",
                                  problem_type="login-busy", retry_after_s=1)
        try:
            yield
        finally:
            self._hashing.release()
        with self._lock:
            self._attempts.pop(account, None)
            window = self._window(place, self._clock())
            if window:
                window.pop()
