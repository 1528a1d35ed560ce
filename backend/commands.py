"""The commands the engine knows, as one explicit table, and their argument models.

`COMMANDS` maps a command's name to the `Session` method that applies it, the pydantic model of
its arguments and whether it is a query (answered, not logged). A route validates a request
body into the argument model and calls `engine.call(name, args)`; the physics process looks
the name up in this table and calls `method(session, **fields of args)`. A name that is not in
the table, or arguments of another type, never reach the session.

Argument models are strict (unknown fields, NaN and ±inf are errors) and reuse the simulator's
typed fields and disturbance specs. Most are also the REST request bodies.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Annotated, Any, Literal

from pydantic import ConfigDict, Field, StrictBool, create_model, field_validator
from pydantic.fields import FieldInfo

from backend.session import Session, uvms_scenarios
from sim.envs.hover import ACTIONS
from sim.schema import Strict
from sim.uvms.alerts import AlertThresholds
from sim.uvms.config import ChannelSection, Depth, HeadingDeg, Mode, Surge
from sim.uvms.disturbance_specs import DisturbanceSpec
from sim.uvms.simulation import CHANNELS

Channel = Literal[CHANNELS]  # "depth" | "heading"
JointDeg = Annotated[float, Field(ge=-360.0, le=360.0, description="deg")]


class Args(Strict):
    """An argument model: the event log records `log_params()`."""

    def log_params(self) -> dict[str, Any]:
        return self.model_dump(mode="json", exclude_unset=True, by_alias=True)

    def kwargs(self) -> dict[str, Any]:
        """The fields as keyword arguments of the session method (values not dumped)."""
        return {name: getattr(self, name) for name in type(self).model_fields}


MAX_STEPS = 1000
"""Physics steps per step request (1 s of sim time): the physics process answers nothing else
while it steps, so a request must end well within a command's deadline even with three plants
on a loaded machine (~1.7 s); step longer with several requests."""


class StepBody(Args):
    steps: Annotated[
        int,
        Field(ge=1, le=MAX_STEPS, description=f"physics steps (1 ms each), at most {MAX_STEPS}"),
    ] = 1


class TimeScaleBody(Args):
    scale: Annotated[float, Field(ge=0.1, le=100.0)] | None = Field(
        description="real-time factor; null = as fast as possible"
    )


class SetpointsBody(Args):
    depth: Depth | None = None
    heading_deg: HeadingDeg | None = None
    surge: Surge | None = None


class ModeBody(Args):
    mode: Mode


class _GainsUpdate(Args):
    model_config = ConfigDict(
        extra="forbid", allow_inf_nan=False, frozen=True, populate_by_name=True
    )

    def merged(self, section: ChannelSection) -> ChannelSection:
        """`section` with the fields given in this body replaced (validated again)."""
        update = self.model_dump(exclude_unset=True, by_alias=True)
        return ChannelSection.model_validate({**section.model_dump(by_alias=True), **update})


def _optional(info: FieldInfo) -> tuple[Any, Any]:
    """A model's field as an optional one, with its constraints, alias and docs (the bodies
    that change any subset of `ChannelSection` or `AlertThresholds`)."""
    annotation = Annotated[info.annotation, *info.metadata] if info.metadata else info.annotation
    return annotation | None, Field(
        None, alias=info.alias, title=info.title, description=info.description,
        json_schema_extra=info.json_schema_extra,
    )  # fmt: skip


GainsBody = create_model(
    "GainsBody",
    __base__=_GainsUpdate,
    __doc__="Any subset of a hover channel's gains (`ChannelSection`); the rest are kept.",
    **{name: _optional(info) for name, info in ChannelSection.model_fields.items()},
)


class ArmTargetBody(Args):
    joints_deg: tuple[JointDeg, JointDeg, JointDeg, JointDeg]


class ArmPresetBody(Args):
    name: str = Field(min_length=1, max_length=64)


class ScenarioLoadBody(Args):
    name: str = Field(min_length=1, max_length=64)

    @field_validator("name")
    @classmethod
    def _shipped(cls, v: str) -> str:
        names = sorted(uvms_scenarios())
        if v not in names:
            raise ValueError(f"unknown scenario {v!r}; choose one of {', '.join(names)}")
        return v


class CompareBody(Args):
    enabled: StrictBool


class ControllerModeArgs(Args):
    channel: Channel
    mode: Mode


class ControllerGainsArgs(Args):
    channel: Channel
    gains: GainsBody

    def log_params(self) -> dict[str, Any]:
        return {"channel": self.channel, **self.gains.log_params()}


class AddDisturbanceArgs(Args):
    spec: DisturbanceSpec

    def log_params(self) -> dict[str, Any]:
        return self.spec.model_dump(mode="json", exclude_none=True)


class _AlertsUpdate(Args):
    def merged(self, current: AlertThresholds) -> AlertThresholds:
        """`current` with the fields given here replaced (validated again)."""
        return AlertThresholds.model_validate(
            {**current.model_dump(), **self.model_dump(exclude_none=True)}
        )


AlertsBody = create_model(
    "AlertsBody",
    __base__=_AlertsUpdate,
    __doc__="Any subset of the loss-of-control thresholds (`AlertThresholds`); the rest are kept.",
    **{name: _optional(info) for name, info in AlertThresholds.model_fields.items()},
)


class AlertsArgs(Args):
    thresholds: AlertsBody

    def log_params(self) -> dict[str, Any]:
        return self.thresholds.model_dump(mode="json", exclude_none=True)


class PolicyBody(Args):
    """A policy to fly as compare's fourth plant (backend/policy.py): `source` a
    ``module:callable`` of a module `UVMS_POLICY_MODULES` allows, or the file name of a
    Stable-Baselines3 model (``.zip``) in `UVMS_POLICY_DIR`."""

    source: str = Field(
        min_length=1, max_length=200, pattern=r"^[A-Za-z0-9_.:-]+$",
        description="module:callable (called with the env, returns observation → action) or "
        "a model file name (.zip) in UVMS_POLICY_DIR",
    )  # fmt: skip
    algo: str = Field(
        "PPO", pattern=r"^[A-Z][A-Za-z0-9]{1,15}$",
        description="the model's Stable-Baselines3 class (PPO, SAC, TD3...)",
    )  # fmt: skip
    observer: StrictBool = Field(
        False, description="the observation ends with the observers' K̂ (HoverEnv observer)"
    )
    action: Literal[ACTIONS] = Field(
        "channels", description="the depth and heading channels' τ, or the four thrusters"
    )


class DisturbanceIdArgs(Args):
    id: str = Field(max_length=200)


@dataclass(frozen=True, slots=True)
class CommandSpec:
    """One command: `method(session, **args.kwargs())` applies it (`args` None: no arguments)."""

    name: str
    method: Callable[..., Any]
    args: type[Args] | None = None
    query: bool = False


COMMANDS: dict[str, CommandSpec] = {
    c.name: c
    for c in (
        # session and time
        CommandSpec("start", Session.start),
        CommandSpec("pause", Session.pause),
        CommandSpec("reset", Session.reset),
        CommandSpec("step", Session.step_n, StepBody),
        CommandSpec("time_scale", Session.set_time_scale, TimeScaleBody),
        # setpoints and controllers
        CommandSpec("setpoints", Session.set_setpoints, SetpointsBody),
        CommandSpec("controller", Session.set_mode, ControllerModeArgs),
        CommandSpec("gains", Session.set_gains, ControllerGainsArgs),
        CommandSpec("alerts", Session.set_alerts, AlertsArgs),
        # disturbances
        CommandSpec("add_disturbance", Session.add_disturbance, AddDisturbanceArgs),
        CommandSpec("remove_disturbance", Session.remove_disturbance, DisturbanceIdArgs),
        CommandSpec("clear_disturbances", Session.clear_disturbances),
        # arm
        CommandSpec("arm", Session.set_arm, ArmTargetBody),
        CommandSpec("arm_preset", Session.set_arm_preset, ArmPresetBody),
        # scenarios and compare
        CommandSpec("load_scenario", Session.load, ScenarioLoadBody),
        CommandSpec("compare", Session.set_compare, CompareBody),
        CommandSpec("policy", Session.load_policy, PolicyBody),
        CommandSpec("unload_policy", Session.unload_policy),
        # queries
        CommandSpec("get_state", Session.state, query=True),
        CommandSpec("get_setpoints", Session.setpoints, query=True),
        CommandSpec("get_controllers", Session.controllers, query=True),
        CommandSpec("get_alerts", Session.alerts, query=True),
        CommandSpec("get_disturbances", Session.disturbances, query=True),
        CommandSpec("get_arm", Session.arm, query=True),
        CommandSpec("get_clock", Session.clock, query=True),
        CommandSpec("get_rows", Session.rows, query=True),
    )
}
