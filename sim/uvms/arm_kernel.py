"""The arm servo compiled: `ArmController.law` of the four joints as one numba function, run at
the servo rate inside the compiled plant's multi-step call (fastplant.py `advance_arm`).

Between two vehicle control ticks the servo depends only on the plant's joint angles and rates
(the encoders are read without noise) and on its own state, so the compiled call can run the
servo ticks that fall between two control ticks (two or three at 250 Hz against 100 Hz) with the
plant steps, instead of stopping at each to run Python. The law, term for term as
`ArmController.law` with `AdaptiveSlidingMode.update` (b = 1, F = 0, K̂ = 0, no hold) and
`ShapedReference.advance` (sim/control/smc.py, reference.py):

    e = q − q_d,  α̇ = q̈_d − k (q̇ − q̇_d),  S = q̇ − q̇_d + k e
    φ = (m₁|S|^a + m₂|S|^b) sat(S, Δ),  σ = S + ∫φ,  a = −(Ĵ − α̇ + φ + (η+γ) sat(σ, Δσ))
    τ = clip(bias + M_jj a, ±effort limit)

then ∫φ and Ĵ step by dt (conditional integration, Ĵ projected onto ±J̄) and the reference's
rate limiter and prefilter by one servo period. The Python objects (the joints' `ShapedReference`
and `AdaptiveSlidingMode`) stay the state's home: `pack` reads their state into an array before
the call and `unpack` writes it back after, so snapshots, telemetry and the reference path see
the same objects. tests/test_fast_closed_loop.py holds this path to the reference path on every
shipped scenario; tests/test_arm_kernel.py holds the law to `ArmController.update` bit for bit.
Units: rad, rad/s, N·m, kg·m², s.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numba as nb
import numpy as np

from sim.uvms import chain as C

if TYPE_CHECKING:
    from sim.uvms.arm_control import ArmController

# the dynamic state of one joint, a row of `pack`'s array
RAMP, TARGET, X0, X1, X2, INTEGRAL, J_HAT, SIGMA, TAU_UNSAT, SATURATED = range(10)
N_STATE = 10
# the fixed parameters of one joint, a row of `parameters`' array
(K, DT, M1, M2, A, B, LAM, EPS, DELTA, DELTA_SIGMA, TAU_MAX, J_BOUND, LIMIT, STEP) = range(14)
AD, BD = 14, 23  # the prefilter's 3×3 transition (row-major) and its input column
N_PAR = 26


def parameters(arm: ArmController) -> np.ndarray:
    """(4, N_PAR): each joint's fixed numbers (gains, limits, the prefilter's matrices), built
    once per controller: nothing here changes while it runs."""
    par = np.zeros((len(arm.cores), N_PAR))
    for j, (ref, core, lim) in enumerate(zip(arm.refs, arm.cores, arm._limits, strict=True)):
        g = core.gains
        par[j, :STEP] = (
            arm.k, arm.dt, g.m1, g.m2, g.a, g.b, g.lam, g.eta_plus_gamma, g.Delta,
            g.Delta_sigma, core.tau_max, core.j_bound(1.0), lim,
        )  # fmt: skip
        par[j, STEP] = ref.rate * ref.dt
        par[j, AD:BD] = np.asarray(ref._ad, dtype=float).ravel()
        par[j, BD : BD + 3] = ref._bd
    return par


def pack(arm: ArmController, out: np.ndarray) -> np.ndarray:
    """The joints' dynamic state (references and cores) into `out` (4, N_STATE)."""
    for j, (r, c) in enumerate(zip(arm.refs, arm.cores, strict=True)):
        out[j] = (r.ramp, r.target, r.x0, r.x1, r.x2, c.integral, c.j_hat, c.sigma,
                  c.tau_unsat, c.saturated)  # fmt: skip
    return out


def unpack(arm: ArmController, state: np.ndarray) -> None:
    """`pack`'s array back into the joints' objects, as Python floats (the reference path's)."""
    for r, c, row in zip(arm.refs, arm.cores, state.tolist(), strict=True):
        r.ramp, r.target, r.x0, r.x1, r.x2 = row[RAMP : X2 + 1]
        c.integral, c.j_hat, c.sigma, c.tau_unsat = row[INTEGRAL : TAU_UNSAT + 1]
        c.saturated = row[SATURATED] != 0.0


@nb.njit(cache=True, inline="always")
def _clip(x: float, lo: float, hi: float) -> float:
    """sim/control/ops.py `_clip_float`: NaN passes through."""
    return lo if x < lo else hi if x > hi else x


@nb.njit(cache=True)
def servo_tick(
    state: np.ndarray,
    par: np.ndarray,
    q: np.ndarray,
    v: np.ndarray,
    bias: np.ndarray,
    inertia: np.ndarray,
    torque: np.ndarray,
    S_out: np.ndarray,
) -> None:
    """One servo tick of every joint (module docstring): torque (N·m) and S into `torque` and
    `S_out`, the state advanced in place. q, v: the plant's generalised position and velocity
    (the joints are q[7:], v[6:])."""
    for j in range(state.shape[0]):
        p = par[j]
        x0, x1, x2 = state[j, X0], state[j, X1], state[j, X2]
        k = p[K]
        e = q[7 + j] - x0
        alpha_dot = x2 - k * (v[6 + j] - x1)
        S = v[6 + j] - x1 + k * e
        # AdaptiveSlidingMode.update(S, F=0, b=1, alpha_dot, k_hat=0, dt)
        mag = abs(S)
        phi = (p[M1] * mag ** p[A] + p[M2] * mag ** p[B]) * _clip(S / p[DELTA], -1.0, 1.0)
        sigma = S + state[j, INTEGRAL]
        switching = p[EPS] * _clip(sigma / p[DELTA_SIGMA], -1.0, 1.0)
        tau = -(0.0 + state[j, J_HAT] + 0.0 - alpha_dot + phi + switching) / 1.0
        state[j, SIGMA] = sigma
        state[j, TAU_UNSAT] = tau
        saturated = abs(tau) > p[TAU_MAX]
        state[j, SATURATED] = 1.0 if saturated else 0.0
        d_int = p[DT] * phi
        d_j = p[DT] * p[LAM] * sigma
        state[j, INTEGRAL] = state[j, INTEGRAL] + (
            0.0 if saturated and tau * d_int * 1.0 < 0 else d_int
        )
        j_next = state[j, J_HAT] + (0.0 if saturated and tau * d_j * 1.0 < 0 else d_j)
        state[j, J_HAT] = _clip(j_next, -p[J_BOUND], p[J_BOUND])
        a = _clip(tau, -p[TAU_MAX], p[TAU_MAX])
        torque[j] = _clip(bias[j] + inertia[j] * a, -p[LIMIT], p[LIMIT])
        S_out[j] = S
        # ShapedReference.advance
        ramp = state[j, RAMP]
        ramp = ramp + _clip(state[j, TARGET] - ramp, -p[STEP], p[STEP])
        state[j, RAMP] = ramp
        ad = p[AD:BD]
        state[j, X0] = ad[0] * x0 + ad[1] * x1 + ad[2] * x2 + p[BD] * ramp
        state[j, X1] = ad[3] * x0 + ad[4] * x1 + ad[5] * x2 + p[BD + 1] * ramp
        state[j, X2] = ad[6] * x0 + ad[7] * x1 + ad[8] * x2 + p[BD + 2] * ramp


# the model terms (`ArmController.update_model`) compiled on chain.py ------------------------


def model_arrays(arm: ArmController) -> tuple:
    """The fixed arrays `model_terms` reads, from the controller's Pinocchio models: the rigid
    model's chain (R, p, axis, inertia, armature) and gravity (3,), the buoyancy model's point
    masses (nb,), first moments (nb, 3) and its gravity (3,). Built once per controller."""
    ch = C.chain_from_model(arm.model)
    bm = arm.bmodel
    n = bm.njoints
    b_mass = np.array([bm.inertias[j].mass for j in range(1, n)])
    b_moment = np.ascontiguousarray(
        [bm.inertias[j].mass * bm.inertias[j].lever for j in range(1, n)]
    )
    return (*ch, np.asarray(arm.model.gravity.linear, dtype=float).copy(), b_mass, b_moment,
            np.asarray(bm.gravity.linear, dtype=float).copy())  # fmt: skip


@nb.njit(cache=True)
def _terms(ch, gravity, b_mass, b_moment, b_gravity, q, v, bias, inertia, w) -> None:
    n = ch.axis.shape[0]
    C.placements_into(ch, q, w)
    w.fext[:] = 0.0
    C.rnea_into(ch, w.liR, w.lip, v, w.zv, gravity, w.fext, w)
    C.point_mass_gravity_into(w.liR, w.lip, ch.axis, b_mass, b_moment, b_gravity, w, w.g1)
    C.crba_into(ch, w.liR, w.lip, w)
    for j in range(n - 1):
        bias[j] = w.tau[6 + j] - w.g1[6 + j]
        inertia[j] = w.M[6 + j, 6 + j]


@nb.njit(cache=True)
def model_terms(
    R, p, axis, inertia6, armature, gravity, b_mass, b_moment, b_gravity, q, v, bias, inertia
) -> None:
    """`ArmController.update_model` compiled: the joints' h(q, v) − g_B(q) into `bias` (4,)
    N·m and their own inertia M_jj(q) into `inertia` (4,) kg·m², with h = RNEA(q, v, 0) of the
    rigid model (gravity included) and g_B the buoyancy model's generalised gravity (chain.py;
    held to `update_model`'s Pinocchio calls by tests/test_arm_kernel.py). q (nq,), v (nv,)."""
    ch = C.Chain(R, p, axis, inertia6, armature)
    w = C.make_work(axis.shape[0], 0)
    _terms(ch, gravity, b_mass, b_moment, b_gravity, q, v, bias, inertia, w)


@nb.njit(cache=True)
def model_terms_many(
    R, p, axis, inertia6, armature, gravity, b_mass, b_moment, b_gravity, Q, V, bias, inertia
) -> None:
    """`model_terms` of B runs: Q (B, nq), V (B, nv) each run's row; `bias` and `inertia`
    (4, B) its column (the lockstep's layout, sim/uvms/lockstep.py)."""
    ch = C.Chain(R, p, axis, inertia6, armature)
    w = C.make_work(axis.shape[0], 0)
    b = np.empty(bias.shape[0])
    m = np.empty(bias.shape[0])
    for i in range(Q.shape[0]):
        _terms(ch, gravity, b_mass, b_moment, b_gravity, Q[i], V[i], b, m, w)
        bias[:, i] = b
        inertia[:, i] = m
