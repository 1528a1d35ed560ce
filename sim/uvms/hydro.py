"""Hydrodynamic and hydrostatic terms of the UVMS (Fossen's notation, SI units).

Vehicle body, in the body frame at the body origin (the centre of buoyancy, CB), with the
relative velocity ν_r = ν − ν_c (ν_c = [Rᵀ v_c; 0], v_c the current in NED):

- added mass M_A = −diag(X_u̇, Y_v̇, Z_ẇ, K_ṗ, M_q̇, N_ṙ), which enters the inertia (the plant adds
  it to the base 6x6 block of the mass matrix) plus its Coriolis–centripetal term C_A(ν_r)ν_r
  and, for an accelerating current or a rotating vehicle in a current, M_A ν̇_c;
- damping τ_D = (D_L + D_NL(ν_r)) ν_r with the (negative) linear and quadratic derivatives;
- buoyancy B acting upward (−z NED) at r_B (gravity is left to Pinocchio).

Arm bodies (fixed housing and links 1-4), cylinders of diameter D and length L:

- added mass (strip theory, :func:`link_added_inertia`): m_a = ρ π D²/4 L at the centroid plus
  m_a L²/12 about the two cross axes, carried as extra inertia of a copy of the Pinocchio model
  ("dynamics model"), so it enters the mass matrix as Σ Jᵀ M_a J and its Coriolis-centripetal
  terms are exact and energy consistent. Limitation: Pinocchio's spatial inertia has a single
  scalar mass, so the translational added mass also acts along the link axis (the brief asked
  for the two cross-flow directions only). A uniform current does not change the force on an
  isotropic added mass; an accelerating current adds Σ J_cᵀ m_a v̇_c (:func:`added_mass_model`).
- cross-flow drag ½ ρ C_d D |v_n| v_n per unit length on the velocity normal to the axis,
  relative to the current, at three points per cylinder (:class:`LinkDrag`), handed to RNEA as
  external forces.

Buoyancy of the arm (``arm_buoyancy`` split over the links by volume) and of the body are
handled by :func:`buoyancy_model`: a copy of the kinematic tree whose "masses" are B_i / g at the
centres of buoyancy, so that Pinocchio's generalised gravity of that model is exactly (minus)
the generalised buoyancy force and its potential energy is (minus) the buoyancy potential.

Not modelled: Froude–Krylov (pressure-gradient) force of an accelerating current, axial drag
of the links, hydrodynamic interaction between the links and the body.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from sim.uvms.chain import force_cross
from sim.uvms.robot import ArmBody

# --------------------------------------------------------------------------------------------
# Vehicle body (body frame, Fossen)
# --------------------------------------------------------------------------------------------


def added_mass_matrix(coeffs: np.ndarray) -> np.ndarray:
    """M_A = −diag(X_u̇, Y_v̇, Z_ẇ, K_ṗ, M_q̇, N_ṙ), 6x6 (kg, kg m²) from the six (negative)
    derivatives ``coeffs``."""
    return np.diag(-np.asarray(coeffs, dtype=float))


def current_in_body(R: np.ndarray, v_c_ned: np.ndarray) -> np.ndarray:
    """Linear current velocity in the body frame, ν_c,1 = Rᵀ v_c (m/s); R body-to-NED."""
    return R.T @ v_c_ned


def added_mass_coriolis(m_a_diag, nu_r) -> np.ndarray:
    """C_A(ν_r) ν_r (N, N m) for a diagonal M_A = diag(m_a_diag); ``m_a_diag`` and ``nu_r``
    are six numbers each (arrays, lists or tuples).

    With h = M_A ν_r = [h₁; h₂]: C_A(ν_r) ν_r = [ω × h₁; v × h₁ + ω × h₂] (Fossen 2011, eq 6.43
    written as a spatial cross product). It is a lagged force on the left-hand side; the
    plant subtracts it. νᵀ C_A(ν) ν = 0, so it does no work. This is the spatial force cross
    product ν_r ×* h, computed by ``chain.force_cross`` (the one implementation: the RNEA and
    the compiled plant call it inside their kernels).
    """
    h = [m * x for m, x in zip(m_a_diag, nu_r, strict=True)]
    return _force_cross(nu_r, h)


# chain.force_cross interpreted, not compiled: called once per reference-plant step from
# Python, numba's dispatch (argument typing, boxing) costs more than its 18 multiplications
_force_cross = force_cross.py_func


def damping_wrench(d_lin: np.ndarray, d_quad: np.ndarray, nu_r: np.ndarray) -> np.ndarray:
    """Damping force τ_D = (D_L + D_NL |ν_r|) ν_r (N, N m) on the vehicle.

    ``d_lin`` = [X_u, Y_v, Z_w, K_p, M_q, N_r] (N s/m, N m s/rad) and ``d_quad`` =
    [X_uu, ..., N_rr] (N s²/m², N m s²/rad²) are Fossen's negative derivatives, so τ_D opposes
    the relative motion. (In Fossen's notation this is −D(ν_r) ν_r.)
    """
    return (d_lin + d_quad * np.abs(nu_r)) * nu_r


def lift_wrench(M_uw: float, N_uv: float, nu_r: np.ndarray) -> np.ndarray:
    """Viscous cross-flow lift moments of the frame (N m): M = M_uw u_r w_r, N = N_uv u_r v_r
    (``params.Lift``; the plant's hot path inlines the same two products)."""
    out = np.zeros(6)
    out[4] = M_uw * nu_r[0] * nu_r[2]
    out[5] = N_uv * nu_r[0] * nu_r[1]
    return out


def current_acceleration_term(
    m_a_diag: np.ndarray, omega: np.ndarray, nu_c1: np.ndarray, R: np.ndarray, a_c_ned: np.ndarray
) -> np.ndarray:
    """M_A ν̇_c (N, N m), the added-mass reaction to the current's acceleration seen in the body.

    ν̇_c = [−ω × ν_c,1 + Rᵀ v̇_c; 0] for a current v_c (NED, irrotational, uniform); ``omega``
    is the body angular velocity (rad/s), ``nu_c1`` = Rᵀ v_c (m/s), ``a_c_ned`` = v̇_c (m/s²).
    """
    w0, w1, w2 = omega
    c0, c1, c2 = nu_c1
    wxc = np.array([w1 * c2 - w2 * c1, w2 * c0 - w0 * c2, w0 * c1 - w1 * c0])
    out = np.zeros(6)
    out[:3] = m_a_diag[:3] * (R.T @ a_c_ned - wxc)
    return out


def buoyancy_wrench_body(B: float, r_B: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Buoyancy of magnitude B (N) acting upward (−z NED) at r_B (m, body frame), as a body
    wrench [f; r_B × f] (N, N m) at the body origin. f = Rᵀ [0, 0, −B]."""
    f = -B * R[2, :]
    return np.concatenate([f, np.cross(r_B, f)])


# --------------------------------------------------------------------------------------------
# Buoyancy via a "buoyancy model" (hydrostatics of all bodies)
# --------------------------------------------------------------------------------------------


def buoyancy_model(
    model: pin.Model,
    g: float,
    body_buoyancy: float,
    r_B: np.ndarray,
    bodies: list[ArmBody],
    body_joint: dict[str, int],
    arm_buoyancy: float,
) -> pin.Model:
    """A copy of ``model`` whose inertias are point "masses" B_i/g (kg) at the centres of
    buoyancy: the vehicle body's ``body_buoyancy`` (N) at r_B and ``arm_buoyancy`` (N) split
    over ``bodies`` by volume, at their centroids.

    For this model ``computeGeneralizedGravity`` returns g_B(q), so the generalised buoyancy
    force is +g_B(q), and −computePotentialEnergy is the buoyancy potential Σ B_i z_i (J).
    Gravity is [0, 0, g] (NED).
    """
    bm = model.copy()
    bm.gravity = pin.Motion(np.array([0.0, 0.0, g]), np.zeros(3))
    for j in range(bm.njoints):
        bm.inertias[j] = pin.Inertia.Zero()
    bm.inertias[1] = pin.Inertia(body_buoyancy / g, np.asarray(r_B, float), np.zeros((3, 3)))
    vol = sum(b.volume for b in bodies)
    for b, c in zip(bodies, _centroids_in_joint(model, bodies, body_joint), strict=True):
        share = arm_buoyancy * b.volume / vol
        j = body_joint[b.link]
        bm.inertias[j] = bm.inertias[j] + pin.Inertia(share / g, c, np.zeros((3, 3)))
    return bm


# --------------------------------------------------------------------------------------------
# Arm links
# --------------------------------------------------------------------------------------------


def cylinder_added_mass(rho: float, D: float, L: float) -> float:
    """Cross-flow added mass of a cylinder, m_a = ρ π D²/4 L (kg), strip theory (C_a = 1)."""
    return rho * np.pi * D * D / 4.0 * L


def cylinder_drag_gain(rho: float, C_d: float, D: float, L: float) -> float:
    """κ = ½ ρ C_d D L (kg/m): cross-flow drag f = −κ |v_n| v_n (N) on a length L (m)."""
    return 0.5 * rho * C_d * D * L


def link_added_inertia(body: ArmBody, rho: float, centroid: np.ndarray, axis: np.ndarray):
    """Added inertia of one arm cylinder as a Pinocchio inertia in its joint frame.

    Strip theory integrated along the link: the cross-flow added mass m_a = ρ π D²/4 L (kg) at
    the centroid and the rotational added inertia m_a L²/12 (kg m²) about the two cross axes.
    Pinocchio's spatial inertia has one scalar mass, so the translational added mass is applied
    in all three directions (also along the axis, where a short cylinder's end faces do carry
    some added mass); this is what lets CRBA/RNEA carry it exactly, with its Coriolis terms.
    """
    m_a = cylinder_added_mass(rho, body.diameter, body.length)
    i_cross = m_a * body.length**2 / 12.0
    a = np.asarray(axis, float)
    I_c = i_cross * (np.eye(3) - np.outer(a, a))
    return pin.Inertia(m_a, np.asarray(centroid, float), I_c)


def added_mass_model(model: pin.Model, bodies: list[ArmBody], body_joint, rho: float):
    """A copy of ``model`` whose inertias are only the arm links' added inertias (no gravity
    scaling). Its generalised gravity under a "gravity" equal to the current acceleration v̇_c
    gives −Σ J_cᵀ m_a v̇_c, the reaction of the links' added mass to an accelerating current."""
    am = model.copy()
    for j in range(am.njoints):
        am.inertias[j] = pin.Inertia.Zero()
    for b, (c, a) in zip(bodies, _geometry_in_joint(model, bodies, body_joint), strict=True):
        j = body_joint[b.link]
        am.inertias[j] = am.inertias[j] + link_added_inertia(b, rho, c, a)
    return am


def hydrostatic_model(
    model: pin.Model, bmodel: pin.Model, gravity: bool, buoyancy: bool, g: float
) -> pin.Model | None:
    """Weight minus buoyancy in one model: per joint the first mass moment Σ m_i c_i −
    Σ (B_i/g) c_B,i as a point "mass" (possibly negative), gravity [0, 0, g].

    Its generalised gravity is g(q) − g_B(q) and its potential energy the gravitational plus
    buoyancy potential (J). Returns None if a joint's net mass is numerically zero (then the
    lever is undefined and the caller must keep the two models apart).
    """
    hm = model.copy()
    hm.gravity = pin.Motion(np.array([0.0, 0.0, g]), np.zeros(3))
    for j in range(hm.njoints):
        m = 0.0
        mc = np.zeros(3)
        if gravity:
            m += model.inertias[j].mass
            mc += model.inertias[j].mass * model.inertias[j].lever
        if buoyancy:
            m -= bmodel.inertias[j].mass
            mc -= bmodel.inertias[j].mass * bmodel.inertias[j].lever
        if j == 0:
            hm.inertias[j] = pin.Inertia.Zero()
            continue
        if abs(m) < 1e-9:
            if np.linalg.norm(mc) > 1e-12:
                return None
            hm.inertias[j] = pin.Inertia.Zero()
        else:
            hm.inertias[j] = pin.Inertia(m, mc / m, np.zeros((3, 3)))
    return hm


def _geometry_in_joint(model: pin.Model, bodies: list[ArmBody], body_joint):
    """(centroid, unit axis) of each body in its parent joint's frame (handles fixed links)."""
    out = []
    for b in bodies:
        frame = model.frames[model.getFrameId(b.link)]
        assert frame.parentJoint == body_joint[b.link]
        out.append((frame.placement.act(b.centroid), frame.placement.rotation @ b.axis_vector))
    return out


def _centroids_in_joint(model: pin.Model, bodies: list[ArmBody], body_joint) -> list[np.ndarray]:
    return [c for c, _ in _geometry_in_joint(model, bodies, body_joint)]


# permutation of a local 6-vector [v; ω] so that the body axis becomes the first coordinate
# (cyclic, so right-handed): axis x -> (x, y, z), axis y -> (y, z, x), axis z -> (z, x, y)
_PERM = {0: (0, 1, 2), 1: (1, 2, 0), 2: (2, 0, 1)}


class LinkDrag:
    """Cross-flow drag of the arm's cylinders, ½ ρ C_d D |v_n| v_n per unit length, evaluated
    at N_POINTS points per cylinder (midpoint rule, L/N_POINTS each) on the velocity normal to
    its axis, relative to the current.

    Works in each body's joint frame on Pinocchio's local velocities ``data.v[j]`` (views). The
    normal velocities at all points are one linear map of the stacked local twists, and the
    local wrenches (at the joint origins) one linear map of the point forces, both precomputed;
    the wrenches are written into ``fext`` (views), which the plant hands to RNEA, so the
    generalised force Σ J_jᵀ f_j is computed in C++.
    """

    N_POINTS = 3

    def __init__(
        self,
        model: pin.Model,
        data: pin.Data,
        bodies: list[ArmBody],
        body_joint: dict[str, int],
        rho: float,
        drag_coefficient: float,
    ) -> None:
        n = len(bodies)
        P = self.N_POINTS
        self.n = n
        self.joints = [body_joint[b.link] for b in bodies]
        if len(set(self.joints)) != n:
            raise ValueError("LinkDrag needs one cylinder per joint")
        geo = _geometry_in_joint(model, bodies, body_joint)
        seg = 1.0 / P
        kappa = [
            cylinder_drag_gain(rho, drag_coefficient, b.diameter, b.length * seg) for b in bodies
        ]
        frac = (np.arange(P) + 0.5) * seg - 0.5
        self.kappa = np.repeat(kappa, P)  # (nP,), kg/m
        T = np.zeros((2, n * P, 6 * n))  # raw local twists -> normal velocity (y', z') at points
        Tc = np.zeros((2, n * P, 3 * n))  # local current -> its normal part at the points
        Tf = np.zeros((6 * n, 2, n * P))  # point forces (y', z') -> local wrench [f; m]
        for k, (b, (c, a)) in enumerate(zip(bodies, geo, strict=True)):
            ax = int(np.argmax(np.abs(a)))
            if not np.isclose(a[ax], 1.0):
                raise ValueError("link axes must be +x, +y or +z of their joint frame")
            i0, i1, i2 = _PERM[ax]
            c0, c1, c2 = c[i0], c[i1], c[i2]
            for p_ in range(P):
                s_ = b.length * frac[p_]
                row = k * P + p_
                # vny = v1' + w2' (c0' + s) − w0' c2'
                T[0, row, 6 * k + i1] += 1.0
                T[0, row, 6 * k + 3 + i2] += c0 + s_
                T[0, row, 6 * k + 3 + i0] += -c2
                # vnz = v2' + w0' c1' − w1' (c0' + s)
                T[1, row, 6 * k + i2] += 1.0
                T[1, row, 6 * k + 3 + i0] += c1
                T[1, row, 6 * k + 3 + i1] += -(c0 + s_)
                Tc[0, row, 3 * k + i1] = -1.0
                Tc[1, row, 3 * k + i2] = -1.0
                # wrench of the point force F' = (0, Fy, Fz) at c' + s e'
                Tf[6 * k + i1, 0, row] = 1.0
                Tf[6 * k + i2, 1, row] = 1.0
                Tf[6 * k + 3 + i0, 0, row] = -c2
                Tf[6 * k + 3 + i0, 1, row] = c1
                Tf[6 * k + 3 + i1, 1, row] = -(c0 + s_)
                Tf[6 * k + 3 + i2, 0, row] = c0 + s_
        self.T = T.reshape(2 * n * P, 6 * n)
        self.Tc = Tc.reshape(2 * n * P, 3 * n)
        self.Tf = -Tf.reshape(6 * n, 2 * n * P)  # force = −κ |v_n| v_n
        self._v = [data.v[j].vector for j in self.joints]
        self._R = [data.oMi[j].rotation for j in self.joints]
        self.fext = pin.StdVec_Force()
        for _ in range(model.njoints):
            self.fext.append(pin.Force.Zero())
        self._f = [self.fext[j].vector for j in self.joints]
        self.force_local = np.zeros((n, 6))
        """Last drag wrench on each body at its joint origin, joint frame [f; m] (N, N m)."""

    def compute(self, v_c: np.ndarray | None) -> pin.StdVec_Force:
        """Update and return ``fext`` from the current ``data.v`` (the caller has run
        forwardKinematics with v). ``v_c``: current in NED (m/s), or None for still water."""
        vn = self.T @ np.concatenate(self._v)
        if v_c is not None:
            u_local = np.matmul(v_c, np.array(self._R))  # rows R_jᵀ v_c
            vn += self.Tc @ u_local.ravel()
        vn2 = vn.reshape(2, -1)
        g = np.hypot(vn2[0], vn2[1])
        g *= self.kappa
        vn2 *= g
        local = self.force_local
        np.matmul(self.Tf, vn, out=local.reshape(-1))
        for k, f in enumerate(self._f):
            f[:] = local[k]
        return self.fext
