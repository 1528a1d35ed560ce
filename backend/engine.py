"""The real-time engine, parent side: starts the physics process and talks to it.

The physics loop (the `Session` and its plants, the tick timing, command application, the tick
statistics, and building the telemetry frames and 3D-view snapshots) runs in its own process,
`backend.physics` (one child per engine, "forkserver" or "spawn" start method, never "fork":
the parent has threads), so it never shares a GIL with the web server or the 3D view. See
`backend.physics` for the timing rules and the two channels.

In this (the parent) process:

* Commands: `submit(name, target, *args)` sends an `Op` (a Session method name and picklable
  arguments) down the command pipe; the child applies it at a tick boundary and replies with
  the sim time at which it took effect. A receiver thread resolves the caller's future with the
  acknowledgement (or the query's result, or a `CommandError`) and writes the event log, which
  lives here, rejections at the HTTP boundary included.
* Telemetry: a second receiver thread reads frames from the output pipe and hands each to the
  asyncio loop (`call_soon_threadsafe`), which fans it out to the subscribers, each with a small
  queue that drops its oldest frames. The child builds frames only while someone is subscribed.
* Health and metrics: every ~25 ms the child sends a status message (3D-view snapshot, health
  numbers, the tick durations since the last one); the parent observes the durations into the
  Prometheus histogram and advances the counters by what the child reports.

An engine that was never started applies commands in-process to a local session (tests).
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import contextlib
import itertools
import logging
import multiprocessing as mp
import os
import threading
import time
from collections import deque
from collections.abc import Callable
from typing import Any

from prometheus_client import CollectorRegistry, Counter, Gauge, Histogram

from backend import physics
from backend.physics import Core, Op, Status
from backend.session import CommandError, EventLog, ViewState, event, uvms_scenarios
from backend.telemetry import Frame

log = logging.getLogger("uvms.engine")

SUBSCRIBER_QUEUE = 8
START_TIMEOUT_S = float(os.environ.get("UVMS_ENGINE_START_TIMEOUT_S", "120"))
_CONTEXT: Any = None


def _context() -> Any:
    """The multiprocessing context: forkserver (the physics module preloaded, so each child
    starts in milliseconds) where available, else spawn."""
    global _CONTEXT
    if _CONTEXT is None:
        if "forkserver" in mp.get_all_start_methods():
            _CONTEXT = mp.get_context("forkserver")
            _CONTEXT.set_forkserver_preload(["backend.physics"])
        else:  # pragma: no cover - not on Linux
            _CONTEXT = mp.get_context("spawn")
    return _CONTEXT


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
        self.ipc_dropped = Counter(
            "uvms_ipc_dropped_messages",
            "frames or views the physics process dropped (the parent fell behind)",
            registry=r,
        )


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


def _unavailable() -> CommandError:
    return CommandError(503, "unavailable", "engine stopped")


class Engine:
    """The physics process's handle: command pipe, output pipe, event log, telemetry fan-out."""

    def __init__(self, scenario: str, telemetry_hz: float = 50.0, start_paused: bool = False):
        if scenario not in uvms_scenarios():
            raise CommandError(404, "not_found", f"name: unknown uvms scenario {scenario!r}")
        self.scenario = scenario
        self.telemetry_hz = float(telemetry_hz)
        self.start_paused = start_paused
        self.metrics = Metrics()
        self.events = EventLog()
        self.subscribers: set[Subscriber] = set()
        self.dropped_frames = 0
        self._loop: asyncio.AbstractEventLoop | None = None
        self._proc: Any = None
        self._conn: Any = None
        self._out: Any = None
        self._threads: list[threading.Thread] = []
        self._started = False
        self._ids = itertools.count(1)
        self._lock = threading.Lock()  # the command pipe's send side and `_pending`
        self._pending: dict[int, tuple[Op, Any, concurrent.futures.Future]] = {}
        self._status = Status(-1, 0.0, 0, not start_paused, 1.0, scenario)
        self._view: ViewState | None = None
        self._health: dict[str, Any] = {}
        self._counted = {"overruns": 0, "late_ticks": 0, "resyncs": 0, "ipc_dropped": 0}
        self._local: Core | None = None
        self._inline = threading.Lock()

    # lifecycle ---------------------------------------------------------------------------
    @property
    def alive(self) -> bool:
        return self._proc is not None and self._proc.is_alive() and self._conn is not None

    @property
    def pid(self) -> int | None:
        return None if self._proc is None else self._proc.pid

    def attach_loop(self, loop: asyncio.AbstractEventLoop | None) -> None:
        self._loop = loop

    def start(self) -> None:
        """Start the physics process and wait until it has built its session."""
        if self.alive:
            return
        ctx = _context()
        conn, child_conn = ctx.Pipe(duplex=True)
        out_r, out_w = ctx.Pipe(duplex=False)
        proc = ctx.Process(
            target=physics.child_main,
            args=(
                child_conn, out_w, self.scenario, self.telemetry_hz, self.start_paused,
                bool(self.subscribers),
            ),
            name="uvms-physics",
            daemon=True,
        )  # fmt: skip
        proc.start()
        child_conn.close()
        out_w.close()
        try:
            if not conn.poll(START_TIMEOUT_S):
                raise RuntimeError("the physics process did not start in time")
            msg = conn.recv()
        except (EOFError, OSError, RuntimeError):
            proc.kill()
            proc.join(5)
            conn.close()
            out_r.close()
            raise
        if msg[0] == "failed":
            proc.join(5)
            conn.close()
            out_r.close()
            raise CommandError(msg[1], msg[2], msg[3])
        _, status, view, health = msg
        self._set_status(status)
        self._view, self._health = view, health
        self._proc, self._conn, self._out, self._started = proc, conn, out_r, True
        self._threads = [
            threading.Thread(target=self._replies, name="uvms-engine-replies", daemon=True),
            threading.Thread(target=self._outputs, name="uvms-engine-frames", daemon=True),
        ]
        for t in self._threads:
            t.start()

    def stop(self, timeout: float = 5.0) -> None:
        proc, conn = self._proc, self._conn
        if proc is not None:
            with self._lock, contextlib.suppress(OSError, ValueError):
                conn.send(("stop",))
            proc.join(timeout)
            if proc.is_alive():
                proc.terminate()
                proc.join(timeout)
            if proc.is_alive():  # pragma: no cover - a child that ignores SIGTERM
                proc.kill()
                proc.join(timeout)
        for t in self._threads:
            t.join(timeout)
        self._threads = []
        with self._lock:
            self._conn = None
            if conn is not None:
                conn.close()
            if self._out is not None:
                self._out.close()
                self._out = None
        self._fail_pending()

    def _fail_pending(self) -> None:
        with self._lock:
            pending, self._pending = self._pending, {}
        for op, params, fut in pending.values():
            if op.logged:
                err = _unavailable()
                self.reject(op.name, err.status, err.error, err.message, params)
            if not fut.done():
                fut.set_exception(_unavailable())

    # cached state of the child ------------------------------------------------------------
    def _set_status(self, status: Status) -> None:
        if status.stamp > self._status.stamp:
            self._status = status
            self.metrics.sim_time.set(status.sim_time)

    @property
    def status(self) -> Status:
        """The newest session summary the child reported (at most ~25 ms old; current as of
        the latest acknowledged command)."""
        if not self._started:
            local = self._local_core()
            return local.status()
        return self._status

    def latest_view(self) -> ViewState:
        """The newest 3D-view snapshot (an immutable object; safe from any thread)."""
        if self._view is None:
            return self._local_core().session.view()
        return self._view

    def health_dict(self, wall: float | None = None) -> dict[str, Any]:
        if not self._started:
            health = self._local_core().health_dict(time.time() if wall is None else wall)
        else:
            health = dict(self._health)
        health["clients"] = len(self.subscribers)
        health["dropped_frames"] = self.dropped_frames
        return health

    def _local_core(self) -> Core:
        with self._inline:
            if self._local is None:
                self._local = Core(self.scenario, self.telemetry_hz, self.start_paused)
            return self._local

    # commands ----------------------------------------------------------------------------
    def submit(
        self,
        name: str,
        target: str,
        *args: Any,
        params: Any = None,
        logged: bool = True,
        **kwargs: Any,
    ) -> concurrent.futures.Future:
        """Queue `session.<target>(*args, **kwargs)` for the next tick boundary (`target`
        `engine.<op>` for the physics core's own operations; a non-callable attribute is read).
        Logged commands resolve to an acknowledgement dict; queries (`logged=False`) to the
        result."""  # fmt: skip
        op = Op(next(self._ids), name, target, args, kwargs or None, logged)
        fut: concurrent.futures.Future = concurrent.futures.Future()
        if not self._started:  # never started (tests): apply here, still one at a time
            core = self._local_core()
            with self._inline:
                self._on_reply(core.apply(op), op, params, fut)
            return fut
        bad: CommandError | None = None
        with self._lock:
            sent = self._conn is not None
            if sent:
                self._pending[op.id] = (op, params, fut)
                try:
                    self._conn.send(op)
                except (OSError, ValueError):
                    self._pending.pop(op.id, None)
                    sent = False
                except Exception as exc:  # arguments that do not pickle
                    self._pending.pop(op.id, None)
                    sent, bad = False, CommandError(422, "validation_error", f"{name}: {exc}")
        if not sent:  # stopped, the physics process died, or the arguments do not pickle
            err = bad if bad is not None else _unavailable()
            if logged:
                self.reject(name, err.status, err.error, err.message, params)
            fut.set_exception(err)
        return fut

    async def call(
        self, name: str, target: str, *args: Any, params: Any = None, **kwargs: Any
    ) -> dict:
        return await asyncio.wrap_future(self.submit(name, target, *args, params=params, **kwargs))

    async def query(self, target: str, *args: Any, **kwargs: Any) -> Any:
        return await asyncio.wrap_future(
            self.submit("query", target, *args, logged=False, **kwargs)
        )

    def reject(self, name: str, status: int, error: str, message: str, params: Any = None):
        """Log a rejected command (at the boundary, or by the session)."""
        ev = self.events
        seq = ev.next_seq()
        ev.append(
            event(
                seq, name, False, self.status.sim_time, status=status, error=error,
                message=message, params=params,
            )
        )  # fmt: skip
        return seq

    def _on_reply(self, msg: tuple, op: Op, params: Any, fut: concurrent.futures.Future) -> None:
        _, _, ok, t, wall, payload, *rest = msg
        if rest:
            self._set_status(rest[0])
        if not ok:
            status, error, message = payload
            if op.logged:
                ev = self.events
                seq = ev.next_seq()
                ev.append(
                    event(
                        seq, op.name, False, t, status=status, error=error, message=message,
                        params=params, wall_time=wall,
                    )
                )  # fmt: skip
            fut.set_exception(CommandError(status, error, message))
            return
        if not op.logged:
            fut.set_result(payload)
            return
        ev = self.events
        seq = ev.next_seq()
        ack = {"ok": True, "seq": seq, "command": op.name, "applied_at_sim_time": t}
        ack["result"] = payload
        ev.append(event(seq, op.name, True, t, params=params, result=payload, wall_time=wall))
        fut.set_result(ack)

    # receiver threads ---------------------------------------------------------------------
    def _replies(self) -> None:
        conn = self._conn
        while True:
            try:
                msg = conn.recv()
            except (EOFError, OSError, ValueError):
                break
            with self._lock:
                entry = self._pending.pop(msg[1], None)
            if entry is not None:
                self._on_reply(msg, *entry)
        with self._lock:
            self._conn = None
        self._fail_pending()

    def _outputs(self) -> None:
        fd = self._out.fileno()
        m = self.metrics
        while True:
            try:
                msg = physics.read_message(fd)
            except (EOFError, OSError, ValueError):
                return
            if msg[0] == "frame":
                frame = Frame(*msg[1:])
                loop = self._loop
                if loop is None:
                    continue
                try:
                    loop.call_soon_threadsafe(self._publish, frame)
                except RuntimeError:  # loop closed during shutdown
                    self._loop = None
                continue
            _, status, view, health, durations, ipc_dropped = msg
            self._set_status(status)
            self._view, self._health = view, health
            for d in durations:
                m.tick.observe(d)
            c = self._counted
            for key, counter, value in (
                ("overruns", m.overruns, health["overruns"]),
                ("late_ticks", m.late, health["late_ticks"]),
                ("resyncs", m.resyncs, health["resyncs"]),
                ("ipc_dropped", m.ipc_dropped, ipc_dropped),
            ):
                if value > c[key]:
                    counter.inc(value - c[key])
                    c[key] = value

    # telemetry fan-out (asyncio loop thread) ----------------------------------------------
    def subscribe(self, rate_hz: float, encoding: str) -> Subscriber:
        every = max(1, round(self.telemetry_hz / rate_hz))
        sub = Subscriber(every, encoding, self._count_drop)
        self.subscribers.add(sub)
        self.metrics.clients.set(len(self.subscribers))
        if len(self.subscribers) == 1:
            self._tell_subscribed(True)
        return sub

    def unsubscribe(self, sub: Subscriber) -> None:
        if sub not in self.subscribers:
            return
        self.subscribers.discard(sub)
        self.metrics.clients.set(len(self.subscribers))
        if not self.subscribers:
            self._tell_subscribed(False)

    def _tell_subscribed(self, on: bool) -> None:
        if self._started:
            self.submit("subscribed", "engine.subscribed", on, logged=False)

    def _count_drop(self) -> None:
        self.dropped_frames += 1
        self.metrics.dropped.inc()

    def _publish(self, frame: Frame) -> None:
        frame.health["clients"] = len(self.subscribers)
        frame.health["dropped_frames"] = self.dropped_frames
        self.metrics.frames.inc()
        for sub in list(self.subscribers):
            sub.offer(frame)
