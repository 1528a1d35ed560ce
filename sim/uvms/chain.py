"""Rigid-body algorithms for the UVMS tree, compiled with numba: a free-flyer base and a serial
chain of revolute joints about a joint-frame axis (x, y or z), the shape of sim/data/uvms.urdf.

The same quantities as Pinocchio's, in its conventions (local frames, spatial vectors
[linear; angular], Featherstone's recursions), for this one tree shape, so the closed loop can
run without Python between its parts (fastplant.py). Held against Pinocchio by
tests/test_fast_plant.py (mass matrix, bias forces, generalised gravity, integration and the
plant's accelerations to 1e-9 at random states).

- configuration q (7 + n): base position (m, world), quaternion [x, y, z, w], joint angles;
- velocity v (6 + n): base twist in the body frame [v; ω], joint rates;
- body k = 0 is the base (Pinocchio joint 1), body k ≥ 1 is joint k + 1 and its child link;
- ``Chain``: per body the placement in its parent's frame (R, p), the joint axis index and
  the spatial inertia as a 6x6 matrix in the body frame (Pinocchio's ``Inertia.matrix()``).

``chain_from_model`` reads a Pinocchio model and refuses any other tree shape.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np


class Chain(NamedTuple):
    """A free-flyer + revolute serial chain as plain arrays (numba takes named tuples)."""

    R: np.ndarray  # (nb, 3, 3) joint placement rotation in the parent frame
    p: np.ndarray  # (nb, 3) joint placement translation in the parent frame, m
    axis: np.ndarray  # (nb,) int64, 0/1/2 for revolute about x/y/z (unused for the base)
    inertia: np.ndarray  # (nb, 6, 6) spatial inertia in the body frame, SI
    armature: np.ndarray  # (nv,) added on the mass matrix diagonal, kg m^2


_REVOLUTE = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2}


def chain_from_model(model) -> Chain:
    """The ``Chain`` of a Pinocchio model: joint 1 a free flyer, joints 2.. revolute about a
    frame axis, each the child of the previous one."""
    n = model.njoints - 1
    if n < 1 or model.joints[1].shortname() != "JointModelFreeFlyer":
        raise ValueError("chain_from_model: joint 1 must be a free flyer")
    axis = np.zeros(n, dtype=np.int64)
    for j in range(2, model.njoints):
        name = model.joints[j].shortname()
        if name not in _REVOLUTE or model.parents[j] != j - 1:
            raise ValueError(f"chain_from_model: joint {j} ({name}) is not a revolute in a chain")
        axis[j - 1] = _REVOLUTE[name]
    R = np.array([model.jointPlacements[j].rotation for j in range(1, model.njoints)])
    p = np.array([model.jointPlacements[j].translation for j in range(1, model.njoints)])
    inertia = np.array([model.inertias[j].matrix() for j in range(1, model.njoints)])
    return Chain(R, p, axis, inertia, np.asarray(model.armature, dtype=float).copy())


# --------------------------------------------------------------------------------------------
# the workspace: every array the step needs, allocated once per compiled call
# --------------------------------------------------------------------------------------------


class Work(NamedTuple):
    """Scratch arrays for one evaluation of the dynamics (``make_work``): the compiled step
    writes into these instead of allocating (numba's allocations were about half of a step).
    One workspace serves one plant at a time; the ``*_into`` functions below fill them."""

    liR: np.ndarray  # (nb, 3, 3) placements in the parent
    lip: np.ndarray  # (nb, 3)
    oR: np.ndarray  # (nb, 3, 3) placements in the world
    op: np.ndarray  # (nb, 3)
    Yc: np.ndarray  # (nb, 6, 6) composite inertias
    M: np.ndarray  # (nv, nv) the mass matrix
    L: np.ndarray  # (nv, nv) its Cholesky factor
    vel: np.ndarray  # (nb, 6) body twists
    acc: np.ndarray  # (nb, 6) body accelerations
    f: np.ndarray  # (nb, 6) body forces
    fext: np.ndarray  # (nb, 6) external forces on the bodies
    vb: np.ndarray  # (nb, 6) body twists (drag)
    vn: np.ndarray  # (2 nP,) normal velocities (drag)
    tau: np.ndarray  # (nv,) RNEA
    g1: np.ndarray  # (nv,) generalised gravity
    g2: np.ndarray  # (nv,)
    rhs: np.ndarray  # (nv,)
    y: np.ndarray  # (nv,)
    a: np.ndarray  # (nv,) the accelerations
    zv: np.ndarray  # (nv,) zeros
    vr: np.ndarray  # (nv,) relative velocity
    dv: np.ndarray  # (nv,) an integration step
    qn: np.ndarray  # (nq,) the integrated configuration
    m3: np.ndarray  # (6, 3, 3) 3x3 scratch
    s6: np.ndarray  # (4, 6) 6-vector scratch
    s3: np.ndarray  # (4, 3) 3-vector scratch
    quat: np.ndarray  # (4,)


@nb.njit(cache=True)
def make_work(n: int, n_points: int) -> Work:
    """A ``Work`` for a chain of ``n`` bodies and ``n_points`` drag points."""
    nv = 5 + n
    return Work(
        np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 3, 3)), np.empty((n, 3)),
        np.empty((n, 6, 6)), np.empty((nv, nv)),
        np.zeros((nv, nv)), np.empty((n, 6)), np.empty((n, 6)), np.empty((n, 6)),
        np.zeros((n, 6)), np.empty((n, 6)), np.empty(2 * n_points), np.empty(nv),
        np.empty(nv), np.empty(nv), np.empty(nv), np.empty(nv), np.empty(nv), np.zeros(nv),
        np.empty(nv), np.empty(nv), np.empty(nv + 1), np.empty((6, 3, 3)), np.empty((4, 6)),
        np.empty((4, 3)), np.empty(4),
    )  # fmt: skip


# --------------------------------------------------------------------------------------------
# small vector helpers (3-vectors and 6-vectors [linear; angular]); the sums run in one order
# (from 0.0, term by term) so that every result is the same bit for bit however it is called
# --------------------------------------------------------------------------------------------


@nb.njit(cache=True)
def mm_into(A: np.ndarray, B: np.ndarray, out: np.ndarray) -> None:
    """out = A B by loops (numba's ``@`` calls BLAS, whose call costs more than these small
    sizes); ``out`` must not be A or B."""
    n, m = A.shape
    k = B.shape[1]
    for i in range(n):
        for j in range(k):
            s = 0.0
            for r in range(m):
                s += A[i, r] * B[r, j]
            out[i, j] = s


@nb.njit(cache=True)
def mm(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """A B, a new array."""
    out = np.empty((A.shape[0], B.shape[1]))
    mm_into(A, B, out)
    return out


@nb.njit(cache=True)
def mv_into(A: np.ndarray, x: np.ndarray, out: np.ndarray) -> None:
    """out = A x by loops; ``out`` must not be x."""
    n, m = A.shape
    for i in range(n):
        s = 0.0
        for r in range(m):
            s += A[i, r] * x[r]
        out[i] = s


@nb.njit(cache=True)
def mv(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    """A x, a new array."""
    out = np.empty(A.shape[0])
    mv_into(A, x, out)
    return out


def sparse_rows(A: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(ptr, idx, val): the nonzero entries of ``A`` row by row (compressed sparse rows), for
    ``sparse_mv_into``: row i's are ``val[ptr[i]:ptr[i + 1]]`` at columns ``idx[...]``, in
    column order."""
    A = np.asarray(A, dtype=float)
    rows, cols = np.nonzero(A)
    ptr = np.zeros(A.shape[0] + 1, dtype=np.int64)
    np.add.at(ptr, rows + 1, 1)
    return np.cumsum(ptr), cols.astype(np.int64), np.ascontiguousarray(A[rows, cols])


@nb.njit(cache=True)
def sparse_mv_into(
    ptr: np.ndarray, idx: np.ndarray, val: np.ndarray, x: np.ndarray, out: np.ndarray
) -> None:
    """out = A x for A in compressed rows (``sparse_rows``); the same sum as ``mv_into``'s in
    the same order, the zero terms left out (x + 0 = x), so the same numbers."""
    for i in range(out.shape[0]):
        s = 0.0
        for j in range(ptr[i], ptr[i + 1]):
            s += val[j] * x[idx[j]]
        out[i] = s


@nb.njit(cache=True)
def mtv_into(A: np.ndarray, x: np.ndarray, out: np.ndarray) -> None:
    """out = Aᵀ x by loops."""
    n, m = A.shape
    out[:] = 0.0
    for r in range(n):
        xr = x[r]
        for i in range(m):
            out[i] += A[r, i] * xr


@nb.njit(cache=True)
def mtv(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Aᵀ x, a new array."""
    out = np.empty(A.shape[1])
    mtv_into(A, x, out)
    return out


@nb.njit(cache=True)
def quat_to_matrix_into(x: float, y: float, z: float, w: float, R: np.ndarray) -> None:
    """R = the rotation matrix of the unit quaternion [x, y, z, w] (Eigen's formula)."""
    tx, ty, tz = 2.0 * x, 2.0 * y, 2.0 * z
    twx, twy, twz = tx * w, ty * w, tz * w
    txx, txy, txz = tx * x, ty * x, tz * x
    tyy, tyz, tzz = ty * y, tz * y, tz * z
    R[0, 0] = 1.0 - (tyy + tzz)
    R[0, 1] = txy - twz
    R[0, 2] = txz + twy
    R[1, 0] = txy + twz
    R[1, 1] = 1.0 - (txx + tzz)
    R[1, 2] = tyz - twx
    R[2, 0] = txz - twy
    R[2, 1] = tyz + twx
    R[2, 2] = 1.0 - (txx + tyy)


@nb.njit(cache=True)
def quat_to_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    """The rotation matrix of the unit quaternion [x, y, z, w], a new array."""
    R = np.empty((3, 3))
    quat_to_matrix_into(x, y, z, w, R)
    return R


@nb.njit(cache=True)
def matrix_to_rpy(R: np.ndarray, out: np.ndarray) -> None:
    """[roll, pitch, yaw] (rad, R = Rz(yaw) Ry(pitch) Rx(roll)) into ``out``: Pinocchio's
    ``rpy.matrixToRpy``, Eigen's ``eulerAngles(2, 1, 0)`` reversed with pitch brought into
    [−π/2, π/2], step by step as they compute it (the same numbers: tests/test_fast_plant.py)."""
    yaw = math.atan2(R[1, 0], R[0, 0])
    c2 = math.sqrt(R[2, 2] * R[2, 2] + R[2, 1] * R[2, 1])
    if yaw < 0.0:  # Eigen keeps its first angle in [0, π]
        yaw += math.pi
        pitch = math.atan2(-R[2, 0], -c2)
    else:
        pitch = math.atan2(-R[2, 0], c2)
    s1, c1 = math.sin(yaw), math.cos(yaw)
    roll = math.atan2(s1 * R[0, 2] - c1 * R[1, 2], c1 * R[1, 1] - s1 * R[0, 1])
    if pitch < -math.pi / 2:
        pitch += 2 * math.pi
    if pitch > math.pi / 2:
        pitch = math.pi - pitch
        roll = roll + math.pi if roll < 0.0 else roll - math.pi
        yaw -= math.pi
    out[0], out[1], out[2] = roll, pitch, yaw


@nb.njit(cache=True)
def orientation(quat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(R, rpy) of the unit quaternion [x, y, z, w]: Pinocchio's
    ``Quaternion(quat).toRotationMatrix()`` and ``rpy.matrixToRpy`` of it, new arrays."""
    R = quat_to_matrix(quat[0], quat[1], quat[2], quat[3])
    rpy = np.empty(3)
    matrix_to_rpy(R, rpy)
    return R, rpy


@nb.njit(cache=True)
def orientations_into(q: np.ndarray, R: np.ndarray, rpy: np.ndarray) -> None:
    """``orientation`` of each row's quaternion q[b, 3:7] into R (3, 3, B) and rpy (3, B)."""
    Rb = np.empty((3, 3))
    out = np.empty(3)
    for b in range(q.shape[0]):
        quat_to_matrix_into(q[b, 3], q[b, 4], q[b, 5], q[b, 6], Rb)
        matrix_to_rpy(Rb, out)
        for i in range(3):
            rpy[i, b] = out[i]
            for j in range(3):
                R[i, j, b] = Rb[i, j]


@nb.njit(cache=True)
def matrix_to_quat(R: np.ndarray, out: np.ndarray) -> None:
    """Unit quaternion [x, y, z, w] of a rotation matrix (Eigen's algorithm) into ``out``."""
    t = R[0, 0] + R[1, 1] + R[2, 2]
    if t > 0.0:
        s = math.sqrt(t + 1.0)
        out[3] = 0.5 * s
        s = 0.5 / s
        out[0] = (R[2, 1] - R[1, 2]) * s
        out[1] = (R[0, 2] - R[2, 0]) * s
        out[2] = (R[1, 0] - R[0, 1]) * s
    else:
        i = 0
        if R[1, 1] > R[0, 0]:
            i = 1
        if R[2, 2] > R[i, i]:
            i = 2
        j = (i + 1) % 3
        k = (j + 1) % 3
        s = math.sqrt(R[i, i] - R[j, j] - R[k, k] + 1.0)
        out[i] = 0.5 * s
        s = 0.5 / s
        out[3] = (R[k, j] - R[j, k]) * s
        out[j] = (R[j, i] + R[i, j]) * s
        out[k] = (R[k, i] + R[i, k]) * s


@nb.njit(cache=True)
def axis_rotation_into(axis: int, angle: float, R: np.ndarray) -> None:
    """R = the rotation by ``angle`` (rad) about the frame axis ``axis`` (0 x, 1 y, 2 z)."""
    c, s = math.cos(angle), math.sin(angle)
    R[:] = 0.0
    i = axis
    j = (i + 1) % 3
    k = (j + 1) % 3
    R[i, i] = 1.0
    R[j, j] = c
    R[j, k] = -s
    R[k, j] = s
    R[k, k] = c


@nb.njit(cache=True)
def axis_rotation(axis: int, angle: float) -> np.ndarray:
    """The rotation by ``angle`` about the frame axis ``axis``, a new array."""
    R = np.empty((3, 3))
    axis_rotation_into(axis, angle, R)
    return R


@nb.njit(cache=True)
def motion_inv_into(R: np.ndarray, p: np.ndarray, m: np.ndarray, out: np.ndarray) -> None:
    """out = X⁻¹ m: a motion [v; ω] given in the parent frame, expressed in the child frame
    placed at (R, p): ω' = Rᵀω, v' = Rᵀ(v − p × ω). ``out`` may be ``m``."""
    w0, w1, w2 = m[3], m[4], m[5]
    a0 = m[0] - (p[1] * w2 - p[2] * w1)
    a1 = m[1] - (p[2] * w0 - p[0] * w2)
    a2 = m[2] - (p[0] * w1 - p[1] * w0)
    for i in range(3):
        out[i] = R[0, i] * a0 + R[1, i] * a1 + R[2, i] * a2
        out[3 + i] = R[0, i] * w0 + R[1, i] * w1 + R[2, i] * w2


@nb.njit(cache=True)
def motion_inv(R: np.ndarray, p: np.ndarray, m: np.ndarray) -> np.ndarray:
    """X⁻¹ m, a new array."""
    out = np.empty(6)
    motion_inv_into(R, p, m, out)
    return out


@nb.njit(cache=True)
def force_act(R: np.ndarray, p: np.ndarray, f: np.ndarray, out: np.ndarray) -> None:
    """out += X* f: a force [f; n] given in the child frame placed at (R, p), expressed in the
    parent frame: f' = R f, n' = R n + p × R f."""
    rf0 = R[0, 0] * f[0] + R[0, 1] * f[1] + R[0, 2] * f[2]
    rf1 = R[1, 0] * f[0] + R[1, 1] * f[1] + R[1, 2] * f[2]
    rf2 = R[2, 0] * f[0] + R[2, 1] * f[1] + R[2, 2] * f[2]
    out[0] += rf0
    out[1] += rf1
    out[2] += rf2
    for i in range(3):
        out[3 + i] += R[i, 0] * f[3] + R[i, 1] * f[4] + R[i, 2] * f[5]
    out[3] += p[1] * rf2 - p[2] * rf1
    out[4] += p[2] * rf0 - p[0] * rf2
    out[5] += p[0] * rf1 - p[1] * rf0


@nb.njit(cache=True)
def motion_cross_into(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """out = a × b for motions [v; ω]: [ω_a × v_b + v_a × ω_b; ω_a × ω_b]."""
    va0, va1, va2, wa0, wa1, wa2 = a[0], a[1], a[2], a[3], a[4], a[5]
    vb0, vb1, vb2, wb0, wb1, wb2 = b[0], b[1], b[2], b[3], b[4], b[5]
    out[0] = wa1 * vb2 - wa2 * vb1 + va1 * wb2 - va2 * wb1
    out[1] = wa2 * vb0 - wa0 * vb2 + va2 * wb0 - va0 * wb2
    out[2] = wa0 * vb1 - wa1 * vb0 + va0 * wb1 - va1 * wb0
    out[3] = wa1 * wb2 - wa2 * wb1
    out[4] = wa2 * wb0 - wa0 * wb2
    out[5] = wa0 * wb1 - wa1 * wb0


@nb.njit(cache=True)
def motion_cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b for motions, a new array."""
    out = np.empty(6)
    motion_cross_into(a, b, out)
    return out


@nb.njit(cache=True)
def force_cross_into(v: np.ndarray, f: np.ndarray, out: np.ndarray) -> None:
    """out = v ×* f for a motion v = [v; ω] and a force f = [f; n]: [ω × f; v × f + ω × n].

    The one implementation of this product: the RNEA's bias forces below, and the vehicle's
    added-mass Coriolis C_A(ν_r) ν_r = ν_r ×* (M_A ν_r) in ``hydro.added_mass_coriolis`` (the
    reference plant) and ``fastplant`` (the compiled one). The terms are summed in the order
    both plants always used (v × f first), so the two vehicles' forces stay bit-identical."""
    v0, v1, v2, w0, w1, w2 = v[0], v[1], v[2], v[3], v[4], v[5]
    f0, f1, f2, n0, n1, n2 = f[0], f[1], f[2], f[3], f[4], f[5]
    out[0] = w1 * f2 - w2 * f1
    out[1] = w2 * f0 - w0 * f2
    out[2] = w0 * f1 - w1 * f0
    out[3] = v1 * f2 - v2 * f1 - w2 * n1 + w1 * n2
    out[4] = v2 * f0 - v0 * f2 - w0 * n2 + w2 * n0
    out[5] = v0 * f1 - v1 * f0 - w1 * n0 + w0 * n1


@nb.njit(cache=True)
def force_cross(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    """v ×* f (``force_cross_into``), a new array."""
    out = np.empty(6)
    force_cross_into(v, f, out)
    return out


# --------------------------------------------------------------------------------------------
# kinematics and dynamics: each ``*_into`` writes into a ``Work`` (the compiled step), each
# plain function allocates one and returns a new array (tests, the Python-callable entries)
# --------------------------------------------------------------------------------------------


@nb.njit(cache=True)
def placements_into(ch: Chain, q: np.ndarray, w: Work) -> None:
    """Each body's placement in its parent (``w.liR``, ``w.lip``) and in the world (``w.oR``,
    ``w.op``). The base's parent is the world."""
    n = ch.axis.shape[0]
    liR, lip, oR, op = w.liR, w.lip, w.oR, w.op
    rot = w.m3[0]
    tmp = w.s3[0]
    quat_to_matrix_into(q[3], q[4], q[5], q[6], rot)
    mm_into(ch.R[0], rot, liR[0])
    mv_into(ch.R[0], q[:3], tmp)
    for i in range(3):
        lip[0, i] = tmp[i] + ch.p[0, i]
    oR[0] = liR[0]
    op[0] = lip[0]
    for k in range(1, n):
        axis_rotation_into(ch.axis[k], q[6 + k], rot)
        mm_into(ch.R[k], rot, liR[k])
        lip[k] = ch.p[k]
        mm_into(oR[k - 1], liR[k], oR[k])
        mv_into(oR[k - 1], lip[k], tmp)
        for i in range(3):
            op[k, i] = op[k - 1, i] + tmp[i]


@nb.njit(cache=True)
def placements(ch: Chain, q: np.ndarray):
    """(liR, lip, oR, op): each body's placement in its parent (nb, 3, 3), (nb, 3) and in the
    world. The base's parent is the world."""
    w = make_work(ch.axis.shape[0], 0)
    placements_into(ch, q, w)
    return w.liR, w.lip, w.oR, w.op


@nb.njit(cache=True)
def body_velocities_into(
    ch: Chain, liR: np.ndarray, lip: np.ndarray, v: np.ndarray, out: np.ndarray
) -> None:
    """Each body's twist in its own frame into ``out`` (nb, 6), Pinocchio's ``data.v``."""
    n = ch.axis.shape[0]
    out[0] = v[:6]
    for k in range(1, n):
        motion_inv_into(liR[k], lip[k], out[k - 1], out[k])
        out[k, 3 + ch.axis[k]] += v[5 + k]


@nb.njit(cache=True)
def body_velocities(ch: Chain, liR: np.ndarray, lip: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Each body's twist in its own frame (nb, 6), a new array."""
    out = np.empty((ch.axis.shape[0], 6))
    body_velocities_into(ch, liR, lip, v, out)
    return out


@nb.njit(cache=True)
def rnea_into(
    ch: Chain,
    liR: np.ndarray,
    lip: np.ndarray,
    v: np.ndarray,
    a: np.ndarray,
    gravity: np.ndarray,
    fext: np.ndarray,
    w: Work,
) -> None:
    """Inverse dynamics τ = M(q) a + C(q, v) v + g(q) − Σ Jᵀ fext into ``w.tau`` (nv,),
    Pinocchio's ``rnea`` (without the armature term, which the plant's a = 0 makes vanish).
    ``gravity`` (3,) in the world frame; ``fext`` (nb, 6) in the body frames."""
    n = ch.axis.shape[0]
    vel, acc, f, tau = w.vel, w.acc, w.f, w.tau
    s, mc, t1, t2 = w.s6[0], w.s6[1], w.s6[2], w.s6[3]
    vel[0] = v[:6]
    # the base's "acceleration" carries −gravity in its frame (Pinocchio's trick)
    acc[0] = a[:6]
    R0 = liR[0]
    for i in range(3):
        acc[0, i] -= R0[0, i] * gravity[0] + R0[1, i] * gravity[1] + R0[2, i] * gravity[2]
    for k in range(1, n):
        ax = ch.axis[k]
        motion_inv_into(liR[k], lip[k], vel[k - 1], vel[k])
        vel[k, 3 + ax] += v[5 + k]
        motion_inv_into(liR[k], lip[k], acc[k - 1], acc[k])
        acc[k, 3 + ax] += a[5 + k]
        s[:] = 0.0
        s[3 + ax] = v[5 + k]
        motion_cross_into(vel[k], s, mc)
        for i in range(6):
            acc[k, i] += mc[i]
    for k in range(n):
        Ik = ch.inertia[k]
        mv_into(Ik, acc[k], t1)
        mv_into(Ik, vel[k], t2)
        force_cross_into(vel[k], t2, mc)
        for i in range(6):
            f[k, i] = t1[i] + mc[i] - fext[k, i]
    for k in range(n - 1, 0, -1):
        tau[5 + k] = f[k, 3 + ch.axis[k]]
        force_act(liR[k], lip[k], f[k], f[k - 1])
    tau[:6] = f[0]


@nb.njit(cache=True)
def rnea(
    ch: Chain,
    liR: np.ndarray,
    lip: np.ndarray,
    v: np.ndarray,
    a: np.ndarray,
    gravity: np.ndarray,
    fext: np.ndarray,
) -> np.ndarray:
    """``rnea_into``, a new array (nv,)."""
    w = make_work(ch.axis.shape[0], 0)
    rnea_into(ch, liR, lip, v, a, gravity, fext, w)
    return w.tau


@nb.njit(cache=True)
def _rotate_block(
    R: np.ndarray, Y: np.ndarray, r0: int, c0: int, tmp: np.ndarray, out: np.ndarray
) -> None:
    """out = R Y[r0:r0 + 3, c0:c0 + 3] Rᵀ (``tmp`` 3x3 scratch)."""
    for i in range(3):
        for j in range(3):
            s = 0.0
            for r in range(3):
                s += R[i, r] * Y[r0 + r, c0 + j]
            tmp[i, j] = s
    for i in range(3):
        for j in range(3):
            s = 0.0
            for r in range(3):
                s += tmp[i, r] * R[j, r]
            out[i, j] = s


@nb.njit(cache=True)
def crba_into(ch: Chain, liR: np.ndarray, lip: np.ndarray, w: Work) -> None:
    """Joint-space inertia M(q) (nv, nv) into ``w.M``, full and symmetric, with the armature
    on the diagonal (Pinocchio's ``crba``)."""
    n = ch.axis.shape[0]
    nv = 5 + n
    Yc = w.Yc
    Yc[:] = ch.inertia
    A, Bm, D, Cm, tmp = w.m3[0], w.m3[1], w.m3[2], w.m3[3], w.m3[4]
    # composite inertias, leaf to root: Y_parent += X Y Xᵀ for the force transform child ->
    # parent X = [[I, 0], [S, I]] diag(R, R), S = [p]×. With [[A, B], [Bᵀ, D]] = diag(R, R) Y
    # diag(R, R)ᵀ and C = S A + Bᵀ: X Y Xᵀ = [[A, Cᵀ], [C, D + S B − C S]] (Y symmetric), the
    # products with S as cross products with p
    for k in range(n - 1, 0, -1):
        R, p = liR[k], lip[k]
        Y = Yc[k]
        _rotate_block(R, Y, 0, 0, tmp, A)
        _rotate_block(R, Y, 0, 3, tmp, Bm)
        _rotate_block(R, Y, 3, 3, tmp, D)
        p0, p1, p2 = p[0], p[1], p[2]
        for j in range(3):  # C = S A + Bᵀ, column by column: p × A[:, j]
            a0, a1, a2 = A[0, j], A[1, j], A[2, j]
            Cm[0, j] = p1 * a2 - p2 * a1 + Bm[j, 0]
            Cm[1, j] = p2 * a0 - p0 * a2 + Bm[j, 1]
            Cm[2, j] = p0 * a1 - p1 * a0 + Bm[j, 2]
        for j in range(3):  # D += S B: p × B[:, j]
            b0, b1, b2 = Bm[0, j], Bm[1, j], Bm[2, j]
            D[0, j] += p1 * b2 - p2 * b1
            D[1, j] += p2 * b0 - p0 * b2
            D[2, j] += p0 * b1 - p1 * b0
        for i in range(3):  # D −= C S: row by row, C[i, :] × p
            c0, c1, c2 = Cm[i, 0], Cm[i, 1], Cm[i, 2]
            D[i, 0] -= c1 * p2 - c2 * p1
            D[i, 1] -= c2 * p0 - c0 * p2
            D[i, 2] -= c0 * p1 - c1 * p0
        Yp = Yc[k - 1]
        for i in range(3):
            for j in range(3):
                Yp[i, j] += A[i, j]
                Yp[i, 3 + j] += Cm[j, i]
                Yp[3 + i, j] += Cm[i, j]
                Yp[3 + i, 3 + j] += D[i, j]
    M = w.M
    M[:] = 0.0
    M[:6, :6] = Yc[0]
    F = w.s6[0]
    Fp = w.s6[1]
    for k in range(1, n):
        col = 5 + k
        for r in range(6):
            F[r] = Yc[k][r, 3 + ch.axis[k]]  # force of a unit rate of joint k, frame k
        M[col, col] = F[3 + ch.axis[k]]
        for j in range(k - 1, -1, -1):
            Fp[:] = 0.0
            force_act(liR[j + 1], lip[j + 1], F, Fp)
            F[:] = Fp
            if j == 0:
                for r in range(6):
                    M[r, col] = F[r]
                    M[col, r] = F[r]
            else:
                val = F[3 + ch.axis[j]]
                M[5 + j, col] = val
                M[col, 5 + j] = val
    for i in range(nv):
        M[i, i] += ch.armature[i]


@nb.njit(cache=True)
def crba(ch: Chain, liR: np.ndarray, lip: np.ndarray) -> np.ndarray:
    """``crba_into``, a new array (nv, nv)."""
    w = make_work(ch.axis.shape[0], 0)
    crba_into(ch, liR, lip, w)
    return w.M


@nb.njit(cache=True)
def point_mass_gravity_into(
    liR: np.ndarray, lip: np.ndarray, axis: np.ndarray, mass: np.ndarray, moment: np.ndarray,
    gravity: np.ndarray, w: Work, tau: np.ndarray,
) -> None:  # fmt: skip
    """Generalised gravity g(q) (nv,) of point masses into ``tau``: ``mass`` (nb,) kg with
    first moments ``moment`` (nb, 3) kg m in the body frames, under ``gravity`` (3,) world,
    m/s²: what Pinocchio's ``computeGeneralizedGravity`` returns for a model with those
    inertias (the rotational inertias do not enter). Masses may be negative (buoyancy)."""
    n = axis.shape[0]
    f = w.f
    f[:] = 0.0
    Rk, Rn = w.m3[1], w.m3[2]
    Rk[:] = 0.0
    for i in range(3):
        Rk[i, i] = 1.0
    gl = w.s3[1]
    for k in range(n):
        mm_into(Rk, liR[k], Rn)
        Rk[:] = Rn
        # Pinocchio's I (−Rᵀ g): minus the weight in the body frame, at the centroid
        mtv_into(Rk, gravity, gl)
        for i in range(3):
            gl[i] = -gl[i]
        for i in range(3):
            f[k, i] = mass[k] * gl[i]
        c = moment[k]
        f[k, 3] = c[1] * gl[2] - c[2] * gl[1]
        f[k, 4] = c[2] * gl[0] - c[0] * gl[2]
        f[k, 5] = c[0] * gl[1] - c[1] * gl[0]
    for k in range(n - 1, 0, -1):
        tau[5 + k] = f[k, 3 + axis[k]]
        force_act(liR[k], lip[k], f[k], f[k - 1])
    tau[:6] = f[0]


@nb.njit(cache=True)
def point_mass_forces_into(
    oR: np.ndarray, mass: np.ndarray, moment: np.ndarray, gravity: np.ndarray, fext: np.ndarray
) -> None:
    """fext (nb, 6) −= the forces ``point_mass_gravity_into`` puts on the bodies (``oR`` their
    world rotations, ``placements_into``): the RNEA with these external forces returns its
    τ plus g(q) in one backward pass (the plant's step, fastplant.py)."""
    g0, g1, g2 = gravity[0], gravity[1], gravity[2]
    for k in range(mass.shape[0]):
        R = oR[k]
        # minus the weight in the body frame, −Rᵀ g, at the centroid
        l0 = -(R[0, 0] * g0 + R[1, 0] * g1 + R[2, 0] * g2)
        l1 = -(R[0, 1] * g0 + R[1, 1] * g1 + R[2, 1] * g2)
        l2 = -(R[0, 2] * g0 + R[1, 2] * g1 + R[2, 2] * g2)
        m, c = mass[k], moment[k]
        fext[k, 0] -= m * l0
        fext[k, 1] -= m * l1
        fext[k, 2] -= m * l2
        fext[k, 3] -= c[1] * l2 - c[2] * l1
        fext[k, 4] -= c[2] * l0 - c[0] * l2
        fext[k, 5] -= c[0] * l1 - c[1] * l0


@nb.njit(cache=True)
def point_mass_gravity(
    liR: np.ndarray, lip: np.ndarray, axis: np.ndarray, mass: np.ndarray, moment: np.ndarray,
    gravity: np.ndarray,
) -> np.ndarray:  # fmt: skip
    """``point_mass_gravity_into``, a new array (nv,)."""
    w = make_work(axis.shape[0], 0)
    tau = np.empty(5 + axis.shape[0])
    point_mass_gravity_into(liR, lip, axis, mass, moment, gravity, w, tau)
    return tau


@nb.njit(cache=True)
def cholesky_solve_into(
    M: np.ndarray, b: np.ndarray, L: np.ndarray, y: np.ndarray, x: np.ndarray
) -> None:
    """x = M⁻¹ b for a symmetric positive definite M (dense Cholesky, M = L Lᵀ into ``L``,
    whose upper triangle stays as it was; ``y`` scratch)."""
    n = b.shape[0]
    for j in range(n):
        s = M[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        d = math.sqrt(s)
        L[j, j] = d
        for i in range(j + 1, n):
            s = M[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / d
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * y[k]
        y[i] = s / L[i, i]
    for i in range(n - 1, -1, -1):
        s = y[i]
        for k in range(i + 1, n):
            s -= L[k, i] * x[k]
        x[i] = s / L[i, i]


@nb.njit(cache=True)
def cholesky_solve(M: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x = M⁻¹ b, a new array."""
    n = b.shape[0]
    x = np.empty(n)
    cholesky_solve_into(M, b, np.zeros((n, n)), np.empty(n), x)
    return x


@nb.njit(cache=True)
def integrate_into(q: np.ndarray, dv: np.ndarray, out: np.ndarray, w: Work) -> None:
    """out = q ⊕ dv, Pinocchio's ``integrate`` for this tree: the base moves by the SE(3)
    exponential of the body twist dv[:6] (the quaternion kept unit and on the side of the old
    one), the joints add dv[6:]. ``out`` must not be q."""
    v0, v1, v2, w0, w1, w2 = dv[0], dv[1], dv[2], dv[3], dv[4], dv[5]
    t2 = w0 * w0 + w1 * w1 + w2 * w2
    t = math.sqrt(t2)
    if t < 1e-4:  # Taylor series, to well below double precision at this angle
        a = 1.0 - t2 / 6.0
        b = 0.5 - t2 / 24.0
        c = 1.0 / 6.0 - t2 / 120.0
    else:
        a = math.sin(t) / t
        b = (1.0 - math.cos(t)) / t2
        c = (t - math.sin(t)) / (t2 * t)
    W, W2, E, V, R0, RE = w.m3[0], w.m3[1], w.m3[2], w.m3[3], w.m3[4], w.m3[5]
    W[0, 0], W[0, 1], W[0, 2] = 0.0, -w2, w1
    W[1, 0], W[1, 1], W[1, 2] = w2, 0.0, -w0
    W[2, 0], W[2, 1], W[2, 2] = -w1, w0, 0.0
    mm_into(W, W, W2)
    for i in range(3):
        for j in range(3):
            eye = 1.0 if i == j else 0.0
            E[i, j] = eye + a * W[i, j] + b * W2[i, j]  # exp3(ω)
            V[i, j] = eye + b * W[i, j] + c * W2[i, j]  # left Jacobian of SO(3)
    quat_to_matrix_into(q[3], q[4], q[5], q[6], R0)
    lin, dp, tmp = w.s3[0], w.s3[1], w.s3[2]
    lin[0], lin[1], lin[2] = v0, v1, v2
    mv_into(V, lin, dp)
    mv_into(R0, dp, tmp)
    for i in range(3):
        out[i] = q[i] + tmp[i]
    quat = w.quat
    mm_into(R0, E, RE)
    matrix_to_quat(RE, quat)
    if quat[0] * q[3] + quat[1] * q[4] + quat[2] * q[5] + quat[3] * q[6] < 0.0:
        for i in range(4):
            quat[i] = -quat[i]
    n2 = quat[0] * quat[0] + quat[1] * quat[1] + quat[2] * quat[2] + quat[3] * quat[3]
    k = (3.0 - n2) / 2.0
    for i in range(4):
        out[3 + i] = quat[i] * k  # first-order normalisation, as Pinocchio
    for i in range(7, q.shape[0]):
        out[i] = q[i] + dv[i - 1]


@nb.njit(cache=True)
def integrate(q: np.ndarray, dv: np.ndarray) -> np.ndarray:
    """q ⊕ dv (``integrate_into``), a new array."""
    out = np.empty(q.shape[0])
    integrate_into(q, dv, out, make_work(q.shape[0] - 7, 0))
    return out
