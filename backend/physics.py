"""The physics process: the session and its plants at 1 kHz of sim time against the wall clock.

`backend.engine.Engine` starts one child process (multiprocessing, "forkserver" or "spawn",
never "fork") that runs `child_main`: a `Core` owns the `Session`, applies commands at tick
boundaries, keeps the tick statistics and builds the telemetry frames and 3D-view snapshots.
The child has no other threads, so nothing in it competes with the physics loop for the GIL.

Timing: absolute deadlines. Step k + 1 is due when the scaled wall clock reaches its sim time,
at `anchor_wall + (k + 1 - anchor_k) * dt / scale`, so sim time cannot drift from the wall
clock however long the run. The loop sleeps (in `conn.poll`, so a command wakes it at once)
until the next telemetry frame or report is due, then runs every step now due back to back in
one batch and builds the frame at the sim-time boundary it belongs to. Within a batch the steps
up to the next control-rate boundary run as one call (`Session.advance`: the compiled plant's
steps between two ticks at once, the numbers of single steps), each counted with the call's
mean duration. At time scales up to 1 frames are paced by sim time (one per `1/telemetry_hz`
of sim time), faster than that, paused or as fast as possible (`scale = None`, steps back to
back in ~5 ms chunks) by the wall clock.
Commands apply at the step boundary where the loop is when they arrive (it looks at the pipe
every `POLL_EVERY` steps of a batch), and their acknowledgement carries that sim time. At 1x
the loop wakes ~90 times a second (50 frames, 40 reports) instead of spinning through 1000
deadlines: one plant costs a few % of a core.

Nothing is skipped: sim time only advances by whole steps. A step that starts more than
`timing.LATE_STEP_S` after it fell due is *late*; one whose work takes longer than its period is
an *overrun*; a frame built more than one frame period after it fell due is a *late frame*. If
the loop falls more than `MAX_BEHIND_S` behind (a suspended process, a debugger, a time scale
the CPU cannot reach), it counts a *resync* and re-anchors the clock at the current step
instead of racing to catch up. Changes of time scale, pause or resume, and resets re-anchor the
deadlines too. `backend.timing` defines the drift, frame-interval and CPU figures reported.

Channels (both created by the parent):

* commands: a duplex `Pipe`. The parent sends `messages.Command`s (a name from the
  `backend.commands.COMMANDS` table and its validated arguments); the child applies each at a
  tick boundary and answers with a `messages.Reply` carrying the sim time it took effect.
  `Subscribe`, `Stall` and `Stop` are the loop's own messages.
* output: a one-way pipe, child → parent, written *non-blocking*: length-prefixed pickles of
  `telemetry.Frame` (one telemetry frame, fanned out as is by the parent) and
  `messages.Report` (every `VIEW_PERIOD_S`: the 3D-view snapshot, the health numbers, and the
  tick durations and frame intervals since the last report for the parent's Prometheus
  histograms; every `SNAPSHOT_PERIOD_S`, and `SNAPSHOT_AFTER_COMMAND_S` after a command, also
  the restart snapshot: `Session.snapshot` pickled, ~15 kB a plant, from which a restarted
  process continues where this one was). Whatever the
  pipe cannot take waits in a small buffer; when that is full, new messages are dropped and
  counted. The child never waits on the parent.

The child exits on `Stop`, when the command pipe reaches EOF, when the output pipe breaks,
or when its parent process is gone (`os.getppid()` changes: with "forkserver" the parent is the
fork server, which exits when the engine's process does).
"""

from __future__ import annotations

import logging
import math
import os
import pickle
import signal
import struct
import time
from typing import Any

from backend import snapshot as snapshots
from backend.commands import COMMANDS
from backend.messages import (
    Command,
    Failed,
    Fault,
    Probe,
    Probed,
    Ready,
    Record,
    Recorded,
    Rejection,
    Reply,
    Report,
    SessionEvent,
    Snapshot,
    Stall,
    Status,
    Stop,
    Subscribe,
    Watchdog,
)
from backend.session import CommandError, Session
from backend.settings import DEFAULTS
from backend.telemetry import Frame
from backend.timing import MAX_BEHIND_S, Health, LoopStats

log = logging.getLogger("uvms.physics")

FAST_CHUNK_S = 0.005
VIEW_PERIOD_S = 0.025  # 40 Hz for the 3D view and the reports (at 1x: 25 Hz, every other frame)
PARENT_CHECK_S = 0.5
RECORD_SHIP_S = 0.1  # recorded rows go to the parent this often (with a report)
RECORD_BACKLOG = 60_000  # recorded items kept while the output pipe is full (~10 min at 1x)
WALL_CLOCK_REASON = "the pilot's heartbeat stopped (the web process's wall clock)"
"""The failsafe's reason when the web process's wall-clock lease check fired first (the physics
behind real time): the same timeout as the sim-time watchdog's "heartbeat stopped"."""
SNAPSHOT_PERIOD_S = 1.0  # a restart snapshot at least this often (wall time)...
SNAPSHOT_AFTER_COMMAND_S = 0.2  # ...and this soon after a command changed the session
POLL_EVERY = 16  # steps in a batch between two looks at the command pipe
BATCH_LIMIT_S = 0.02  # a batch yields to the frames and reports after this long (catch-up)
OUTBOX_LIMIT = 256 * 1024  # bytes waiting for the output pipe before messages are dropped
LENGTH = struct.Struct("!I")


class ParentGone(Exception):
    pass


class Outbox:
    """Length-prefixed pickles into a non-blocking pipe; bounded, drops new messages when full."""

    def __init__(self, fd: int) -> None:
        self.fd = fd
        os.set_blocking(fd, False)
        self._buf = bytearray()
        self.dropped = 0

    def put(self, msg: Frame | Report) -> bool:
        if len(self._buf) > OUTBOX_LIMIT:
            self.flush()
            if len(self._buf) > OUTBOX_LIMIT:
                self.dropped += 1
                return False
        data = pickle.dumps(msg, protocol=pickle.HIGHEST_PROTOCOL)
        self._buf += LENGTH.pack(len(data))
        self._buf += data
        self.flush()
        return True

    def flush(self) -> None:
        while self._buf:
            try:
                n = os.write(self.fd, self._buf)
            except BlockingIOError:
                return
            except (BrokenPipeError, OSError) as exc:
                raise ParentGone from exc
            del self._buf[:n]


def read_message(fd: int) -> Frame | Report:
    """The parent's side of `Outbox`: one message (blocking); EOFError when the child is gone."""
    (n,) = LENGTH.unpack(_read_exact(fd, LENGTH.size))
    return pickle.loads(_read_exact(fd, n))


def _read_exact(fd: int, n: int) -> bytes:
    buf = bytearray()
    while len(buf) < n:
        chunk = os.read(fd, n - len(buf))
        if not chunk:
            raise EOFError
        buf += chunk
    return bytes(buf)


class Core:
    """The session plus everything the physics loop does with it (in the child process)."""

    def __init__(
        self,
        scenario: str,
        telemetry_hz: float = DEFAULTS.telemetry_hz,
        start_paused: bool = False,
        subscribed: bool = False,
        record: bool = False,
        restore: Snapshot | None = None,
        drop_disturbances: bool = False,
        fast: bool = True,
    ) -> None:
        """`restore`: continue from that snapshot (`drop_disturbances`: without the
        operator's disturbances) instead of the scenario's initial state; `fast`: the compiled
        plant (`UVMSSimulation`)."""
        snap = restore.load() if restore is not None else None
        self.session = Session(snap.scenario if snap else scenario, telemetry_hz, fast)
        self.session.running = not start_paused
        if snap is not None:
            self.session.restore(snap, drop_disturbances)
        self.telemetry_hz = float(telemetry_hz)
        self.stats = LoopStats()
        self.subscribed = subscribed
        self.out: Outbox | None = None
        self._stamp = 0
        self._seq = 0
        self._last_frame_wall = -math.inf  # perf_counter of the last wall-paced frame
        self._last_state_wall = 0.0
        self._last_version = -1
        self._last_report = -math.inf
        self._stop = False
        self._active: set[str] = set()
        self._last_ship = -math.inf
        self._last_command = restore.command_id if restore is not None else 0
        self._snapshot_command = self._last_command
        self._last_snapshot = -math.inf  # perf_counter of the last snapshot sent
        self._snapshot_retry = -math.inf  # one the pipe could not take: not before then again
        if record:  # from sim time 0, or the snapshot's
            self.set_recording(True, "restore" if snap is not None else "start")
        self.loop_errors = 0
        self.last_error: str | None = None
        self.lease_epoch = 0  # the newest pilot's lease the web process told us of
        self.faults: dict[str, Fault] = {}  # tests: by command name, for its next application
        self._anchor(time.perf_counter())
        self.session.clock = self.sample_wall

    @property
    def dt(self) -> float:
        return self.session.sim.dt

    # commands ----------------------------------------------------------------------------
    def apply(self, cmd: Command) -> Reply:
        """Apply one command from the table at this step boundary (never raises).

        All or nothing: a command is checked (its deadline, the lease it was sent under), then
        applied inside a `Session.checkpoint`; if anything raises before its reply is ready
        (a `CommandError`, a bug, a result that does not pickle) the session is rolled back and
        the reply is the rejection. So an ack means applied and a rejection means nothing
        changed. `step` is the exception: its steps are applied one by one and its ack says
        how many ran (a fault stops it there; time cannot be rolled back cheaply)."""
        s = self.session
        t = s.t
        spec = COMMANDS.get(cmd.name)
        rejection = None
        if spec is None:
            rejection = Rejection(404, "not_found", f"no command {cmd.name!r}")
        elif not (isinstance(cmd.args, spec.args) if spec.args is not None else cmd.args is None):
            want = spec.args.__name__ if spec.args is not None else "no arguments"
            got = type(cmd.args).__name__
            rejection = Rejection(422, "validation_error", f"{cmd.name}: takes {want}, got {got}")
        fault = self.faults.pop(cmd.name, None) if spec is not None else None
        if rejection is None and fault is not None and fault.phase == "before":
            try:
                self._inject(fault)
            except Exception as exc:
                rejection = Rejection(500, "internal", f"{cmd.name}: not applied: {exc}")
        late = time.time() - cmd.deadline
        if rejection is None and late > 0:
            rejection = Rejection(
                504, "timeout", f"{cmd.name}: not applied, its deadline passed {late:.3f} s ago"
            )
        if rejection is None and not spec.query:
            rejection = self._stale(cmd)
        if rejection is not None:
            return Reply(cmd.id, t, time.time(), rejection=rejection)
        atomic = not spec.query and spec.name != "step"
        cp = s.checkpoint() if atomic else None
        k0 = s.k
        try:
            result = spec.method(s, **(cmd.args.kwargs() if cmd.args is not None else {}))
            if fault is not None and fault.phase == "during":
                self._inject(fault)
            pickle.dumps(result, protocol=pickle.HIGHEST_PROTOCOL)  # the reply can be sent
        except Exception as exc:
            if cp is not None:
                s.rollback(cp)
            elif spec.name == "step" and s.k > k0:  # steps ran: applied as far as they went
                log.exception("%s stopped after %d steps", cmd.name, s.k - k0)
                result = {"steps": s.k - k0, "sim_time": s.t}
                return Reply(cmd.id, t, time.time(), result=result, status=self.status())
            if isinstance(exc, CommandError):
                rejection = Rejection(exc.status, exc.error, exc.message)
            else:  # a bug, an input the models let through, or an injected fault
                log.exception("command %s failed (rolled back)", cmd.name)
                rejection = Rejection(422, "validation_error", f"{cmd.name}: {exc}")
            return Reply(cmd.id, t, time.time(), rejection=rejection)
        if fault is not None and fault.phase == "after":
            try:  # applied: whatever fails now, the answer is the ack
                self._inject(fault)
            except Exception:
                log.exception("after %s was applied", cmd.name)
        if not spec.query:
            self._last_report = -math.inf  # refresh the view and state soon
            self._last_command = cmd.id  # and the restart snapshot
        return Reply(cmd.id, t, time.time(), result=result, status=self.status())

    def _stale(self, cmd: Command) -> Rejection | None:
        """A command sent under a lease that is no longer the pilot's: a newer lease was
        taken since, or the failsafe engaged for it (the web process drops that lease a few
        ms later; whatever it let through meanwhile must not override the failsafe)."""
        if cmd.epoch is None:
            return None
        fs = self.session.failsafe
        if cmd.epoch < self.lease_epoch:
            why = "a newer lease has been taken since"
        elif fs.engaged_for(cmd.epoch):
            why = f"the failsafe engaged at sim time {fs.at:.3f} s ({fs.reason})"
        else:
            return None
        return Rejection(
            409, "conflict",
            f"lease: {cmd.name} was sent under a lease that no longer holds control ({why}); "
            "not applied; take control again (POST /api/lease)",
        )  # fmt: skip

    @staticmethod
    def _inject(fault: Fault) -> None:
        """Tests (`Fault`): raise, sleep or die here."""
        if fault.action == "raise":
            raise RuntimeError(f"injected fault {fault.phase} {fault.name}")
        if fault.action == "sleep":
            time.sleep(fault.seconds)
        elif fault.action == "die":
            os._exit(9)

    def status(self) -> Status:
        s = self.session
        self._stamp += 1
        return Status(self._stamp, s.t, s.k, s.running, s.time_scale, s.scenario_name)

    def sample_wall(self) -> float:
        """Unix time at which the session's current step was due (its rows' `wall_s`): the
        loop runs the steps due in batches, so a step's due time, not the moment the batch
        reached it, is when the sample was taken; now if paused or not paced."""
        s = self.session
        wall, perf = time.time(), time.perf_counter()
        scale = s.time_scale
        if not s.running or not scale or (s.running, scale) != self._anchor_key[1:]:
            return wall
        due = self._anchor_wall + (s.k - self._anchor_k) * self.dt / scale
        return wall - max(0.0, perf - due)

    # the loop ----------------------------------------------------------------------------
    def _anchor(self, now: float) -> None:
        """Deadlines count from here: step k + 1 is due at
        `anchor_wall + (k + 1 - anchor_k) * dt / scale` (perf_counter seconds)."""
        s = self.session
        self._anchor_wall, self._anchor_k = now, s.k
        self._anchor_key = (s.k, s.running, s.time_scale)
        self._frame_every = max(1, round(1.0 / (self.dt * self.telemetry_hz)))
        self.stats.anchored()

    def run(self, conn: Any, out: Outbox, parent_pid: int) -> None:
        """Until `Stop`: apply commands, run the steps due by the wall clock, send frames and
        reports, then sleep until the next frame or report is due or a message arrives.

        No exception ends the loop but `ParentGone`: one escaping an iteration (a fault the
        session did not catch, a frame or report that cannot be built) is logged and counted
        (`loop_errors` in the health numbers) and the loop goes on."""
        self.out = out
        self._next_parent_check = time.perf_counter() + PARENT_CHECK_S
        self._anchor(time.perf_counter())
        self._report()
        while not self._stop:
            try:
                self._iteration(conn, out, parent_pid)
            except ParentGone:
                raise
            except Exception as exc:
                self.loop_errors += 1
                self.last_error = f"{type(exc).__name__}: {exc}"[:300]
                log.exception("physics loop iteration failed (the loop goes on)")
                time.sleep(0.01)  # never a hot loop on a persistent fault

    def _iteration(self, conn: Any, out: Outbox, parent_pid: int) -> None:
        s = self.session
        clock = time.perf_counter
        now = clock()
        if now >= self._next_parent_check:
            self._next_parent_check = now + PARENT_CHECK_S
            if os.getppid() != parent_pid:
                raise ParentGone
        # the steps due by now first, so a command that woke the loop applies at the
        # boundary of its arrival time
        if s.running and not s.halted and s.time_scale is not None:
            self._run_due(conn)
        elif s.running and not s.halted:
            self._run_fast(conn)
        self._drain(conn)
        if self._stop:
            return
        if (s.k, s.running, s.time_scale) != self._anchor_key:
            self._anchor(clock())  # a command moved time, paused, resumed or rescaled
        out.flush()
        paced = s.running and not s.halted and s.time_scale is not None and s.time_scale <= 1.0
        wake = self._housekeeping(clock(), wall_frames=not paced)
        if s.running and not s.halted and s.time_scale is None:
            return  # as fast as possible: no sleep
        if s.running and not s.halted and self._behind(clock()):
            return  # a batch stopped at its time limit with steps still due: no sleep
        if paced:  # the step that reaches the next frame's sim time
            fe = self._frame_every
            next_k = (s.k // fe + 1) * fe
            period = self.dt / s.time_scale
            frame_wake = self._anchor_wall + (next_k - self._anchor_k) * period
            # a report due less than a report period before the next frame waits for it: one
            # wake-up instead of two (at 1x: reports at 25 Hz with every other frame). A
            # wake-up costs more than its work: after a sleep the caches are cold, and the
            # steps run at half their speed
            wake = frame_wake if frame_wake - wake < VIEW_PERIOD_S else min(wake, frame_wake)
        timeout = min(wake, self._next_parent_check) - clock()
        if timeout > 0:
            conn.poll(timeout)  # sleeps; a command wakes it at once
            self.stats.wakeups += 1

    def _behind(self, now: float) -> bool:
        """Steps are due by the wall clock that have not run (a batch that hit its time
        limit: catching up, or a time scale faster than the CPU can keep)."""
        s = self.session
        scale = s.time_scale
        if scale is None:
            return False
        return self._anchor_k + int((now - self._anchor_wall) * scale / self.dt) > s.k

    def _run_due(self, conn: Any) -> None:
        """Run every step due by now, back to back, and each sim-paced frame (scale ≤ 1) right
        after the step that reaches its sim time. Every `POLL_EVERY` steps it looks at the
        command pipe and stops early when a message waits (so commands apply at the next step
        boundary) or when the batch has run for `BATCH_LIMIT_S` (catching up, or a time scale
        the CPU cannot reach), so frames and reports still go out."""
        s = self.session
        stats = self.stats
        clock = time.perf_counter
        scale = s.time_scale
        period = self.dt / scale
        paced = scale <= 1.0
        now = clock()
        target = self._anchor_k + int((now - self._anchor_wall) / period)
        if (target - s.k) * period > MAX_BEHIND_S:
            stats.resync()
            self._anchor(now)
            return
        fe = self._frame_every
        frame_period = fe * period
        limit = now + BATCH_LIMIT_S
        n, next_poll = 0, POLL_EVERY
        while s.k < target and not s.halted:
            k = s.k
            m = min(target - k, s.quiet_steps(scale))
            if paced:
                m = min(m, fe - k % fe)
            due = self._anchor_wall + (k + 1 - self._anchor_k) * period
            start = clock()
            m = s.advance(m)  # fewer if the plants faulted on the way
            end = clock()
            stats.run(m, end - start, start - due, period)
            if paced and s.k % fe == 0:
                stats.frame(end, end - (due + (m - 1) * period) > frame_period)
                self._frame(time.time())
            n += m
            if n >= next_poll:
                next_poll = n + POLL_EVERY
                if conn.poll() or end > limit:
                    break
        self._anchor_key = (s.k, s.running, s.time_scale)
        elapsed_sim = (s.k - self._anchor_k) * self.dt
        stats.measure_drift(elapsed_sim - (clock() - self._anchor_wall) * scale)

    def _run_fast(self, conn: Any) -> None:
        """As fast as possible: steps back to back for `FAST_CHUNK_S`, or until a message."""
        s = self.session
        clock = time.perf_counter
        end = clock() + FAST_CHUNK_S
        n, next_poll = 0, POLL_EVERY
        while clock() < end and not s.halted:
            start = clock()
            m = s.advance(s.quiet_steps(None))
            self.stats.run(m, clock() - start, 0.0, None)
            n += m
            if n >= next_poll:
                next_poll = n + POLL_EVERY
                if conn.poll():
                    break
        self._anchor_key = (s.k, s.running, s.time_scale)

    def _drain(self, conn: Any) -> None:
        while conn.poll():
            try:
                msg = conn.recv()
            except EOFError:
                raise ParentGone from None
            match msg:
                case Command():
                    self._reply(conn, msg, self.apply(msg))
                case Subscribe(on=on):
                    self.subscribed = on
                case Record(on=on, segment=segment):
                    self.set_recording(on, segment=segment)
                case Stall(seconds=seconds):
                    time.sleep(seconds)
                case Probe(n=n):
                    self._send(conn, Probed(n))
                case Fault(name=name):
                    self.faults[name] = msg
                case Watchdog(epoch=epoch, timeout_s=timeout_s, action=action, engage=engage):
                    self.lease_epoch = max(self.lease_epoch, epoch)
                    if engage:
                        if self.session.failsafe.epoch == epoch:
                            self.session.engage_failsafe(WALL_CLOCK_REASON)
                    else:
                        self.session.arm_watchdog(epoch, timeout_s, action)
                    self._last_report = -math.inf
                case Stop():
                    self._stop = True
                    return
                case _:
                    log.error("unknown message %r from the parent", type(msg).__name__)

    @staticmethod
    def _send(conn: Any, msg: Any) -> None:
        try:
            conn.send(msg)
        except OSError:
            raise ParentGone from None

    def _reply(self, conn: Any, cmd: Command, reply: Reply) -> None:
        try:
            conn.send(reply)
        except OSError:
            raise ParentGone from None
        except Exception as exc:  # a result that does not pickle: a bug, reported as such
            log.exception("reply to %s does not pickle", cmd.name)
            rejection = Rejection(500, "internal", f"{cmd.name}: {exc}")
            conn.send(Reply(cmd.id, reply.sim_time, reply.wall_time, rejection=rejection))

    def _housekeeping(self, now: float, wall_frames: bool) -> float:
        """Wall-paced work: the report (with the 3D view), and the telemetry frame when frames
        are not sim-paced (paused, faster than real time). Returns when it is next due."""
        if now - self._last_report >= VIEW_PERIOD_S:
            self._last_report = now
            self._report()
        wake = self._last_report + VIEW_PERIOD_S
        if wall_frames:
            frame_period = 1.0 / self.telemetry_hz
            if now - self._last_frame_wall >= frame_period:
                self._last_frame_wall = now
                self._frame(time.time())
            wake = min(wake, self._last_frame_wall + frame_period)
        return wake

    def set_recording(self, on: bool, reason: str = "start", segment: bool = False) -> None:
        """Start (a segment start at the current instant) or stop keeping every control
        tick's rows; `segment`: a segment start even if rows are already kept."""
        s = self.session
        if on and (segment or not s.record_rows):
            s.record_rows = True
            self._active = self._active_disturbances()
            s.mark_segment(reason)
        elif not on:
            s.record_rows = False
            s.recorded.clear()

    def _active_disturbances(self) -> set[str]:
        return {d["id"] for d in self.session.disturbances() if d["active"]}

    def _ship_recorded(self) -> None:
        """The recorded items since the last report (kept for the next one if the pipe is
        full), and the disturbances whose window opened or closed meanwhile."""
        s = self.session
        if not s.record_rows or self.out is None:
            return
        active = self._active_disturbances()
        if active != self._active:
            for id_ in sorted(active ^ self._active):
                on = id_ in active
                s.recorded.append(SessionEvent("disturbance", s.t, f"{id_} {'on' if on else 'off'}",
                                               {"id": id_, "active": on}))  # fmt: skip
            self._active = active
        if s.recorded and self.out.put(Recorded(s.recorded)):
            s.recorded = []
        elif len(s.recorded) > RECORD_BACKLOG:  # the parent is gone or stuck: keep the newest
            del s.recorded[: len(s.recorded) - RECORD_BACKLOG]

    def _report(self) -> None:
        if self.out is None:
            return
        now = time.perf_counter()
        if now - self._last_ship >= RECORD_SHIP_S:  # fewer, larger messages: less pickling
            self._last_ship = now
            self._ship_recorded()
        ticks, intervals = self.stats.take_pending()
        snapshot = self._snapshot_due(now)
        sent = self.out.put(
            Report(
                status=self.status(),
                view=self.session.view(),
                health=self.health(time.time()),
                tick_durations=ticks,
                frame_intervals=intervals,
                ipc_dropped=self.out.dropped,
                snapshot=snapshot,
                failsafe=self.session.failsafe,
                policy=self.session.policy.public(),
            )
        )
        if snapshot is not None and sent:
            self._last_snapshot, self._snapshot_command = now, snapshot.command_id
        elif snapshot is not None:  # the pipe is full: pickling it at every report would not help
            self._snapshot_retry = now + SNAPSHOT_AFTER_COMMAND_S

    def _snapshot_due(self, now: float) -> Snapshot | None:
        """The restart snapshot, every `SNAPSHOT_PERIOD_S` and `SNAPSHOT_AFTER_COMMAND_S`
        after a command (the newest one kept by the engine: what a restart continues from)."""
        since = now - self._last_snapshot
        changed = self._last_command != self._snapshot_command
        if now < self._snapshot_retry:
            return None
        if since < SNAPSHOT_PERIOD_S and not (changed and since >= SNAPSHOT_AFTER_COMMAND_S):
            return None
        snap = self.session.snapshot(copies=False)  # pickled at once: the pickle is the copy
        data = snapshots.dumps(snap)
        carried = tuple(i for i in snap.operator_disturbances if i in self.session.sim.disturbances)
        return Snapshot(snap.t, self._last_command, len(carried), data, carried)

    def _frame(self, wall: float) -> None:
        if not self.subscribed or self.out is None:
            return
        s = self.session
        self._seq += 1
        state = None
        if s.version != self._last_version or wall - self._last_state_wall >= 1.0:
            state = s.state()
            self._last_version, self._last_state_wall = s.version, wall
        self.out.put(
            Frame(
                seq=self._seq,
                sim_time=s.t,
                wall_time=wall,
                running=s.running,
                time_scale=s.time_scale,
                compare=s.compare,
                health=self.health(wall),
                plants=s.packed_rows(),  # buffers of doubles: pickle ~40x faster than floats
                disturbances=[
                    {k: d[k] for k in ("id", "kind", "remaining_s", "active")}
                    for d in s.disturbances()
                ],
                state=state,
            )
        )

    def health(self, wall: float) -> Health:
        """The health numbers (`backend.timing`); the parent fills in its own."""
        s = self.session
        return self.stats.health(wall, s.t, s.running, self.loop_errors, s.faults)


def child_main(
    conn: Any,
    out_conn: Any,
    scenario: str,
    telemetry_hz: float,
    start_paused: bool,
    subscribed: bool,
    record: bool = False,
    restore: Snapshot | None = None,
    drop_disturbances: bool = False,
    fast: bool = True,
) -> None:
    """The child process's entry point (`restore`: a previous child's newest snapshot, to
    continue from; `drop_disturbances`: without the operator's disturbances). The parent's
    death shows as EOF on the command pipe,
    and as a new `os.getppid()` (our parent is the engine's process with "spawn", the fork
    server, which exits with it, with "forkserver")."""
    parent_pid = os.getppid()
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent stops us (Ctrl-C goes to both)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    try:
        core = Core(scenario, telemetry_hz, start_paused, subscribed, record, restore,
                    drop_disturbances, fast)  # fmt: skip
    except CommandError as exc:
        conn.send(Failed(exc.status, exc.error, exc.message))
        return
    except Exception as exc:
        conn.send(Failed(500, "internal", f"physics process: {exc!r}"))
        raise
    out = Outbox(out_conn.fileno())
    conn.send(Ready(core.status(), core.session.view(), core.health(time.time())))
    try:
        core.run(conn, out, parent_pid)
    except ParentGone:
        pass
    except Exception:  # keep the reason; the parent reports the engine as down
        log.exception("physics loop stopped")
        raise
    finally:
        out_conn.close()
        conn.close()
