"""Typed descriptions of every disturbance kind: one definition for scenario files and for the
backend's request bodies. `build(spec)` turns a validated spec into the simulation object.

Ranges are generous but physical for a 19 kg ROV (forces up to 500 N, moments up to 200 N·m,
water speeds up to 5 m/s); anything outside is rejected with the field named.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import Field, ValidationInfo, field_validator, model_validator

from sim.axes import Axis, Frame
from sim.expr import MAX_LENGTH, ExpressionError, compile_time_function
from sim.schema import NonNegative, Positive, Strict, unit
from sim.uvms.disturbances import (
    RISE_TIME_S,
    Disturbance,
    GaussMarkovCurrent,
    Pulse,
    Step,
    TimeFunctionLoad,
    WaterJet,
    WaveForce,
    check_burst,
)

LOAD_LIMIT = 500.0  # N (X, Y, Z) or N·m (K, M, N): the largest load a request may ask for
Vec3 = tuple[float, float, float]


Load = Annotated[
    float,
    Field(ge=-LOAD_LIMIT, le=LOAD_LIMIT, description="N (X, Y, Z) or N·m (K, M, N)",
          json_schema_extra=unit("N or N·m")),
]  # fmt: skip
Speed = Annotated[float, Field(ge=-5.0, le=5.0, description="m/s", json_schema_extra=unit("m/s"))]


class _Spec(Strict):
    id: str | None = Field(None, min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.-]+$")
    t_on: NonNegative = Field(0.0, description="start, s of sim time", json_schema_extra=unit("s"))
    t_off: NonNegative | None = Field(
        None, description="end, s (none: open-ended)", json_schema_extra=unit("s")
    )

    @model_validator(mode="after")
    def _window(self):
        if self.t_off is not None and self.t_off < self.t_on:
            raise ValueError(f"t_off ({self.t_off}) must not be before t_on ({self.t_on})")
        return self

    def kwargs(self) -> dict:
        d = self.model_dump(exclude={"kind"})
        d["t_off"] = math.inf if self.t_off is None else self.t_off
        return d


class TimeFunctionSpec(_Spec):
    """The paper's k(t): an expression of t on one axis, e.g. "5*sin(0.1*t) + 6*cos(0.3*t)"."""

    kind: Literal["time_function"]
    expression: str = Field(max_length=MAX_LENGTH, description="a function of t (s), in N or N·m")
    axis: Axis = "M"
    frame: Frame = "body"

    @field_validator("expression")
    @classmethod
    def _valid(cls, v: str, info: ValidationInfo) -> str:
        """Defined, and within ±LOAD_LIMIT, at every t of the window (an interval enclosure,
        not samples: `sim.expr`)."""
        t_on = info.data.get("t_on", 0.0)
        t_off = info.data.get("t_off")
        try:
            compile_time_function(
                v, t_on, math.inf if t_off is None else max(t_off, t_on), LOAD_LIMIT
            )
        except ExpressionError as exc:
            raise ValueError(str(exc)) from None
        return v


class StepSpec(_Spec):
    """A constant force or moment from t_on to t_off."""

    kind: Literal["step"]
    axis: Axis
    magnitude: Load
    frame: Frame = "body"


MIN_BURST_S = 1e-3  # one physics step: a shorter burst or period has no physical meaning


class _Burst(_Spec):
    """The burst schedule pulses and water jets share (`disturbances.BurstSchedule`).
    Durations and periods are at least `MIN_BURST_S`; the rise and fall fit in the burst and a
    period is no shorter than the burst (422 naming the field, not an error in the plant)."""

    duration: float = Field(
        ge=MIN_BURST_S, le=600, description="one burst, s", json_schema_extra=unit("s")
    )
    rise_time: float = Field(
        RISE_TIME_S,
        ge=0,
        le=60,
        description="raised-cosine rise and fall, s",
        json_schema_extra=unit("s"),
    )
    period: float | None = Field(
        None, ge=MIN_BURST_S, le=3600, description="repeat every, s (none: one burst)",
        json_schema_extra=unit("s"),
    )  # fmt: skip

    @model_validator(mode="after")
    def _schedule(self):
        check_burst(self.duration, self.rise_time, self.period)
        return self


class PulseSpec(_Burst):
    """A burst (water-cannon hit): smooth rise and fall, optionally repeating every `period`."""

    kind: Literal["pulse"]
    axis: Axis
    magnitude: Load
    frame: Frame = "body"


class WaveSpec(_Spec):
    """Second-order wave load, eq (12), per axis; gains in N or N·m."""

    kind: Literal["wave"]
    axes: list[Axis] = Field(default_factory=lambda: ["X", "Y", "Z"], min_length=1, max_length=6)
    gain: float = Field(
        10.0, ge=0, le=200, description="N or N·m", json_schema_extra=unit("N or N·m")
    )
    damping: float = Field(0.1, gt=0, le=1, description="relative damping ζ")
    omega_e: float = Field(
        0.8, gt=0, le=10, description="encounter frequency, rad/s", json_schema_extra=unit("rad/s")
    )
    drift_std: float = Field(
        0.0, ge=0, le=100, description="slow drift, N or N·m", json_schema_extra=unit("N or N·m")
    )
    drift_time_constant: Positive = Field(
        60.0, description="drift time constant, s", json_schema_extra=unit("s")
    )
    frame: Frame = "ned"


class CurrentSpec(_Spec):
    """Ocean current, eq (13)-(14): first-order Gauss–Markov velocity in NED."""

    kind: Literal["current"]
    mean: tuple[Speed, Speed, Speed] = Field(
        (0.0, 0.0, 0.0), description="mean water velocity [n, e, d], m/s"
    )
    mu: float = Field(
        0.05, gt=0, le=10, description="Gauss–Markov rate μ, 1/s", json_schema_extra=unit("1/s")
    )
    sigma: float = Field(
        0.02, ge=0, le=2, description="noise intensity σ, m/s", json_schema_extra=unit("m/s")
    )
    max_speed: float = Field(
        1.5, gt=0, le=5, description="speed bound, m/s", json_schema_extra=unit("m/s")
    )
    start_stationary: bool = False


class WaterJetSpec(_Burst):
    """A water cannon as a local current of `speed` m/s along NED `direction`, in bursts."""

    kind: Literal["water_jet"]
    direction: Vec3 = Field(description="NED direction [n, e, d] (any length but zero)")
    speed: float = Field(ge=0, le=5, description="jet speed, m/s", json_schema_extra=unit("m/s"))
    jitter: float = Field(0.0, ge=0, le=1, description="relative burst-to-burst speed spread")

    @field_validator("direction")
    @classmethod
    def _nonzero(cls, v: Vec3) -> Vec3:
        if math.hypot(*v) == 0.0:
            raise ValueError("direction must be a non-zero vector")
        return v


DisturbanceSpec = Annotated[
    TimeFunctionSpec | StepSpec | PulseSpec | WaveSpec | CurrentSpec | WaterJetSpec,
    Field(discriminator="kind"),
]

_CLASSES: dict[str, type[Disturbance]] = {
    "time_function": TimeFunctionLoad,
    "step": Step,
    "pulse": Pulse,
    "wave": WaveForce,
    "current": GaussMarkovCurrent,
    "water_jet": WaterJet,
}
KINDS: tuple[str, ...] = tuple(_CLASSES)
"""Every disturbance kind (the `kind` tags of `DisturbanceSpec`)."""


def build(spec: _Spec) -> Disturbance:
    """The simulation object for a validated spec (its random stream comes from the set)."""
    return _CLASSES[spec.kind](**spec.kwargs())  # type: ignore[attr-defined]
