"""Response models of the REST API (docs/api.md): what each endpoint returns, so the OpenAPI
document types every body and the dashboard's generated types follow it."""

from __future__ import annotations

from typing import Any, Generic, Literal, TypeVar

from pydantic import BaseModel, Field

from backend.commands import Channel
from backend.timing import Health  # the dataclass crossing the process boundary documents itself
from sim.uvms.alerts import AlertThresholds
from sim.uvms.config import ChannelSection, Mode

R = TypeVar("R")


class Ack(BaseModel, Generic[R]):
    """A command applied: its sequence number in the event log and the sim time it took effect
    (a step boundary)."""

    ok: Literal[True] = True
    seq: int
    command: str
    applied_at_sim_time: float
    result: R


# command results ------------------------------------------------------------------------------
class Running(BaseModel):
    running: bool


class SimTime(BaseModel):
    sim_time: float


class Stepped(BaseModel):
    steps: int
    sim_time: float


class TimeScale(BaseModel):
    time_scale: float | None = Field(description="real-time factor; null = as fast as possible")


class Setpoints(BaseModel):
    depth: float = Field(description="m below the surface")
    heading_deg: float
    surge: float = Field(description="m/s")


class ModeSet(BaseModel):
    channel: Channel
    mode: Mode


class GainsSet(BaseModel):
    channel: Channel
    gains: ChannelSection


class DisturbanceAdded(BaseModel):
    id: str
    t_on: float = Field(description="absolute sim time, s")
    t_off: float | None = Field(description="absolute sim time, s; null = open-ended")


class Removed(BaseModel):
    removed: list[str]


class ArmTarget(BaseModel):
    target_deg: list[float]


class ScenarioLoaded(BaseModel):
    scenario: str
    sim_time: float


class CompareSet(BaseModel):
    compare: bool
    plants: list[str]


class PolicyFault(BaseModel):
    reason: str = Field(description="what the policy did: raised, NaN or a wrong shape")
    at: float = Field(description="sim time of the fault, s")


class PolicyState(BaseModel):
    """The loaded policy (backend/policy.py): compare's fourth plant, labelled `label`."""

    label: str = Field(description="its plant's label in compare (a plant mode)")
    source: str = Field(description="module:callable or the model file it was loaded from")
    algo: str
    observer: bool
    action: str
    state: Literal["loading", "ready", "failed"] = Field(
        description="a model file loads in the background; compare flies it once ready"
    )
    reason: str | None = Field(description="why it failed to load")
    fault: PolicyFault | None = Field(
        description="the flying instance's fault: its plant holds on its own laws since"
    )


class PolicyUnloaded(BaseModel):
    policy: None = None


# queries --------------------------------------------------------------------------------------
class DisturbanceSummary(BaseModel):
    id: str
    kind: str
    remaining_s: float | None = Field(description="s; null = open-ended")
    active: bool


class ErrorScore(BaseModel):
    """One plant's tracking error over a window, at every control tick: depth z − z_ref,
    heading wrap(ψ − ψ_ref). Null before the first tick."""

    samples: int
    depth_rms_m: float | None
    depth_peak_m: float | None = Field(description="largest |depth error|, m")
    heading_rms_deg: float | None
    heading_peak_deg: float | None = Field(description="largest |heading error|, deg")


class ScoreWindow(BaseModel):
    t0_s: float = Field(description="sim time the window began, s")
    duration_s: float
    disturbance: str | None = Field(
        description="id of the disturbance whose onset began it; null: compare's start"
    )
    plants: dict[str, ErrorScore]
    best: dict[Channel, str | None] = Field(
        description="per channel, the running plant with the lowest RMS error"
    )


class Comparison(BaseModel):
    """Compare mode's score (backend.comparison)."""

    since_compare: ScoreWindow
    since_disturbance: ScoreWindow | None = Field(
        description="from the onset of the disturbance that began last (a disturbance already "
        "acting when compare began: from compare's start); null: none has"
    )


class State(BaseModel):
    """The session summary (also sent on the telemetry websocket when it changes)."""

    scenario: str
    running: bool
    sim_time: float
    time_scale: float | None
    compare: bool
    plants: list[str]
    modes: dict[Channel, Mode]
    plant_modes: dict[str, dict[Channel, Mode]]
    setpoints: Setpoints
    disturbances: list[DisturbanceSummary]
    arm: ArmTarget
    telemetry_hz: float
    physics_hz: float
    control_hz: float
    faults: dict[str, str] = Field(
        default_factory=dict, description="plant label → why it stopped (reset restores it)"
    )
    failsafe: dict[str, Any] = Field(
        default_factory=dict,
        description="the pilot watchdog: state (off, armed, engaged), action, renewed_at and "
        "at (sim time it was last renewed, it acted), reason",
    )
    viewer_url: str | None = Field(None, description="the 3D view, or null when it is off")
    viewer_legend: str | None = Field(
        None, description="what the 3D view's arrows, colours and planes mean, one line"
    )
    alerts: dict[str, list[str]] = Field(
        description="per plant label, the loss-of-control alerts raised now (GET /api/alerts)"
    )
    comparison: Comparison | None = Field(
        None, description="compare mode: running RMS and peak error per plant; null otherwise"
    )
    policy: PolicyState | None = Field(
        None, description="the policy loaded to fly in compare (PUT /api/policy); null: none"
    )


class Range(BaseModel):
    min: float
    max: float
    unit: str


class SetpointsView(Setpoints):
    ranges: dict[str, Range]


class ChannelController(BaseModel):
    mode: Mode
    gains: ChannelSection


class Controllers(BaseModel):
    compare: bool
    plants: dict[str, dict[Channel, Mode]]
    channels: dict[Channel, ChannelController]


class Disturbance(DisturbanceSummary):
    t_on: float = Field(description="absolute sim time, s")
    t_off: float | None = Field(description="absolute sim time, s; null = open-ended")
    pending: bool


class Disturbances(BaseModel):
    disturbances: list[Disturbance]


class JointLimits(BaseModel):
    lower: list[float]
    upper: list[float]


class Arm(BaseModel):
    joints_deg: list[float]
    target_deg: list[float]
    torques_Nm: list[float]
    limits_deg: JointLimits
    velocity_limit_dps: float
    effort_limit_Nm: list[float]
    presets: dict[str, list[float]]


class ScenarioInfo(BaseModel):
    name: str
    description: str


class Scenarios(BaseModel):
    current: str
    scenarios: list[ScenarioInfo]


class Event(BaseModel):
    """One applied or rejected command."""

    seq: int
    command: str
    ok: bool
    sim_time: float
    wall_time: float
    params: Any = None
    result: Any = None
    status: int | None = None
    error: str | None = None
    message: str | None = None


class Events(BaseModel):
    last_seq: int
    events: list[Event]


class Client(BaseModel):
    rate_hz: float
    encoding: Literal["json", "binary"]
    sent: int
    dropped: int
    queued: int


class Clients(BaseModel):
    clients: list[Client]
    health: Health


class Healthz(BaseModel):
    status: Literal["ok"]
    sim_time: float
    running: bool
    restarts: int = Field(0, description="physics process restarts by the supervisor")


class Alerts(BaseModel):
    """The loss-of-control thresholds (one set for every plant) and, per plant, the alerts
    raised now (names from `sim.uvms.alerts.ALERTS`)."""

    thresholds: AlertThresholds
    active: dict[str, list[str]]


# recordings (docs/recording.md) -------------------------------------------------------------
class RecordingStatus(BaseModel):
    enabled: bool
    session: str | None = Field(description="the session being recorded")
    segment: int | None
    rows_written: int
    error: str | None = Field(description="the writer's last error, if it stopped")
    dir: str = Field(description="the recordings directory")


class MarkerDropped(BaseModel):
    session: str | None
    segment: int | None
    sim_time: float = Field(description="s, where the marker sits")
    note: str


class SessionSummary(BaseModel):
    id: str
    name: str
    notes: str
    started: float = Field(description="Unix s")
    updated: float = Field(description="Unix s of the last write")
    ended: float | None = Field(description="Unix s; null while recorded or cut short")
    status: Literal["recording", "complete", "cut_short"]
    version: str = Field(description="the software that recorded it")
    meta: dict[str, Any]
    segments: int
    rows: int
    duration_s: float = Field(description="sim s over all segments")
    scenarios: list[str]
    controllers: list[str]
    markers: int
    bytes: int = Field(description="disk use")


class Sessions(BaseModel):
    sessions: list[SessionSummary]
    bytes: int = Field(description="disk use of every recording")
    dir: str


class SegmentInfo(BaseModel):
    idx: int
    started: float = Field(description="Unix s")
    base_ns: int = Field(description="Unix ns of the segment's t = 0 (exports' log times)")
    reason: str = Field(description="start | reset | load_scenario | compare")
    scenario: str
    compare: bool
    plants: list[str]
    controllers: list[str]
    rows: int
    t_first: float | None = Field(description="sim s")
    t_last: float | None = Field(description="sim s")
    bytes: int
    meta: dict[str, Any] = Field(description="scenario, seed, setpoints, gains, modes...")


class RecordedEvent(BaseModel):
    id: int
    segment: int
    sim_time: float = Field(description="s")
    wall_time: float = Field(description="Unix s")
    kind: str = Field(description="command | rejected | disturbance | alert | marker | ...")
    summary: str
    data: dict[str, Any]


class SessionDetail(SessionSummary):
    segment_list: list[SegmentInfo]
    markers_list: list[RecordedEvent]


class SessionEvents(BaseModel):
    events: list[RecordedEvent]


class SessionDeletion(BaseModel):
    """The first call's answer carries `confirm` (a one-time token, `expires_in_s`); the
    second, with `?confirm=`, deletes."""

    deleted: bool
    session: str
    confirm: str | None = None
    expires_in_s: float | None = None
    bytes: int | None = None
    name: str | None = None


class ReplayViewInfo(BaseModel):
    """A replay 3D view: where to embed it and the position it draws."""

    id: str = Field(description="the view's id (random: the page that opened it moves it)")
    session: str
    url: str = Field(description="the view's own viser page (embed it as the live one)")
    position: float = Field(description="timeline s (segments end to end), clamped to length")
    length: float = Field(description="timeline s")
    segment: int = Field(description="the segment at the position")
    sim_time: float = Field(description="sim s in that segment")
    speed: float
    playing: bool
    idle_close_s: float = Field(description="closed when not moved or read for this long")


class ReplayViewsSummary(BaseModel):
    open: int
    max: int
    idle_close_s: float


class ReplayViewClosed(BaseModel):
    closed: bool
    id: str
