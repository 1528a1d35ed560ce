"""Per-role caps on the web process's long work: exports and replay streams (issue 17).

Tokens are per role, not per person (every viewer shares the viewer token), so a cap per role
is what one careless script can exhaust, and a cap over all roles is what the machine can
afford: on two cores the physics process needs one, so at most two exports run at once (each in
a niced process of its own, `backend.recording.jobs`), and a viewer's scripts can take only one
of them. One over a cap is a 429 `rate_limited` naming the cap, with `Retry-After`; nothing is
queued, so nothing waits on the event loop.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator, Mapping
from contextlib import contextmanager

from fastapi import HTTPException

RETRY_AFTER_S = 5
CAPS: dict[str, dict[str, int]] = {
    # kind: {role: at most this many at once, "all": over every role}
    "export": {"viewer": 1, "pilot": 2, "admin": 2, "all": 2},
    "replay": {"viewer": 2, "pilot": 3, "admin": 3, "all": 4},
}


class Busy(HTTPException):
    """A cap is reached: 429 with the one error body and `Retry-After`."""

    def __init__(self, message: str) -> None:
        super().__init__(429, message, headers={"Retry-After": str(RETRY_AFTER_S)})


class WorkSlots:
    """Counts of running work per (kind, role); thread-safe."""

    def __init__(self, caps: Mapping[str, Mapping[str, int]] | None = None) -> None:
        self.caps = {k: dict(v) for k, v in (caps or CAPS).items()}
        self._held: dict[tuple[str, str], int] = {}
        self._lock = threading.Lock()

    def held(self, kind: str, role: str | None = None) -> int:
        with self._lock:
            if role is not None:
                return self._held.get((kind, role), 0)
            return sum(n for (k, _), n in self._held.items() if k == kind)

    def take(self, kind: str, role: str) -> None:
        """One slot of `kind` for `role`, or `Busy` naming the cap reached."""
        caps = self.caps[kind]
        with self._lock:
            mine = self._held.get((kind, role), 0)
            total = sum(n for (k, _), n in self._held.items() if k == kind)
            if mine >= caps.get(role, caps["all"]):
                raise Busy(f"{kind}s: a {role} may run {caps[role]} at once and "
                           f"{mine} are running; retry when one ends")  # fmt: skip
            if total >= caps["all"]:
                raise Busy(f"{kind}s: the server runs {caps['all']} at once and all are "
                           "in use; retry when one ends")  # fmt: skip
            self._held[(kind, role)] = mine + 1

    def give(self, kind: str, role: str) -> None:
        with self._lock:
            n = self._held.get((kind, role), 0) - 1
            if n > 0:
                self._held[(kind, role)] = n
            else:
                self._held.pop((kind, role), None)

    @contextmanager
    def hold(self, kind: str, role: str) -> Iterator[None]:
        self.take(kind, role)
        try:
            yield
        finally:
            self.give(kind, role)
