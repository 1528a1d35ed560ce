"""The session's event log: every command, applied or rejected, numbered, in the web process
(`GET /api/events`). Thread-safe (commands are acknowledged from the engine's receiver thread,
rejections at the HTTP boundary from the asyncio loop) and bounded."""

from __future__ import annotations

import threading
import time
from collections import deque
from typing import Any


class EventLog:
    """Applied and rejected commands; `record` is the one way in."""

    def __init__(self, maxlen: int = 5000) -> None:
        self._lock = threading.Lock()
        self._events: deque[dict[str, Any]] = deque(maxlen=maxlen)
        self._seq = 0

    def record(
        self, command: str, ok: bool, sim_time: float, wall_time: float | None = None, **extra: Any
    ) -> int:
        """Append one event and return its sequence number. `extra`: `params`, `result`, or
        `status`, `error`, `message` of a rejection."""
        with self._lock:
            self._seq += 1
            self._events.append(
                {
                    "seq": self._seq,
                    "command": command,
                    "ok": ok,
                    "sim_time": sim_time,
                    "wall_time": time.time() if wall_time is None else wall_time,
                    **extra,
                }
            )
            return self._seq

    def since(self, seq: int = 0) -> list[dict[str, Any]]:
        with self._lock:
            return [e for e in self._events if e["seq"] > seq]

    @property
    def last_seq(self) -> int:
        return self._seq
