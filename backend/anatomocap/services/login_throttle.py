"""Login throttling: a bound on concurrent password hashing, and attempt limits that slow guessing without
letting anyone lock an account's owner out.

Each argon2id verification costs its memory (64 MiB by default) and lanes for a fraction of a second, so
unbounded concurrent logins take the machine's memory and cores from every other request (issue 16,
finding 3). A lockout counted per account alone hands attackers a denial of service: five wrong passwords
for a known user name refused its owner's right one for 300 s (issue 34, finding 4). :class:`LoginThrottle`
gives every login attempt, before any hashing or database work, three sliding windows:

- per (account, address) pair, the tight limit (``pair_attempts``, 5 per 300 s): someone guessing one
  account from one place is stopped, and only there;
- per address (``address_attempts``, 20 per 300 s): one place trying many accounts (password spraying);
- per account (``account_attempts``, 30 per 300 s), counted and enforced only for addresses the account
  has not signed in from within ``known_address_s`` (30 days): guessing one account from many places is
  slowed to that rate, while its owner, from an address they signed in from lately, is never refused by it.

An attempt over a limit is refused at once with the seconds until its window lets one through
(``Retry-After``). A success clears its pair's attempts, gives its address and account attempt back, and
makes the address known to the account; it leaves the other addresses' account attempts counted (the
owner signing in does not reset a distributed attack's count). A bounded semaphore around the verification
lets at most ``hash_concurrency`` run at once; an attempt that cannot start within ``hash_wait_s`` is
refused as busy instead of queueing without end.

The design is OWASP's: the Authentication Cheat Sheet ("Login Throttling", "Account Lockout": lockouts must
not let an attacker lock other users out) and "Slow Down Online Guessing Attacks with Device Cookies"
(the lockout applies to clients the account has not authenticated from; a trusted client keeps its own
counter), with the client's address as its device identity — so an attacker behind the owner's own
address (the same NAT) shares the owner's pair limit, and an owner at a new address during a distributed
attack waits for the account's window. RFC 6585 §4 gives 429 and ``Retry-After``. The address is the TCP
peer, or the client a trusted proxy names (``Settings.trusted_proxies``). The counts and the known
addresses live in the process (each API process throttles what it receives; a restart forgets them).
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
#: Addresses remembered per account (the most recent successes).
_KNOWN_PER_ACCOUNT = 16


@dataclass(frozen=True)
class ThrottleLimits:
    """Attempts allowed per ``window_s`` for one (account, address) pair, one address and one account (from
    addresses it has not signed in from within ``known_address_s``); concurrent verifications."""

    pair_attempts: int = 5
    account_attempts: int = 30
    address_attempts: int = 20
    window_s: float = 300.0
    known_address_s: float = 30 * 24 * 3600.0
    hash_concurrency: int = 2
    hash_wait_s: float = 2.0


class LoginThrottle:
    """Thread-safe attempt windows, known addresses and the hashing semaphore of one API process."""

    def __init__(self, limits: ThrottleLimits, clock: Callable[[], float] = time.monotonic) -> None:
        self.limits = limits
        self._clock = clock
        self._lock = threading.Lock()
        self._attempts: dict[tuple[str, ...], deque[float]] = defaultdict(deque)
        self._known: dict[str, dict[str, float]] = {}  # account -> {address: time of its last success}
        self._hashing = threading.BoundedSemaphore(limits.hash_concurrency)

    def _window(self, key: tuple[str, ...], now: float) -> deque[float]:
        window = self._attempts[key]
        while window and window[0] <= now - self.limits.window_s:
            window.popleft()
        return window

    def _refuse_if_full(self, key: tuple[str, ...], limit: int, now: float, what: str) -> None:
        window = self._window(key, now)
        if len(window) >= limit:
            retry_after_s = max(1, math.ceil(window[0] + self.limits.window_s - now))
            raise TooManyRequests(f"too many login attempts for this {what}; retry in {retry_after_s} s",
                                  problem_type="login-throttled", retry_after_s=retry_after_s, limit=limit,
                                  window_s=self.limits.window_s, scope=what)

    def is_known(self, username: str, address: str | None, now: float | None = None) -> bool:
        """Whether the account signed in from ``address`` within ``known_address_s``."""
        seen = self._known.get(normalise_username(username), {}).get(address or "unknown")
        return seen is not None and (self._clock() if now is None else now) - seen < self.limits.known_address_s

    def _remember(self, account: str, place: str, now: float) -> None:
        known = self._known.setdefault(account, {})
        known.pop(place, None)
        known[place] = now
        while len(known) > _KNOWN_PER_ACCOUNT:
            del known[next(iter(known))]

    @contextlib.contextmanager
    def attempt(self, username: str, address: str | None) -> Iterator[None]:
        """Count one login attempt and hold a hashing slot for the block; the block raising (wrong password)
        keeps the attempt counted, a block that returns (success) clears the pair's attempts, gives the
        address's and the account's back and makes the address known to the account.

        Raises:
            TooManyRequests: ``login-throttled`` over a limit (``scope``: ``account from this address``,
                ``address`` or ``account``), ``login-busy`` when no hashing slot frees up within
                ``hash_wait_s``; both carry ``retry_after_s``.
        """
        name, place = normalise_username(username), address or "unknown"
        pair, by_address, account = ("pair", name, place), ("address", place), ("account", name)
        now = self._clock()
        with self._lock:
            if len(self._attempts) > _PRUNE_ABOVE:
                for key in [key for key in self._attempts if not self._window(key, now)]:
                    del self._attempts[key]
            known = self.is_known(username, address, now)
            self._refuse_if_full(pair, self.limits.pair_attempts, now, "account from this address")
            self._refuse_if_full(by_address, self.limits.address_attempts, now, "address")
            if not known:
                self._refuse_if_full(account, self.limits.account_attempts, now, "account")
                self._attempts[account].append(now)
            self._attempts[pair].append(now)
            self._attempts[by_address].append(now)
        if not self._hashing.acquire(timeout=self.limits.hash_wait_s):
            raise TooManyRequests("the server is busy checking other logins; retry shortly",
                                  problem_type="login-busy", retry_after_s=1)
        try:
            yield
        finally:
            self._hashing.release()
        with self._lock:
            now = self._clock()
            self._attempts.pop(pair, None)
            for key in (by_address, *(() if known else (account,))):
                window = self._window(key, now)
                if window:
                    window.pop()
            self._remember(name, place, now)
