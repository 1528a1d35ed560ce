"""Command authority: roles and tokens, the one pilot's lease, per-client rate limits.

Roles (`Role`), each allowed what the one before it is: `viewer` (reads, telemetry, its own
replay views), `pilot` (commands, with the lease), `admin` (also restarts the physics process,
deletes recordings). Each route declares the role and lease it needs
(`backend.routes.deps.access`). Each role has one token: from the settings (`UVMS_VIEWER_TOKEN`,
`UVMS_PILOT_TOKEN`, `UVMS_ADMIN_TOKEN`) or generated at start and printed once by `uvms serve`.
REST takes `Authorization: Bearer <token>`; the websocket `?token=<token>` (browsers cannot set
headers on a websocket) or the same header.

The lease (`Authority`): one pilot at a time holds control. `POST /api/lease` takes it (409
naming the holder when someone holds it, unless `force`: an explicit take-over), it is renewed
by `POST /api/lease/heartbeat` (every `heartbeat_s`: a quarter of the timeout, the first at
once) and every command must carry its id (`X-Lease`). A lease
whose heartbeat stops for `lease_timeout_s` is dropped and the physics process's failsafe acts
(`backend.session.Session.failsafe`); control returns only when a pilot takes the lease again.

Every failure is the one error body: 401 (no or unknown token), 403 (the role may not), 409
(the lease), 429 (rate limit, with `Retry-After`).
"""

from __future__ import annotations

import hmac
import secrets
import threading
import time
from contextvars import ContextVar
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

from backend.lease_client import LEASE_HEADER as LEASE_HEADER  # re-exported
from backend.session import CommandError


class Role(StrEnum):
    """The roles, least first: each may do what the ones before it may."""

    VIEWER = "viewer"
    PILOT = "pilot"
    ADMIN = "admin"


ROLES = tuple(Role)
RANK = {r: i for i, r in enumerate(ROLES)}
# the budget per client (role and address: a viewer token is shared) of a viewer's
# state-changing reads (its own replay view): a page sends one every 100 ms while playing
# (frontend/src/replayscene.ts), more while scrubbing
VIEWER_ACTION_RATE_HZ, VIEWER_ACTION_BURST = 10.0, 20.0
# the epoch of the lease the current request was checked against (`deps.Access` sets it): the
# engine sends it with the command, and the physics process refuses a command whose lease is
# no longer the pilot's when it gets to it (a newer one, or the failsafe engaged for it)
LEASE_EPOCH: ContextVar[int | None] = ContextVar("uvms_lease_epoch", default=None)


class Tokens:
    """The three tokens; `role(token)` by constant-time comparison."""

    def __init__(self, given: dict[str, str | None]) -> None:
        self.generated = [r for r in ROLES if not given.get(r)]
        self.by_role = {r: given.get(r) or secrets.token_urlsafe(18) for r in ROLES}

    def role(self, token: str | None) -> str | None:
        if not token:
            return None
        found = None
        for role, t in self.by_role.items():
            if hmac.compare_digest(token.encode(), t.encode()):
                found = role
        return found


def bearer(header: str | None) -> str | None:
    if header and header[:7].lower() == "bearer ":
        return header[7:].strip()
    return None


def require(tokens: Tokens, token: str | None, need: str) -> str:
    """The token's role if it is at least `need`, else 401/403 as a `CommandError`."""
    role = tokens.role(token)
    if role is None:
        msg = "token: missing" if not token else "token: not a token of this server"
        raise CommandError(401, "unauthorized", msg + " (Authorization: Bearer <token>)")
    if RANK[role] < RANK[need]:
        raise CommandError(403, "forbidden", f"token: a {role} may not do this (needs {need})")
    return role


@dataclass
class Lease:
    id: str
    name: str
    role: str
    watchdog: bool
    since: float = field(default_factory=time.time)
    beat: float = field(default_factory=time.monotonic)
    epoch: int = 0

    def public(self) -> dict[str, Any]:
        return {"name": self.name, "role": self.role, "since": self.since,
                "watchdog": self.watchdog}  # fmt: skip


BEATS_PER_TIMEOUT = 4
"""The pilot beats this many times per failsafe timeout (3 s: every 0.75 s), so the failsafe
acts only after three beats in a row were missed or late: heartbeat round trips of 2.4 s on a
loaded machine fired it twice on a live pilot at one beat a second."""


class Authority:
    """Who holds control (web process; thread-safe). The engine arms the physics process's
    failsafe when a watched lease is taken or renewed (`on_change`)."""

    def __init__(self, timeout_s: float, action: str) -> None:
        self.timeout_s, self.action = timeout_s, action
        self.heartbeat_s = timeout_s / BEATS_PER_TIMEOUT  # what `POST /api/lease` asks for
        self.holder: Lease | None = None
        self.last_event: str | None = None  # the newest change, one line (take-over, failsafe)
        self._lock = threading.Lock()
        self._epoch = 0

    def public(self) -> dict[str, Any]:
        h = self.holder
        return {"type": "authority", "holder": None if h is None else h.public(),
                "timeout_s": self.timeout_s, "action": self.action,
                "last_event": self.last_event}  # fmt: skip

    def take(self, name: str, role: str, force: bool, watchdog: bool) -> tuple[Lease, Lease | None]:
        """A new lease; (the lease, the one it displaced). 409 if held and not `force`."""
        with self._lock:
            old = self.holder
            if old is not None and not force:
                raise CommandError(
                    409, "conflict",
                    f"lease: held by {old.name!r} since "
                    f"{time.strftime('%H:%M:%S', time.localtime(old.since))}; "
                    "take over with force: true",
                )  # fmt: skip
            self._epoch += 1
            lease = Lease(secrets.token_urlsafe(12), name, role, watchdog, epoch=self._epoch)
            self.holder = lease
            self.last_event = (
                f"{name} took control from {old.name}" if old else f"{name} took control"
            )
            return lease, old

    def _held(self, lease_id: str | None) -> Lease:
        h = self.holder
        if h is None or not lease_id or not hmac.compare_digest(h.id, lease_id):
            who = f"held by {h.name!r}" if h else "nobody holds it"
            raise CommandError(
                409, "conflict",
                f"lease: you do not hold control ({who}); take it first (POST /api/lease)",
            )  # fmt: skip
        return h

    def check(self, lease_id: str | None) -> Lease:
        with self._lock:
            return self._held(lease_id)

    def heartbeat(self, lease_id: str | None) -> Lease:
        with self._lock:
            h = self._held(lease_id)
            h.beat = time.monotonic()
            return h

    def release(self, lease_id: str | None) -> Lease:
        with self._lock:
            h = self._held(lease_id)
            self.holder = None
            self.last_event = f"{h.name} released control"
            return h

    def drop(self, epoch: int, why: str) -> Lease | None:
        """Drop the lease of `epoch` (its heartbeat stopped): the failsafe's side here."""
        with self._lock:
            h = self.holder
            if h is None or h.epoch != epoch:
                return None
            self.holder = None
            self.last_event = why
            return h

    def excuse(self, stalled_s: float) -> None:
        """This process's own loop stood still for `stalled_s` (a stall of the web process,
        not of the pilot): that time does not count against the held lease's heartbeat, since
        the pilot's beats were waiting unread in the socket. The physics process's sim-time
        watchdog still guards a web process that stays stalled."""
        with self._lock:
            h = self.holder
            if h is not None and stalled_s > 0.0:
                h.beat = min(time.monotonic(), h.beat + stalled_s)

    def expired(self) -> Lease | None:
        """The held lease if its heartbeat is older than the timeout (watched leases only)."""
        h = self.holder
        if h is not None and h.watchdog and time.monotonic() - h.beat > self.timeout_s:
            return h
        return None


class RateLimiter:
    """A token bucket per client: `rate` requests (`what`) a second, bursts of `burst`."""

    def __init__(self, rate: float, burst: float, what: str = "commands") -> None:
        self.rate, self.burst, self.what = rate, burst, what
        self._buckets: dict[str, tuple[float, float]] = {}
        self._lock = threading.Lock()

    def take(self, key: str) -> None:
        now = time.monotonic()
        with self._lock:
            level, last = self._buckets.get(key, (self.burst, now))
            level = min(self.burst, level + (now - last) * self.rate)
            if level < 1.0:
                wait = (1.0 - level) / self.rate
                self._buckets[key] = (level, now)
                raise CommandError(
                    429, "rate_limited",
                    f"{self.what}: more than {self.rate:g}/s from this client; "
                    f"retry in {wait:.2f} s",
                )  # fmt: skip
            self._buckets[key] = (level - 1.0, now)
            if len(self._buckets) > 10_000:  # forget idle clients
                self._buckets = {k: v for k, v in self._buckets.items() if now - v[1] < 60}
