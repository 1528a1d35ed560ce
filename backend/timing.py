"""What the real-time loop measures of itself, and the CPU meter both processes use.

`LoopStats` lives in the physics process: step (tick) durations, late steps, overruns and
resyncs; the sim-time drift against the wall clock; the interval between telemetry frames and
the frames built late. The parent receives the raw tick durations and frame intervals in each
`messages.Report` for its Prometheus histograms, and the summary numbers (`health`).

Definitions (wall seconds unless named otherwise):

* drift: sim time elapsed since the clock was anchored minus wall time elapsed times the time
  scale, in s of sim time, measured after each batch of steps (negative: sim time behind).
  Absolute deadlines keep it bounded: it does not grow with the run's length.
* frame interval: wall time between two consecutive telemetry frames (sim-paced frames at
  time scales up to 1 are due every `1/telemetry_hz` of sim time).
* late frame: a sim-paced frame built more than one frame period after it fell due.
* late step: a step that starts more than `LATE_STEP_S` after it fell due (the loop runs
  steps in batches, so each step normally starts up to one batch after its due time).
"""

from __future__ import annotations

import dataclasses
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Annotated, Any

import numpy as np
from pydantic import ConfigDict, Field

WINDOW = 2000  # samples in each sliding window (2 s of steps at 1 kHz, 40 s of frames)
LATE_STEP_S = 0.05  # a step this far behind its due time is late (batches are ≤ 25 ms)
MAX_BEHIND_S = 1.0  # the physics loop this far behind re-anchors its clock (a resync), s


# One definition for both sides: the frozen numbers crossing the process boundary (in every
# `messages.Report` and telemetry frame; the field order is the JSON object's) are also the
# API's schema (`responses.Clients`; pydantic reads the dataclass and each field's description).
@dataclass(frozen=True, slots=True)
class Health:
    """The real-time loop's health (also in every telemetry frame); see `backend.timing`. The
    physics process fills in its own numbers; the web process its `cpu_web_pct`, `clients`
    and `dropped_frames` (`with_web`)."""

    # every field is in every response: the API's output schema lists them all as required
    __pydantic_config__ = ConfigDict(json_schema_serialization_defaults_required=True)

    tick_p50_us: Annotated[
        float, Field(description=f"step duration, median of the last {WINDOW} steps")
    ] = 0.0
    tick_p99_us: float = 0.0
    overruns: Annotated[
        int, Field(description="steps whose work took longer than their period")
    ] = 0
    late_ticks: Annotated[
        int, Field(description=f"steps started > {LATE_STEP_S * 1e3:g} ms after they fell due")
    ] = 0
    resyncs: Annotated[
        int, Field(description=f"clock re-anchored after falling > {MAX_BEHIND_S:g} s behind")
    ] = 0
    wakeups: Annotated[int, Field(description="times the physics loop woke from its sleep")] = 0
    real_time_factor: Annotated[float, Field(description="sim s per wall s over the last ~1 s")] = (
        0.0
    )
    drift_ms: Annotated[
        float, Field(description="sim time minus scaled wall time since the anchor, ms")
    ] = 0.0
    max_drift_ms: Annotated[float, Field(description="largest |drift| since the anchor, ms")] = 0.0
    frame_interval_p50_ms: Annotated[
        float, Field(description="wall time between sim-paced frames")
    ] = 0.0
    frame_interval_p99_ms: float = 0.0
    late_frames: Annotated[int, Field(description="frames built > 1 frame period after due")] = 0
    cpu_physics_pct: Annotated[
        float, Field(description="physics process, % of one core, last ~1 s")
    ] = 0.0
    cpu_web_pct: Annotated[float, Field(description="web process, % of one core, last ~1 s")] = 0.0
    clients: int = 0
    dropped_frames: Annotated[int, Field(description="frames dropped for slow clients")] = 0
    loop_errors: Annotated[
        int, Field(description="physics loop iterations that raised (logged)")
    ] = 0
    faults: Annotated[
        dict[str, str], Field(description="plant label → why it stopped (reset restores it)")
    ] = field(default_factory=dict)

    def with_web(self, cpu_web_pct: float, clients: int, dropped_frames: int) -> Health:
        """These numbers with the web process's own."""
        return dataclasses.replace(
            self, cpu_web_pct=cpu_web_pct, clients=clients, dropped_frames=dropped_frames
        )

    def as_dict(self) -> dict[str, Any]:
        """The JSON object."""
        return dataclasses.asdict(self)


class Window:
    """A sliding window of samples with cached percentiles."""

    def __init__(self, size: int = WINDOW) -> None:
        self._buf = np.zeros(size)
        self._n = 0
        self._pct = (0.0, 0.0)
        self._pct_wall = -1.0

    def add(self, x: float) -> None:
        self._buf[self._n % len(self._buf)] = x
        self._n += 1

    def clear(self) -> None:
        self._n = 0

    def percentiles(self, wall: float) -> tuple[float, float]:
        """(p50, p99), recomputed at most every 0.2 s of `wall`."""
        if wall - self._pct_wall >= 0.2:
            self._pct_wall = wall
            if self._n:
                window = self._buf[: min(self._n, len(self._buf))]
                p50, p99 = np.percentile(window, (50, 99))
                self._pct = (float(p50), float(p99))
            else:
                self._pct = (0.0, 0.0)
        return self._pct


class CpuMeter:
    """This process's CPU use (all its threads), % of one core, over the last ≥ 1 s.

    The process's CPU clock is read once a window, not at each call: `time.process_time`
    (clock_gettime(CLOCK_PROCESS_CPUTIME_ID)) is a real system call that sums the times of
    all the process's threads, and on this project's 2-core VMs it was the physics process's
    costliest line (~19 % of its samples under py-spy at 1x with 50 clients: it ran with every
    frame and report, 75 times a second)."""

    def __init__(self, window_s: float = 1.0) -> None:
        self.window_s = window_s
        now = time.perf_counter(), time.process_time()
        self._mark = now
        self._pct = 0.0

    def percent(self) -> float:
        wall = time.perf_counter()
        w0, c0 = self._mark
        if wall - w0 >= self.window_s:
            cpu = time.process_time()
            self._pct = 100.0 * (cpu - c0) / (wall - w0)
            self._mark = (wall, cpu)
        return self._pct


class LoopStats:
    """The physics loop's own numbers (see the module docstring)."""

    def __init__(self) -> None:
        self.ticks = Window()
        self.frame_intervals = Window()
        self.overruns = 0
        self.late_ticks = 0
        self.late_frames = 0
        self.resyncs = 0
        self.wakeups = 0  # times the loop woke from its sleep
        self.drift = 0.0  # s of sim time, latest
        self.max_drift = 0.0  # s of sim time, largest |drift| since the clock was anchored
        self.pending_ticks: list[float] = []  # not yet reported to the parent
        self.pending_intervals: list[float] = []
        self._last_frame_wall: float | None = None
        self._rtf: deque[tuple[float, float]] = deque()
        self.cpu = CpuMeter()

    def tick(self, duration: float, late: bool, overrun: bool) -> None:
        self.ticks.add(duration)
        self.pending_ticks.append(duration)
        self.late_ticks += late
        self.overruns += overrun

    def run(self, n: int, total: float, late_by: float, period: float | None) -> None:
        """`n` steps run as one call (the loop runs the steps up to the next control tick at
        once) in `total` s, the first started `late_by` s after it fell due, steps due every
        `period` s (None: as fast as possible, never late nor overrun). Each step is counted
        with the mean duration, as if started one after the other: step j late by
        `late_by + j * (total / n - period)`."""
        d = total / n
        if period is None:
            for _ in range(n):
                self.tick(d, False, False)
            return
        for j in range(n):
            self.tick(d, late_by + j * (d - period) > LATE_STEP_S, d > period)

    def frame(self, wall: float, late: bool) -> None:
        """A sim-paced frame built at `wall` (perf_counter); `late`: > one period past due."""
        if self._last_frame_wall is not None:
            interval = wall - self._last_frame_wall
            self.frame_intervals.add(interval)
            self.pending_intervals.append(interval)
        self._last_frame_wall = wall
        self.late_frames += late

    def measure_drift(self, drift: float) -> None:
        self.drift = drift
        self.max_drift = max(self.max_drift, abs(drift))

    def anchored(self) -> None:
        """The clock was re-anchored (pause, resume, new scale, reset): intervals and drift
        start again."""
        self._last_frame_wall = None
        self.drift = self.max_drift = 0.0

    def resync(self) -> None:
        self.resyncs += 1
        self.anchored()

    def take_pending(self) -> tuple[list[float], list[float]]:
        ticks, self.pending_ticks = self.pending_ticks, []
        intervals, self.pending_intervals = self.pending_intervals, []
        return ticks, intervals

    def real_time_factor(self, wall: float, sim_time: float, running: bool) -> float:
        """Sim seconds per wall second over the last ~1 s."""
        hist = self._rtf
        if hist and (sim_time < hist[-1][1] or not running):
            hist.clear()
        hist.append((wall, sim_time))
        while len(hist) > 2 and wall - hist[1][0] >= 1.0:
            hist.popleft()
        if not running or len(hist) < 2 or wall - hist[0][0] <= 0:
            return 0.0
        return (sim_time - hist[0][1]) / (wall - hist[0][0])

    def health(
        self,
        wall: float,
        sim_time: float,
        running: bool,
        loop_errors: int = 0,
        faults: dict[str, str] | None = None,
    ) -> Health:
        """The summary numbers (`clients`, `dropped_frames` and `cpu_web_pct` are the
        parent's: `Health.with_web`)."""
        t50, t99 = self.ticks.percentiles(wall)
        f50, f99 = self.frame_intervals.percentiles(wall)
        return Health(
            tick_p50_us=round(t50 * 1e6, 1),
            tick_p99_us=round(t99 * 1e6, 1),
            overruns=self.overruns,
            late_ticks=self.late_ticks,
            resyncs=self.resyncs,
            wakeups=self.wakeups,
            real_time_factor=round(self.real_time_factor(wall, sim_time, running), 4),
            drift_ms=round(self.drift * 1e3, 3),
            max_drift_ms=round(self.max_drift * 1e3, 3),
            frame_interval_p50_ms=round(f50 * 1e3, 2),
            frame_interval_p99_ms=round(f99 * 1e3, 2),
            late_frames=self.late_frames,
            cpu_physics_pct=round(self.cpu.percent(), 1),
            loop_errors=loop_errors,
            faults=dict(faults or {}),
        )  # fmt: skip
