"""Generated recordings for tests and benchmarks: deterministic rows of every column (a sine per
column, one NaN and one +inf to exercise the non-finite paths), markers and events, written
through the real `Recorder`."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from backend.recording.schema import SIGNALS
from backend.recording.writer import Recorder

COMPARE_LABELS = ("pid", "asmc", "ndo-asmc")


def row_values(t: float, slot: int) -> list[float]:
    """The generated value of every column at sim time `t` for plant `slot` (`t_s` = t)."""
    j = np.arange(1, len(SIGNALS))
    vals = np.sin(0.1 * j * t + slot) * (1.0 + j) + 1e-3 * slot
    return [t, *vals.tolist()]


def write_segment(
    rec: Recorder,
    seconds: float,
    rate_hz: float = 100.0,
    compare: bool = False,
    reason: str = "start",
    scenario: str = "pool-depth",
    markers: Sequence[tuple[float, str]] = (),
    nonfinite: bool = True,
    sync_every: int = 0,
) -> list[list[list[float]]]:
    """One segment of `seconds` at `rate_hz`; returns the rows fed ([tick][plant][column]).
    `sync_every` > 0: wait for the writer every that many ticks (one stored chunk each)."""
    labels = COMPARE_LABELS if compare else ("ndo-asmc",)
    rec.begin_segment(scenario, labels, compare, reason, {"scenario": scenario, "seed": 7})
    n = round(seconds * rate_hz)
    fed = []
    pending = sorted(markers)
    for k in range(n):
        t = k / rate_hz
        tick = [row_values(t, slot) for slot in range(len(labels))]
        if nonfinite and k == 3:
            tick[0][5] = float("nan")
            tick[0][7] = float("inf")
        modes = [{"depth": m, "heading": m} for m in labels]
        rec.rows(list(zip(labels, modes, tick, strict=True)))
        while pending and pending[0][0] <= t:
            tm, note = pending.pop(0)
            rec.marker(note, tm)
        if k == n // 2:
            rec.event("command", t, "setpoints", {"depth": 2.0})
            rec.event("rejected", t, "setpoints: depth out of range", {"status": 422})
        fed.append(tick)
        if sync_every and (k + 1) % sync_every == 0:
            rec.sync()
    return fed
