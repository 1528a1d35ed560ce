"""The UVMS plant compiled: the same equations as plant.py, one numba kernel per step or run of
steps, with the thrusters' first-order lag inside it.

``FastUVMSPlant`` is a ``UVMSPlant`` whose ``step`` (the 1 kHz hot path) runs ``accelerations``
below instead of Pinocchio's calls and the Python glue: the rigid-body terms come from
chain.py (CRBA, RNEA with the links' drag as external forces, generalised gravity of the
hydrostatic point masses), the fluid terms mirror ``UVMSPlant._assemble`` term by term (same
order of operations where it matters), and the integration is the same semi-implicit Euler
with Pinocchio's exponential map. Everything else (diagnostics, energy, momentum, the coupling
wrench, the models the controllers use) is inherited and stays on Pinocchio. ``advance`` runs
n steps of thruster lag + plant in one call, for the closed loop between its control ticks;
``advance_arm`` the same with the arm servo's ticks inside (arm_kernel.py).

Mirrors (keep in step when they change): ``UVMSPlant._assemble``, ``UVMSPlant.accelerations``,
``UVMSPlant.step``, ``hydro.LinkDrag.compute`` (with v_c None), ``hydro.buoyancy_wrench_body``,
``ThrusterBank.step``. tests/test_fast_plant.py holds the two against each other (1e-9 on the
accelerations at random states and inputs, and the closed loop on every shipped scenario).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

from sim.uvms import chain as C
from sim.uvms.arm_kernel import servo_tick
from sim.uvms.params import UVMSParams
from sim.uvms.plant import PlantOptions, UVMSPlant


class PlantArrays(NamedTuple):
    """Everything the compiled step needs, as arrays and floats (built by ``FastUVMSPlant``)."""

    chain: C.Chain  # the dynamics model: rigid + the arm's added inertia, no gravity
    h_mass: np.ndarray  # (nb,) weight − buoyancy as point masses, kg
    h_moment: np.ndarray  # (nb, 3) their first moments in the body frames, kg m
    a_mass: np.ndarray  # (nb,) the links' added masses, kg (accelerating current)
    a_moment: np.ndarray  # (nb, 3) kg m
    g: float  # m/s²
    # the links' drag maps (hydro.LinkDrag T, Tf) in compressed rows (``C.sparse_rows``):
    # each point sees one body's twist, each body sums its own points' forces
    drag_T_ptr: np.ndarray  # (2 nP + 1,) T (2 nP, 6 nb): body twists -> normal velocities
    drag_T_idx: np.ndarray
    drag_T_val: np.ndarray
    drag_Tf_ptr: np.ndarray  # (6 nb + 1,) Tf (6 nb, 2 nP): point forces -> body wrenches
    drag_Tf_idx: np.ndarray
    drag_Tf_val: np.ndarray
    drag_kappa: np.ndarray  # (nP,) kg/m
    ma: np.ndarray  # (6,) M_A diagonal, kg, kg m²
    dl: np.ndarray  # (6,) linear damping (negative)
    dq: np.ndarray  # (6,) quadratic damping (negative)
    lift_M_uw: float
    lift_N_uv: float
    hull_height: float  # m
    body_buoyancy: float  # N
    r_B: np.ndarray  # (3,) m
    displaced_mass: float  # kg
    effort_limit: np.ndarray  # (4,) N m
    flags: np.ndarray  # (7,) bool: see _FLAGS


@nb.njit(cache=True)
def unpack(flat: tuple) -> PlantArrays:
    """The ``PlantArrays`` of ``flat`` = (*chain, *the other fields): the kernels take the flat
    tuple, which numba's dispatcher types four times faster than nested named tuples."""
    ch = C.Chain(flat[0], flat[1], flat[2], flat[3], flat[4])
    return PlantArrays(
        ch, flat[5], flat[6], flat[7], flat[8], flat[9], flat[10], flat[11], flat[12],
        flat[13], flat[14], flat[15], flat[16], flat[17], flat[18], flat[19], flat[20],
        flat[21], flat[22], flat[23], flat[24], flat[25], flat[26], flat[27],
    )  # fmt: skip


def flatten(pa: PlantArrays) -> tuple:
    """The flat tuple ``unpack`` reads."""
    return (*pa.chain, *pa[1:])


_FLAGS = ("arm_drag", "arm_added_mass", "veh_added_mass", "veh_damping", "buoyancy", "clip", "h")
ARM_DRAG, ARM_ADDED, VEH_ADDED, VEH_DAMP, BUOY, CLIP, HYDROSTATIC = range(7)


@nb.njit(cache=True)
def work_for(pa: PlantArrays) -> C.Work:
    """A workspace (chain.py ``Work``) for this plant's dynamics."""
    return C.make_work(pa.chain.axis.shape[0], pa.drag_kappa.shape[0])


@nb.njit(cache=True)
def link_drag_into(pa: PlantArrays, w: C.Work, v: np.ndarray, v_c: np.ndarray, has_vc: bool):
    """The links' drag (``hydro.LinkDrag.compute``) as forces on the bodies, in their frames,
    into ``w.fext`` (nb, 6), at the placements in ``w`` (``C.placements_into`` first): the
    normal velocities at the drag points of the body twists relative to the current v_c
    (NED), each point's quadratic drag, summed back onto its body."""
    ch = pa.chain
    R = w.oR[0]
    v_rel = w.vr
    v_rel[:] = v
    if has_vc:
        for i in range(3):
            v_rel[i] -= R[0, i] * v_c[0] + R[1, i] * v_c[1] + R[2, i] * v_c[2]
    C.body_velocities_into(ch, w.liR, w.lip, v_rel, w.vb)
    vn = w.vn
    C.sparse_mv_into(pa.drag_T_ptr, pa.drag_T_idx, pa.drag_T_val, w.vb.reshape(w.vb.size), vn)
    nP = pa.drag_kappa.shape[0]
    for k in range(nP):
        gk = math.hypot(vn[k], vn[nP + k]) * pa.drag_kappa[k]
        vn[k] *= gk
        vn[nP + k] *= gk
    fext = w.fext
    C.sparse_mv_into(pa.drag_Tf_ptr, pa.drag_Tf_idx, pa.drag_Tf_val, vn, fext.reshape(fext.size))


@nb.njit(cache=True)
def _coupling(
    pa: PlantArrays, w: C.Work, q: np.ndarray, v: np.ndarray, a: np.ndarray, v_c: np.ndarray,
    fz: np.ndarray, centroid: np.ndarray, out: np.ndarray,
) -> None:  # fmt: skip
    """``coupling_flat`` on a workspace ``w``."""
    ch = pa.chain
    n = ch.axis.shape[0]
    C.placements_into(ch, q, w)
    fext = w.fext
    if pa.flags[ARM_DRAG]:
        link_drag_into(pa, w, v, v_c, v_c[0] != 0.0 or v_c[1] != 0.0 or v_c[2] != 0.0)
    else:
        fext[:] = 0.0
    fext[0, :] = 0.0  # the arm's forces only
    for k in range(1, n):
        Rk = w.oR[k]
        f0, f1, f2 = fz[k - 1] * Rk[2, 0], fz[k - 1] * Rk[2, 1], fz[k - 1] * Rk[2, 2]
        c = centroid[k - 1]
        fext[k, 0] += f0
        fext[k, 1] += f1
        fext[k, 2] += f2
        fext[k, 3] += c[1] * f2 - c[2] * f1
        fext[k, 4] += c[2] * f0 - c[0] * f2
        fext[k, 5] += c[0] * f1 - c[1] * f0
    g0 = w.s3[3]
    g0[:] = 0.0
    C.rnea_into(ch, w.liR, w.lip, v, a, g0, fext, w)
    out[:] = 0.0
    C.force_act(w.liR[1], w.lip[1], w.f[1], out)
    for i in range(6):
        out[i] = -out[i]


@nb.njit(cache=True)
def coupling_flat(
    flat: tuple, q: np.ndarray, v: np.ndarray, a: np.ndarray, v_c: np.ndarray,
    fz: np.ndarray, centroid: np.ndarray, out: np.ndarray,
) -> None:  # fmt: skip
    """``UVMSPlant.coupling_wrench_on_vehicle`` compiled, into ``out`` (6,): the RNEA of the
    dynamics model at (q, v, a = the last v̇) with the arm links' drag (in the current v_c,
    NED; zeros for none) and their weight − buoyancy ``fz`` (N along NED z, per arm body, at
    ``centroid`` (nb − 1, 3) in the body frames) as external forces; the vehicle feels minus
    the force that body 1 (base_yaw) receives from it, in the vehicle's frame."""
    pa = unpack(flat)
    _coupling(pa, work_for(pa), q, v, a, v_c, fz, centroid, out)


@nb.njit(cache=True)
def coupling_many(
    flat: tuple, q: np.ndarray, v: np.ndarray, a: np.ndarray, v_c: np.ndarray,
    fz: np.ndarray, centroid: np.ndarray, out: np.ndarray,
) -> None:  # fmt: skip
    """``coupling_flat`` for each row of the (B, ...) arrays (B plants of one parameter set)
    into ``out`` (B, 6): the same numbers as B calls of it."""
    pa = unpack(flat)
    w = work_for(pa)
    for b in range(q.shape[0]):
        _coupling(pa, w, q[b], v[b], a[b], v_c[b], fz, centroid, out[b])


@nb.njit(cache=True)
def accelerations_into(
    pa: PlantArrays,
    w: C.Work,
    q: np.ndarray,
    v: np.ndarray,
    wrench: np.ndarray,
    joint_torque: np.ndarray,
    v_c: np.ndarray,
    a_c: np.ndarray,
    ext: np.ndarray,
    damping_out: np.ndarray,
    added_out: np.ndarray,
    tj_out: np.ndarray,
) -> float:
    """v̇ into ``w.a`` at (q, v) for the thrust wrench, joint torques, current v_c and its
    acceleration a_c (NED; zeros for none) and the external wrench: ``UVMSPlant``'s
    ``accelerations``; returns the submerged fraction. Writes the vehicle's damping and
    added-mass wrenches and the applied (clipped) joint torques into the ``*_out`` arrays
    (zeros when those terms are off). Allocates nothing: every array is ``w``'s."""
    ch = pa.chain
    fl = pa.flags
    nv = v.shape[0]
    has_vc = v_c[0] != 0.0 or v_c[1] != 0.0 or v_c[2] != 0.0
    has_ac = a_c[0] != 0.0 or a_c[1] != 0.0 or a_c[2] != 0.0
    C.placements_into(ch, q, w)
    liR, lip = w.liR, w.lip
    R = w.oR[0]
    C.crba_into(ch, liR, lip, w)
    M = w.M
    fext = w.fext
    if fl[ARM_DRAG]:
        link_drag_into(pa, w, v, v_c, has_vc)
    else:
        fext[:] = 0.0
    # the hydrostatic point masses' generalised gravity g(q) (and the links' added masses'
    # under the current's acceleration) as forces on the bodies: the RNEA's one backward pass
    # then gives C(q, v) v + g(q) − Jᵀ f_drag
    s3 = w.s3[3]
    s3[:] = 0.0
    s3[2] = pa.g
    C.point_mass_forces_into(w.oR, pa.h_mass, pa.h_moment, s3, fext)
    if has_ac and fl[ARM_ADDED]:
        C.point_mass_forces_into(w.oR, pa.a_mass, pa.a_moment, a_c, fext)
    s3[2] = 0.0
    C.rnea_into(ch, liR, lip, v, w.zv, s3, fext, w)
    rhs, tau_b = w.rhs, w.tau
    for i in range(nv):
        rhs[i] = -tau_b[i]
    h = pa.hull_height
    s_sub = min(1.0, max(0.0, (q[2] + 0.5 * h) / h))
    if s_sub < 1.0 and fl[BUOY]:
        f0, f1, f2 = (
            -pa.body_buoyancy * R[2, 0],
            -pa.body_buoyancy * R[2, 1],
            -pa.body_buoyancy * R[2, 2],
        )
        rb = pa.r_B
        k = 1.0 - s_sub
        rhs[0] -= k * f0
        rhs[1] -= k * f1
        rhs[2] -= k * f2
        rhs[3] -= k * (rb[1] * f2 - rb[2] * f1)
        rhs[4] -= k * (rb[2] * f0 - rb[0] * f2)
        rhs[5] -= k * (rb[0] * f1 - rb[1] * f0)
    b0 = b1 = b2 = 0.0
    if has_ac:
        b0 = R[0, 0] * a_c[0] + R[1, 0] * a_c[1] + R[2, 0] * a_c[2]
        b1 = R[0, 1] * a_c[0] + R[1, 1] * a_c[1] + R[2, 1] * a_c[2]
        b2 = R[0, 2] * a_c[0] + R[1, 2] * a_c[1] + R[2, 2] * a_c[2]
        if fl[BUOY]:
            dmass = s_sub * pa.displaced_mass
            rhs[0] += dmass * b0
            rhs[1] += dmass * b1
            rhs[2] += dmass * b2
    u, vv, ww, p, qq, r = v[0], v[1], v[2], v[3], v[4], v[5]
    c0 = c1 = c2 = 0.0
    if has_vc:
        c0 = R[0, 0] * v_c[0] + R[1, 0] * v_c[1] + R[2, 0] * v_c[2]
        c1 = R[0, 1] * v_c[0] + R[1, 1] * v_c[1] + R[2, 1] * v_c[2]
        c2 = R[0, 2] * v_c[0] + R[1, 2] * v_c[1] + R[2, 2] * v_c[2]
        u -= c0
        vv -= c1
        ww -= c2
    tv = added_out
    tv[:] = 0.0
    if fl[VEH_ADDED]:
        ma = pa.ma
        if s_sub < 1.0:
            for i in range(6):
                M[i, i] += s_sub * ma[i]
            m0, m1, m2, m3, m4, m5 = (
                s_sub * ma[0], s_sub * ma[1], s_sub * ma[2],
                s_sub * ma[3], s_sub * ma[4], s_sub * ma[5],
            )  # fmt: skip
        else:
            for i in range(6):
                M[i, i] += ma[i]
            m0, m1, m2, m3, m4, m5 = ma[0], ma[1], ma[2], ma[3], ma[4], ma[5]
        # −C_A(ν_r) ν_r = −ν_r ×* h, h = M_A ν_r (hydro.added_mass_coriolis)
        nu_r, hm = w.s6[0], w.s6[1]
        nu_r[0], nu_r[1], nu_r[2], nu_r[3], nu_r[4], nu_r[5] = u, vv, ww, p, qq, r
        hm[0], hm[1], hm[2] = m0 * u, m1 * vv, m2 * ww
        hm[3], hm[4], hm[5] = m3 * p, m4 * qq, m5 * r
        C.force_cross_into(nu_r, hm, tv)
        for i in range(6):
            tv[i] = -tv[i]
        if has_vc or has_ac:  # the reference takes v_c = 0 when only a_c is given
            a0 = -(qq * c2 - r * c1)
            a1 = -(r * c0 - p * c2)
            a2 = -(p * c1 - qq * c0)
            if has_ac:
                a0, a1, a2 = a0 + b0, a1 + b1, a2 + b2
            tv[0] += m0 * a0
            tv[1] += m1 * a1
            tv[2] += m2 * a2
    td = damping_out
    td[:] = 0.0
    if fl[VEH_DAMP]:
        dl, dq = pa.dl, pa.dq
        td[0] = (dl[0] + dq[0] * abs(u)) * u
        td[1] = (dl[1] + dq[1] * abs(vv)) * vv
        td[2] = (dl[2] + dq[2] * abs(ww)) * ww
        td[3] = (dl[3] + dq[3] * abs(p)) * p
        td[4] = (dl[4] + dq[4] * abs(qq)) * qq
        td[5] = (dl[5] + dq[5] * abs(r)) * r
        td[4] += pa.lift_M_uw * u * ww
        td[5] += pa.lift_N_uv * u * vv
        if s_sub < 1.0:
            for i in range(6):
                td[i] *= s_sub
    if fl[VEH_DAMP]:
        for i in range(6):
            rhs[i] += tv[i] + td[i]
    elif fl[VEH_ADDED]:
        for i in range(6):
            rhs[i] += tv[i]
    for i in range(6):
        rhs[i] += wrench[i]
    for i in range(6):
        rhs[i] += ext[i]
    lim = pa.effort_limit
    for i in range(joint_torque.shape[0]):
        t = joint_torque[i]
        if fl[CLIP]:
            t = min(max(t, -lim[i]), lim[i])
        tj_out[i] = t
        rhs[6 + i] += t
    C.cholesky_solve_into(M, rhs, w.L, w.y, w.a)
    return s_sub


@nb.njit(cache=True)
def accelerations(
    pa: PlantArrays, q, v, wrench, joint_torque, v_c, a_c, ext, damping_out, added_out, tj_out
) -> tuple[np.ndarray, float]:
    """(v̇, submerged fraction): ``accelerations_into`` on a workspace of its own."""
    w = work_for(pa)
    s_sub = accelerations_into(
        pa, w, q, v, wrench, joint_torque, v_c, a_c, ext, damping_out, added_out, tj_out
    )
    return w.a, s_sub


@nb.njit(cache=True)
def accelerations_flat(
    flat: tuple, q, v, wrench, joint_torque, v_c, a_c, ext, d_out, a_out, tj_out
):
    """``accelerations`` on the flat tuple (the Python-callable entry)."""
    return accelerations(
        unpack(flat), q, v, wrench, joint_torque, v_c, a_c, ext, d_out, a_out, tj_out
    )


@nb.njit(cache=True)
def _advance(
    pa: PlantArrays,
    w: C.Work,
    n_steps: int,
    dt: float,
    q: np.ndarray,
    v: np.ndarray,
    vdot: np.ndarray,
    thrust: np.ndarray,
    command: np.ndarray,
    B: np.ndarray,
    lag_gain: float,
    wrench: np.ndarray,
    joint_torque: np.ndarray,
    v_c: np.ndarray,
    a_c: np.ndarray,
    ext: np.ndarray,
    damping_out: np.ndarray,
    added_out: np.ndarray,
    tj_out: np.ndarray,
) -> float:
    """``n_steps`` of thruster lag (``ThrusterBank.step``: thrust, wrench = B thrust) and the
    plant's semi-implicit Euler step, inputs held; q, v, v̇, thrust, wrench updated in place
    (``w`` the workspace). Returns the submerged fraction of the last dynamics evaluation.
    ``lag_gain`` ≤ 0: no thruster step (``wrench`` is applied as given)."""
    s_sub = 1.0
    nt = thrust.shape[0]
    dv = w.dv
    for _ in range(n_steps):
        if lag_gain > 0.0:
            for i in range(nt):
                thrust[i] += (command[i] - thrust[i]) * lag_gain
            for r in range(6):
                acc = 0.0
                for i in range(nt):
                    acc += B[r, i] * thrust[i]
                wrench[r] = acc
        s_sub = accelerations_into(
            pa, w, q, v, wrench, joint_torque, v_c, a_c, ext, damping_out, added_out, tj_out
        )
        a = w.a
        vdot[:] = a
        for i in range(v.shape[0]):
            v[i] += dt * a[i]
        for i in range(v.shape[0]):
            dv[i] = dt * v[i]
        C.integrate_into(q, dv, w.qn, w)
        q[:] = w.qn
    return s_sub


@nb.njit(cache=True)
def advance(
    flat: tuple, n_steps: int, dt: float, q, v, vdot, thrust, command, B, lag_gain: float,
    wrench, joint_torque, v_c, a_c, ext, damping_out, added_out, tj_out,
) -> float:  # fmt: skip
    """``_advance`` on the flat tuple (the Python-callable entry for one plant)."""
    pa = unpack(flat)
    return _advance(
        pa, work_for(pa), n_steps, dt, q, v, vdot, thrust, command, B, lag_gain, wrench,
        joint_torque, v_c, a_c, ext, damping_out, added_out, tj_out,
    )  # fmt: skip


@nb.njit(cache=True)
def advance_many(
    flat: tuple, n_steps: int, dt: float, q, v, vdot, thrust, command, B, lag_gain: float,
    wrench, joint_torque, v_c, a_c, ext, damping_out, added_out, tj_out, s_sub_out,
) -> None:  # fmt: skip
    """``_advance`` for each row of the (P, ...) arrays: P plants of one parameter set, each
    row updated in place as ``advance`` updates one plant; ``s_sub_out`` (P,) their submerged
    fractions."""
    pa = unpack(flat)
    w = work_for(pa)
    for b in range(q.shape[0]):
        s_sub_out[b] = _advance(
            pa, w, n_steps, dt, q[b], v[b], vdot[b], thrust[b], command[b], B, lag_gain,
            wrench[b], joint_torque[b], v_c[b], a_c[b], ext[b], damping_out[b], added_out[b],
            tj_out[b],
        )  # fmt: skip


@nb.njit(cache=True)
def advance_arm(
    flat: tuple, n_steps: int, dt: float, q, v, vdot, thrust, command, B, lag_gain: float,
    wrench, joint_torque, v_c, a_c, ext, damping_out, added_out, tj_out,
    k0: int, first: int, arm_every: int, arm_state, arm_par, bias, inertia, torque, S_out,
) -> float:  # fmt: skip
    """``advance`` with the arm servo inside (arm_kernel.py): at each step k0 + i, i ≥
    ``first``, that is a multiple of ``arm_every`` the servo ticks first (``torque``,
    ``S_out`` and ``arm_state`` updated, ``joint_torque`` set to ``torque``), then the step
    runs with it, as the closed loop's ``_servo`` before each plant step does (``first`` = 1:
    step k0's tick was run already)."""
    pa = unpack(flat)
    w = work_for(pa)
    s_sub = 1.0
    for i in range(n_steps):
        if i >= first and (k0 + i) % arm_every == 0:
            servo_tick(arm_state, arm_par, q, v, bias, inertia, torque, S_out)
            joint_torque[:] = torque
        s_sub = _advance(  # np.int64(1), not 1: a literal 1 compiles a second _advance
            pa, w, np.int64(1), dt, q, v, vdot, thrust, command, B, lag_gain, wrench,
            joint_torque, v_c, a_c, ext, damping_out, added_out, tj_out,
        )  # fmt: skip
    return s_sub


_Z3 = np.zeros(3)
_Z6 = np.zeros(6)
_Z4 = np.zeros(4)


def _vec(x, zero: np.ndarray) -> np.ndarray:
    return zero if x is None else np.asarray(x, dtype=float)


class FastUVMSPlant(UVMSPlant):
    """``UVMSPlant`` with the compiled step (see the module docstring); same constructor."""

    def __init__(
        self,
        params: UVMSParams | None = None,
        options: PlantOptions | None = None,
        rho: float | None = None,
    ) -> None:
        super().__init__(params, options, rho)
        opt = self.options
        nb_ = self.dmodel.njoints - 1
        if self.hmodel is not None:
            hm = self.hmodel
            h_mass = np.array([hm.inertias[j].mass for j in range(1, nb_ + 1)])
            h_moment = np.array(
                [hm.inertias[j].mass * hm.inertias[j].lever for j in range(1, nb_ + 1)]
            )
        else:  # weight and buoyancy kept apart by the reference: the same sum of first moments
            h_mass = np.zeros(nb_)
            h_moment = np.zeros((nb_, 3))
            for j in range(1, nb_ + 1):
                if opt.gravity:
                    ri = self.model.inertias[j]
                    h_mass[j - 1] += ri.mass
                    h_moment[j - 1] += ri.mass * ri.lever
                if opt.use_buoyancy:
                    bi = self.bmodel.inertias[j]
                    h_mass[j - 1] -= bi.mass
                    h_moment[j - 1] -= bi.mass * bi.lever
        am = self.amodel
        a_mass = np.array([am.inertias[j].mass for j in range(1, nb_ + 1)])
        a_moment = np.array([am.inertias[j].mass * am.inertias[j].lever for j in range(1, nb_ + 1)])
        drag = self.drag
        if drag.joints != list(range(1, nb_ + 1)):
            raise ValueError("FastUVMSPlant: one drag body per joint, in joint order, expected")
        flags = np.zeros(len(_FLAGS), dtype=np.bool_)
        flags[ARM_DRAG] = self._arm_drag
        flags[ARM_ADDED] = self._arm_added_mass
        flags[VEH_ADDED] = self._veh_added_mass
        flags[VEH_DAMP] = self._veh_damping
        flags[BUOY] = opt.use_buoyancy
        flags[CLIP] = self._clip
        flags[HYDROSTATIC] = self._hydrostatics
        T_ptr, T_idx, T_val = C.sparse_rows(drag.T)
        Tf_ptr, Tf_idx, Tf_val = C.sparse_rows(drag.Tf)
        self.arrays = PlantArrays(
            chain=C.chain_from_model(self.dmodel),
            h_mass=h_mass,
            h_moment=np.ascontiguousarray(h_moment),
            a_mass=a_mass,
            a_moment=np.ascontiguousarray(a_moment),
            g=float(self.g),
            drag_T_ptr=T_ptr,
            drag_T_idx=T_idx,
            drag_T_val=T_val,
            drag_Tf_ptr=Tf_ptr,
            drag_Tf_idx=Tf_idx,
            drag_Tf_val=Tf_val,
            drag_kappa=np.ascontiguousarray(drag.kappa, dtype=float),
            ma=np.asarray(self._ma, dtype=float),
            dl=np.asarray(self._dl, dtype=float),
            dq=np.asarray(self._dq, dtype=float),
            lift_M_uw=float(self._lift_M_uw),
            lift_N_uv=float(self._lift_N_uv),
            hull_height=float(self.hull_height),
            body_buoyancy=float(self.body_buoyancy) if opt.use_buoyancy else 0.0,
            r_B=self.r_B.astype(float),
            displaced_mass=float(self._displaced_mass),
            effort_limit=self.effort_limit.astype(float),
            flags=flags,
        )
        self.flat = flatten(self.arrays)
        self._damping = np.zeros(6)
        self._added = np.zeros(6)
        self._tj = np.zeros(4)
        self._coupling_arrays: tuple | None = None  # coupling_wrench_on_vehicle's constants
        self._dummy_thrust = np.zeros(0)
        self._dummy_B = np.zeros((6, 0))
        # compile (first use) or load the cached machine code now, at construction, not in the
        # middle of a real-time loop: zero steps change nothing
        self.advance(0, 1e-3, _Z6, _Z4, _Z3, _Z6, _Z3)

    def _orientation(self, quat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Both at once, compiled (chain.orientation: Pinocchio's numbers, ~1 µs, not ~5)."""
        return C.orientation(np.ascontiguousarray(quat))

    def fast_accelerations(
        self, q, v, wrench_body=None, joint_torque=None, current_ned=None,
        external_wrench_body=None, current_accel_ned=None,
    ) -> np.ndarray:  # fmt: skip
        """The compiled ``accelerations`` (same arguments); a new array."""
        a, _ = accelerations_flat(
            self.flat, np.asarray(q, float), np.asarray(v, float), _vec(wrench_body, _Z6),
            _vec(joint_torque, _Z4), _vec(current_ned, _Z3), _vec(current_accel_ned, _Z3),
            _vec(external_wrench_body, _Z6), self._damping, self._added, self._tj,
        )  # fmt: skip
        return a

    def advance(
        self,
        n_steps: int,
        dt: float,
        wrench: np.ndarray,
        joint_torque: np.ndarray,
        current_ned: np.ndarray,
        external_wrench_body: np.ndarray,
        current_accel_ned: np.ndarray,
        bank=None,
        command: np.ndarray | None = None,
        servo: tuple | None = None,
    ) -> None:
        """``n_steps`` compiled steps with the inputs held; with a ``ThrusterBank`` and its
        ``command`` the thrusters lag toward it first in each step (``bank.step``), and
        ``wrench`` is ignored (the bank's own is used and updated). ``servo``: the arm servo
        inside the call, ``advance_arm``'s (k0, first, arm_every, arm_state, arm_par, bias,
        inertia, torque, S_out), ``joint_torque`` then updated in place at its ticks."""
        if bank is not None:
            if dt != bank._dt:  # the bank's cached gain, as ThrusterBank.step keeps it
                bank._dt = dt
                bank._gain = -math.expm1(-dt / bank.time_constant)
            thrust, cmd, B, gain, wr = (
                bank.thrust,
                np.asarray(command, float),
                bank.B,
                bank._gain,
                bank.wrench,
            )
        else:
            thrust, cmd, B, gain, wr = (
                self._dummy_thrust,
                self._dummy_thrust,
                self._dummy_B,
                0.0,
                np.array(wrench, float),
            )
        q = self.q.copy()  # the reference replaces q each step: keep views others hold intact
        args = (
            self.flat, n_steps, dt, q, self.v, self.vdot, thrust, cmd, B, gain, wr,
            joint_torque, current_ned, current_accel_ned, external_wrench_body,
            self._damping, self._added, self._tj,
        )  # fmt: skip
        s_sub = advance(*args) if servo is None else advance_arm(*args, *servo)
        self.q = q
        v_c = np.asarray(current_ned, float) if np.count_nonzero(current_ned) else None
        a_c = np.asarray(current_accel_ned, float) if np.count_nonzero(current_accel_ned) else None
        self.finish(n_steps, dt, s_sub, v_c, a_c)

    def finish(self, n_steps: int, dt: float, s_sub: float, v_c, a_c) -> None:
        """The bookkeeping after a compiled run of ``n_steps`` (q, v, v̇ and the ``_damping``,
        ``_added``, ``_tj`` outputs already written) with the current ``v_c`` and its
        acceleration ``a_c`` (NED, None for zero): what the diagnostics read."""
        self.submerged = s_sub
        self._last_current = (_Z3 if v_c is None and a_c is not None else v_c, a_c)
        self.t += n_steps * dt
        self.last_joint_torque = self._tj.copy()
        rep = self.hydro_last
        rep.vehicle_damping = self._damping.tolist()
        rep.vehicle_added_mass = self._added.tolist()

    def coupling_wrench_on_vehicle(self) -> np.ndarray:
        """``UVMSPlant.coupling_wrench_on_vehicle`` (same definition), compiled: one call
        instead of Pinocchio's kinematics, the links' drag in numpy and an RNEA (~70 µs, at
        every recorded tick)."""
        if self._coupling_arrays is None:
            super().coupling_wrench_on_vehicle()  # builds the constant geometry it reads
            _, _, joints, fz, centroids = self._coupling_cache
            nb_ = self.dmodel.njoints - 1
            if sorted(joints) != list(range(2, nb_ + 1)):
                raise ValueError("coupling_wrench_on_vehicle: one body per arm joint expected")
            fz_b, c_b = np.zeros(nb_ - 1), np.zeros((nb_ - 1, 3))
            for i, j in enumerate(joints):
                fz_b[j - 2], c_b[j - 2] = fz[i], centroids[i]
            self._coupling_arrays = (fz_b, c_b)
        v_c, _ = self._last_current
        out = np.empty(6)
        coupling_flat(
            self.flat, self.q, self.v, self.vdot, _Z3 if v_c is None else np.asarray(v_c, float),
            *self._coupling_arrays, out,
        )  # fmt: skip
        return out

    def step(
        self,
        dt: float,
        wrench_body=None,
        joint_torque=None,
        current_ned=None,
        external_wrench_body=None,
        current_accel_ned=None,
    ) -> None:
        """``UVMSPlant.step``, compiled."""
        if self.vdot.shape != (self.nv,) or not self.vdot.flags.writeable:
            self.vdot = np.zeros(self.nv)
        self.advance(
            1, dt, _vec(wrench_body, _Z6), _vec(joint_torque, _Z4), _vec(current_ned, _Z3),
            _vec(external_wrench_body, _Z6), _vec(current_accel_ned, _Z3),
        )  # fmt: skip
