"""The session's event log: every command, applied or rejected, numbered, in the web process
(`GET /api/events`). Thread-safe (commands are acknowledged from the engine's receiver thread,
rejections at the HTTP boundary from the asyncio loop) and bounded. Entries are kept as compact
JSON, decoded when asked for (a setpoint command: ~0.4 kB against ~1.4 kB as a dict, so a full
log holds ~2 MB instead of ~7 MB); listeners get the dict."""

from __future__ import annotations

import json
import logging
import math
import threading
import time
from collections import deque
from collections.abc import Callable
from typing import Any

log = logging.getLogger("uvms.events")

MAX_DEPTH = 8  # nesting kept of a logged value; deeper parts become "..."
MAX_ITEMS = 64  # items kept of a logged list or object
MAX_TEXT = 500  # characters kept of a logged string


def safe(value: Any, depth: int = 0) -> Any:
    """`value` as the event log stores it: plain JSON that always serialises (strings valid
    UTF-8, lone surrogates replaced; no NaN; bounded depth, width and length), whatever a
    client sent."""
    if value is None or isinstance(value, bool | int):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else repr(value)
    if isinstance(value, str):
        return value[:MAX_TEXT].encode("utf-8", "replace").decode("utf-8")
    if depth >= MAX_DEPTH:
        return "..."
    if isinstance(value, dict):
        items = list(value.items())[:MAX_ITEMS]
        return {str(safe(str(k))): safe(v, depth + 1) for k, v in items}
    if isinstance(value, list | tuple):
        return [safe(v, depth + 1) for v in list(value)[:MAX_ITEMS]]
    return safe(repr(value))


class EventLog:
    """Applied and rejected commands; `record` is the one way in."""

    def __init__(self, maxlen: int = 5000) -> None:
        self._lock = threading.Lock()
        self._events: deque[tuple[int, bytes]] = deque(maxlen=maxlen)
        self._seq = 0
        self.listeners: list[Callable[[dict[str, Any]], None]] = []  # e.g. the recorder

    def record(
        self, command: str, ok: bool, sim_time: float, wall_time: float | None = None, **extra: Any
    ) -> int:
        """Append one event and return its sequence number. `extra`: `params`, `result`, or
        `status`, `error`, `message` of a rejection."""
        with self._lock:
            self._seq += 1
            event = {
                "seq": self._seq,
                "command": command,
                "ok": ok,
                "sim_time": sim_time,
                "wall_time": time.time() if wall_time is None else wall_time,
                **{k: safe(v) for k, v in extra.items()},
            }
            self._events.append((self._seq, _encode(event)))
            seq = self._seq
        for listener in list(self.listeners):
            try:
                listener(event)
            except Exception:  # a listener never loses the event for the log
                log.exception("event listener failed")
        return seq

    def since(self, seq: int = 0) -> list[dict[str, Any]]:
        with self._lock:
            kept = [data for s, data in self._events if s > seq]
        return [json.loads(data) for data in kept]

    @property
    def last_seq(self) -> int:
        return self._seq


def _encode(event: dict[str, Any]) -> bytes:
    """Compact JSON; `safe` made every value serialisable, and Python's json reads back what it
    writes (NaN included), so `since` returns what `record` stored."""
    return json.dumps(event, separators=(",", ":")).encode()
