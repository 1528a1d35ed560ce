"""Scenarios are data: TOML files validated by typed models.

A malformed or incomplete file raises `ScenarioError` naming the file, the key and what is
wrong. Scenario kinds are told apart by the top-level `kind` key.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import ConfigDict, Field, ValidationError, field_validator, model_validator

from sim.expr import ExpressionError, TimeFunction, compile_time_function
from sim.schema import NonPositive, Positive, Strict, read_toml

SCENARIO_DIR = Path(str(resources.files("sim") / "scenarios"))


class ReducedModelSection(Strict):
    """Reduced vertical-plane model coefficients (paper eq 21-23), SI units."""

    u: Positive = Field(description="surge speed, m/s")
    Iyy: Positive = Field(description="pitch inertia, kg m^2")
    M_qdot: NonPositive = Field(description="pitch added mass, kg m^2 (Fossen sign)")
    M_uq: NonPositive = Field(description="speed-dependent pitch damping, N m s/(m rad)")
    M_qq: NonPositive = Field(description="quadratic pitch damping, N m s^2/rad^2")
    x_G: float = Field(description="CG ahead of CB, m")
    z_G: float = Field(description="CG below CB (NED), m")
    W: Positive = Field(description="weight, N")


class ActuatorSection(Strict):
    tau_max: Positive = Field(description="pitch-moment limit, N m")


class ReferenceSection(Strict):
    initial: float = Field(0.0, description="depth the reference starts from, m")
    target: float = Field(description="depth setpoint, m")
    ramp_rate: Positive = Field(description="ramp rate limit, m/s")
    prefilter_omega: Positive = Field(description="third-order prefilter bandwidth, rad/s")


class TimeLoadSection(Strict):
    """A moment k(t) in N m, given as an expression of t, acting for t_on <= t <= t_off."""

    expression: str
    t_on: Annotated[float, Field(ge=0)]
    t_off: Annotated[float, Field(ge=0)]

    @field_validator("expression")
    @classmethod
    def _valid_expression(cls, v: str) -> str:
        try:
            TimeFunction(v)
        except ExpressionError as exc:
            raise ValueError(str(exc)) from None
        return v

    @model_validator(mode="after")
    def _ordered(self) -> TimeLoadSection:
        if self.t_off <= self.t_on:
            raise ValueError(f"t_off ({self.t_off}) must be after t_on ({self.t_on})")
        try:  # defined and bounded over the window (sim.expr's interval enclosure)
            compile_time_function(self.expression, self.t_on, self.t_off)
        except ExpressionError as exc:
            raise ValueError(f"expression: {exc}") from None
        return self


class ReducedGainsSection(Strict):
    """Paper section 4 gains plus the open choices of docs/choices.md."""

    model_config = ConfigDict(
        extra="forbid", allow_inf_nan=False, frozen=True, populate_by_name=True
    )

    k1: Positive
    k2: Positive
    m1: Positive
    m2: Positive
    a: Positive
    b: Positive
    lam: Positive = Field(alias="lambda")
    f1: Positive
    f2: Positive
    f3: Positive
    eta_plus_gamma: Positive
    Delta: Positive
    Delta_sigma: Positive


class InitialReducedSection(Strict):
    z: float = 0.0
    theta: float = 0.0
    q: float = 0.0


class SimulationSection(Strict):
    duration: Positive = Field(description="run length, s")
    rate_hz: Positive = Field(1000.0, description="physics and control rate, Hz")

    @property
    def dt(self) -> float:
        return 1.0 / self.rate_hz


class ReducedMetricsSection(Strict):
    hold_band: Positive = Field(0.1, description="|z - target| band for time_to_hold, m")


class ReducedScenario(Strict):
    """The paper's simulation study (section 4) and variations of it."""

    kind: Literal["reduced"]
    name: str
    description: str = ""
    model: ReducedModelSection
    actuator: ActuatorSection
    reference: ReferenceSection
    disturbance: TimeLoadSection
    gains: ReducedGainsSection
    initial: InitialReducedSection = InitialReducedSection()
    simulation: SimulationSection
    metrics: ReducedMetricsSection = ReducedMetricsSection()

    @model_validator(mode="after")
    def _window_inside_run(self) -> ReducedScenario:
        if self.disturbance.t_on >= self.simulation.duration:
            raise ValueError("disturbance.t_on must be before simulation.duration")
        return self


Scenario = ReducedScenario  # | UVMSScenario, see parse_scenario


class ScenarioError(ValueError):
    """A scenario file could not be read or validated; the message names file and key."""


def _format_errors(path: str, exc: ValidationError) -> str:
    lines = []
    for err in exc.errors():
        loc = ".".join(str(p) for p in err["loc"]) or "(top level)"
        msg = err["msg"]
        if err["type"] == "missing":
            msg = "required key is missing"
        elif err["type"] == "extra_forbidden":
            msg = "unknown key"
        got = "" if err["type"] in ("missing", "extra_forbidden") else f" (got {err['input']!r})"
        lines.append(f"{path}: key '{loc}': {msg}{got}")
    return "\n".join(lines)


def parse_scenario(data: dict[str, Any], source: str = "<scenario>") -> Scenario:
    """Validate an already-parsed TOML document."""
    kind = data.get("kind")
    from sim.uvms.config import UVMSScenario  # the full plant imports heavier modules

    kinds: dict[str, type[Strict]] = {"reduced": ReducedScenario, "uvms": UVMSScenario}
    if kind not in kinds:
        raise ScenarioError(f"{source}: key 'kind': must be one of {sorted(kinds)} (got {kind!r})")
    try:
        return kinds[kind].model_validate(data)
    except ValidationError as exc:
        raise ScenarioError(_format_errors(source, exc)) from None


def resolve_shipped(
    name_or_path: str | Path, folder: Path, what: str, error: type[Exception]
) -> Path:
    """A path to a file, or the name of a `what` ("scenario", "campaign") shipped in `folder`;
    `error` names the shipped ones when neither exists."""
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        return p
    shipped = folder / f"{name_or_path}.toml"
    if shipped.exists():
        return shipped
    names = sorted(f.stem for f in folder.glob("*.toml"))
    raise error(
        f"no {what} file or shipped {what} named {str(name_or_path)!r} "
        f"(shipped: {', '.join(names)})"
    )


def resolve_scenario_path(name_or_path: str | Path) -> Path:
    """A path to a file, or the name of a scenario shipped with the package."""
    return resolve_shipped(name_or_path, SCENARIO_DIR, "scenario", ScenarioError)


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Read and validate a scenario file (or a shipped scenario by name)."""
    path = resolve_scenario_path(name_or_path)
    return parse_scenario(read_toml(path, ScenarioError), str(path))


def with_seed(scenario: Scenario, seed: int | None) -> Scenario:
    """The scenario with its random seed replaced (None: unchanged), validated like the file's
    `seed` (an integer ≥ 0): same scenario + seed, same numbers."""
    if seed is None:
        return scenario
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ScenarioError(f"seed must be an integer >= 0, got {seed!r}")
    if "seed" not in type(scenario).model_fields:
        raise ScenarioError(f"scenario {scenario.name!r} has no random seed (it is deterministic)")
    return scenario.model_copy(update={"seed": seed})
