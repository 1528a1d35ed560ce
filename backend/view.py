"""The 3D view's contract: what the physics process snapshots of each plant and the viewer
draws (`backend.viewer`). One type for both sides; immutable and picklable, so a snapshot
crosses the process boundary and is read from any thread as is.

Frames and units: NED earth frame, body frame x forward, y starboard, z down; SI (m, N, rad)
unless a name says otherwise (`_deg`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from sim.uvms.simulation import UVMSSimulation

Vec3 = tuple[float, float, float]
Vec4 = tuple[float, float, float, float]


@dataclass(frozen=True, slots=True)
class PlantView:
    """One plant at one instant."""

    label: str  # "pid" | "asmc" | "ndo-asmc", or "ndo-asmc/pid" for mixed modes
    position_ned: Vec3  # m
    quaternion_xyzw: Vec4  # body-to-NED
    joint_angles: Vec4  # rad
    thrust: Vec4  # N, actual thrust per thruster
    disturbance_force_body: Vec3  # N, true disturbance force: explicit + current-induced drag
    estimate_force_body: Vec3  # N, the heave observer's estimate along body z
    depth_setpoint: float  # m
    heading_setpoint_deg: float  # deg


@dataclass(frozen=True, slots=True)
class ViewState:
    """One snapshot for the view: sim time and 1 plant, or 3 side by side in compare mode."""

    sim_time: float
    plants: tuple[PlantView, ...]
    trails: tuple[tuple[tuple[float, float, float, float], ...], ...] | None = None
    """Per plant, the trail to draw: samples (t, n, e, d), oldest first. None (live): the
    viewer samples the positions of the frames it draws; a replay gives the recorded path,
    so that a seek shows the path that led there."""


def plant_view(label: str, sim: UVMSSimulation) -> PlantView:
    """The view of one simulated plant now."""
    base, joints = sim.pose()
    hover = sim.hover
    k_hat_depth_N = float(hover.depth.out.k_hat * hover.heave.m_eff)
    return PlantView(
        label=label,
        position_ned=tuple(base[:3].tolist()),
        quaternion_xyzw=tuple(base[3:7].tolist()),
        joint_angles=tuple(joints.tolist()),
        thrust=tuple(np.asarray(sim.bank.thrust, float).tolist()),
        disturbance_force_body=tuple((sim.ext_wrench[:3] + sim.current_drag_body()).tolist()),
        estimate_force_body=(0.0, 0.0, k_hat_depth_N),
        depth_setpoint=float(hover.depth_ref.target),
        heading_setpoint_deg=float(np.degrees(hover.heading_setpoint)),
    )
