"""The signal catalogue: every value of the data row, with its unit, group, rate and meaning.

Read this file to know which signals exist. The row `UVMSSimulation.record_row` returns, the
telemetry frame's `channels` (docs/api.md calls them channels), the recording's columns and
the exports' (Parquet, CSV, .mat, MCAP) are these, in this order; the MCAP / Foxglove topic
`/<plant>/<group>` carries a group's signals. Generated from this table (`uvms generate`, a
test fails when stale): the signals table of docs/api.md, the channel lists of
docs/telemetry.schema.json and the page's `frontend/src/generated/signals.ts`.

The row is built by name: the simulation returns its values as a mapping of *source* names
(`UVMSSimulation.record_values`: a scalar, or a vector whose elements are consecutive
signals here) and `row()` lays them out in catalogue order, so an entry cannot land in
another's column by position.

Units: SI, angles in degrees (``deg``, ``deg/s``); ``1``: dimensionless (flags are 0/1).
Rates (every signal is sampled in every row: each control tick when recorded, each frame in
telemetry):

* ``physics``: changes every physics step (1 kHz): the plant's state and what acts on it;
* ``control``: changes at the control ticks (100 Hz by default) and is held in between:
  measurements, estimates, controller outputs, alerts;
* ``event``: changes on an operator command (setpoints, targets).
"""

# ruff: noqa: E501  (the catalogue is a table: one signal a line)
from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal, get_args

import numpy as np

from sim.axes import AXES
from sim.uvms.alerts import ALERTS

Rate = Literal["physics", "control", "event"]
RATES: tuple[str, ...] = get_args(Rate)

GROUPS: tuple[str, ...] = (
    "time", "thrusters", "arm", "coupling", "disturbance", "alerts", "depth", "heading", "motion",
)  # fmt: skip
"""Signal groups, in the order of the MCAP / Foxglove topics (`time`: `t_s`, which every
group's message carries, has no topic of its own)."""

THRUSTERS = 4
"""Thrusters of the reference vehicle (signals `thrust_<i>_N` ... for i = 1..THRUSTERS)."""
JOINTS = 4
"""Arm joints (signals `joint_<i>_deg` ... for i = 1..JOINTS)."""


@dataclass(frozen=True, slots=True)
class Signal:
    """One value of the data row."""

    name: str  # the column / channel name (carries its unit's suffix: _m, _deg, _N, ...)
    unit: str  # SI ("deg", "deg/s" for angles); "1" dimensionless
    group: str  # one of GROUPS
    rate: Rate
    description: str
    source: str  # the key of `UVMSSimulation.record_values` it comes from
    index: int | None = None  # its element of a vector source; None: a scalar source


def _one(name: str, unit: str, group: str, rate: Rate, description: str) -> Signal:
    return Signal(name, unit, group, rate, description, source=name)


def _each(
    source: str, names: Sequence[str], units: Sequence[str] | str, group: str, rate: Rate,
    description: str,
) -> list[Signal]:  # fmt: skip
    """The signals of a vector source, element i named `names[i]`; `{i}` / `{axis}` in the
    description is the element's 1-based index / axis name."""
    units = [units] * len(names) if isinstance(units, str) else list(units)
    return [
        Signal(n, u, group, rate, description.format(i=i + 1, axis=n.split("_")[1]), source, i)
        for i, (n, u) in enumerate(zip(names, units, strict=True))
    ]


_T = range(1, THRUSTERS + 1)
_J = range(1, JOINTS + 1)
_FM = ("N", "N", "N", "N*m", "N*m", "N*m")  # units of a wrench's X, Y, Z, K, M, N
_W = [f"{a}_{'N' if u == 'N' else 'Nm'}" for a, u in zip(AXES, _FM, strict=True)]

CATALOGUE: tuple[Signal, ...] = (
    _one("t_s", "s", "time", "physics", "sim time in the segment"),
    _one("depth_m", "m", "depth", "physics", "true depth z (NED, down positive)"),
    _one("depth_ref_m", "m", "depth", "control", "depth reference: the shaped setpoint the depth controller tracks"),
    _one("depth_setpoint_m", "m", "depth", "event", "depth setpoint the operator set"),
    _one("depth_meas_m", "m", "depth", "control", "measured depth (pressure sensor); true depth without sensors"),
    _one("depth_hat_m", "m", "depth", "control", "depth estimate of the heave Kalman filter"),
    _one("w_mps", "m/s", "depth", "physics", "true heave velocity w (body)"),
    _one("w_hat_mps", "m/s", "depth", "control", "heave velocity estimate the depth controller uses"),
    _one("heading_deg", "deg", "heading", "physics", "true heading ψ (yaw, ZYX)"),
    _one("heading_ref_deg", "deg", "heading", "control", "heading reference: the shaped setpoint the heading controller tracks"),
    _one("heading_setpoint_deg", "deg", "heading", "event", "heading setpoint the operator set"),
    _one("heading_meas_deg", "deg", "heading", "control", "measured heading (compass/AHRS); true heading without sensors"),
    _one("roll_deg", "deg", "motion", "physics", "true roll φ"),
    _one("pitch_deg", "deg", "motion", "physics", "true pitch θ"),
    _one("r_dps", "deg/s", "heading", "physics", "true yaw rate r (body)"),
    _one("north_m", "m", "motion", "physics", "true north position (NED)"),
    _one("east_m", "m", "motion", "physics", "true east position (NED)"),
    _one("u_mps", "m/s", "motion", "physics", "true surge velocity u (body)"),
    _one("v_mps", "m/s", "motion", "physics", "true sway velocity v (body)"),
    _one("surge_setpoint_mps", "m/s", "motion", "event", "surge speed setpoint the operator set"),
    _one("depth_error_m", "m", "depth", "physics", "depth tracking error: true depth − depth reference"),
    _one("heading_error_deg", "deg", "heading", "physics", "heading tracking error: true heading − heading reference, wrapped to ±180"),
    _one("tau_x_N", "N", "motion", "control", "commanded surge force (controller wrench X)"),
    _one("tau_z_N", "N", "depth", "control", "commanded heave force (controller wrench Z)"),
    _one("tau_k_Nm", "N*m", "motion", "control", "commanded roll moment (controller wrench K)"),
    _one("tau_n_Nm", "N*m", "heading", "control", "commanded yaw moment (controller wrench N)"),
    _one("sigma_depth", "m/s", "depth", "control", "sliding variable σ of the depth channel"),
    _one("sigma_heading", "rad/s", "heading", "control", "sliding variable σ of the heading channel"),
    _one("j_hat_depth_N", "N", "depth", "control", "adaptive term Ĵ of the depth channel, as a force (× effective mass)"),
    _one("j_hat_heading_Nm", "N*m", "heading", "control", "adaptive term Ĵ of the heading channel, as a moment (× effective inertia)"),
    _one("k_hat_depth_N", "N", "depth", "control", "observer estimate k̂ of the heave disturbance, as a force"),
    _one("k_true_depth_N", "N", "depth", "control", "true heave disturbance k the observer estimates, as a force"),
    _one("k_hat_heading_Nm", "N*m", "heading", "control", "observer estimate k̂ of the yaw disturbance, as a moment"),
    _one("k_true_heading_Nm", "N*m", "heading", "control", "true yaw disturbance k the observer estimates, as a moment"),
    *_each("thrust_cmd_N", [f"thrust_cmd_{i}_N" for i in _T], "N", "thrusters", "control", "thrust command of thruster {i} (allocator output)"),
    *_each("thrust_N", [f"thrust_{i}_N" for i in _T], "N", "thrusters", "physics", "thrust of thruster {i} (after its lag)"),
    *_each("sat", [f"sat_{i}" for i in _T], "1", "thrusters", "control", "1 while thruster {i}'s command is saturated"),
    *_each("joint_deg", [f"joint_{i}_deg" for i in _J], "deg", "arm", "physics", "angle of arm joint {i}"),
    *_each("joint_rate_dps", [f"joint_rate_{i}_dps" for i in _J], "deg/s", "arm", "physics", "rate of arm joint {i}"),
    *_each("joint_target_deg", [f"joint_target_{i}_deg" for i in _J], "deg", "arm", "event", "target angle of arm joint {i}"),
    *_each("joint_torque_Nm", [f"joint_torque_{i}_Nm" for i in _J], "N*m", "arm", "control", "torque of arm joint {i} (arm controller output)"),
    *_each("coupling", [f"coupling_{w}" for w in _W], _FM, "coupling", "physics", "wrench the arm exerts on the vehicle, body axis {axis}"),
    *_each("dist", [f"dist_{w}" for w in _W], _FM, "disturbance", "physics", "explicit disturbance wrench on the vehicle, body axis {axis}"),
    *_each("dist_ned_N", [f"dist_{a}_N" for a in "ned"], "N", "disturbance", "physics", "explicit disturbance force, NED axis {axis}"),
    *_each("current_mps", [f"current_{a}_mps" for a in "ned"], "m/s", "disturbance", "physics", "ambient current velocity, NED axis {axis}"),
    *_each("current_drag_N", [f"current_drag_{a}_N" for a in "XYZ"], "N", "disturbance", "physics",
           "part of the hull's damping force due to the current, body axis {axis} (dist + current_drag: the true disturbance force)"),
    _one("chan_sat_depth", "1", "depth", "control", "1 while the depth channel's command is saturated"),
    _one("chan_sat_heading", "1", "heading", "control", "1 while the heading channel's command is saturated"),
    _one("submerged_fraction", "1", "motion", "physics", "fraction of the hull's volume under the free surface, 0..1"),
    *_each("alert", [f"alert_{a}" for a in ALERTS], "1", "alerts", "control", "1 while the loss-of-control alert `{axis}` is active"),
)  # fmt: skip
"""Every signal of the row, in row order."""

NAMES: tuple[str, ...] = tuple(s.name for s in CATALOGUE)
"""The row's signal names in order (`RECORD_COLUMNS`, the telemetry hello's `channels`)."""
BY_NAME: dict[str, Signal] = {s.name: s for s in CATALOGUE}


def _layout() -> tuple[tuple[str, int], ...]:
    """(source, n) runs of the row: n = 0 a scalar source, else a vector of n elements whose
    signals stand here consecutively in element order."""
    runs: list[tuple[str, int]] = []
    for s in CATALOGUE:
        if s.index is None:
            runs.append((s.source, 0))
        elif s.index == 0:
            runs.append((s.source, 1))
        elif runs and runs[-1] == (s.source, s.index):
            runs[-1] = (s.source, s.index + 1)
        else:
            raise AssertionError(
                f"signals: {s.name} is not next to element {s.index - 1} of {s.source}"
            )
    return tuple(runs)


LAYOUT = _layout()
SOURCES: dict[str, int] = dict(LAYOUT)
"""Every source `record_values` must give: 0 a scalar, n a vector of n values."""
assert len(BY_NAME) == len(CATALOGUE), "signals: duplicate name"
assert {s.group for s in CATALOGUE} <= set(GROUPS) and len(SOURCES) == len(LAYOUT)


def row(values: Mapping[str, Any]) -> list[float]:
    """The row (NAMES order) of a mapping source -> scalar or vector (`SOURCES`); KeyError
    naming a missing source, ValueError if a vector has the wrong length. Every value a
    Python float (exactly the value given): numpy scalars in a row would cost ~20× more to
    pickle or pack, as the live process and the recorder do with every row. ~8 µs: it runs
    once per recorded tick or frame, not per physics step."""
    out: list[float] = []
    append, extend = out.append, out.extend
    for source, n in LAYOUT:
        v = values[source]
        if n:
            extend(v.tolist() if type(v) is np.ndarray else [float(x) for x in v])
        else:
            append(float(v))
    if len(out) != len(NAMES):
        raise ValueError(f"signals: a row of {len(out)} values, the catalogue has {len(NAMES)}")
    return out


def rows(values: Mapping[str, Any], n: int) -> np.ndarray:
    """`row` of n runs at once (sim/uvms/lockstep.py): a scalar source's value is a number
    (every run's) or (n,) array, a vector source's (k,) (every run's) or (k, n); the
    (n, len(NAMES)) table, run i's row `row` of its own values, number for number."""
    out = np.empty((n, len(NAMES)))
    j = 0
    for source, k in LAYOUT:
        v = np.asarray(values[source], dtype=float)
        if k:
            if v.shape not in ((k,), (k, n)):
                raise ValueError(f"signals: {source} has shape {v.shape}, not ({k},) or ({k}, {n})")
            out[:, j : j + k] = (v[:, None] if v.ndim == 1 else v).T
            j += k
        else:
            if v.shape not in ((), (n,)):
                raise ValueError(f"signals: {source} has shape {v.shape}, not () or ({n},)")
            out[:, j] = v
            j += 1
    return out


def group_signals(group: str) -> tuple[str, ...]:
    """The names of one group's signals, in row order."""
    return tuple(s.name for s in CATALOGUE if s.group == group)
