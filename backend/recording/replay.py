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
import json
import math
import threading
import time
from collections.abc import AsyncIterator, Awaitable, Callable, Iterator
from typing import Any

import numpy as np

from backend.recording.export import Selection
from backend.recording.schema import MODE_BY_CODE, SIGNALS
from backend.recording.store import Store

SPEED_MIN, SPEED_MAX = 0.1, 10.0
RATE_MAX_HZ = 100.0


def _finite(x: float) -> float | None:
    return x if math.isfinite(x) else None


def frames(
    store: Store,
    sel: Selection,
    rate_hz: float = 50.0,
    late: Callable[[float], bool] | None = None,
) -> Iterator[tuple[float, dict]]:
    """(timeline s, message) in order: one telemetry message per kept tick, events between.
    `late(position)` true: that tick's message is not built (the stream is behind; events are
    never skipped)."""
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
            if late is not None and late(offset + tick - seg_start):
                continue
            plants = [
                {
                    "label": seg.plants[slots[i]],
                    "modes": {"depth": MODE_BY_CODE[dms[i]], "heading": MODE_BY_CODE[hms[i]]},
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


MAX_FRAMES_PER_S = 200.0
"""Telemetry frames a replay stream sends per wall second at most: `rate_hz` is lowered to
`MAX_FRAMES_PER_S / speed` (10x at 100 Hz asked: 20 Hz of sim time, 200 frames a second)."""
MAX_LAG_S = 0.5
"""A telemetry frame due this long ago is dropped (the stream or its client is behind)."""
BATCH_ITEMS = 64
"""Messages read and encoded per worker call (the stream's buffer: at most one batch)."""
FLUSH_S = 0.02
"""Messages due within this of each other go out in one write."""


def stream_rate(rate_hz: float, speed: float) -> float:
    """The telemetry rate a stream at `speed` uses for the `rate_hz` asked."""
    return min(float(rate_hz), MAX_FRAMES_PER_S / float(speed))


class ReplayStream:
    """A replay as newline-delimited JSON, never blocking the event loop: the store is read
    and the messages encoded in a worker thread, `BATCH_ITEMS` at a time (the only buffer);
    the loop only waits for each one's time. When it falls behind (a slow client, a busy
    machine) telemetry frames due more than `MAX_LAG_S` ago are skipped, unbuilt (their `seq`
    numbers are missing: the client sees how many); events are always sent. `aclose()` (the
    client went, the server stops) ends it after the batch in hand and closes the store (the
    stream owns it)."""

    def __init__(
        self,
        store: Store,
        sel: Selection,
        rate_hz: float,
        speed: float,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if not SPEED_MIN <= speed <= SPEED_MAX:
            raise ValueError(f"speed: from {SPEED_MIN} to {SPEED_MAX} (got {speed})")
        self.speed = float(speed)
        self.rate_hz = stream_rate(rate_hz, speed)
        self.skipped = 0
        self.closed = False
        self._clock = clock
        self._start: float | None = None
        self._store = store
        self._lock = threading.Lock()  # one batch at a time; the store closes after it
        self._items = frames(store, sel, self.rate_hz, late=self._late)

    def _due(self, position: float) -> float:
        assert self._start is not None
        return self._start + position / self.speed

    def _late(self, position: float) -> bool:
        if self._clock() - self._due(position) > MAX_LAG_S:
            self.skipped += 1
            return True
        return False

    def next_batch(self) -> list[tuple[float, bool, bytes]]:
        """Up to `BATCH_ITEMS` (timeline s, is telemetry, encoded line); [] at the end (the
        worker's side)."""
        with self._lock:
            if self._start is None:
                self._start = self._clock()
            out: list[tuple[float, bool, bytes]] = []
            if self.closed:
                return out
            for position, msg in self._items:
                line = (json.dumps(msg) + "\n").encode()
                out.append((position, msg["type"] == "telemetry", line))
                if len(out) >= BATCH_ITEMS or self.closed:
                    break
            return out

    def _close(self) -> None:
        self.closed = True
        with self._lock:  # after the batch a worker may still be encoding
            self._items.close()
            self._store.close()

    async def aclose(self) -> None:
        self.closed = True
        await asyncio.to_thread(self._close)

    async def lines(
        self, sleep: Callable[[float], Awaitable[Any]] = asyncio.sleep
    ) -> AsyncIterator[bytes]:
        """The encoded messages, each written when the timeline reaches it at `speed`."""
        while not self.closed:
            batch = await asyncio.to_thread(self.next_batch)
            if not batch:
                return
            out: list[bytes] = []
            for position, telemetry, data in batch:
                wait = self._due(position) - self._clock()
                if telemetry and wait < -MAX_LAG_S:  # the client is behind: drop, not queue
                    self.skipped += 1
                    continue
                if wait > FLUSH_S:
                    if out:
                        yield b"".join(out)
                        out = []
                    await sleep(wait)
                out.append(data)
            if out:
                yield b"".join(out)
            await sleep(0)  # let the loop run between batches, even when nothing waited
