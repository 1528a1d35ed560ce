"""The real-time engine, parent side: starts the physics process and talks to it.

The physics loop (the `Session` and its plants, the tick timing, command application, the tick
statistics, and building the telemetry frames and 3D-view snapshots) runs in its own process,
`backend.physics` (one child per engine, "forkserver" or "spawn" start method, never "fork":
the parent has threads), so it never shares a GIL with the web server or the 3D view. See
`backend.physics` for the timing rules and the two channels.

In this (the parent) process:

* Commands: `submit(name, args)` sends a `messages.Command` (a name from the
  `backend.commands.COMMANDS` table and its validated argument model) down the command pipe;
  the child applies it at a tick boundary and replies with the sim time at which it took
  effect. A receiver thread resolves the caller's future with the acknowledgement (or the
  query's result, or a `CommandError`) and writes the event log (`backend.events`), which lives
  here, rejections at the HTTP boundary included.
* Telemetry: a second receiver thread reads `telemetry.Frame`s from the output pipe and hands
  each to the asyncio loop, which fans it out to the subscribers (`backend.fanout`). The child
  builds frames only while someone is subscribed.
* Health and metrics: every ~25 ms the child sends a `messages.Report` (3D-view snapshot,
  health numbers, the failsafe's state, the tick durations since the last one); the same
  thread advances the Prometheus metrics by it (`backend.metrics`). About every second a
  report carries the restart snapshot (`messages.Snapshot`, `backend.snapshot`); the engine
  keeps the newest, as bytes, and a restarted process continues from it (`restart`).
* Authority: the lease holder (`backend.auth`) and the physics process's failsafe meet here:
  `watch`/`unwatch` arm and disarm the child's watchdog, the supervisor (`supervise`, a task on
  the loop, every 0.1 s) drops a lease whose heartbeat stopped or whose failsafe engaged
  (`_check_lease`) and restarts a dead process.

Commands to an engine that is not running are 503 `unavailable`.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import contextlib
import itertools
import logging
import math
import os
import threading
import time
from collections import deque
from typing import Any

from pydantic import BaseModel

from backend import physics, subprocs
from backend.auth import LEASE_EPOCH, Authority, Lease
from backend.commands import COMMANDS
from backend.events import EventLog
from backend.failsafe import FailsafeAction, FailsafeState
from backend.fanout import Fanout, Subscriber
from backend.messages import (
    Command,
    Failed,
    Fault,
    Probe,
    Probed,
    Ready,
    Record,
    Recorded,
    Reply,
    Report,
    SegmentStart,
    SessionEvent,
    Snapshot,
    Stall,
    Status,
    Stop,
    Subscribe,
    Watchdog,
)
from backend.metrics import Metrics
from backend.session import CommandError, uvms_scenarios
from backend.settings import DEFAULTS
from backend.telemetry import Frame
from backend.timing import CpuMeter, Health
from backend.view import ViewState

log = logging.getLogger("uvms.engine")

START_TIMEOUT_S = float(os.environ.get("UVMS_ENGINE_START_TIMEOUT_S", "120"))
RESTORE_GUARD_S = 30.0  # died this soon after restoring disturbances: the next restart drops them
LOOP_STALL_S = 0.25
"""The supervisor woke this much later than it asked: its loop stood still (a stall of this
process), and the stall is excused from the pilot's heartbeat age (`Authority.excuse`)."""


def _log_params(args: Any) -> Any:
    """The arguments as the event log shows them (their repr if they do not serialise)."""
    try:
        return args.log_params()
    except Exception:
        return repr(args)[:200]


def _unavailable(why: str = "engine stopped") -> CommandError:
    return CommandError(503, "unavailable", why)


GONE = (
    "the physics process exited before answering: not applied (a restarted process starts "
    "from the state it last reported, which a command reaches only after its ack)"
)


class Engine:
    """The physics process's handle: command pipe, output pipe, event log, telemetry fan-out."""

    def __init__(
        self,
        scenario: str,
        telemetry_hz: float = DEFAULTS.telemetry_hz,
        start_paused: bool = False,
        stall_s: float = DEFAULTS.stall_s,
        command_timeout_s: float = DEFAULTS.command_timeout_s,
        lease_timeout_s: float = DEFAULTS.lease_timeout_s,
        failsafe_action: FailsafeAction = DEFAULTS.failsafe_action,
        fast: bool = True,
    ):
        if scenario not in uvms_scenarios():
            raise CommandError(404, "not_found", f"name: unknown uvms scenario {scenario!r}")
        self.scenario = scenario
        self.telemetry_hz = float(telemetry_hz)
        self.start_paused = start_paused
        self.fast = bool(fast)  # the compiled plant (False: the reference path)
        self.metrics = Metrics()
        self.events = EventLog()
        self._proc: Any = None
        self._conn: Any = None
        self._out: Any = None
        self._threads: list[threading.Thread] = []
        self._ids = itertools.count(1)
        self._lock = threading.Lock()  # the command pipe's send side and `_pending`
        self._pending: dict[int, tuple[Command, Any, concurrent.futures.Future]] = {}
        self._probes: dict[int, concurrent.futures.Future] = {}
        self._status = Status(-1, 0.0, 0, not start_paused, 1.0, scenario)
        self._view: ViewState | None = None
        self._health = Health()  # until a report
        self._cpu = CpuMeter()
        self.fanout = Fanout(self.metrics, self._tell_subscribed, self._cpu.percent)
        # every control tick's rows, segment starts and session events go to these (the
        # recorder, the Foxglove live server): objects with on_segment, on_rows, on_event
        self.sinks: list[Any] = []
        self._rows_t = -math.inf  # sim time of the latest recorded tick (`_dispatch`), s
        self._record = False
        self.stall_s = float(stall_s)
        self.command_timeout_s = float(command_timeout_s)
        self._last_report = time.monotonic()
        self._snapshot: Snapshot | None = None  # the newest, from the reports
        self._acked: deque[tuple[int, str]] = deque(maxlen=64)  # (id, name) of applied commands
        self._restored_disturbances_at = -math.inf  # monotonic time of the last such restart
        self._restarting = threading.Lock()  # one restart at a time
        self.restarts = 0
        self.last_exit: str | None = None
        self.authority = Authority(lease_timeout_s, failsafe_action)
        self._failsafe = FailsafeState()  # the child's `Session.failsafe`, as last reported

    # lifecycle ---------------------------------------------------------------------------
    @property
    def alive(self) -> bool:
        return self._proc is not None and self._proc.is_alive() and self._conn is not None

    @property
    def pid(self) -> int | None:
        return None if self._proc is None else self._proc.pid

    def attach_loop(self, loop: asyncio.AbstractEventLoop | None) -> None:
        self.fanout.loop = loop

    def condition(self) -> tuple[str, str | None]:
        """("ok", None), ("down", why) or ("stalled", why): the supervisor's view. Stalled: the
        process lives but has sent no report for `stall_s` (SIGSTOP, a blocked loop)."""
        proc = self._proc
        if proc is None:
            return "down", self.last_exit or "the physics process is not running"
        if not proc.is_alive() or self._conn is None:
            code = proc.exitcode
            why = f"the physics process exited (code {code})" if code is not None else (
                "the physics process closed its pipe"
            )  # fmt: skip
            return "down", why
        quiet = time.monotonic() - self._last_report
        if quiet > self.stall_s:
            return "stalled", f"no report from the physics process for {quiet:.1f} s"
        return "ok", None

    def restart(self, reason: str) -> bool:
        """Kill the physics process (dead, stalled or not) and start a new one that continues
        from the newest snapshot (`Session.snapshot`, taken about every second and soon after
        each command: the plants, controllers, observers, references, estimator, sensors and
        disturbances with their generators, sim time); the event says what was lost (the sim
        time between the snapshot and the process's last report, and the commands applied
        after it). Without a snapshot the scenario starts again. A disturbance can be what
        killed it: when the process dies again within `RESTORE_GUARD_S` of a restart that
        restored the operator's disturbances, the next one leaves them out, and the event says
        so. One restart at a time: a call while another runs waits for it and returns False
        (it joined that one). Blocking: call it off the event loop."""
        if not self._restarting.acquire(blocking=False):
            with self._restarting:  # joins the restart under way
                return False
        try:
            self._restart(reason)
        finally:
            self._restarting.release()
        return True

    def _restart(self, reason: str) -> None:
        proc = self._proc
        if proc is not None and proc.is_alive():
            proc.kill()
        self.stop(timeout=2.0)
        # where it was (all read now): its last report, or its last recorded tick if later (the
        # rows ship with the reports but a report may trail the rows it came with)
        last_t = max(self.status.sim_time, self._rows_t)
        self._rows_t = -math.inf  # the next process's rows count afresh
        self.last_exit = reason
        self.restarts += 1
        self.metrics.restarts.inc()
        snap = self._snapshot
        message = f"{reason}; {self._loss(snap, last_t)}"
        drop = False
        if snap is not None and snap.disturbances:
            now = time.monotonic()
            names = ", ".join(snap.disturbance_ids) or "ids not known"
            if now - self._restored_disturbances_at < RESTORE_GUARD_S:
                drop = True
                message += (
                    f"; the operator's {snap.disturbances} disturbance(s) were left out "
                    f"({names}): the process died again within {RESTORE_GUARD_S:g} s of a "
                    "restart that restored them"
                )
            else:
                self._restored_disturbances_at = now
                message += f"; {snap.disturbances} disturbance(s) restored ({names})"
        try:
            self.start(restore=snap, drop_disturbances=drop)
        except CommandError as exc:
            if snap is None:
                raise
            # a snapshot that does not restore would fail every restart after: forget it
            self._snapshot = None
            message += (
                f"; the snapshot could not be restored ({exc.message}): the scenario starts "
                "again from t = 0"
            )
            self.start()
        self.events.record("physics_restart", True, self.status.sim_time, message=message)
        h = self.authority.holder
        if h is not None:  # the new process has no watchdog: control must be taken again
            self.authority.drop(
                h.epoch, f"physics process restarted: {h.name} must take control again"
            )
        log.warning("physics process restarted (%s)", message)

    def _loss(self, snap: Snapshot | None, last_t: float) -> str:
        """What a restart from `snap` loses, in words, for the event log."""
        if snap is None:
            return "no snapshot yet: the scenario starts again from t = 0"
        lost = [name for id_, name in self._acked if id_ > snap.command_id]
        text = (
            f"continues from the snapshot at sim time {snap.sim_time:.3f} s; "
            f"{max(0.0, last_t - snap.sim_time):.3f} s of sim time lost "
            f"(the process last reported t = {last_t:.3f} s)"
        )
        if lost:
            text += f"; {len(lost)} command(s) applied after the snapshot lost: {', '.join(lost)}"
        return text

    def start(self, restore: Snapshot | None = None, drop_disturbances: bool = False) -> None:
        """Start the physics process and wait until it has built its session (from `restore`,
        a snapshot of a previous process, when given)."""
        if self.alive:
            return
        ctx = subprocs.context()
        conn, child_conn = ctx.Pipe(duplex=True)
        out_r, out_w = ctx.Pipe(duplex=False)
        proc = ctx.Process(
            target=physics.child_main,
            args=(
                child_conn, out_w, self.scenario, self.telemetry_hz, self.start_paused,
                bool(self.subscribers), self._record, restore, drop_disturbances, self.fast,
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
        if isinstance(msg, Failed):
            proc.join(5)
            conn.close()
            out_r.close()
            raise CommandError(msg.status, msg.error, msg.message)
        assert isinstance(msg, Ready), type(msg)
        self._status = msg.status  # a new child counts its stamps from 0
        self._view, self._health = msg.view, msg.health
        self._last_report = time.monotonic()
        self.metrics.new_process()
        self._proc, self._conn, self._out = proc, conn, out_r
        self._threads = [
            threading.Thread(target=self._replies, name="uvms-engine-replies", daemon=True),
            threading.Thread(target=self._outputs, name="uvms-engine-frames", daemon=True),
        ]
        for t in self._threads:
            t.start()

    def stop(self, timeout: float = 5.0) -> None:
        proc, conn = self._proc, self._conn
        if proc is not None:
            with self._lock, contextlib.suppress(OSError, ValueError, AttributeError):
                conn.send(Stop())
            proc.join(timeout)
            if proc.is_alive():
                proc.terminate()
                proc.join(timeout)
            if proc.is_alive():  # pragma: no cover - a child that ignores SIGTERM
                proc.kill()
                proc.join(timeout)
        self._proc = None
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

    def _fail_pending(self, why: str = "engine stopped") -> None:
        with self._lock:
            pending, self._pending = self._pending, {}
            probes, self._probes = self._probes, {}
        for probe in probes.values():
            probe.set_exception(_unavailable(why))
        for cmd, params, fut in pending.values():
            err = _unavailable(f"{cmd.name}: {why}")
            if not COMMANDS[cmd.name].query:
                self.reject(cmd.name, err.status, err.error, err.message, params)
            if not fut.done():
                fut.set_exception(err)

    # cached state of the child ------------------------------------------------------------
    def _set_status(self, status: Status) -> None:
        if status.stamp > self._status.stamp:
            self._status = status
            self.metrics.sim_time.set(status.sim_time)

    @property
    def status(self) -> Status:
        """The newest session summary the child reported (at most ~25 ms old; current as of
        the latest acknowledged command)."""
        return self._status

    def latest_view(self) -> ViewState | None:
        """The newest 3D-view snapshot (an immutable object; safe from any thread), or None
        before the physics process has started."""
        return self._view

    def health_dict(self) -> dict[str, Any]:
        """The physics process's latest health numbers, with the web process's own."""
        return self.fanout.web_health(self._health).as_dict()

    # commands ----------------------------------------------------------------------------
    def submit(self, name: str, args: BaseModel | None = None) -> concurrent.futures.Future:
        """Queue command `name` of the `COMMANDS` table with its argument model for the next
        tick boundary. Commands resolve to an acknowledgement dict (and are logged), queries
        to their result. A name not in the table or arguments of the wrong type raise here."""
        spec = COMMANDS[name]
        if not (isinstance(args, spec.args) if spec.args is not None else args is None):
            want = spec.args.__name__ if spec.args is not None else "no arguments"
            raise TypeError(f"{name} takes {want}, got {type(args).__name__}")
        epoch = None if spec.query else LEASE_EPOCH.get()
        cmd = Command(next(self._ids), name, args, time.time() + self.command_timeout_s, epoch)
        params = None if spec.query or args is None else _log_params(args)
        fut: concurrent.futures.Future = concurrent.futures.Future()
        bad: CommandError | None = None
        with self._lock:
            sent = self._conn is not None
            if sent:
                self._pending[cmd.id] = (cmd, params, fut)
                try:
                    self._conn.send(cmd)
                except (OSError, ValueError):
                    self._pending.pop(cmd.id, None)
                    sent = False
                except Exception as exc:  # arguments that do not pickle
                    self._pending.pop(cmd.id, None)
                    sent, bad = False, CommandError(422, "validation_error", f"{name}: {exc}")
        if not sent:  # not started, stopped, the physics process died, or unpicklable arguments
            err = bad if bad is not None else _unavailable()
            if not spec.query:
                self.reject(name, err.status, err.error, err.message, params)
            fut.set_exception(err)
        return fut

    async def call(self, name: str, args: BaseModel | None = None) -> Any:
        """`submit` awaited: the acknowledgement of a command, the result of a query.

        Every command carries a deadline `command_timeout_s` from now, which the physics
        process checks before it applies it (a command is never applied after its client
        gave up). An answer that is late is not guessed: the engine sends a `Probe`, which the
        physics process answers after everything sent before it, so by then this command's
        real outcome is known (applied: the ack, however late; not yet started: the 504 it
        got for its deadline). Only a physics process that answers nothing for `stall_s` more
        gives a 503 whose outcome is unknown (it says so; the event log records the outcome
        when the process answers)."""
        fut = self.submit(name, args)
        answer = asyncio.shield(asyncio.wrap_future(fut))
        try:
            return await asyncio.wait_for(answer, self.command_timeout_s + 0.25)
        except TimeoutError:
            pass
        probe = self._probe()
        with contextlib.suppress(TimeoutError, CommandError):
            await asyncio.wait_for(asyncio.shield(asyncio.wrap_future(probe)), self.stall_s)
        if fut.done():
            return fut.result()
        raise CommandError(
            503,
            "unavailable",
            f"{name}: the physics process has not answered for "
            f"{self.command_timeout_s + 0.25 + self.stall_s:.3g} s (stalled?); the outcome is "
            "not known yet (GET /api/events records it when it answers)",
        )

    def _probe(self) -> concurrent.futures.Future:
        """A `Probe` down the command pipe; resolves when the physics process answers it."""
        fut: concurrent.futures.Future = concurrent.futures.Future()
        n = next(self._ids)
        with self._lock:
            self._probes[n] = fut
        self._send(Probe(n))
        return fut

    def inject_fault(self, name: str, phase: str, action: str, seconds: float = 0.0) -> None:
        """Tests: a fault in the next application of command `name` (`messages.Fault`)."""
        self._send(Fault(name, phase, action, seconds))

    def stall(self, seconds: float) -> None:
        """Hold the physics loop for `seconds` (tests: catch-up and the late-tick count)."""
        self._send(Stall(seconds))

    def set_recording(self, on: bool, new_segment: bool = False) -> None:
        """Ask the physics process for every control tick's rows (for `sinks`), or stop
        (before `start`: from sim time 0); `new_segment`: a segment start with the session's
        metadata now, even if rows already flow (a recording switched on while the Foxglove
        live server takes them: the new session's first segment)."""
        self._record = bool(on)
        if self._conn is not None:
            self._send(Record(self._record, bool(new_segment) and self._record))

    def _dispatch(self, items: list[Any]) -> None:
        """Recorded items to every sink, in order; a failing sink is logged, never fatal."""
        for item in reversed(items):  # the latest recorded tick: a restart's loss counts to it
            if not isinstance(item, (SegmentStart, SessionEvent)):
                self._rows_t = float(item[0][2][0])
                break
        for sink in list(self.sinks):
            try:
                for item in items:
                    if isinstance(item, SegmentStart):
                        sink.on_segment(item.scenario, item.labels, item.compare, item.reason,
                                        item.meta)  # fmt: skip
                    elif isinstance(item, SessionEvent):
                        sink.on_event(item.kind, item.sim_time, item.summary, item.data)
                    else:
                        sink.on_rows(item)
            except Exception:
                log.exception("recording sink %s failed", type(sink).__name__)

    def _send(self, msg: Any) -> None:
        with self._lock, contextlib.suppress(OSError, ValueError, AttributeError):
            self._conn.send(msg)

    def reject(self, name: str, status: int, error: str, message: str, params: Any = None) -> int:
        """Log a rejected command (at the boundary, or by the session)."""
        return self.events.record(
            name, False, self.status.sim_time, status=status, error=error, message=message,
            params=params,
        )  # fmt: skip

    def _on_reply(
        self, reply: Reply, cmd: Command, params: Any, fut: concurrent.futures.Future
    ) -> None:
        if reply.status is not None:
            self._set_status(reply.status)
        query = COMMANDS[cmd.name].query
        if reply.rejection is not None:
            r = reply.rejection
            if not query:
                self.events.record(
                    cmd.name, False, reply.sim_time, reply.wall_time, status=r.status,
                    error=r.error, message=r.message, params=params,
                )  # fmt: skip
            fut.set_exception(CommandError(r.status, r.error, r.message))
            return
        if query:
            fut.set_result(reply.result)
            return
        self._acked.append((cmd.id, cmd.name))
        seq = self.events.record(
            cmd.name, True, reply.sim_time, reply.wall_time, params=params, result=reply.result
        )
        fut.set_result(
            {"ok": True, "seq": seq, "command": cmd.name, "applied_at_sim_time": reply.sim_time,
             "result": reply.result}
        )  # fmt: skip

    # receiver threads ---------------------------------------------------------------------
    def _replies(self) -> None:
        conn = self._conn
        while True:
            try:
                msg = conn.recv()
            except (EOFError, OSError, ValueError):
                break
            if isinstance(msg, Probed):
                with self._lock:
                    probe = self._probes.pop(msg.n, None)
                if probe is not None:
                    probe.set_result(True)
                continue
            if not isinstance(msg, Reply):
                log.error("unexpected %s on the command pipe", type(msg).__name__)
                continue
            with self._lock:
                entry = self._pending.pop(msg.id, None)
            if entry is not None:
                self._on_reply(msg, *entry)
        with self._lock:
            self._conn = None
        self._fail_pending(GONE)

    def _outputs(self) -> None:
        fd = self._out.fileno()
        while True:
            try:
                msg = physics.read_message(fd)
            except (EOFError, OSError, ValueError):
                return
            if isinstance(msg, Recorded):
                self._dispatch(msg.items)
                continue
            if isinstance(msg, Frame):
                self.fanout.call_soon(self.fanout.publish, msg)
                continue
            if not isinstance(msg, Report):
                log.error("unexpected %s on the output pipe", type(msg).__name__)
                continue
            self._policy_events(msg.policy)
            self._last_report = time.monotonic()
            self._set_status(msg.status)
            self._view, self._health = msg.view, msg.health
            if msg.snapshot is not None:
                self._snapshot = msg.snapshot
            moved = msg.failsafe.state != self._failsafe.state
            self._failsafe = msg.failsafe
            if moved:  # every client sees the failsafe arm, act or disarm, whoever acted
                self._announce_soon()
            self.metrics.observe(msg, self._cpu.percent())

    # telemetry fan-out (`backend.fanout`) --------------------------------------------------
    @property
    def subscribers(self) -> set[Subscriber]:
        return self.fanout.subscribers

    @property
    def dropped_frames(self) -> int:
        return self.fanout.dropped_frames

    def _policy_events(self, policy: dict[str, Any] | None) -> None:
        """What the session's policy did by itself (backend/policy.py), in the event log: a
        model that finished loading (or failed to), a flying policy that faulted to a hold."""
        last = getattr(self, "_policy_seen", None) or {}
        now = policy or {}
        self._policy_seen = now
        source = now.get("source")
        if last.get("state") == "loading" and now.get("state") in ("ready", "failed"):
            ok = now["state"] == "ready"
            message = f"policy {source}: " + ("ready" if ok else f"failed: {now.get('reason')}")
            self.events.record("policy_loaded", ok, self.status.sim_time, message=message)
        fault = now.get("fault")
        if fault and fault != last.get("fault"):
            self.events.record(
                "policy_fault", False, fault["at"],
                message=f"policy {source} faulted, its plant holds: {fault['reason']}",
            )  # fmt: skip

    def subscribe(self, rate_hz: float, encoding: str) -> Subscriber:
        """A telemetry client at `rate_hz` (every n-th of the engine's frames)."""
        return self.fanout.subscribe(max(1, round(self.telemetry_hz / rate_hz)), encoding)

    def unsubscribe(self, sub: Subscriber) -> None:
        self.fanout.unsubscribe(sub)

    def _tell_subscribed(self, on: bool) -> None:
        self._send(Subscribe(on))

    # authority ------------------------------------------------------------------------------
    def watch(self, lease: Lease) -> None:
        """Arm or renew the physics process's failsafe for this lease (none for an admin's
        lease taken with `watchdog: false`)."""
        a = self.authority
        self._send(Watchdog(lease.epoch, a.timeout_s if lease.watchdog else None, a.action))

    def unwatch(self, lease: Lease) -> None:
        self._send(Watchdog(lease.epoch, None))

    @property
    def failsafe(self) -> dict[str, Any]:
        """The physics process's failsafe as last reported (`FailsafeState.as_dict`)."""
        return self._failsafe.as_dict()

    def authority_message(self) -> dict[str, Any]:
        return {**self.authority.public(), "failsafe": self.failsafe}

    def announce(self, event: str, message: str, ok: bool = True) -> None:
        """Log an authority event and tell every client who holds control now."""
        self.events.record(event, ok, self.status.sim_time, message=message)
        self.broadcast(self.authority_message())

    def _check_lease(self) -> None:
        """The failsafe's side here (supervisor, every tick): a lease whose heartbeat stopped
        (the wall clock) or whose failsafe the physics process engaged (its sim time) is
        dropped, with an event and an authority message; the physics process acts."""
        a = self.authority
        h = a.holder
        if h is None:
            return
        fs = self.failsafe
        engaged = fs.get("state") == "engaged" and fs.get("epoch") == h.epoch
        if not engaged and a.expired() is None:
            return
        why = (
            f"failsafe: {h.name}'s heartbeat stopped for more than {a.timeout_s:g} s; "
            f"action {a.action}; take control again to command"
        )
        if a.drop(h.epoch, why) is None:
            return
        if not engaged:
            self._send(Watchdog(h.epoch, None, a.action, engage=True))
        self.announce("failsafe", why, ok=False)

    def _announce_soon(self) -> None:
        """`authority_message` to every client, from the loop thread (a receiver thread's
        call)."""
        self.fanout.call_soon(lambda: self.broadcast(self.authority_message()))

    def broadcast_soon(self, message: dict[str, Any]) -> None:
        """`broadcast` from any thread (on the loop thread, soon)."""
        self.fanout.call_soon(self.broadcast, message)

    def broadcast(self, message: dict[str, Any]) -> None:
        """A text message to every telemetry client (loop thread)."""
        self.fanout.broadcast(message)

    def physics_status(self) -> dict[str, Any]:
        cond, reason = self.condition()
        return {"type": "status", "physics": cond, "reason": reason, "restarts": self.restarts}

    async def supervise(self, auto_restart: bool = True, every_s: float = 0.1) -> None:
        """The physics process's supervisor (a task on the app's loop): on every change of
        `condition()` it tells every client (a `status` message), logs an event and sets the
        `uvms_physics_up` gauge; a dead process is restarted from the newest snapshot
        when `auto_restart` (a stalled one only on `POST /api/engine/restart`)."""
        last = "ok"
        self.metrics.up.set(1 if self.alive else 0)
        while True:
            slept = time.monotonic()
            await asyncio.sleep(every_s)
            stalled = time.monotonic() - slept - every_s
            if stalled > LOOP_STALL_S:  # the loop stood still: the pilot's beats wait unread
                self.authority.excuse(stalled)
            self._check_lease()
            cond, reason = self.condition()
            self.metrics.up.set(1 if cond == "ok" else 0)
            if cond != last:
                last = cond
                log.warning("physics process %s%s", cond, f": {reason}" if reason else "")
                self.events.record(
                    "physics_" + cond, cond == "ok", self.status.sim_time, message=reason
                )
                self.broadcast(self.physics_status())
            if cond == "down" and auto_restart:
                try:
                    await asyncio.to_thread(self.restart, reason or "down")
                    self.broadcast(self.authority_message())
                except Exception as exc:
                    log.error("physics process restart failed: %s", exc)
                    self.last_exit = f"restart failed: {exc}"
                    await asyncio.sleep(1.0)
