"""Request bodies of the REST API: strict pydantic models (unknown fields, NaN and ±inf are
errors), reusing the simulator's typed fields and disturbance specs where they exist."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import ConfigDict, Field, StrictBool, field_validator, model_validator

from sim.schema import Positive, Strict
from sim.uvms.alerts import AlertThresholds
from sim.uvms.config import ChannelSection, Depth, HeadingDeg, Mode, Surge
from sim.uvms.disturbance_specs import DisturbanceSpec

Channel = Literal["depth", "heading"]
JointDeg = Annotated[float, Field(ge=-360.0, le=360.0, description="deg")]

__all__ = [
    "AlertsBody",
    "ArmPresetBody",
    "ArmTargetBody",
    "Channel",
    "CompareBody",
    "DisturbanceSpec",
    "GainsBody",
    "ModeBody",
    "ScenarioLoadBody",
    "SetpointsBody",
    "StepBody",
    "TimeScaleBody",
]


class StepBody(Strict):
    steps: Annotated[int, Field(ge=1, le=10000, description="physics steps (1 ms each)")] = 1


class TimeScaleBody(Strict):
    scale: Annotated[float, Field(ge=0.1, le=100.0)] | None = Field(
        description="real-time factor; null = as fast as possible"
    )


class SetpointsBody(Strict):
    depth: Depth | None = None
    heading_deg: HeadingDeg | None = None
    surge: Surge | None = None


class ModeBody(Strict):
    mode: Mode


class GainsBody(Strict):
    """Any subset of a hover channel's gains (`ChannelSection`); the rest are kept."""

    model_config = ConfigDict(
        extra="forbid", allow_inf_nan=False, frozen=True, populate_by_name=True
    )

    k1: Positive | None = None
    m1: Positive | None = None
    m2: Positive | None = None
    a: Positive | None = None
    b: Positive | None = None
    lam: Positive | None = Field(None, alias="lambda")
    f1: Positive | None = None
    f2: Positive | None = None
    eta_plus_gamma: Positive | None = None
    Delta: Positive | None = None
    Delta_sigma: Positive | None = None
    tau_max: Positive | None = None
    ramp_rate: Positive | None = None
    prefilter_omega: Positive | None = None
    pid_omega: Positive | None = None

    def merged(self, section: ChannelSection) -> ChannelSection:
        """`section` with the fields given in this body replaced (validated again)."""
        update = self.model_dump(exclude_unset=True, by_alias=True)
        return ChannelSection.model_validate({**section.model_dump(by_alias=True), **update})


class ArmTargetBody(Strict):
    joints_deg: tuple[JointDeg, JointDeg, JointDeg, JointDeg]


class ArmPresetBody(Strict):
    name: str = Field(min_length=1, max_length=64)


class ScenarioLoadBody(Strict):
    name: str = Field(min_length=1, max_length=64)

    @field_validator("name")
    @classmethod
    def _shipped(cls, v: str) -> str:
        from backend.session import uvms_scenarios

        names = sorted(uvms_scenarios())
        if v not in names:
            raise ValueError(f"unknown scenario {v!r}; choose one of {', '.join(names)}")
        return v


class CompareBody(Strict):
    enabled: StrictBool


class AlertsBody(Strict):
    """Any subset of the loss-of-control thresholds (`AlertThresholds`); the rest are kept."""

    depth_error_m: float | None = None
    heading_error_deg: float | None = None
    pitch_deg: float | None = None
    roll_deg: float | None = None
    surfaced_m: float | None = None
    raise_after_s: float | None = None
    clear_after_s: float | None = None
    clear_fraction: float | None = None

    @model_validator(mode="after")
    def _valid(self) -> AlertsBody:
        AlertThresholds.model_validate(self.model_dump(exclude_none=True))  # ranges, one source
        return self

    def merged(self, current: AlertThresholds) -> AlertThresholds:
        """`current` with the fields given here replaced (validated again)."""
        return AlertThresholds.model_validate(
            {**current.model_dump(), **self.model_dump(exclude_none=True)}
        )
