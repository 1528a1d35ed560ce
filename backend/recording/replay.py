"""Replay of a recorded session: its frames in order, paced at a requested speed (0.1x-10x).

`frames()` turns the stored rows into messages shaped like the live telemetry frames of
docs/api.md (`type: "telemetry"`, `sim_time`, `plants` with `label`, `modes` and `channels`),
plus `segment`, and the session's events and markers (`type: "event"`) where they happened;
each with its place on the replay timeline: sim seconds from the first frame, the segments laid
end to end. `paced()` releases them when the timeline reaches them at `speed` (an injectable
clock and sleep, so the schedule is tested without the wall clock). `rate_hz` decimates the
100 Hz rows (default 50 Hz, as the live telemetry).
"""

from __future__ import annotations

import asyncio
import math
import time
from collections.abc import AsyncIterator, Awaitable, Callable, Iterator
from typing import Any

import numpy as np

from backend.recording.export import Selection
from backend.recording.schema import MODE_NAMES, SIGNALS
from backend.recording.store import Store

SPEED_MIN, SPEED_MAX = 0.1, 10.0
RATE_MAX_HZ = 100.0


def _finite(x: float) -> float | None:
    return x if math.isfinite(x) else None


def frames(store: Store, sel: Selection, rate_hz: float = 50.0) -> Iterator[tuple[float, dict]]:
    """(timeline s, message) in order: one telemetry message per kept tick, events between."""
    events: dict[int, list[dict[str, Any]]] = {}
    for e in store.events(sel.session, sel.segment, sel.t_from, sel.t_to):
        events.setdefault(e["segment"], []).append(e)
    step = 1.0 / rate_hz
    offset = 0.0  # timeline position of the current segment's t = its first kept time
    seg_idx, seg_start, seg_end, next_t = None, 0.0, 0.0, -math.inf
    seq = 0
    for seg, batch in store.batches(sel.session, sel.segment, sel.t_from, sel.t_to):
        t = batch.column("t_s").to_numpy()
        if seg.idx != seg_idx:
            if seg_idx is not None:
                for e in events.pop(seg_idx, []):  # the previous segment's last events
                    yield offset + max(0.0, e["sim_time"] - seg_start), _event(e)
                offset += seg_end - seg_start
            seg_idx, seg_start, next_t = seg.idx, float(t[0]), -math.inf
        values = np.column_stack([batch.column(c).to_numpy() for c in SIGNALS])
        slots = batch.column("plant").to_numpy()
        dms = batch.column("depth_mode").to_numpy()
        hms = batch.column("heading_mode").to_numpy()
        starts = np.flatnonzero(slots == 0)  # each tick starts with plant slot 0
        ends = [*starts[1:], len(t)]
        pending = events.get(seg.idx, [])
        for a, b in zip(starts, ends, strict=True):
            tick = float(t[a])
            while pending and pending[0]["sim_time"] <= tick:
                e = pending.pop(0)
                yield offset + max(0.0, e["sim_time"] - seg_start), _event(e)
            seg_end = tick
            if tick + 1e-9 < next_t:
                continue
            next_t = tick + step
            seq += 1
            plants = [
                {
                    "label": seg.plants[slots[i]],
                    "modes": {"depth": MODE_NAMES[dms[i]], "heading": MODE_NAMES[hms[i]]},
                    "channels": dict(zip(SIGNALS, map(_finite, values[i].tolist()), strict=True)),
                }
                for i in range(a, b)
            ]
            msg = {"type": "telemetry", "seq": seq, "segment": seg.idx, "sim_time": tick,
                   "plants": plants}  # fmt: skip
            yield offset + tick - seg_start, msg
    if seg_idx is not None:
        for e in events.pop(seg_idx, []):
            yield offset + max(0.0, e["sim_time"] - seg_start), _event(e)


def _event(e: dict[str, Any]) -> dict[str, Any]:
    return {"type": "event", "segment": e["segment"], "sim_time": e["sim_time"],
            "kind": e["kind"], "summary": e["summary"]}  # fmt: skip


async def paced(
    items: Iterator[tuple[float, dict]],
    speed: float,
    clock: Callable[[], float] = time.monotonic,
    sleep: Callable[[float], Awaitable[Any]] = asyncio.sleep,
) -> AsyncIterator[dict]:
    """The messages, each when `clock()` reaches start + timeline / speed."""
    if not SPEED_MIN <= speed <= SPEED_MAX:
        raise ValueError(f"speed: from {SPEED_MIN} to {SPEED_MAX} (got {speed})")
    start = clock()
    for position, msg in items:
        wait = start + position / speed - clock()
        if wait > 0:
            await sleep(wait)
        yield msg
