"""Telemetry frames: built once per frame in the physics process, encoded once per frame (JSON
text or the binary layout of docs/api.md) on the web process's asyncio loop, then fanned out."""

from __future__ import annotations

import json
import math
import struct
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from backend.timing import Health
from sim.uvms.signals import NAMES as SIGNALS

try:  # optional, faster; not a dependency
    import orjson
except ImportError:  # pragma: no cover - depends on the environment
    orjson = None

SCHEMA = "uvms-telemetry/1"
BINARY_MAGIC = b"UVT1"
_HEADER = struct.Struct("<4sIddBBH")  # magic, seq, sim_time, wall_time, n_plants, flags, n_ch
FLAG_RUNNING, FLAG_COMPARE = 1, 2


@dataclass(slots=True)
class Frame:
    """One snapshot of every plant; `state` is set when the summary changed (or each second)."""

    seq: int
    sim_time: float
    wall_time: float
    running: bool
    time_scale: float | None
    compare: bool
    health: Health  # the web process sets its own numbers (`Health.with_web`) before fan-out
    plants: list[tuple[str, dict[str, str], Sequence[float]]]  # a row: list or array('d')
    disturbances: list[dict[str, Any]]
    state: dict[str, Any] | None = None
    _json: str | None = field(default=None, repr=False)
    _binary: bytes | None = field(default=None, repr=False)

    def to_dict(self) -> dict[str, Any]:
        return {
            "type": "telemetry",
            "schema": SCHEMA,
            "seq": self.seq,
            "sim_time": self.sim_time,
            "wall_time": self.wall_time,
            "running": self.running,
            "time_scale": self.time_scale,
            "compare": self.compare,
            "health": self.health.as_dict(),
            "plants": [
                {
                    "label": label,
                    "modes": modes,
                    "channels": dict(zip(SIGNALS, _finite(row), strict=True)),
                }
                for label, modes, row in self.plants
            ],
            "disturbances": self.disturbances,
        }

    def json(self) -> str:
        """The JSON text message (encoded once, cached)."""
        if self._json is None:
            self._json = dumps(self.to_dict())
        return self._json

    def binary(self) -> bytes:
        """The binary message (encoded once, cached); non-finite values are sent as NaN."""
        if self._binary is None:
            flags = (FLAG_RUNNING if self.running else 0) | (FLAG_COMPARE if self.compare else 0)
            head = _HEADER.pack(
                BINARY_MAGIC,
                self.seq & 0xFFFFFFFF,
                self.sim_time,
                self.wall_time,
                len(self.plants),
                flags,
                len(SIGNALS),
            )
            values = np.asarray([row for _, _, row in self.plants], dtype="<f8")
            self._binary = head + values.tobytes()
        return self._binary


def _finite(row: Sequence[float]) -> list[float | None]:
    """JSON has no NaN or infinity: those become null."""
    return [x if math.isfinite(x) else None for x in map(float, row)]


def dumps(obj: Any) -> str:
    if orjson is not None:
        return orjson.dumps(obj).decode()
    return json.dumps(obj, separators=(",", ":"), allow_nan=False)


def hello(rate_hz: float, encoding: str) -> str:
    return dumps(
        {
            "type": "hello",
            "schema": SCHEMA,
            "channels": list(SIGNALS),
            "rate_hz": rate_hz,
            "encoding": encoding,
        }
    )


def state_message(state: dict[str, Any]) -> str:
    return dumps({"type": "state", **state})


def decode_binary(data: bytes) -> dict[str, Any]:
    """Inverse of `Frame.binary` (for tests and clients written in Python)."""
    magic, seq, sim_time, wall_time, n_plants, flags, n_ch = _HEADER.unpack_from(data)
    if magic != BINARY_MAGIC:
        raise ValueError(f"not a telemetry frame (magic {magic!r})")
    values = np.frombuffer(data, dtype="<f8", offset=_HEADER.size).reshape(n_plants, n_ch)
    return {
        "seq": seq,
        "sim_time": sim_time,
        "wall_time": wall_time,
        "running": bool(flags & FLAG_RUNNING),
        "compare": bool(flags & FLAG_COMPARE),
        "values": values,
    }
