"""The real-time engine: one physics thread runs the session at 1 kHz against the wall clock.

Timing: step k is due at `anchor + (k - k_anchor) * dt / scale` (absolute deadlines, so no
drift). The thread sleeps until the next deadline, then runs every due step back to back
(catch-up). A step that starts more than one period after its deadline is counted as *late*;
one whose work takes longer than its period is an *overrun*. Nothing is skipped: sim time
only advances by whole steps. If the loop falls more than `MAX_BEHIND_S` behind (a suspended
process, a debugger, a time scale the CPU cannot reach), it counts a *resync* and re-anchors
the clock at the current step instead of racing to catch up. Changes of time scale, pause or
resume, and resets re-anchor the deadlines too. `scale = None` runs steps back to back in ~5 ms
chunks and yields the GIL (`time.sleep(0)`) between chunks so the web threads stay responsive.
Starting the engine lowers the interpreter's GIL switch interval to `SWITCH_INTERVAL_S`
(0.5 ms; env `UVMS_SWITCH_INTERVAL_S`) so that web and 3D-view threads hand the GIL back
to the physics thread well within one period.

Commands enter through one thread-safe queue and apply at a tick boundary; each is answered
with the sim time at which it took effect and logged (rejected ones too).

Telemetry: the physics thread builds one `Frame` per telemetry period (at time scales up to
1 every `1/telemetry_hz` of sim time; faster, paused or as fast as possible, every
`1/telemetry_hz` of wall time) only when someone is subscribed, and hands it to the asyncio
loop with `call_soon_threadsafe`; the loop fans it out to subscribers, each with a small queue
that drops its oldest frames. The physics thread never waits on a client.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import logging
import os
import queue
import sys
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from prometheus_client import CollectorRegistry, Counter, Gauge, Histogram

from backend.session import CommandError, Session, ViewState, event
from backend.telemetry import Frame

log = logging.getLogger("uvms.engine")

MAX_BEHIND_S = 1.0
FAST_CHUNK_S = 0.005
VIEW_PERIOD_S = 0.025  # 40 Hz for the 3D view
HEALTH_WINDOW = 2000  # ticks in the sliding window of tick durations
SUBSCRIBER_QUEUE = 8
SWITCH_INTERVAL_S = float(os.environ.get("UVMS_SWITCH_INTERVAL_S", "0.0005"))


class Metrics:
    """Prometheus metrics in a per-app registry (several apps can live in one process)."""

    def __init__(self) -> None:
        self.registry = r = CollectorRegistry()
        buckets = (2e-5, 4e-5, 6e-5, 8e-5, 1e-4, 1.5e-4, 2e-4, 3e-4, 5e-4, 1e-3, 2e-3, 5e-3, 1e-2)
        self.tick = Histogram(
            "uvms_tick_duration_seconds", "work per physics tick", buckets=buckets, registry=r
        )
        self.overruns = Counter("uvms_overruns", "ticks longer than their period", registry=r)
        self.late = Counter("uvms_late_ticks", "ticks started > 1 period late", registry=r)
        self.resyncs = Counter("uvms_resyncs", "clock re-anchored (> 1 s behind)", registry=r)
        self.clients = Gauge("uvms_clients", "telemetry websocket clients", registry=r)
        self.dropped = Counter("uvms_dropped_frames", "frames dropped for slow clients", registry=r)
        self.sim_time = Gauge("uvms_sim_time_seconds", "session sim time", registry=r)
        self.frames = Counter("uvms_telemetry_frames", "telemetry frames built", registry=r)


class Health:
    """Tick statistics: a sliding window of durations plus counters (physics thread writes)."""

    def __init__(self, metrics: Metrics) -> None:
        self.metrics = metrics
        self._buf = np.zeros(HEALTH_WINDOW)
        self._n = 0
        self.overruns = 0
        self.late_ticks = 0
        self.resyncs = 0
        self._pct = (0.0, 0.0)
        self._pct_wall = 0.0
        self._rtf: deque[tuple[float, float]] = deque()

    def record(self, duration: float, late: bool, overrun: bool) -> None:
        self._buf[self._n % HEALTH_WINDOW] = duration
        self._n += 1
        self.metrics.tick.observe(duration)
        if late:
            self.late_ticks += 1
            self.metrics.late.inc()
        if overrun:
            self.overruns += 1
            self.metrics.overruns.inc()

    def resync(self) -> None:
        self.resyncs += 1
        self.metrics.resyncs.inc()

    def percentiles_us(self, wall: float) -> tuple[float, float]:
        """(p50, p99) of the window in µs, recomputed at most every 0.2 s."""
        if wall - self._pct_wall >= 0.2 and self._n:
            window = self._buf[: min(self._n, HEALTH_WINDOW)]
            p50, p99 = np.percentile(window, (50, 99))
            self._pct = (float(p50) * 1e6, float(p99) * 1e6)
            self._pct_wall = wall
        return self._pct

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


class Subscriber:
    """One telemetry client: a bounded queue that drops its oldest frames (loop thread only)."""

    def __init__(self, every: int, encoding: str, on_drop: Callable[[], None]) -> None:
        self.every = max(1, every)
        self.encoding = encoding
        self.queue: deque[Frame] = deque(maxlen=SUBSCRIBER_QUEUE)
        self.pending_state: dict[str, Any] | None = None
        self.dropped = 0
        self.sent = 0
        self._ready = asyncio.Event()
        self._on_drop = on_drop

    def offer(self, frame: Frame) -> None:
        if frame.state is not None:
            self.pending_state = frame.state
        if frame.seq % self.every:
            return
        if len(self.queue) == self.queue.maxlen:
            self.dropped += 1
            self._on_drop()
        self.queue.append(frame)
        self._ready.set()

    async def next(self) -> Frame:
        while not self.queue:
            self._ready.clear()
            await self._ready.wait()
        return self.queue.popleft()


@dataclass
class _Command:
    name: str
    fn: Callable[[Session], Any]
    params: Any
    future: concurrent.futures.Future
    logged: bool


class Engine:
    """Owns the session, the physics thread, the command queue and the telemetry fan-out."""

    def __init__(self, scenario: str, telemetry_hz: float = 50.0, start_paused: bool = False):
        self.session = Session(scenario)
        self.session.running = not start_paused
        self.telemetry_hz = float(telemetry_hz)
        self.metrics = Metrics()
        self.health = Health(self.metrics)
        self._queue: queue.SimpleQueue[_Command] = queue.SimpleQueue()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._inline = threading.Lock()
        self._loop: asyncio.AbstractEventLoop | None = None
        self.subscribers: set[Subscriber] = set()
        self.dropped_frames = 0
        self._seq = 0
        self._last_frame_wall = 0.0
        self._last_state_wall = 0.0
        self._last_version = -1
        self._last_view_wall = 0.0
        self._view: ViewState = self.session.view()

    # lifecycle ---------------------------------------------------------------------------
    @property
    def dt(self) -> float:
        return self.session.sim.dt

    @property
    def alive(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def attach_loop(self, loop: asyncio.AbstractEventLoop | None) -> None:
        self._loop = loop

    def start(self) -> None:
        if self.alive:
            return
        # the physics thread must get the GIL back within a fraction of a period: the
        # interpreter's default hand-over interval (5 ms) would make every tick late
        if sys.getswitchinterval() > SWITCH_INTERVAL_S:
            sys.setswitchinterval(SWITCH_INTERVAL_S)
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="uvms-physics", daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 5.0) -> None:
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None
        while True:  # answer whatever is still queued
            try:
                cmd = self._queue.get_nowait()
            except queue.Empty:
                break
            cmd.future.set_exception(CommandError(503, "unavailable", "engine stopped"))

    def latest_view(self) -> ViewState:
        """The newest 3D-view snapshot (an immutable object; safe from any thread)."""
        return self._view

    # commands ----------------------------------------------------------------------------
    def submit(
        self, name: str, fn: Callable[[Session], Any], params: Any = None, logged: bool = True
    ) -> concurrent.futures.Future:
        """Queue `fn(session)` for the next tick boundary. Logged commands resolve to an
        acknowledgement dict; queries (`logged=False`) to `fn`'s result."""
        cmd = _Command(name, fn, params, concurrent.futures.Future(), logged)
        if self.alive:
            self._queue.put(cmd)
            self._wake.set()
        else:  # no physics thread (tests, shutdown): apply now, still one at a time
            with self._inline:
                self._apply(cmd)
        return cmd.future

    async def call(self, name: str, fn: Callable[[Session], Any], params: Any = None) -> dict:
        return await asyncio.wrap_future(self.submit(name, fn, params))

    async def query(self, fn: Callable[[Session], Any]) -> Any:
        return await asyncio.wrap_future(self.submit("query", fn, logged=False))

    def reject(self, name: str, status: int, error: str, message: str, params: Any = None):
        """Log a command rejected before it reached the queue (validation at the boundary)."""
        ev = self.session.events
        seq = ev.next_seq()
        ev.append(
            event(
                seq, name, False, self.session.t, status=status, error=error, message=message,
                params=params,
            )
        )  # fmt: skip
        return seq

    def _apply(self, cmd: _Command) -> None:
        s = self.session
        t = s.t
        try:
            result = cmd.fn(s)
        except CommandError as exc:
            if cmd.logged:
                self.reject(cmd.name, exc.status, exc.error, exc.message, cmd.params)
            cmd.future.set_exception(exc)
            return
        except Exception as exc:  # a bug or an input the models let through
            log.exception("command %s failed", cmd.name)
            err = CommandError(422, "validation_error", f"{cmd.name}: {exc}")
            if cmd.logged:
                self.reject(cmd.name, err.status, err.error, err.message, cmd.params)
            cmd.future.set_exception(err)
            return
        if not cmd.logged:
            cmd.future.set_result(result)
            return
        seq = s.events.next_seq()
        ack = {"ok": True, "seq": seq, "command": cmd.name, "applied_at_sim_time": t}
        ack["result"] = result
        s.events.append(event(seq, cmd.name, True, t, params=cmd.params, result=result))
        self._last_view_wall = 0.0  # refresh the view and state soon
        cmd.future.set_result(ack)

    def _drain(self) -> None:
        while True:
            try:
                cmd = self._queue.get_nowait()
            except queue.Empty:
                return
            self._apply(cmd)

    # physics thread ----------------------------------------------------------------------
    def _run(self) -> None:
        s = self.session
        frame_every = max(1, round(1.0 / (self.dt * self.telemetry_hz)))
        anchor_wall = time.perf_counter()
        anchor_k = expect_k = s.k
        running, scale = s.running, s.time_scale
        perf = time.perf_counter
        try:
            while not self._stop.is_set():
                self._drain()
                if s.k != expect_k or s.running != running or s.time_scale != scale:
                    running, scale = s.running, s.time_scale
                    anchor_wall, anchor_k, expect_k = perf(), s.k, s.k
                now = perf()
                if not running:
                    self._housekeeping(now, frame_due=True)
                    self._wake.wait(0.005)
                    self._wake.clear()
                    expect_k = s.k
                    continue
                if scale is None:
                    end = now + FAST_CHUNK_S
                    while perf() < end and self._queue.empty():
                        self._tick(None, False, None)
                    expect_k = s.k
                    time.sleep(0)
                    continue
                period = self.dt / scale
                deadline = anchor_wall + (s.k - anchor_k) * period
                if now < deadline:
                    time.sleep(deadline - now)
                    continue
                if now - deadline > MAX_BEHIND_S:
                    self.health.resync()
                    anchor_wall, anchor_k = now, s.k
                    continue
                paced = frame_every if scale <= 1.0 else None
                self._tick(period, now - deadline > period, paced)
                expect_k = s.k
        except Exception:  # keep the reason; the app reports the engine as down
            log.exception("physics thread stopped")
            raise

    def _tick(self, period: float | None, late: bool, frame_every: int | None) -> None:
        start = time.perf_counter()
        s = self.session
        s.step()
        if frame_every is not None:
            if s.k % frame_every == 0:
                self._frame(time.time())
            self._housekeeping(start, frame_due=False)
        else:
            self._housekeeping(start, frame_due=True)
        dur = time.perf_counter() - start
        self.health.record(dur, late, period is not None and dur > period)

    def _housekeeping(self, now: float, frame_due: bool) -> None:
        """Wall-paced work: the 3D-view snapshot, and the telemetry frame when not sim-paced."""
        if now - self._last_view_wall >= VIEW_PERIOD_S:
            self._last_view_wall = now
            self._view = self.session.view()
        if frame_due and now - self._last_frame_wall >= 1.0 / self.telemetry_hz:
            self._frame(time.time())

    def _frame(self, wall: float) -> None:
        self._last_frame_wall = time.perf_counter()
        s = self.session
        self.metrics.sim_time.set(s.t)
        loop = self._loop
        if loop is None or not self.subscribers:
            return
        self._seq += 1
        state = None
        if s.version != self._last_version or wall - self._last_state_wall >= 1.0:
            state = s.state(self.telemetry_hz)
            self._last_version, self._last_state_wall = s.version, wall
        frame = Frame(
            seq=self._seq,
            sim_time=s.t,
            wall_time=wall,
            running=s.running,
            time_scale=s.time_scale,
            compare=s.compare,
            health=self.health_dict(wall),
            plants=s.rows(),
            disturbances=[
                {k: d[k] for k in ("id", "kind", "remaining_s", "active")} for d in s.disturbances()
            ],
            state=state,
        )
        self.metrics.frames.inc()
        try:
            loop.call_soon_threadsafe(self._publish, frame)
        except RuntimeError:  # loop closed during shutdown
            self._loop = None

    def health_dict(self, wall: float | None = None) -> dict[str, Any]:
        wall = time.time() if wall is None else wall
        h, s = self.health, self.session
        p50, p99 = h.percentiles_us(wall)
        return {
            "tick_p50_us": round(p50, 1),
            "tick_p99_us": round(p99, 1),
            "overruns": h.overruns,
            "late_ticks": h.late_ticks,
            "resyncs": h.resyncs,
            "real_time_factor": round(h.real_time_factor(wall, s.t, s.running), 4),
            "clients": len(self.subscribers),
            "dropped_frames": self.dropped_frames,
        }

    # telemetry fan-out (asyncio loop thread) ----------------------------------------------
    def subscribe(self, rate_hz: float, encoding: str) -> Subscriber:
        every = max(1, round(self.telemetry_hz / rate_hz))
        sub = Subscriber(every, encoding, self._count_drop)
        self.subscribers.add(sub)
        self.metrics.clients.set(len(self.subscribers))
        return sub

    def unsubscribe(self, sub: Subscriber) -> None:
        self.subscribers.discard(sub)
        self.metrics.clients.set(len(self.subscribers))

    def _count_drop(self) -> None:
        self.dropped_frames += 1
        self.metrics.dropped.inc()

    def _publish(self, frame: Frame) -> None:
        for sub in list(self.subscribers):
            sub.offer(frame)
