"""Typed model of a full-UVMS scenario file (`kind = "uvms"`): initial state, setpoints and
their schedule, controller gains, arm moves, disturbances, sensors and run length.

Every number a run uses is visible in the scenario file or in the reference vehicle
(`sim/data/uvms.toml`); defaults here are the paper's gains plus the open choices of
docs/choices.md.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Annotated, Any, Literal

from pydantic import ConfigDict, Field, model_validator

from sim.control.channel import DEFAULT_MODE, MODES
from sim.control.smc import SlidingModeGains
from sim.schema import NonNegative, Positive, Strict, unit
from sim.uvms.alerts import AlertThresholds
from sim.uvms.disturbance_specs import DisturbanceSpec

Mode = Literal[MODES]  # "pid" | "asmc" | "ndo-asmc"
DEPTH_RANGE = (0.0, 300.0)
"""Depth setpoints, m below the surface (NED z): the surface to the rated depth."""
Depth = Annotated[
    float,
    Field(ge=DEPTH_RANGE[0], le=DEPTH_RANGE[1], description="m below the surface",
          json_schema_extra=unit("m")),
]  # fmt: skip
HeadingDeg = Annotated[
    float,
    Field(ge=-360.0, le=360.0, description="deg, NED (0 = north)", json_schema_extra=unit("deg")),
]
Surge = Annotated[float, Field(ge=-1.0, le=2.0, description="m/s", json_schema_extra=unit("m/s"))]
JointsDeg = tuple[float, float, float, float]


class SlidingModeSection(Strict):
    """Gains of the shared ASMC core (41)-(44); `lambda` is the adaptation gain λ."""

    model_config = ConfigDict(
        extra="forbid", allow_inf_nan=False, frozen=True, populate_by_name=True
    )

    m1: Positive = 2.1
    m2: Positive = 2.1
    a: Positive = 0.6
    b: Positive = 1.2
    lam: Positive = Field(0.1, alias="lambda")
    eta_plus_gamma: Positive = 0.3
    Delta: Positive = 0.2
    Delta_sigma: Positive = 0.2

    def smc_gains(self) -> SlidingModeGains:
        return SlidingModeGains(
            self.m1, self.m2, self.a, self.b, self.lam,
            self.eta_plus_gamma, self.Delta, self.Delta_sigma,
        )  # fmt: skip


# Units of the hover channels' gains, derived from the laws as sim/control states them: the chain
# ẋ₁ = x₂, ẋ₂ = F + bτ + K with x₁ in m (depth) or rad (heading, ramp_rate aside), S₂ = ė + k₁e
# in m/s or rad/s, and the ASMC law (44) τ = −(1/b)[F + Ĵ + K̂ − α̇ + φ(S) + (η+γ) sat(σ, Δσ)]
# summing accelerations (m/s² or rad/s²); dĴ/dt = λσ, K̂ = m + f₁x₁ + f₂x₂ (observer.py).
_S = {"depth": "m/s", "heading": "rad/s"}  # S₂, σ and their boundary layers
_ACC = {"depth": "m/s²", "heading": "rad/s²"}  # the terms of (44), Ĵ and K̂


def _gain(name: str, title: str, description: str, u: str | dict[str, str]) -> Any:
    """A `SlidingModeSection` field again (its default and alias), with the hover channels'
    title, description and unit."""
    base = SlidingModeSection.model_fields[name]
    return Field(base.default, alias=base.alias, title=title, description=description,
                 json_schema_extra=unit(u))  # fmt: skip


class ChannelSection(SlidingModeSection):
    """One hover channel: backstepping k₁, the ASMC core, the NDO, PID and reference shaping.
    Each field has a title and a unit (per channel where depth's and heading's differ)."""

    m1: Positive = _gain(
        "m1", "reaching gain m₁", "φ(S) = (m₁|S|^a + m₂|S|^b) sat(S, Δ), an acceleration",
        {"depth": "m/s² per (m/s)^a", "heading": "rad/s² per (rad/s)^a"},
    )  # fmt: skip
    m2: Positive = _gain(
        "m2", "reaching gain m₂", "φ(S) = (m₁|S|^a + m₂|S|^b) sat(S, Δ), an acceleration",
        {"depth": "m/s² per (m/s)^b", "heading": "rad/s² per (rad/s)^b"},
    )  # fmt: skip
    a: Positive = _gain("a", "reaching exponent a", "exponent of |S| in m₁|S|^a", "1")
    b: Positive = _gain("b", "reaching exponent b", "exponent of |S| in m₂|S|^b", "1")
    lam: Positive = _gain(
        "lam", "adaptation gain λ", "dĴ/dt = λσ: the adaptive term Ĵ (an acceleration) "
        "integrates the sliding variable σ", "1/s²",
    )  # fmt: skip
    eta_plus_gamma: Positive = _gain(
        "eta_plus_gamma", "switching gain η+γ",
        "(η+γ) sat(σ, Δσ) in the control law (44), an acceleration", _ACC,
    )  # fmt: skip
    Delta: Positive = _gain("Delta", "boundary layer Δ", "width of sat(S, Δ) in φ(S)", _S)
    Delta_sigma: Positive = _gain(
        "Delta_sigma", "boundary layer Δσ", "width of sat(σ, Δσ) in (44)", _S
    )
    k1: Positive = Field(
        1.5, title="surface slope k₁", description="S₂ = ė + k₁e: the error's decay rate on the "
        "sliding surface", json_schema_extra=unit("1/s"),
    )  # fmt: skip
    f1: Positive = Field(
        1.0, title="observer gain f₁", description="K̂ = m + f₁x₁ + f₂x₂ (the NDO)",
        json_schema_extra=unit("1/s²"),
    )  # fmt: skip
    f2: Positive = Field(
        1.0, title="observer gain f₂", description="K̂ = m + f₁x₁ + f₂x₂: K̂ converges with "
        "time constant 1/f₂", json_schema_extra=unit("1/s"),
    )  # fmt: skip
    tau_max: Positive = Field(
        title="actuator share τ_max",
        description="the channel's share of the thrusters",
        json_schema_extra=unit({"depth": "N", "heading": "N*m"}),
    )
    ramp_rate: Positive = Field(
        title="reference rate limit",
        description="the shaped setpoint's largest rate",
        json_schema_extra=unit({"depth": "m/s", "heading": "deg/s"}),
    )
    prefilter_omega: Positive = Field(
        1.5, title="reference filter ω", description="bandwidth of the setpoint prefilter",
        json_schema_extra=unit("rad/s"),
    )  # fmt: skip
    pid_omega: Positive | None = Field(
        None, title="PID ω", description="PID pole-placement bandwidth (default: k1, the SMC "
        "bandwidth)", json_schema_extra=unit("rad/s"),
    )  # fmt: skip
    pid_zeta: Positive = Field(
        1.0, title="PID ζ", description="PID's damping: poles at -omega and of s^2 + 2 zeta "
        "omega s + omega^2 (1: all three at -omega)", json_schema_extra=unit("1"),
    )  # fmt: skip


class RollSection(Strict):
    kp: NonNegative = 10.0  # N m/rad
    kd: NonNegative = 3.0  # N m s/rad


class ModelErrorSection(Strict):
    """Deliberate design-model error (sim/uvms/design.py): each design value is the plant's
    times (1 + error). 0 everywhere: the controllers are designed on the plant itself."""

    heave_mass: Annotated[float, Field(ge=-0.9, le=9.0)] = 0.0
    yaw_inertia: Annotated[float, Field(ge=-0.9, le=9.0)] = 0.0
    damping: Annotated[float, Field(ge=-0.9, le=9.0)] = 0.0
    buoyancy: Annotated[float, Field(ge=-0.5, le=0.5)] = 0.0


class ControlSection(Strict):
    rate_hz: Positive = 100.0
    model_error: ModelErrorSection = ModelErrorSection()
    depth_mode: Mode = DEFAULT_MODE
    heading_mode: Mode = DEFAULT_MODE
    depth: ChannelSection = ChannelSection(tau_max=55.0, ramp_rate=0.3)
    heading: ChannelSection = ChannelSection(tau_max=5.0, ramp_rate=20.0)
    roll: RollSection = RollSection()


class ArmSection(SlidingModeSection):
    """Joint-space back-stepping ASMC: α = q̇_d − k(q − q_d), S = q̇ − α, core on S.

    m₁, m₂ keep the paper's values (rad/s² per (rad/s)^a)."""

    rate_hz: Positive = Field(250.0, description="servo rate of the sliding-mode loop, Hz")
    k: Positive = 5.0  # 1/s, position error surface
    # the sliding loop inside the boundary layer: σ̈ = −λσ − ((η+γ)/Δσ) σ̇, chosen critically
    # damped at 30 rad/s (λ = 30², (η+γ)/Δσ = 60 1/s), well inside the 250 Hz servo rate
    lam: Positive = Field(900.0, alias="lambda")
    eta_plus_gamma: Positive = 3.0
    Delta: Positive = 0.05
    Delta_sigma: Positive = 0.05
    prefilter_omega: Positive = 3.0
    presets: dict[str, JointsDeg] = Field(
        default_factory=lambda: {
            # zero pose: arm straight forward under the bow; positive pitch raises (robot.py)
            "stow": (0.0, 0.0, 135.0, 0.0),
            "reach": (0.0, -30.0, -20.0, 0.0),
            "grasp": (0.0, -60.0, -30.0, 90.0),
        }
    )


class InitialSection(Strict):
    depth: Depth = 0.0
    heading_deg: HeadingDeg = 0.0
    joints_deg: JointsDeg | str = "stow"
    surge: Surge = 0.0


class SetpointSection(Strict):
    depth: Depth
    heading_deg: HeadingDeg = 0.0
    surge: Surge = 0.0


class ScheduledEvent(Strict):
    """Something the operator does at time t: new setpoints, an arm target or preset."""

    t: NonNegative
    depth: Depth | None = None
    heading_deg: HeadingDeg | None = None
    surge: Surge | None = None
    arm: JointsDeg | str | None = None


class SensorSection(Strict):
    noise: bool = True


class UVMSSimulationSection(Strict):
    duration: Positive
    rate_hz: Positive = 1000.0
    record_rate_hz: Positive = 100.0
    settle_time: NonNegative = Field(10.0, description="statistics start here, s")

    @model_validator(mode="after")
    def _window(self) -> UVMSSimulationSection:
        """The statistics window [settle_time, duration] must hold samples: a run that ends at
        or before its settle time would score on one row or none (an RMS of ~0, no effort)."""
        if self.settle_time >= self.duration:
            raise ValueError(
                f"settle_time {self.settle_time:g} s must be below duration {self.duration:g} s "
                "(statistics are taken from settle_time to the end)"
            )
        return self

    @property
    def n_steps(self) -> int:
        """Physics steps of a run to its end (`duration`)."""
        return round(self.duration / (1.0 / self.rate_hz))

    @property
    def record_every(self) -> int:
        """Physics steps between two recorded rows (`record_rate_hz`)."""
        return max(1, round(self.rate_hz / self.record_rate_hz))

    def record_chunks(self) -> Iterator[tuple[int, bool]]:
        """A run to its end in chunks of one record period: (steps to advance, whether a row
        is recorded after them); a last, shorter chunk records none."""
        every, n_steps, done = self.record_every, self.n_steps, 0
        while done < n_steps:
            chunk = min(every, n_steps - done)
            done += chunk
            yield chunk, chunk == every


class UVMSScenario(Strict):
    """A full-plant scenario: `uvms run/compare` and the console load these."""

    kind: Literal["uvms"]
    name: str
    description: str = ""
    sources: str = Field("", description="where the disturbance magnitudes come from")
    seed: Annotated[int, Field(ge=0)] = 0
    rho_water: Positive | None = Field(None, description="kg/m^3; default: reference vehicle's")
    initial: InitialSection = InitialSection()
    setpoints: SetpointSection
    schedule: list[ScheduledEvent] = Field(default_factory=list)
    control: ControlSection = ControlSection()
    arm: ArmSection = ArmSection()
    disturbances: list[DisturbanceSpec] = Field(default_factory=list)
    sensors: SensorSection = SensorSection()
    alerts: AlertThresholds = AlertThresholds()
    simulation: UVMSSimulationSection

    @model_validator(mode="after")
    def _consistent(self) -> UVMSScenario:
        presets = self.arm.presets
        for where, value in [("initial.joints_deg", self.initial.joints_deg)] + [
            (f"schedule[{i}].arm", e.arm) for i, e in enumerate(self.schedule)
        ]:
            if isinstance(value, str) and value not in presets:
                raise ValueError(f"{where}: unknown arm preset {value!r}; have {sorted(presets)}")
        if self.simulation.rate_hz % self.control.rate_hz:
            raise ValueError("control.rate_hz must divide simulation.rate_hz")
        if self.simulation.rate_hz % self.arm.rate_hz:
            raise ValueError("arm.rate_hz must divide simulation.rate_hz")
        ids = [d.id for d in self.disturbances if d.id is not None]
        if len(ids) != len(set(ids)):
            raise ValueError("disturbance ids must be unique")
        return self
