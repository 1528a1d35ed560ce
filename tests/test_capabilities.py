"""`GET /api/capabilities` against its sources: every limit it reports is the one the validators
enforce (a value at a bound passes, one beyond it is rejected), the joint limits are the URDF's,
the thrust limits the reference vehicle's, the modes the controllers'."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from pydantic import TypeAdapter, ValidationError

from backend.capabilities import capabilities
from backend.commands import SetpointsBody
from sim.control.channel import MODES
from sim.uvms.disturbance_specs import MIN_BURST_S, DisturbanceSpec
from sim.uvms.params import load_params

SPEC = TypeAdapter(DisturbanceSpec)
CAPS = capabilities(("pool-depth",))
URDF = Path(__file__).resolve().parents[1] / "sim" / "data" / "uvms.urdf"


def _minimal(kind) -> dict:
    """A valid body of `kind` from its required fields' reported ranges and options."""
    body = {"kind": kind.kind}
    for f in kind.fields:
        if not f.required:
            continue
        if f.type == "enum":
            value = f.options[0]
        elif f.type == "string":
            value = "sin(t)"  # an expression defined and bounded on any window
        else:
            lo, hi = f.minimum or 0.0, f.maximum if f.maximum is not None else 1.0
            value = (lo + hi) / 2 if f.minimum is not None or f.maximum is not None else 1.0
        body[f.name] = [value] * f.length[0] if f.length else value
    return body


def test_every_kind_of_the_union_with_its_fields():
    kinds = {k.kind: k for k in CAPS.disturbance_kinds}
    assert set(kinds) == {"time_function", "step", "pulse", "wave", "current", "water_jet"}
    for k in kinds.values():
        assert k.description and {"id", "t_on", "t_off"} <= {f.name for f in k.fields}
        SPEC.validate_python(_minimal(k))  # the reported required fields are enough
    pulse = {f.name: f for f in kinds["pulse"].fields}
    assert pulse["magnitude"].minimum == -500 and pulse["magnitude"].maximum == 500
    assert pulse["duration"].required and pulse["rise_time"].default == 0.2
    assert pulse["axis"].options == ["X", "Y", "Z", "K", "M", "N"] and pulse["axis"].type == "enum"
    jet = {f.name: f for f in kinds["water_jet"].fields}
    assert jet["speed"].unit == "m/s" and jet["direction"].length == (3, 3)
    # pulses and jets share one burst schedule, so the same fields with the same limits
    for name in ("duration", "rise_time", "period"):
        assert jet[name] == pulse[name]


@pytest.mark.parametrize("kind", [k.kind for k in CAPS.disturbance_kinds])
def test_reported_bounds_are_the_enforced_bounds(kind):
    k = next(k for k in CAPS.disturbance_kinds if k.kind == kind)
    base = _minimal(k)
    if kind in ("pulse", "water_jet"):
        base["rise_time"] = 0.0  # so duration may go down to its bound
        base["duration"] = MIN_BURST_S  # and period too (it may not be shorter)
    checked = 0
    for f in k.fields:
        if f.type != "number" or f.name in ("rise_time",):
            continue
        for bound, outward in ((f.minimum, -1.0), (f.maximum, 1.0)):
            if bound is None:
                continue
            outside = bound + outward * max(1.0, abs(bound))
            body = {**base, f.name: [outside] * f.length[0] if f.length else outside}
            with pytest.raises(ValidationError):
                SPEC.validate_python(body)
            inside = bound - outward * 1e-6
            body = {**base, f.name: [inside] * f.length[0] if f.length else inside}
            SPEC.validate_python(body)
            checked += 1
    assert checked > 0 or kind == "time_function"


def test_limits_come_from_the_vehicle_the_urdf_and_the_validators():
    p = load_params()
    assert CAPS.controller_modes == list(MODES) and CAPS.channels == ["depth", "heading"]
    assert (CAPS.thrust_limits_N.forward, CAPS.thrust_limits_N.reverse) == (
        p.thrusters.max_forward,
        p.thrusters.max_reverse,
    )
    urdf = {
        j.get("name"): j.find("limit")
        for j in ET.parse(URDF).getroot().iter("joint")
        if j.get("type") == "revolute"
    }
    assert [j.name for j in CAPS.joints] == list(urdf)
    for j in CAPS.joints:
        lim = urdf[j.name]
        assert j.lower_deg == pytest.approx(math.degrees(float(lim.get("lower"))), abs=1e-4)
        assert j.upper_deg == pytest.approx(math.degrees(float(lim.get("upper"))), abs=1e-4)
        assert j.effort_Nm == pytest.approx(float(lim.get("effort")))
    assert CAPS.arm_presets == ["stow", "reach", "grasp"]
    limits = CAPS.setpoint_limits
    for name, (lo, hi) in (
        ("depth", limits.depth_m),
        ("heading_deg", limits.heading_deg),
        ("surge", limits.surge_m_s),
    ):
        SetpointsBody(**{name: lo})
        SetpointsBody(**{name: hi})
        for bad in (lo - 0.001, hi + 0.001):
            with pytest.raises(ValidationError):
                SetpointsBody(**{name: bad})
