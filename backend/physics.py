"""The physics process: the session and its plants at 1 kHz against the wall clock.

`backend.engine.Engine` starts one child process (multiprocessing, "forkserver" or "spawn",
never "fork") that runs `child_main`: a `Core` owns the `Session`, applies commands at tick
boundaries, keeps the tick statistics and builds the telemetry frames and 3D-view snapshots.
The child has no other threads, so nothing in it competes with the physics loop for the GIL.

Timing: step k is due at `anchor + (k - k_anchor) * dt / scale` (absolute deadlines, so no
drift). The loop sleeps until the next deadline, then runs every due step back to back
(catch-up). A step that starts more than one period after its deadline is counted as *late*;
one whose work takes longer than its period is an *overrun*. Nothing is skipped: sim time
only advances by whole steps. If the loop falls more than `MAX_BEHIND_S` behind (a suspended
process, a debugger, a time scale the CPU cannot reach), it counts a *resync* and re-anchors
the clock at the current step instead of racing to catch up. Changes of time scale, pause or
resume, and resets re-anchor the deadlines too. `scale = None` runs steps back to back in ~5 ms
chunks, checking for commands between steps.

Waiting: the loop sleeps until `SPIN_S` before a deadline and busy-waits the rest, calling
`sched_yield` so other processes still get the core. On a small VM a step that follows a 1 ms
sleep costs ~3-5x a warm one (the vCPU idles, caches go cold): with the default `SPIN_S` of one
period (never sleep at real time) tick p99 stays under 1 ms; `UVMS_PHYSICS_SPIN_S=0` sleeps
the whole wait (less CPU, slower ticks). The process also asks for a higher priority
(`UVMS_PHYSICS_NICE`, default -10; ignored without the privilege).

Channels (both created by the parent):

* commands: a duplex `Pipe`. The parent sends `messages.Command`s (a name from the
  `backend.commands.COMMANDS` table and its validated arguments); the child applies each at a
  tick boundary and answers with a `messages.Reply` carrying the sim time it took effect.
  `Subscribe`, `Stall` and `Stop` are the loop's own messages.
* output: a one-way pipe, child → parent, written *non-blocking*: length-prefixed pickles of
  `telemetry.Frame` (one telemetry frame, fanned out as is by the parent) and
  `messages.Report` (every `VIEW_PERIOD_S`: the 3D-view snapshot, the health numbers, and the
  tick durations since the last report for the parent's Prometheus histogram). Whatever the
  pipe cannot take waits in a small buffer; when that is full, new messages are dropped and
  counted. The child never waits on the parent.

The child exits on `Stop`, when the command pipe reaches EOF, when the output pipe breaks,
or when its parent process is gone (`os.getppid()` changes: with "forkserver" the parent is the
fork server, which exits when the engine's process does).
"""

from __future__ import annotations

import contextlib
import logging
import os
import pickle
import signal
import struct
import time
from collections import deque
from typing import Any

import numpy as np

from backend.commands import COMMANDS
from backend.messages import (
    Command,
    Failed,
    Ready,
    Rejection,
    Reply,
    Report,
    Stall,
    Status,
    Stop,
    Subscribe,
)
from backend.session import CommandError, Session
from backend.telemetry import Frame

log = logging.getLogger("uvms.physics")

MAX_BEHIND_S = 1.0
FAST_CHUNK_S = 0.005
VIEW_PERIOD_S = 0.025  # 40 Hz for the 3D view and the status messages
HEALTH_WINDOW = 2000  # ticks in the sliding window of tick durations
PARENT_CHECK_S = 0.5
OUTBOX_LIMIT = 256 * 1024  # bytes waiting for the output pipe before messages are dropped
LENGTH = struct.Struct("!I")
# busy-wait this long before each deadline instead of sleeping (env UVMS_PHYSICS_SPIN_S)
SPIN_S = float(os.environ.get("UVMS_PHYSICS_SPIN_S", "0.001"))
# the physics process's niceness relative to its parent's, if allowed (env UVMS_PHYSICS_NICE)
NICE = int(os.environ.get("UVMS_PHYSICS_NICE", "-10"))


class ParentGone(Exception):
    pass


class Health:
    """Tick statistics: a sliding window of durations plus counters."""

    def __init__(self) -> None:
        self._buf = np.zeros(HEALTH_WINDOW)
        self._n = 0
        self.overruns = 0
        self.late_ticks = 0
        self.resyncs = 0
        self.pending: list[float] = []  # durations not yet reported to the parent
        self._pct = (0.0, 0.0)
        self._pct_wall = 0.0
        self._rtf: deque[tuple[float, float]] = deque()

    def record(self, duration: float, late: bool, overrun: bool) -> None:
        self._buf[self._n % HEALTH_WINDOW] = duration
        self._n += 1
        self.pending.append(duration)
        if late:
            self.late_ticks += 1
        if overrun:
            self.overruns += 1

    def resync(self) -> None:
        self.resyncs += 1

    def take_pending(self) -> list[float]:
        out, self.pending = self.pending, []
        return out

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
        telemetry_hz: float = 50.0,
        start_paused: bool = False,
        subscribed: bool = False,
    ) -> None:
        self.session = Session(scenario, telemetry_hz)
        self.session.running = not start_paused
        self.telemetry_hz = float(telemetry_hz)
        self.health = Health()
        self.subscribed = subscribed
        self.out: Outbox | None = None
        self._stamp = 0
        self._seq = 0
        self._last_frame_wall = 0.0
        self._last_state_wall = 0.0
        self._last_version = -1
        self._last_view_wall = 0.0
        self._stop = False

    @property
    def dt(self) -> float:
        return self.session.sim.dt

    # commands ----------------------------------------------------------------------------
    def apply(self, cmd: Command) -> Reply:
        """Apply one command from the table at this step boundary (never raises)."""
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
        if rejection is not None:
            return Reply(cmd.id, t, time.time(), rejection=rejection)
        try:
            result = spec.method(s, **(cmd.args.kwargs() if cmd.args is not None else {}))
        except CommandError as exc:
            rejection = Rejection(exc.status, exc.error, exc.message)
            return Reply(cmd.id, t, time.time(), rejection=rejection)
        except Exception as exc:  # a bug or an input the models let through
            log.exception("command %s failed", cmd.name)
            rejection = Rejection(422, "validation_error", f"{cmd.name}: {exc}")
            return Reply(cmd.id, t, time.time(), rejection=rejection)
        if not spec.query:
            self._last_view_wall = 0.0  # refresh the view and state soon
        return Reply(cmd.id, t, time.time(), result=result, status=self.status())

    def status(self) -> Status:
        s = self.session
        self._stamp += 1
        return Status(self._stamp, s.t, s.k, s.running, s.time_scale, s.scenario_name)

    # the loop ----------------------------------------------------------------------------
    def run(self, conn: Any, out: Outbox, parent_pid: int) -> None:
        self.out = out
        s = self.session
        frame_every = max(1, round(1.0 / (self.dt * self.telemetry_hz)))
        perf = time.perf_counter
        anchor_wall = perf()
        anchor_k = expect_k = s.k
        running, scale = s.running, s.time_scale
        next_parent_check = anchor_wall + PARENT_CHECK_S
        spin = SPIN_S
        self._status_message(anchor_wall)
        while not self._stop:
            self._drain(conn)
            if self._stop:
                break
            if s.k != expect_k or s.running != running or s.time_scale != scale:
                running, scale = s.running, s.time_scale
                anchor_wall, anchor_k, expect_k = perf(), s.k, s.k
            now = perf()
            if now >= next_parent_check:
                next_parent_check = now + PARENT_CHECK_S
                if os.getppid() != parent_pid:
                    raise ParentGone
            out.flush()
            if not running:
                self._housekeeping(now, frame_due=True)
                conn.poll(0.005)
                expect_k = s.k
                continue
            if scale is None:
                end = now + FAST_CHUNK_S
                while perf() < end and not conn.poll():
                    self._tick(None, False, None)
                expect_k = s.k
                continue
            period = self.dt / scale
            deadline = anchor_wall + (s.k - anchor_k) * period
            if now < deadline:
                if deadline - now > spin:
                    time.sleep(deadline - now - spin)
                else:  # the last stretch: busy-wait (the core stays warm), yielding to others
                    while perf() < deadline:
                        os.sched_yield()
                continue
            if now - deadline > MAX_BEHIND_S:
                self.health.resync()
                anchor_wall, anchor_k = now, s.k
                continue
            paced = frame_every if scale <= 1.0 else None
            self._tick(period, now - deadline > period, paced)
            expect_k = s.k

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
                case Stall(seconds=seconds):
                    time.sleep(seconds)
                case Stop():
                    self._stop = True
                    return
                case _:
                    log.error("unknown message %r from the parent", type(msg).__name__)

    def _reply(self, conn: Any, cmd: Command, reply: Reply) -> None:
        try:
            conn.send(reply)
        except OSError:
            raise ParentGone from None
        except Exception as exc:  # a result that does not pickle: a bug, reported as such
            log.exception("reply to %s does not pickle", cmd.name)
            rejection = Rejection(500, "internal", f"{cmd.name}: {exc}")
            conn.send(Reply(cmd.id, reply.sim_time, reply.wall_time, rejection=rejection))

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
        """Wall-paced work: the status message (with the 3D view), and the telemetry frame
        when not sim-paced."""
        if now - self._last_view_wall >= VIEW_PERIOD_S:
            self._last_view_wall = now
            self._status_message(now)
        if frame_due and now - self._last_frame_wall >= 1.0 / self.telemetry_hz:
            self._frame(time.time())

    def _status_message(self, now: float) -> None:
        if self.out is None:
            return
        self.out.put(
            Report(
                status=self.status(),
                view=self.session.view(),
                health=self.health_dict(time.time()),
                tick_durations=self.health.take_pending(),
                ipc_dropped=self.out.dropped,
            )
        )

    def _frame(self, wall: float) -> None:
        self._last_frame_wall = time.perf_counter()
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
                health=self.health_dict(wall),
                plants=s.rows(),
                disturbances=[
                    {k: d[k] for k in ("id", "kind", "remaining_s", "active")}
                    for d in s.disturbances()
                ],
                state=state,
            )
        )

    def health_dict(self, wall: float) -> dict[str, Any]:
        """The health numbers; `clients` and `dropped_frames` are filled in by the parent."""
        h, s = self.health, self.session
        p50, p99 = h.percentiles_us(wall)
        return {
            "tick_p50_us": round(p50, 1),
            "tick_p99_us": round(p99, 1),
            "overruns": h.overruns,
            "late_ticks": h.late_ticks,
            "resyncs": h.resyncs,
            "real_time_factor": round(h.real_time_factor(wall, s.t, s.running), 4),
            "clients": 0,
            "dropped_frames": 0,
        }


def child_main(
    conn: Any,
    out_conn: Any,
    scenario: str,
    telemetry_hz: float,
    start_paused: bool,
    subscribed: bool,
) -> None:
    """The child process's entry point. The parent's death shows as EOF on the command pipe,
    and as a new `os.getppid()` (our parent is the engine's process with "spawn", the fork
    server, which exits with it, with "forkserver")."""
    parent_pid = os.getppid()
    if NICE:
        with contextlib.suppress(OSError):  # lowering needs CAP_SYS_NICE; then run as is
            os.nice(NICE)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent stops us (Ctrl-C goes to both)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    try:
        core = Core(scenario, telemetry_hz, start_paused, subscribed)
    except CommandError as exc:
        conn.send(Failed(exc.status, exc.error, exc.message))
        return
    except Exception as exc:
        conn.send(Failed(500, "internal", f"physics process: {exc!r}"))
        raise
    out = Outbox(out_conn.fileno())
    conn.send(Ready(core.status(), core.session.view(), core.health_dict(time.time())))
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
