"""Coupled rigid-multibody plant of the full UVMS (vehicle + 4-joint arm) in water.

The robot is the generated URDF (:mod:`sim.uvms.robot`) on a Pinocchio free-flyer:

- configuration q (nq = 11): NED position of the CB (m), body-to-NED quaternion [x, y, z, w],
  four joint angles (rad);
- velocity v (nv = 10): body linear velocity [u, v, w] (m/s) and body angular velocity
  [p, q, r] (rad/s) — Fossen's ν, Pinocchio's free-flyer velocity in the local frame — then the
  four joint rates (rad/s).

World frame NED (z down): ``model.gravity`` = [0, 0, +g]. Equations of motion (Fossen, with the
relative velocity ν_r = ν − ν_c and the current given in NED):

    (M_RB(q) + M_A + Σ J_cᵀ A J_c) v̇ = τ_thrust + τ_joints + τ_ext − nle(q, v)
        − C_A(ν_r) ν_r + M_A ν̇_c + ρV Rᵀv̇_c + τ_D(ν_r) + g_B(q) + Q_arm(q, v)

M_RB and nle (Coriolis, centrifugal and gravity of every mass) come from Pinocchio's CRBA and
nonLinearEffects; M_A = −diag(X_u̇ .. N_ṙ) is added to the base 6x6 block; the terms of
:mod:`sim.uvms.hydro` give C_A, τ_D (linear + quadratic damping), the buoyancy g_B(q) of the
body and of each arm link, and Q_arm (the links' cross-flow drag and added-mass bias forces,
with their added inertia Σ J_cᵀ A J_c in the mass matrix).

Water density ρ (``rho``): buoyancy, the vehicle's added mass M_A, its linear and quadratic
damping and lift, and the arm's drag and added mass all scale with ρ/ρ_ref, the tables in
uvms.toml being at ρ_ref = ``environment.rho_water``.

Free surface: the vehicle body is a box of height h = ``robot.BODY_SIZE[2]`` about the CB. Its
submerged fraction s = clip((z + h/2)/h, 0, 1) (level attitude; ``submerged``) scales its
buoyancy, its added mass M_A (and C_A) and its damping, so a vehicle pushed up floats at the
surface with part of the hull out of the water (depth z < 0) instead of flying on. Left out,
named: the arm links keep their full buoyancy, drag and added mass (they hang below the hull),
wave-making and the potential-energy bookkeeping of the fading buoyancy (``potential_energy``
assumes a submerged hull).

Accelerating current: besides M_A ν̇_c, the Froude-Krylov force of a uniformly accelerating
current, ρV Rᵀv̇_c, acts on the body (V its displaced volume, B_body/g); the force of a spatial
gradient of the current is left out (the current is uniform).

Integration, chosen by measurement (``benchmarks/bench_plant_dynamics.py``): semi-implicit
(symplectic) Euler with one dynamics evaluation per step, v ← v + dt v̇(q, v), then
q ← integrate(q, dt v) (Pinocchio's exponential map, which keeps the quaternion unit). Measured
on the development machine: 22-25 µs per step in still water, 29 µs in a current (Pinocchio's
own calls are ~5 µs of that; the rest is Python/numpy call overhead, so RK2 costs 52 µs and RK4
105 µs per step: two and four evaluations). Over 10 s of a driven hover with the arm on a PD,
the Euler step at 1 ms stays within 1.8e-4 (m, rad) of an RK4 reference at 0.25 ms, RK2/RK4 at
1 ms within 7e-5: not worth 2-4x the cost in a closed loop budgeted at 50 µs per 1 kHz step.
The symplectic scheme keeps the energy error bounded (0.04 % of the kinetic energy over 10 s
without damping), conserves momentum to O(dt) (exactly in continuous time), and halving the step
changes a 60 s hover by 0.3 mm (tests/test_plant_physics.py).

Per step: ``crba`` and ``rnea`` on a "dynamics model" (rigid inertias plus the arm bodies'
added inertia, no gravity; RNEA with v̇ = 0 and the links' drag as external forces gives the
Coriolis/centrifugal terms minus Σ Jᵀ f_drag), one generalised-gravity call on a "hydrostatic
model" (weight minus buoyancy as point masses), the vehicle's Fossen terms in scalar Python,
and Pinocchio's sparse Cholesky of the total mass matrix.

Each joint carries the motors' reflected rotor inertia ``robot.JOINT_ARMATURE`` on the diagonal
of the mass matrix (Pinocchio's armature). The plant does not enforce joint position limits (the
URDF records them); joint torques are clipped to ``arm.effort_limit`` unless
``PlantOptions.clip_joint_torque`` is False.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from sim.state import Stateful
from sim.uvms import hydro
from sim.uvms.params import UVMSParams, load_params
from sim.uvms.robot import BODY_SIZE, JOINT_ARMATURE, arm_bodies, build_urdf, trim

ARM_JOINT_IDS = (2, 3, 4, 5)
"""Pinocchio joint ids of base_yaw, shoulder_pitch, elbow_pitch, wrist_roll."""


@dataclass(frozen=True)
class PlantOptions:
    """Switches for the physics terms (all on by default).

    ``gravity``: weight of all bodies. ``buoyancy``: buoyancy of the body and the arm links.
    ``damping``: every dissipative term (vehicle linear + quadratic damping and the links'
    cross-flow drag). ``added_mass``: every added-mass term (vehicle M_A, C_A, M_A ν̇_c and the
    links' added mass). ``arm_hydrodynamics``: the links' drag and added mass (buoyancy of the
    links stays with ``buoyancy``). ``water``: False removes all fluid effects (buoyancy,
    damping, added mass, arm hydrodynamics): a rigid multibody in vacuum.
    ``clip_joint_torque``: saturate joint torques at ``arm.effort_limit``.
    """

    gravity: bool = True
    buoyancy: bool = True
    damping: bool = True
    added_mass: bool = True
    arm_hydrodynamics: bool = True
    water: bool = True
    clip_joint_torque: bool = True

    @property
    def use_buoyancy(self) -> bool:
        return self.water and self.buoyancy

    @property
    def use_damping(self) -> bool:
        return self.water and self.damping

    @property
    def use_added_mass(self) -> bool:
        return self.water and self.added_mass

    @property
    def use_arm_drag(self) -> bool:
        return self.water and self.arm_hydrodynamics and self.damping

    @property
    def use_arm_added_mass(self) -> bool:
        return self.water and self.arm_hydrodynamics and self.added_mass


@dataclass
class HydroReport:
    """Fluid and hydrostatic forces applied in the last dynamics evaluation.

    ``vehicle_damping`` τ_D and ``vehicle_added_mass`` (−C_A(ν_r)ν_r + M_A ν̇_c): body-frame
    wrenches [X, Y, Z, K, M, N] (N, N m) at the CB, as 6-sequences (lists on the hot path).
    The arm bodies' drag wrenches are in ``UVMSPlant.drag.force_local`` (joint frames).
    """

    vehicle_damping: list[float] = field(default_factory=lambda: [0.0] * 6)
    vehicle_added_mass: list[float] = field(default_factory=lambda: [0.0] * 6)


class UVMSPlant(Stateful):
    """The coupled vehicle-manipulator plant. See the module docstring for states and model.

    ``UVMSPlant(params=None, options=PlantOptions(), rho=None)``: ``rho`` overrides
    ``environment.rho_water`` (kg/m³; pool scenarios use 1000). ``snapshot()``/``restore()``
    (`sim.state.Stateful`): the state q, v, the last step's v̇ and fluid forces, time.
    """

    STATE = ("q", "v", "vdot", "t", "submerged", "hydro_last", "last_joint_torque",
             "_last_current")  # fmt: skip

    def __init__(
        self,
        params: UVMSParams | None = None,
        options: PlantOptions | None = None,
        rho: float | None = None,
    ) -> None:
        self.params = params if params is not None else load_params()
        self.options = options if options is not None else PlantOptions()
        p = self.params
        self.g = p.environment.g
        self.rho = float(rho) if rho is not None else p.environment.rho_water
        opt = self.options

        self.urdf = build_urdf(p)
        model = pin.buildModelFromXML(self.urdf, pin.JointModelFreeFlyer())
        model.gravity = pin.Motion(
            np.array([0.0, 0.0, self.g if opt.gravity else 0.0]), np.zeros(3)
        )
        model.armature = np.concatenate([np.zeros(6), np.full(4, JOINT_ARMATURE)])
        self.model = model
        """Rigid-body model (gravity per options): gravity, energy, momentum."""
        self.data = model.createData()
        self._edata = model.createData()  # for energy/momentum/coupling queries
        self.nq, self.nv = model.nq, model.nv

        bodies = arm_bodies(p)
        self.bodies = bodies
        body_joint = {b.link: model.frames[model.getFrameId(b.link)].parentJoint for b in bodies}
        self.body_joint = body_joint

        # hydrostatics: buoyancy scaled by rho relative to the reference density
        rho_scale = self.rho / p.environment.rho_water
        self.body_buoyancy = p.vehicle.body_buoyancy * rho_scale
        self.arm_buoyancy = p.vehicle.arm_buoyancy * rho_scale
        self.r_B = np.array(trim(p).body_cb, dtype=float)  # the body's own CB (robot.trim)
        self.bmodel = hydro.buoyancy_model(
            model, self.g, self.body_buoyancy, self.r_B, bodies, body_joint, self.arm_buoyancy
        )
        self.bdata = self.bmodel.createData()

        # dynamics model: rigid inertias + the arm bodies' added inertia, no gravity
        dmodel = model.copy()
        dmodel.gravity = pin.Motion.Zero()
        self.amodel = hydro.added_mass_model(model, bodies, body_joint, self.rho)
        self.adata = self.amodel.createData()
        if opt.use_arm_added_mass:
            for j in range(dmodel.njoints):
                dmodel.inertias[j] = dmodel.inertias[j] + self.amodel.inertias[j]
        self.dmodel = dmodel
        self.ddata = dmodel.createData()
        self._cdata = dmodel.createData()

        # weight and buoyancy in one model when possible (one Pinocchio call per step)
        self.hmodel = hydro.hydrostatic_model(
            model, self.bmodel, opt.gravity, opt.use_buoyancy, self.g
        )
        self.hdata = self.hmodel.createData() if self.hmodel is not None else None
        self._hydrostatics = opt.gravity or opt.use_buoyancy

        # vehicle constants (Fossen): the tables hold values at environment.rho_water; added
        # mass, damping and lift all scale with the density like buoyancy does
        self.rho_scale = rho_scale
        self.M_A_diag = -p.vehicle.added_mass.as_array() * rho_scale
        self.M_A = np.diag(self.M_A_diag)
        self.D_lin = p.vehicle.linear_damping.as_array() * rho_scale
        self.D_quad = p.vehicle.quadratic_damping.as_array() * rho_scale
        self._ma = self.M_A_diag.tolist()
        self._dl = self.D_lin.tolist()
        self._dq = self.D_quad.tolist()
        self._lift_M_uw = p.vehicle.lift.M_uw * rho_scale
        self._lift_N_uv = p.vehicle.lift.N_uv * rho_scale
        # free surface: the body is a box of height hull_height about the CB (robot.BODY_SIZE)
        self.hull_height = float(BODY_SIZE[2])
        self.submerged = 1.0
        """Submerged fraction of the vehicle body in the last dynamics evaluation (0..1)."""
        # Froude-Krylov force of a uniformly accelerating current on the body: ρ V v̇_c
        self._displaced_mass = self.body_buoyancy / self.g
        self._base_diag = np.arange(6) * (self.nv + 1)  # flat indices of the base block diagonal

        self.drag = hydro.LinkDrag(
            dmodel, self.ddata, bodies, body_joint, self.rho, p.arm.drag_coefficient
        )
        self._no_fext = pin.StdVec_Force()
        for _ in range(dmodel.njoints):
            self._no_fext.append(pin.Force.Zero())
        self.effort_limit = np.array(p.arm.effort_limit, dtype=float)

        self._R = self.ddata.oMi[1].rotation  # view, body -> NED
        self._orientation_key: bytes | None = None  # `rotation`'s and `rpy`'s, for this q
        self._rotation = np.eye(3)
        self._rpy: np.ndarray | None = None
        self._v_rel = np.zeros(self.nv)
        self._coupling_cache = None
        self._M6 = self.ddata.M[:6, :6]  # view on the base block of the mass matrix
        self._neg_lim = -self.effort_limit
        self._clip = opt.clip_joint_torque
        self._arm_drag = opt.use_arm_drag
        self._arm_added_mass = opt.use_arm_added_mass
        self._veh_added_mass = opt.use_added_mass
        self._veh_damping = opt.use_damping
        self._rhs = np.zeros(self.nv)
        self._rhs6 = self._rhs[:6]
        self._rhs4 = self._rhs[6:]
        self._zero3 = np.zeros(3)
        self._zero10 = np.zeros(self.nv)
        self._last_current = (None, None)
        self.hydro_last = HydroReport()
        self.last_joint_torque = np.zeros(4)
        """Joint torques actually applied in the last step (after clipping), N m."""

        self.q = pin.neutral(model)
        self.v = np.zeros(self.nv)
        self.vdot = np.zeros(self.nv)
        """Generalised acceleration of the last step (v̇), SI."""
        self.t = 0.0

    # ----------------------------------------------------------------------------------------
    # state
    # ----------------------------------------------------------------------------------------

    def reset(
        self,
        position_ned=(0.0, 0.0, 0.0),
        rpy=(0.0, 0.0, 0.0),
        joint_angles=(0.0, 0.0, 0.0, 0.0),
        nu=None,
        joint_rates=None,
    ) -> None:
        """Set the state: CB position (m, NED), roll/pitch/yaw (rad, ZYX), joint angles (rad),
        body velocity ν (6, m/s and rad/s) and joint rates (rad/s); time back to 0."""
        q = np.zeros(self.nq)
        q[:3] = position_ned
        R = pin.rpy.rpyToMatrix(*[float(a) for a in rpy])
        q[3:7] = pin.Quaternion(R).coeffs()
        q[7:] = joint_angles
        self.q = q
        v = np.zeros(self.nv)
        if nu is not None:
            v[:6] = nu
        if joint_rates is not None:
            v[6:] = joint_rates
        self.v = v
        self.vdot = np.zeros(self.nv)
        self.t = 0.0

    @property
    def position_ned(self) -> np.ndarray:
        """CB position in NED, m."""
        return self.q[:3].copy()

    @property
    def depth(self) -> float:
        """Depth of the CB (NED z), m."""
        return float(self.q[2])

    @property
    def rotation(self) -> np.ndarray:
        """Body-to-NED rotation matrix (a new array). Pinocchio's, kept for the quaternion it
        was computed from: a control tick and its record read it four or five times a state
        (~2.6 µs a computation, ~0.5 µs to check the key), and `q` is public (assigned or
        changed in place by a restore, a test), so the key is the quaternion's bytes."""
        quat = self.q[3:7]
        key = quat.tobytes()
        if key != self._orientation_key:
            self._orientation_key = key
            self._rotation, self._rpy = self._orientation(quat)
        return self._rotation.copy()

    def _orientation(self, quat: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """(R, rpy or None: `rpy` computes it when asked) of the quaternion [x, y, z, w]."""
        return pin.Quaternion(quat).toRotationMatrix(), None

    @property
    def rpy(self) -> np.ndarray:
        """[roll φ, pitch θ, yaw ψ] (rad), ZYX convention (R = Rz(ψ) Ry(θ) Rx(φ)); a new
        array, kept for its quaternion as `rotation`."""
        R = self.rotation  # refreshed for this q (and `_rpy` with it, when computed at once)
        if self._rpy is None:
            self._rpy = pin.rpy.matrixToRpy(R)
        return self._rpy.copy()

    @property
    def nu(self) -> np.ndarray:
        """Body velocity ν = [u, v, w, p, q, r] (m/s, rad/s)."""
        return self.v[:6].copy()

    @property
    def joint_angles(self) -> np.ndarray:
        """Arm joint angles, rad."""
        return self.q[7:].copy()

    @property
    def joint_rates(self) -> np.ndarray:
        """Arm joint rates, rad/s."""
        return self.v[6:].copy()

    # ----------------------------------------------------------------------------------------
    # dynamics
    # ----------------------------------------------------------------------------------------

    def _assemble(self, q, v, v_c, a_c) -> None:
        """Fill ddata.M with the total mass matrix and self._rhs with every state-dependent
        generalised force (hydrostatics, fluid forces, Coriolis), for (q, v).

        ``v_c``/``a_c``: current velocity/acceleration in NED, or None when zero.
        """
        dmodel, ddata = self.dmodel, self.ddata
        opt = self.options
        rep = self.hydro_last
        pin.crba(dmodel, ddata, q)
        if self._arm_drag:
            if v_c is not None:
                # a uniform current is a translation: the links' velocities relative to the
                # water are those of the configuration moving with ν − Rᵀv_c
                R = pin.Quaternion(q[3:7]).toRotationMatrix()
                v_rel = self._v_rel
                v_rel[:] = v
                v_rel[:3] -= R.T @ v_c
                pin.forwardKinematics(dmodel, ddata, q, v_rel)
            else:
                pin.forwardKinematics(dmodel, ddata, q, v)
            fext = self.drag.compute(None)
        else:
            fext = self._no_fext
            if v_c is not None:
                pin.forwardKinematics(dmodel, ddata, q)
        # C(q, v) v of the rigid + added inertias, minus Σ Jᵀ f_drag
        tau_b = pin.rnea(dmodel, ddata, q, v, self._zero10, fext)
        rhs = self._rhs
        if self.hmodel is not None:
            # weight − buoyancy: rhs = −(tau_b + g(q) − g_B(q))
            np.add(tau_b, pin.computeGeneralizedGravity(self.hmodel, self.hdata, q), out=rhs)
            np.negative(rhs, out=rhs)
        else:
            np.negative(tau_b, out=rhs)
            if opt.gravity:
                rhs -= pin.computeGeneralizedGravity(self.model, self.data, q)
            if opt.use_buoyancy:
                rhs += pin.computeGeneralizedGravity(self.bmodel, self.bdata, q)
        if a_c is not None and self._arm_added_mass:
            self.amodel.gravity = pin.Motion(np.asarray(a_c, float), np.zeros(3))
            rhs -= pin.computeGeneralizedGravity(self.amodel, self.adata, q)
        # free surface: the body's buoyancy, added mass and damping scale with its submerged
        # fraction s (docs/model.md §7 "Free surface")
        s_sub = self.submerged_fraction(q)
        self.submerged = s_sub
        if s_sub < 1.0 and opt.use_buoyancy:
            R = pin.Quaternion(q[3:7]).toRotationMatrix()
            self._rhs6 -= (1.0 - s_sub) * hydro.buoyancy_wrench_body(
                self.body_buoyancy, self.r_B, R
            )
        if a_c is not None and opt.use_buoyancy:
            # Froude-Krylov: the pressure gradient accelerating the water acts on the displaced
            # volume, ρ V v̇_c (uniform current; a spatial gradient of the current is left out)
            # (v_c is set whenever a_c is, so the kinematics above updated self._R)
            self._rhs6[:3] += (s_sub * self._displaced_mass) * (self._R.T @ a_c)
        # vehicle body terms in the body frame (scalar fast path, Fossen)
        if not (self._veh_added_mass or self._veh_damping):
            return
        u, vv, w, p, qq, r = v[:6].tolist()
        if v_c is not None:
            nuc = (self._R.T @ v_c).tolist()
            u -= nuc[0]
            vv -= nuc[1]
            w -= nuc[2]
        if self._veh_added_mass:
            if s_sub < 1.0:
                self._M6 += s_sub * self.M_A
                m_a = [s_sub * m for m in self._ma]
            else:
                np.add(self._M6, self.M_A, out=self._M6)
                m_a = self._ma
            # −C_A(ν_r) ν_r
            tau_v = [-x for x in hydro.added_mass_coriolis(m_a, (u, vv, w, p, qq, r)).tolist()]
            if v_c is not None:
                # + M_A ν̇_c, ν̇_c = −ω × ν_c + Rᵀ v̇_c (hydro.current_acceleration_term)
                c0, c1, c2 = nuc
                a0 = -(qq * c2 - r * c1)
                a1 = -(r * c0 - p * c2)
                a2 = -(p * c1 - qq * c0)
                if a_c is not None:
                    b0, b1, b2 = (self._R.T @ a_c).tolist()
                    a0, a1, a2 = a0 + b0, a1 + b1, a2 + b2
                m0, m1, m2 = m_a[:3]
                tau_v[0] += m0 * a0
                tau_v[1] += m1 * a1
                tau_v[2] += m2 * a2
            rep.vehicle_added_mass = tau_v
        else:
            tau_v = [0.0] * 6
        if self._veh_damping:
            d0, d1, d2, d3, d4, d5 = self._dl
            e0, e1, e2, e3, e4, e5 = self._dq
            td = [
                (d0 + e0 * abs(u)) * u,
                (d1 + e1 * abs(vv)) * vv,
                (d2 + e2 * abs(w)) * w,
                (d3 + e3 * abs(p)) * p,
                (d4 + e4 * abs(qq)) * qq,
                (d5 + e5 * abs(r)) * r,
            ]
            # viscous cross-flow lift moments (params.Lift): M_uw u_r w_r, N_uv u_r v_r
            td[4] += self._lift_M_uw * u * w
            td[5] += self._lift_N_uv * u * vv
            if s_sub < 1.0:
                td = [s_sub * x for x in td]
            rep.vehicle_damping = td
            tau_v = [x + y for x, y in zip(tau_v, td, strict=True)]
        self._rhs6 += tau_v

    def accelerations(
        self,
        q: np.ndarray,
        v: np.ndarray,
        wrench_body=None,
        joint_torque=None,
        current_ned=None,
        external_wrench_body=None,
        current_accel_ned=None,
    ) -> np.ndarray:
        """Generalised acceleration v̇ (10,) at (q, v) for the given inputs (see :meth:`step`).
        Returns a new array."""
        v_c = None
        if current_ned is not None:
            v_c = np.asarray(current_ned, dtype=float)
            if not np.count_nonzero(v_c):
                v_c = None
        a_c = None
        if current_accel_ned is not None:
            a_c = np.asarray(current_accel_ned, dtype=float)
            if not np.count_nonzero(a_c):
                a_c = None
        if a_c is not None and v_c is None:
            v_c = self._zero3
        self._last_current = (v_c, a_c)
        self._assemble(q, v, v_c, a_c)
        if wrench_body is not None:
            self._rhs6 += wrench_body
        if external_wrench_body is not None:
            self._rhs6 += external_wrench_body
        if joint_torque is not None:
            if self._clip:
                tj = np.minimum(np.maximum(joint_torque, self._neg_lim), self.effort_limit)
            else:
                tj = joint_torque
            self._rhs4 += tj
            self.last_joint_torque = tj
        pin.cholesky.decompose(self.dmodel, self.ddata)
        return pin.cholesky.solve(self.dmodel, self.ddata, self._rhs)

    def step(
        self,
        dt: float,
        wrench_body=None,
        joint_torque=None,
        current_ned=None,
        external_wrench_body=None,
        current_accel_ned=None,
    ) -> None:
        """Advance the state by ``dt`` (s) with semi-implicit Euler.

        ``wrench_body`` (6,): thrust wrench [X, Y, Z, K, M, N] at the body origin, body frame
        (N, N m). ``joint_torque`` (4,): arm motor torques (N m). ``current_ned`` (3,): water
        current velocity in NED (m/s); ``current_accel_ned`` (3,) its acceleration (m/s²).
        ``external_wrench_body`` (6,): any other wrench at the body origin, body frame.
        """
        vdot = self.accelerations(
            self.q,
            self.v,
            wrench_body,
            joint_torque,
            current_ned,
            external_wrench_body,
            current_accel_ned,
        )
        self.vdot = vdot
        v = self.v
        v += dt * vdot
        self.q = pin.integrate(self.model, self.q, dt * v)
        self.t += dt

    # ----------------------------------------------------------------------------------------
    # diagnostics (not on the hot path)
    # ----------------------------------------------------------------------------------------

    def mass_matrix(self, q: np.ndarray | None = None) -> np.ndarray:
        """Total generalised inertia (10x10, SI) at q (default: the current state): rigid body
        + vehicle added mass M_A (base block) + the arm bodies' added inertia. Symmetric
        positive definite. Uses its own Pinocchio data."""
        q = self.q if q is None else np.asarray(q, dtype=float)
        M = pin.crba(self.dmodel, self._cdata, q).copy()
        if self.options.use_added_mass:
            M[:6, :6] += self.submerged_fraction(q) * self.M_A
        return M

    def submerged_fraction(self, q: np.ndarray | None = None) -> float:
        """Submerged fraction (0..1) of the vehicle body at q: 1 with the CB deeper than half
        the hull height, 0 with the whole hull above the surface (NED z < −h/2)."""
        z = float((self.q if q is None else q)[2])
        h = self.hull_height
        return min(1.0, max(0.0, (z + 0.5 * h) / h))

    def kinetic_energy(self) -> float:
        """½ vᵀ M_total(q) v (J): rigid body plus added-mass (fluid) kinetic energy."""
        M = self.mass_matrix(self.q)
        return 0.5 * float(self.v @ M @ self.v)

    def potential_energy(self) -> float:
        """Gravitational plus buoyancy potential (J), zero with all bodies at z = 0 (NED):
        −Σ m_i g z_i + Σ B_i z_i, with the switched-off terms left out."""
        e = 0.0
        if self.options.gravity:
            e += pin.computePotentialEnergy(self.model, self._edata, self.q)
        if self.options.use_buoyancy:
            e -= pin.computePotentialEnergy(self.bmodel, self.bdata, self.q)
        return float(e)

    def energy(self) -> float:
        """Total mechanical energy (J): kinetic (with added mass) + potential. Conserved when
        damping, thrust and joint torques are off and there is no current."""
        return self.kinetic_energy() + self.potential_energy()

    def momentum_world(self) -> np.ndarray:
        """Total rigid-body momentum of vehicle + arm, NED: [linear (kg m/s), angular about
        the NED origin (kg m²/s)]. The fluid's momentum is not included."""
        d = self._edata
        h = pin.computeCentroidalMomentum(self.model, d, self.q, self.v)
        c = d.com[0]
        lin = h.linear.copy()
        return np.concatenate([lin, h.angular + np.cross(c, lin)])

    def buoyancy_wrench_body(self) -> np.ndarray:
        """Buoyancy of the vehicle body alone at r_B, body-frame wrench (N, N m)."""
        return hydro.buoyancy_wrench_body(self.body_buoyancy, self.r_B, self.rotation)

    @property
    def hydro_wrench_last(self) -> np.ndarray:
        """Hydrodynamic wrench on the vehicle body in the last step (body frame, N, N m):
        damping + added-mass Coriolis/current terms. Buoyancy: :meth:`buoyancy_wrench_body`;
        the arm's fluid forces: ``hydro_last`` and :meth:`coupling_wrench_on_vehicle`."""
        return np.asarray(self.hydro_last.vehicle_damping, float) + np.asarray(
            self.hydro_last.vehicle_added_mass, float
        )

    def coupling_wrench_on_vehicle(self) -> np.ndarray:
        """Wrench (body frame, at the CB, [X, Y, Z, K, M, N] in N and N m) that the moving arm
        (links 1-4) exerts on the vehicle through the base_yaw joint, at the current state and
        the last step's acceleration.

        RNEA of the dynamics model (rigid + added inertia) with the last v̇, and as external
        forces the links' drag, weight and buoyancy, gives the reaction f₂ transmitted to the
        arm through joint 2; the arm pushes on the vehicle with −f₂.
        """
        dm, cd = self.dmodel, self._cdata
        q, v, a = self.q, self.v, self.vdot
        opt = self.options
        v_c, _ = self._last_current
        if self._coupling_cache is None:  # constant geometry, built on first use
            fx = pin.StdVec_Force()
            for _ in range(dm.njoints):
                fx.append(pin.Force.Zero())
            vol = np.array([b.volume for b in self.bodies])
            B = self.arm_buoyancy * vol / vol.sum()
            geo = hydro._geometry_in_joint(dm, self.bodies, self.body_joint)
            arm = [k for k, b in enumerate(self.bodies) if self.body_joint[b.link] in ARM_JOINT_IDS]
            joints = [self.body_joint[self.bodies[k].link] for k in arm]
            if len(set(joints)) != len(joints):
                raise ValueError("coupling_wrench_on_vehicle: one body per arm joint expected")
            # weight − buoyancy of each arm link (N, along NED z), at its centroid
            fz = np.zeros(len(arm))
            if opt.gravity:
                fz += [self.bodies[k].mass * self.g for k in arm]
            if opt.use_buoyancy:
                fz -= B[arm]
            # gravity acts at the rigid CoM of the link, which is its centroid here
            centroids = np.array([geo[k][0] for k in arm])  # (n, 3), joint frames
            self._coupling_cache = (fx, arm, joints, fz, centroids)
        fext, arm, joints, fz, c = self._coupling_cache
        pin.forwardKinematics(dm, cd, q, v)
        if opt.use_arm_drag:
            pin.forwardKinematics(dm, self.ddata, q, v)
            self.drag.compute(v_c)
        # the field force in each link's joint frame: Rᵀ (0, 0, fz) = fz · (row 2 of R); all
        # links at once, [f; c × f] written out (np.cross costs more than the work here)
        f = fz[:, None] * np.array([cd.oMi[j].rotation[2] for j in joints])
        w = np.empty((len(arm), 6))
        w[:, :3] = f
        w[:, 3] = c[:, 1] * f[:, 2] - c[:, 2] * f[:, 1]
        w[:, 4] = c[:, 2] * f[:, 0] - c[:, 0] * f[:, 2]
        w[:, 5] = c[:, 0] * f[:, 1] - c[:, 1] * f[:, 0]
        if opt.use_arm_drag:
            w += self.drag.force_local[arm]
        for i, j in enumerate(joints):
            fext[j] = pin.Force(w[i])
        pin.rnea(dm, cd, q, v, a, fext)
        j2 = ARM_JOINT_IDS[0]
        return -cd.liMi[j2].act(cd.f[j2]).vector.copy()
