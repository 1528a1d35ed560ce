"""Every message between the web process (`backend.engine`) and the physics process
(`backend.physics`): typed, frozen, picklable; each side dispatches on the type, never on a
position in a tuple.

Command pipe (duplex):

* parent → child: `Command` (a name from `backend.commands.COMMANDS` and its validated
  arguments), `Subscribe` (whether anyone wants telemetry frames), `Record` (whether anyone
  wants every control tick's rows: the recorder, the Foxglove live server), `Stall` (tests:
  hold the loop), `Stop`.
* child → parent: first `Ready` or `Failed`, then one `Reply` per `Command`.

Output pipe (child → parent, non-blocking): `telemetry.Frame` (the very type the parent fans
out to the websocket clients), `Report` (every ~25 ms: status, 3D-view snapshot, health,
tick durations for the Prometheus histogram) and, while recording, `Recorded` (with each
report: the rows of every control tick since the last one, segment starts and disturbance
windows opening or closing, in order).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from pydantic import BaseModel

from backend import snapshot
from backend.failsafe import DEFAULT_FAILSAFE_ACTION, FailsafeAction, FailsafeState
from backend.snapshot import SessionSnapshot
from backend.timing import Health
from backend.view import ViewState


@dataclass(frozen=True, slots=True)
class Status:
    """What the parent caches of the session; a newer `stamp` wins."""

    stamp: int
    sim_time: float
    k: int
    running: bool
    time_scale: float | None
    scenario: str


# parent → child -----------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class Command:
    """Apply `COMMANDS[name]` with `args` (an instance of its argument model, or None)."""

    id: int
    name: str
    args: BaseModel | None = None
    deadline: float = float("inf")  # time.time() after which it must not be applied
    epoch: int | None = None  # the pilot's lease it was sent under (None: no lease)


@dataclass(frozen=True, slots=True)
class Subscribe:
    """Build telemetry frames (someone is subscribed) or not."""

    on: bool


@dataclass(frozen=True, slots=True)
class Record:
    """Keep every control tick's rows of every plant for the parent (`Recorded`), or not;
    `segment`: start a segment (with the session's metadata) at this instant even when rows are
    already kept (a recording switched on while the Foxglove live server already takes them)."""

    on: bool
    segment: bool = False


@dataclass(frozen=True, slots=True)
class Stall:
    """Hold the physics loop for `seconds` (tests: a blocked tick is caught up and counted)."""

    seconds: float


@dataclass(frozen=True, slots=True)
class Watchdog:
    """The pilot's lease `epoch` is alive: (re)arm the failsafe for `timeout_s` of sim time
    from now with `action` (`backend.failsafe`); `timeout_s` None disarms it, and
    `engage` acts at once (the lease was dropped by the web process's wall clock)."""

    epoch: int
    timeout_s: float | None
    action: FailsafeAction = DEFAULT_FAILSAFE_ACTION
    engage: bool = False


@dataclass(frozen=True, slots=True)
class Probe:
    """Answer `Probed(n)` (on the command pipe): every command sent before it has been
    answered by then, so a caller whose answer is late learns the outcome, never guesses."""

    n: int


@dataclass(frozen=True, slots=True)
class Fault:
    """Tests: inject a fault into the next application of command `name`: `phase` before,
    during (the command's change made, then the fault) or after (applied, before the reply);
    `action` raise (an exception escapes), sleep (`seconds`: a slow physics process) or die
    (`os._exit`: the process is gone)."""

    name: str
    phase: str
    action: str
    seconds: float = 0.0


@dataclass(frozen=True, slots=True)
class Stop:
    """End the physics loop."""


# child → parent, command pipe ---------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class Ready:
    """The session is built; the loop starts."""

    status: Status
    view: ViewState
    health: Health


@dataclass(frozen=True, slots=True)
class Probed:
    """The answer to `Probe` `n`."""

    n: int


@dataclass(frozen=True, slots=True)
class Rejection:
    """Why a command did not apply: an HTTP-like status, an error code, one line."""

    status: int
    error: str
    message: str


@dataclass(frozen=True, slots=True)
class Failed(Rejection):
    """The session could not be built (as a `Rejection` says why)."""


@dataclass(frozen=True, slots=True)
class Reply:
    """The answer to `Command` `id`: its result, or its rejection; `sim_time` is when it took
    effect (a step boundary), `status` the session after it (None for queries)."""

    id: int
    sim_time: float
    wall_time: float
    result: Any = None
    rejection: Rejection | None = None
    status: Status | None = None

    @property
    def ok(self) -> bool:
        return self.rejection is None


# child → parent, output pipe ----------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class Snapshot:
    """A `backend.snapshot.SessionSnapshot` in transit: pickled once by the physics process
    (`data`), kept as bytes by the engine and handed to the next process on a restart, with
    what the engine needs to say what a restart from it loses."""

    sim_time: float  # the session's sim time when it was taken, s
    command_id: int  # the newest `Command.id` applied before it (0: none)
    disturbances: int  # how many of the operator's disturbances it carries
    data: bytes
    disturbance_ids: tuple[str, ...] = ()  # their ids (the event log names them)

    def load(self) -> SessionSnapshot:
        """The `SessionSnapshot` (the physics process's side); ValueError if it is not one
        of this build (`backend.snapshot.loads`)."""
        return snapshot.loads(self.data)


@dataclass(frozen=True, slots=True)
class Report:
    """Periodic: the session summary, the 3D-view snapshot, the health numbers, the tick
    durations and frame intervals (s) since the last report, and how many output messages
    the child dropped."""

    status: Status
    view: ViewState
    health: Health
    tick_durations: list[float] = field(default_factory=list)
    frame_intervals: list[float] = field(default_factory=list)
    ipc_dropped: int = 0
    snapshot: Snapshot | None = None  # about every second and after commands
    failsafe: FailsafeState = field(default_factory=FailsafeState)  # `Session.failsafe`
    policy: dict[str, Any] | None = None  # the loaded policy: `PolicySlot.public()`


@dataclass(frozen=True, slots=True)
class SegmentStart:
    """Sim time restarted (reset, scenario load, compare on/off), recording started, or a
    restarted physics process continues from a snapshot: `reason` one of start, reset,
    load_scenario, compare, restore; `meta` from
    `backend.recording.meta.segment_meta`."""

    reason: str
    scenario: str
    labels: tuple[str, ...]
    compare: bool
    meta: dict[str, Any]


@dataclass(frozen=True, slots=True)
class SessionEvent:
    """Something the session did by itself (a scheduled disturbance's window opening or
    closing), for the recording."""

    kind: str
    sim_time: float
    summary: str
    data: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True, slots=True)
class Recorded:
    """What the recording needs since the last one, in order: `SegmentStart`, `SessionEvent`,
    or one control tick (a list of (label, modes, RECORD_COLUMNS row) per plant)."""

    items: list[Any]
