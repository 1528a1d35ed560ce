"""What the console can do, for a client to build its controls from: controller modes, channels,
every disturbance kind with its fields' types, units, ranges and defaults, thrust and joint
limits, arm presets, setpoint ranges and the shipped scenarios (`GET /api/capabilities`).

Nothing here is typed twice: every value is read from its one source — the controller modes
from `sim.control.channel.MODES`, the disturbance fields from the pydantic spec models in
`sim.uvms.disturbance_specs` (their annotations, `Field` constraints, defaults and docstrings),
the thrust and joint limits from the reference vehicle (`sim/data/uvms.toml` through
`sim.uvms.params`, joint position limits from `sim.uvms.robot`, as the URDF has them), the
setpoint ranges from the request bodies' field types (`sim.uvms.config`).
"""

from __future__ import annotations

import math
import types
import typing
from functools import cache
from typing import Any, Literal

import annotated_types as at
from pydantic import BaseModel, Field
from pydantic.fields import FieldInfo

from sim.control.channel import MODES
from sim.uvms.config import ArmSection, Depth, HeadingDeg, Surge
from sim.uvms.disturbance_specs import DisturbanceSpec
from sim.uvms.params import load_params
from sim.uvms.robot import JOINT_POSITION_LIMITS
from sim.uvms.simulation import CHANNELS

FieldType = Literal["number", "integer", "string", "enum", "boolean"]


class FieldCapability(BaseModel):
    """One field of a disturbance body. `length` is null for a scalar; for a vector or a list it
    is [min, max] items (a fixed-length vector has min = max), each item of `type`."""

    name: str
    type: FieldType
    unit: str | None
    minimum: float | None
    maximum: float | None
    default: Any | None
    required: bool
    options: list[str] | None
    description: str | None
    length: tuple[int, int] | None = Field(
        description="null for a scalar; [min, max] items for a vector or list"
    )


class DisturbanceKind(BaseModel):
    kind: str
    description: str
    fields: list[FieldCapability]


class ThrustLimits(BaseModel):
    forward: float = Field(description="N, maximum forward thrust of one thruster")
    reverse: float = Field(description="N, maximum reverse thrust (magnitude) of one thruster")


class JointCapability(BaseModel):
    name: str
    lower_deg: float
    upper_deg: float
    effort_Nm: float


class SetpointLimits(BaseModel):
    depth_m: tuple[float, float]
    heading_deg: tuple[float, float]
    surge_m_s: tuple[float, float]


class Capabilities(BaseModel):
    """`GET /api/capabilities`: the lists and limits a client builds its controls from."""

    controller_modes: list[str]
    channels: list[str]
    disturbance_kinds: list[DisturbanceKind]
    thrust_limits_N: ThrustLimits
    joints: list[JointCapability]
    arm_presets: list[str]
    setpoint_limits: SetpointLimits
    scenarios: list[str]


# reading pydantic annotations ---------------------------------------------------------------
def bounds(annotation: Any) -> tuple[float | None, float | None]:
    """(lower, upper) of an `Annotated[float, Field(ge=..., le=...)]` type or a field's
    metadata list (strict bounds `gt`/`lt` are reported as the bound itself)."""
    metadata = annotation if isinstance(annotation, list) else _metadata(annotation)
    lo = hi = None
    for m in metadata:
        if isinstance(m, FieldInfo):
            mlo, mhi = bounds(list(m.metadata))
            lo, hi = mlo if mlo is not None else lo, mhi if mhi is not None else hi
        elif isinstance(m, at.Ge | at.Gt):
            lo = float(m.ge if isinstance(m, at.Ge) else m.gt)
        elif isinstance(m, at.Le | at.Lt):
            hi = float(m.le if isinstance(m, at.Le) else m.lt)
    return lo, hi


def _metadata(annotation: Any) -> list[Any]:
    if typing.get_origin(annotation) is typing.Annotated:
        return list(annotation.__metadata__)
    return []


def _strip_optional(annotation: Any) -> Any:
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        if len(args) == 1:
            return args[0]
    return annotation


def _unit(infos: list[Any]) -> str | None:
    """The unit a field declares (`json_schema_extra=unit(...)`), on the field or its type."""
    for info in infos:
        extra = getattr(info, "json_schema_extra", None)
        if isinstance(extra, dict) and "unit" in extra:
            return str(extra["unit"])
    return None


def _scalar(annotation: Any) -> tuple[FieldType, list[str] | None, list[Any]]:
    """(type, options, constraint metadata) of a scalar annotation."""
    meta = _metadata(annotation)
    base = typing.get_args(annotation)[0] if meta else annotation
    if typing.get_origin(base) is Literal:
        return "enum", [str(v) for v in typing.get_args(base)], meta
    if base is bool:
        return "boolean", None, meta
    if base is int:
        return "integer", None, meta
    if base is float:
        return "number", None, meta
    return "string", None, meta


def field_capability(name: str, info: FieldInfo) -> FieldCapability:
    annotation = _strip_optional(info.annotation)
    length: tuple[int, int] | None = None
    item = annotation
    origin = typing.get_origin(annotation)
    if origin is tuple:
        args = typing.get_args(annotation)
        length, item = (len(args), len(args)), args[0]
    elif origin is list:
        lo, hi = 0, 0
        for m in info.metadata:
            lo = getattr(m, "min_length", lo)
            hi = getattr(m, "max_length", hi)
        length, item = (lo, hi), typing.get_args(annotation)[0]
    kind, options, meta = _scalar(item)
    lo, hi = bounds(meta + list(info.metadata))
    infos = [info] + [m for m in meta if isinstance(m, FieldInfo)]
    description = next((i.description for i in infos if i.description), None)
    required = info.is_required()
    default = None if required else info.get_default(call_default_factory=True)
    if isinstance(default, float) and not math.isfinite(default):
        default = None
    if isinstance(default, tuple):
        default = list(default)
    return FieldCapability(
        name=name, type=kind, unit=_unit(infos), minimum=lo, maximum=hi,
        default=default, required=required, options=options, description=description,
        length=length,
    )  # fmt: skip


def disturbance_kinds() -> list[DisturbanceKind]:
    """Every disturbance kind of the `DisturbanceSpec` union, its fields in declaration order."""
    union = typing.get_args(DisturbanceSpec)[0]
    out = []
    for model in typing.get_args(union):
        kind = typing.get_args(model.model_fields["kind"].annotation)[0]
        fields = [field_capability(n, f) for n, f in model.model_fields.items() if n != "kind"]
        doc = " ".join((model.__doc__ or "").split())
        out.append(DisturbanceKind(kind=kind, description=doc, fields=fields))
    return out


def setpoint_limits() -> SetpointLimits:
    return SetpointLimits(
        depth_m=bounds(Depth), heading_deg=bounds(HeadingDeg), surge_m_s=bounds(Surge)
    )


def setpoint_ranges() -> dict[str, dict[str, Any]]:
    """`GET /api/setpoints`'s `ranges`: per field of the setpoints body, its bounds and unit."""
    out = {}
    for name, annotation in (("depth", Depth), ("heading_deg", HeadingDeg), ("surge", Surge)):
        lo, hi = bounds(annotation)
        out[name] = {"min": lo, "max": hi, "unit": _unit(_metadata(annotation))}
    return out


@cache
def capabilities(scenarios: tuple[str, ...]) -> Capabilities:
    """The console's capabilities; `scenarios` are the shipped scenario names."""
    p = load_params()
    joints = [
        JointCapability(
            name=name,
            lower_deg=math.degrees(JOINT_POSITION_LIMITS[name][0]),
            upper_deg=math.degrees(JOINT_POSITION_LIMITS[name][1]),
            effort_Nm=effort,
        )
        for name, effort in zip(p.arm.joints, p.arm.effort_limit, strict=True)
    ]
    return Capabilities(
        controller_modes=list(MODES),
        channels=list(CHANNELS),
        disturbance_kinds=disturbance_kinds(),
        thrust_limits_N=ThrustLimits(
            forward=p.thrusters.max_forward, reverse=p.thrusters.max_reverse
        ),
        joints=joints,
        arm_presets=list(ArmSection().presets),
        setpoint_limits=setpoint_limits(),
        scenarios=list(scenarios),
    )
