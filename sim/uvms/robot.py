"""URDF description of the reference UVMS, generated from the parameters.

``sim/data/uvms.urdf`` is the single description of the robot (the plant loads it, the 3D view
draws it); it is produced by :func:`build_urdf` and a test checks that the shipped file equals
the generator's output. Regenerate it with ``python -m sim.uvms.robot``.

Frames (all URDF frames are NED-like body frames): x forward, y starboard, z down; the origin of
``base_link`` is the vehicle's centre of buoyancy (CB).

Vehicle body (``base_link``): a box of BODY_SIZE = 0.45 x 0.34 x 0.25 m centred on the CB, of
mass ``vehicle.mass - vehicle.arm_mass`` with principal inertia ``inertia`` about its CG. The box
is its collision geometry (and the plant's free-surface hull); what is drawn (:func:`hull_visuals`)
is an open-frame ROV inside that box: two side plates, a buoyancy block on top, an electronics
tube along x with a camera dome at the bow, two skids, and one duct per thruster placed and
oriented as the thruster allocation has them (``sim.uvms.thrusters.ThrusterLayout``, via
``params.thrusters.layout``).

Trim: the paper's Table 2 gives CG and CB of the whole UVMS (r_G, r_B). The body is ballasted
(:func:`trim`) so that with the arm in ``arm.trim_joint_angles_deg`` (stowed) the whole UVMS has
its CG at r_G and its CB at r_B: the body's own CG and CB sit slightly aft and above to balance
the arm's weight and buoyancy at the bow. The vehicle then hovers level with the arm stowed.

Arm (alpha5-like, mounted under the bow at ``arm.mount_position``). Every joint frame is parallel
to the body frame at zero angles, so the joint axes are simply the body axes at the zero pose:

- ``arm_base`` (fixed, mass link_masses[0]): a vertical housing cylinder, ARM_BASE_LENGTH = 0.05 m
  (assumed) long, hanging down (+z) from the mount point.
- ``base_yaw`` (revolute about z) at the bottom of the housing, then ``link1`` (turret): cylinder
  along +z (down), length link_lengths[0].
- ``shoulder_pitch`` (about y) at the bottom of the turret, then ``link2`` (upper arm) along +x.
- ``elbow_pitch`` (about y) at the end of the upper arm, then ``link3`` (forearm) along +x.
- ``wrist_roll`` (about x) at the end of the forearm, then ``link4`` (wrist + jaw) along +x.
- ``jaw`` (fixed, massless) at the end of link4 with two finger boxes as visuals; its origin is
  the tool point.

Zero pose: the arm hangs the turret down from the mount and points straight forward,
horizontally, 0.25 m below the CB; the tool point is at x = 0.30 + 0.151 + 0.15 + 0.10 = 0.701 m.
Positive shoulder/elbow pitch raises the arm (right-hand rule about +y, like vehicle pitch:
nose-up), so the arm reaches down with negative pitch angles. Positive base yaw turns the arm to
starboard.

Position limits (chosen here, not from a source): base_yaw +-pi/2 (the arm stays in front of
the bow), shoulder_pitch +-pi/2, elbow_pitch +-2.5 rad (folds back without the forearm passing
through the upper arm), wrist_roll +-pi. Effort limits ``arm.effort_limit``, velocity limit
``arm.velocity_limit`` for every joint.

Link inertias: solid cylinders of diameter ``arm.link_diameter`` (axial ½ m r², transverse
m (3 r² + L²) / 12) about each link's centroid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sim.uvms.params import UVMSParams, load_params

URDF_PATH = Path(__file__).resolve().parent.parent / "data" / "uvms.urdf"
"""The shipped, generated robot description."""

BODY_SIZE = (0.45, 0.34, 0.25)
"""Vehicle box (length, width, height), m: a visual/collision primitive only."""

ARM_BASE_LENGTH = 0.05
"""Length of the fixed arm housing, m (assumed)."""

JOINT_POSITION_LIMITS = {
    "base_yaw": (-math.pi / 2, math.pi / 2),
    "shoulder_pitch": (-math.pi / 2, math.pi / 2),
    "elbow_pitch": (-2.5, 2.5),
    "wrist_roll": (-math.pi, math.pi),
}
"""Joint position limits, rad (chosen here; see the module docstring)."""

JOINT_ARMATURE = 0.005
"""Reflected rotor inertia of each joint's motor through its gearbox, kg m² (assumed: a small
BLDC rotor ~5e-7 kg m² behind a ~100:1 reduction). Not part of URDF: the plant sets Pinocchio's
``model.armature`` from it. Without it the wrist roll (6.7e-5 kg m² about its axis) would be too
stiff a mode for a 1 kHz explicit step under any useful joint controller."""

_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}
# rpy that turns a URDF cylinder (local z) onto the given axis
_CYL_RPY = {"x": (0.0, math.pi / 2, 0.0), "y": (math.pi / 2, 0.0, 0.0), "z": (0.0, 0.0, 0.0)}


@dataclass(frozen=True)
class ArmBody:
    """One cylindrical arm body, described in the frame of the link it belongs to.

    ``link``: URDF link name; ``axis``: "x"/"y"/"z", the cylinder axis in the link frame;
    ``start``: the cylinder's start point in the link frame, m; ``length``, ``diameter`` in m;
    ``mass`` in kg. The cylinder runs from ``start`` to ``start + length * axis``.
    """

    link: str
    axis: str
    start: tuple[float, float, float]
    length: float
    diameter: float
    mass: float

    @property
    def axis_vector(self) -> np.ndarray:
        """Unit cylinder axis in the link frame."""
        return np.array(_AXES[self.axis])

    @property
    def centroid(self) -> np.ndarray:
        """Centroid in the link frame, m."""
        return np.array(self.start) + 0.5 * self.length * self.axis_vector

    @property
    def volume(self) -> float:
        """Geometric volume pi D^2 / 4 L, m^3."""
        return math.pi * self.diameter**2 / 4.0 * self.length


def arm_bodies(params: UVMSParams) -> list[ArmBody]:
    """The five arm bodies (fixed housing, links 1-4) in their link frames."""
    a = params.arm
    d = a.link_diameter
    L = a.link_lengths
    m = a.link_masses
    return [
        # the housing's link frame is arm_base, placed at the mount point
        ArmBody("arm_base", "z", (0.0, 0.0, 0.0), ARM_BASE_LENGTH, d, m[0]),
        ArmBody("link1", "z", (0.0, 0.0, 0.0), L[0], d, m[1]),
        ArmBody("link2", "x", (0.0, 0.0, 0.0), L[1], d, m[2]),
        ArmBody("link3", "x", (0.0, 0.0, 0.0), L[2], d, m[3]),
        ArmBody("link4", "x", (0.0, 0.0, 0.0), L[3], d, m[4]),
    ]


def _f(x: float) -> str:
    s = f"{x:.9g}"
    return "0" if s == "-0" else s


def _v(xs) -> str:
    return " ".join(_f(float(x)) for x in xs)


def _cylinder_inertia(body: ArmBody) -> tuple[float, float, float]:
    """Principal inertia (about x, y, z of the link frame) of a solid cylinder, kg m^2."""
    r = body.diameter / 2.0
    axial = 0.5 * body.mass * r * r
    transverse = body.mass * (3.0 * r * r + body.length**2) / 12.0
    return tuple(axial if ax == body.axis else transverse for ax in "xyz")  # type: ignore[return-value]


def _inertial(mass: float, xyz, ixyz) -> str:
    ixx, iyy, izz = ixyz
    return (
        "    <inertial>\n"
        f'      <origin xyz="{_v(xyz)}" rpy="0 0 0"/>\n'
        f'      <mass value="{_f(mass)}"/>\n'
        f'      <inertia ixx="{_f(ixx)}" ixy="0" ixz="0" iyy="{_f(iyy)}" iyz="0"'
        f' izz="{_f(izz)}"/>\n'
        "    </inertial>\n"
    )


def _cylinder_geometry(body: ArmBody, material: str) -> str:
    c = body.centroid
    geom = (
        f'      <origin xyz="{_v(c)}" rpy="{_v(_CYL_RPY[body.axis])}"/>\n'
        "      <geometry>\n"
        f'        <cylinder radius="{_f(body.diameter / 2)}" length="{_f(body.length)}"/>\n'
        "      </geometry>\n"
    )
    return (
        f"    <visual>\n{geom}"
        f'      <material name="{material}"/>\n'
        f"    </visual>\n"
        f"    <collision>\n{geom}    </collision>\n"
    )


def _link(body: ArmBody, material: str) -> str:
    return (
        f'  <link name="{body.link}">\n'
        + _inertial(body.mass, body.centroid, _cylinder_inertia(body))
        + _cylinder_geometry(body, material)
        + "  </link>\n"
    )


@dataclass(frozen=True)
class HullVisual:
    """One drawn part of the vehicle body (``base_link``): a URDF geometry element placed at
    ``xyz`` (m, body frame) turned by ``rpy`` (rad, URDF fixed-axis roll-pitch-yaw)."""

    name: str
    geometry: str
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    material: str


THRUSTER_DUCT = (0.045, 0.07)
"""Drawn thruster duct (radius, length), m (about a T200's nozzle; a visual only)."""


def rpy_z_onto(d) -> tuple[float, float, float]:
    """URDF rpy that turns the local z axis (a URDF cylinder's) onto the unit vector ``d``.

    With roll 0, R = Rz(yaw) Ry(pitch) gives R e_z = (cos yaw sin pitch, sin yaw sin pitch,
    cos pitch): pitch = acos(d_z), yaw = atan2(d_y, d_x)."""
    x, y, z = (float(c) for c in d)
    n = math.sqrt(x * x + y * y + z * z)
    x, y, z = x / n, y / n, z / n
    pitch = math.acos(max(-1.0, min(1.0, z)))
    yaw = math.atan2(y, x) if abs(x) + abs(y) > 1e-12 else 0.0
    return (0.0, pitch, yaw)


def hull_visuals(params: UVMSParams) -> list[HullVisual]:
    """What the 3D view draws of the vehicle body: an open-frame ROV within BODY_SIZE, its
    thruster ducts where the allocation's layout puts them (centred on rᵢ, axis along dᵢ)."""
    sx, sy, sz = BODY_SIZE
    plate = 0.012
    foam_h = 0.07
    tube_r = 0.055
    parts = [
        HullVisual(f"frame_{side}", f'<box size="{_v((sx, plate, sz))}"/>',
                   (0.0, sgn * (sy - plate) / 2, 0.0), (0.0, 0.0, 0.0), "frame")
        for side, sgn in (("port", -1.0), ("starboard", 1.0))
    ]  # fmt: skip
    parts.append(HullVisual("buoyancy", f'<box size="{_v((sx, sy - 2 * plate, foam_h))}"/>',
                            (0.0, 0.0, -(sz - foam_h) / 2), (0.0, 0.0, 0.0), "hull"))  # fmt: skip
    tube_len = sx - 2 * tube_r
    tube = f'<cylinder radius="{_f(tube_r)}" length="{_f(tube_len)}"/>'
    parts.append(HullVisual("electronics", tube, (0.0, 0.0, 0.02), _CYL_RPY["x"], "tube"))
    parts.append(HullVisual("camera_dome", f'<sphere radius="{_f(tube_r)}"/>',
                            (tube_len / 2, 0.0, 0.02), (0.0, 0.0, 0.0), "dome"))  # fmt: skip
    parts += [
        HullVisual(f"skid_{side}", f'<box size="{_v((sx, 0.03, 0.02))}"/>',
                   (0.0, sgn * 0.11, (sz - 0.02) / 2), (0.0, 0.0, 0.0), "frame")
        for side, sgn in (("port", -1.0), ("starboard", 1.0))
    ]  # fmt: skip
    layout = params.thrusters.layout
    radius, length = THRUSTER_DUCT
    for i, (r, d) in enumerate(zip(layout.positions, layout.directions, strict=True)):
        parts.append(HullVisual(f"thruster{i + 1}",
                                f'<cylinder radius="{_f(radius)}" length="{_f(length)}"/>',
                                tuple(float(c) for c in r), rpy_z_onto(d), "thruster"))  # fmt: skip
    return parts


@dataclass(frozen=True)
class Trim:
    """Where the vehicle body's own CG and CB sit (body frame, m) for the whole UVMS to have
    its CG at r_G and CB at r_B with the arm in the trim pose."""

    body_cg: tuple[float, float, float]
    body_cb: tuple[float, float, float]


def trim(params: UVMSParams) -> Trim:
    """Body CG = (m r_G − Σ mᵢ cᵢ)/m_body, body CB = (B r_B − Σ Bᵢ cᵢ)/B_body, with the arm
    bodies' centroids cᵢ at the trim pose and the arm buoyancy split by volume."""
    import pinocchio as pin  # local: robot.py stays importable without Pinocchio for the URDF

    veh = params.vehicle
    model = pin.buildModelFromXML(_build_urdf(params, veh.r_G))
    data = model.createData()
    q = np.radians(np.asarray(params.arm.trim_joint_angles_deg, dtype=float))
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    bodies = arm_bodies(params)
    vol = sum(b.volume for b in bodies)
    m_moment = np.zeros(3)
    b_moment = np.zeros(3)
    for b in bodies:
        c = data.oMf[model.getFrameId(b.link)].act(b.centroid)
        m_moment += b.mass * c
        b_moment += veh.arm_buoyancy * b.volume / vol * c
    m_arm = sum(b.mass for b in bodies)
    m_body = veh.body_mass
    cg = ((m_body + m_arm) * np.array(veh.r_G) - m_moment) / m_body
    cb = (veh.buoyancy * np.array(veh.r_B) - b_moment) / veh.body_buoyancy
    return Trim(tuple(float(x) for x in cg), tuple(float(x) for x in cb))


def build_urdf(params: UVMSParams | None = None) -> str:
    """Return the URDF (as a string) of the reference UVMS described by ``params``, trimmed."""
    p = params if params is not None else load_params()
    return _build_urdf(p, trim(p).body_cg)


def _build_urdf(p: UVMSParams, body_cg) -> str:
    veh, arm = p.vehicle, p.arm
    bodies = arm_bodies(p)
    sx, sy, sz = BODY_SIZE
    out: list[str] = []
    out.append('<?xml version="1.0"?>\n')
    out.append("<!-- Generated by sim/uvms/robot.py from sim/data/uvms.toml. Do not edit. -->\n")
    out.append(
        "<!-- Frames: x forward, y starboard, z down (NED body); base_link origin = CB. -->\n"
    )
    out.append('<robot name="uvms">\n')
    out.append('  <material name="hull"><color rgba="0.95 0.65 0.1 1"/></material>\n')
    out.append('  <material name="arm"><color rgba="0.2 0.2 0.22 1"/></material>\n')
    out.append('  <material name="jaw"><color rgba="0.6 0.6 0.65 1"/></material>\n')
    out.append('  <material name="frame"><color rgba="0.16 0.17 0.19 1"/></material>\n')
    out.append('  <material name="tube"><color rgba="0.72 0.76 0.8 1"/></material>\n')
    out.append('  <material name="dome"><color rgba="0.55 0.75 0.95 1"/></material>\n')
    out.append('  <material name="thruster"><color rgba="0.08 0.08 0.1 1"/></material>\n')
    # vehicle body: drawn as an open-frame ROV (hull_visuals), colliding as its box
    box = (
        '      <origin xyz="0 0 0" rpy="0 0 0"/>\n'
        f'      <geometry><box size="{_v((sx, sy, sz))}"/></geometry>\n'
    )
    visuals = "".join(
        f'    <visual name="{v.name}">\n'
        f'      <origin xyz="{_v(v.xyz)}" rpy="{_v(v.rpy)}"/>\n'
        f"      <geometry>{v.geometry}</geometry>\n"
        f'      <material name="{v.material}"/>\n    </visual>\n'
        for v in hull_visuals(p)
    )
    out.append(
        '  <link name="base_link">\n'
        + _inertial(veh.body_mass, body_cg, veh.inertia)
        + visuals
        + f"    <collision>\n{box}    </collision>\n"
        + "  </link>\n"
    )
    # fixed arm housing
    out.append(_link(bodies[0], "arm"))
    out.append(
        '  <joint name="arm_mount" type="fixed">\n'
        '    <parent link="base_link"/>\n    <child link="arm_base"/>\n'
        f'    <origin xyz="{_v(arm.mount_position)}" rpy="0 0 0"/>\n'
        "  </joint>\n"
    )
    # the four revolute joints; each joint sits at the far end of its parent's cylinder
    parents = ["arm_base", "link1", "link2", "link3"]
    for i, (jname, axis) in enumerate(zip(arm.joints, arm.joint_axes, strict=True)):
        parent_body = bodies[i]
        child_body = bodies[i + 1]
        origin = np.array(parent_body.start) + parent_body.length * parent_body.axis_vector
        lo, hi = JOINT_POSITION_LIMITS.get(jname, (-math.pi, math.pi))
        out.append(_link(child_body, "arm"))
        out.append(
            f'  <joint name="{jname}" type="revolute">\n'
            f'    <parent link="{parents[i]}"/>\n    <child link="{child_body.link}"/>\n'
            f'    <origin xyz="{_v(origin)}" rpy="0 0 0"/>\n'
            f'    <axis xyz="{_v(_AXES[axis])}"/>\n'
            f'    <limit lower="{_f(lo)}" upper="{_f(hi)}" effort="{_f(arm.effort_limit[i])}"'
            f' velocity="{_f(arm.velocity_limit)}"/>\n'
            "  </joint>\n"
        )
    # jaw: fixed, massless, two finger boxes (open by half the stroke each side)
    last = bodies[-1]
    tip = np.array(last.start) + last.length * last.axis_vector
    finger_len = 0.04
    half_gap = 0.5 * arm.jaw_stroke + 0.005
    fingers = ""
    for side in (-1.0, 1.0):
        fingers += (
            "    <visual>\n"
            f'      <origin xyz="{_v((-finger_len / 2, side * half_gap, 0.0))}" rpy="0 0 0"/>\n'
            f'      <geometry><box size="{_v((finger_len, 0.006, 0.02))}"/></geometry>\n'
            '      <material name="jaw"/>\n'
            "    </visual>\n"
        )
    out.append(f'  <link name="jaw">\n{fingers}  </link>\n')
    out.append(
        '  <joint name="jaw_mount" type="fixed">\n'
        '    <parent link="link4"/>\n    <child link="jaw"/>\n'
        f'    <origin xyz="{_v(tip)}" rpy="0 0 0"/>\n'
        "  </joint>\n"
    )
    out.append("</robot>\n")
    return "".join(out)


def write_urdf(path: str | Path = URDF_PATH, params: UVMSParams | None = None) -> Path:
    """Write :func:`build_urdf` output to ``path`` (default ``sim/data/uvms.urdf``)."""
    p = Path(path)
    p.write_text(build_urdf(params), encoding="utf-8")
    return p


if __name__ == "__main__":
    print(write_urdf())
