"""Fixed-step closed-loop simulation of a reduced scenario.

Physics and control share one rate (1 kHz in the paper study). Each step: the controller sees
the state at t, returns τ held over the step; controller, observer and reference states advance
once (explicit Euler); the plant advances by one RK4 step with k(t) evaluated inside the step.
Same scenario, same numbers, bit for bit: nothing here is random.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from sim.control.ops import ARRAY_OPS, FLOAT_OPS, Ops
from sim.control.reference import ShapedReference
from sim.control.smc import SlidingModeGains
from sim.expr import compile_array_function, compile_time_function
from sim.reduced.controller import BacksteppingGains, ReducedDepthController
from sim.reduced.model import ReducedModel, rk4_step
from sim.scenario import ReducedModelSection, ReducedScenario

CONTROLLERS = ("asmc", "ndo-asmc")
COLUMNS = (
    "t_s",
    "z_m",
    "z_ref_m",
    "theta_rad",
    "q_rad_s",
    "tau_Nm",
    "k_Nm",
    "k_hat_Nm",
    "j_hat_Nm",
)


@dataclass
class ReducedRun:
    """Time series of one run; every array has one entry per control step (batch: per column)."""

    controller: str
    scenario: ReducedScenario
    data: dict[str, np.ndarray]
    sigma: np.ndarray
    s3: np.ndarray

    def __getitem__(self, key: str) -> np.ndarray:
        return self.data[key]


def model_of(sc: ReducedScenario) -> ReducedModel:
    m = sc.model
    return ReducedModel(m.u, m.Iyy, m.M_qdot, m.M_uq, m.M_qq, m.x_G, m.z_G, m.W)


def disturbance_of(sc: ReducedScenario) -> Callable[[float], float]:
    """k(t) in N·m: the scenario's expression inside [t_on, t_off], zero outside."""
    t_on, t_off = sc.disturbance.t_on, sc.disturbance.t_off
    f = compile_time_function(sc.disturbance.expression, t_on, t_off)

    def k(t: float) -> float:
        return f(t) if t_on <= t <= t_off else 0.0

    return k


def sliding_mode_gains(sc: ReducedScenario) -> SlidingModeGains:
    """The ASMC core's gains of a reduced scenario."""
    g = sc.gains
    return SlidingModeGains(g.m1, g.m2, g.a, g.b, g.lam, g.eta_plus_gamma, g.Delta, g.Delta_sigma)


def controller_of(
    sc: ReducedScenario,
    controller: str,
    ops: Ops = FLOAT_OPS,
    model: ReducedModel | None = None,
) -> ReducedDepthController:
    """The controller of a scenario; `model` replaces the scenario's (a batch's stacked model)."""
    if controller not in CONTROLLERS:
        raise ValueError(
            f"unknown controller {controller!r}; choose one of {', '.join(CONTROLLERS)}"
        )
    g = sc.gains
    smc = sliding_mode_gains(sc)
    observer = (g.f1, g.f2, g.f3) if controller == "ndo-asmc" else None
    return ReducedDepthController(
        model if model is not None else model_of(sc),
        BacksteppingGains(g.k1, g.k2),
        smc,
        observer,
        sc.actuator.tau_max,
        ops,
    )


def run_reduced(sc: ReducedScenario, controller: str, batch: int | None = None) -> ReducedRun:
    """Run one scenario with 'asmc' or 'ndo-asmc'.

    With `batch=B` the same loop runs on numpy arrays of B copies (initial depths spread by
    ±0.5 m so the copies differ); used to measure vectorised throughput.
    """
    ops = FLOAT_OPS if batch is None else ARRAY_OPS
    model = model_of(sc)
    ctrl = controller_of(sc, controller, ops)
    z: Any = sc.initial.z
    theta: Any = sc.initial.theta
    q: Any = sc.initial.q
    if batch is not None:
        spread = np.linspace(-0.5, 0.5, batch) if batch > 1 else np.zeros(1)
        z = z + spread
        theta = np.full(batch, theta)
        q = np.full(batch, q)
    cols, sigma, s3 = _closed_loop(sc, model, ctrl, disturbance_of(sc), (z, theta, q), batch)
    n = sigma.shape[-1]
    t_col = np.arange(n) * sc.simulation.dt
    if batch is None:
        return ReducedRun(controller, sc, {"t_s": t_col, **cols}, sigma, s3)
    data = {"t_s": np.repeat(t_col[:, None], batch, 1), **{c: v.T for c, v in cols.items()}}
    return ReducedRun(controller, sc, data, sigma.T, s3.T)


# the keys a batch may vary from copy to copy; everything else must agree within a batch
BATCH_VARIES = ("model", "initial", "disturbance")


def batch_bytes_per_copy(sc: ReducedScenario) -> int:
    """Bytes one copy adds to a `run_reduced_batch` of `sc`: its recorded columns, σ and S₃
    (float64, one per step) and its k(t) table (two half-step samples per step)."""
    n = round(sc.simulation.duration * sc.simulation.rate_hz)
    return 8 * n * (len(COLUMNS) - 1 + 2 + 2)


def _stack(sections: Sequence[Any], cls: type) -> Any:
    """One dataclass from per-copy sections of floats: a field the copies share stays a float,
    one that differs becomes an array (one element per copy). Elementwise, a float and an array
    of equal elements give the same numbers; the float costs nothing per step."""
    fields = sections[0].model_dump()
    values = {k: [getattr(s, k) for s in sections] for k in fields}
    return cls(**{k: v[0] if v.count(v[0]) == len(v) else np.array(v) for k, v in values.items()})


def run_reduced_batch(
    scenarios: Sequence[ReducedScenario],
    controller: str,
    plants: Sequence[ReducedModelSection] | None = None,
) -> list[ReducedRun]:
    """Run B scenario copies as one vectorised loop; returns one run per copy.

    The copies may differ in `model` (the controller's model), `initial` and `disturbance`;
    `plants` gives the plant's true model per copy (model error: the plant differs from the
    model the controller uses; default: the same). Every other key must agree. k(t) of each
    copy is tabulated once on the half-step grid RK4 samples. Each copy's numbers depend on
    its own inputs only (every operation is elementwise), so a copy gives the same numbers in
    any batch. A copy that diverges ends with non-finite states and does not affect the others.
    """
    if not scenarios:
        return []
    sc0 = scenarios[0]
    fixed = {k: v for k, v in sc0.model_dump().items() if k not in (*BATCH_VARIES, "name")}
    for sc in scenarios[1:]:
        other = {k: v for k, v in sc.model_dump().items() if k not in (*BATCH_VARIES, "name")}
        if other != fixed:
            diff = sorted(k for k in fixed if fixed[k] != other.get(k))
            raise ValueError(f"a batch may vary only {BATCH_VARIES}; copies differ in {diff}")
    if plants is not None and len(plants) != len(scenarios):
        raise ValueError("one plant model per scenario copy")
    b = len(scenarios)
    ctrl_model = _stack([sc.model for sc in scenarios], ReducedModel)
    plant_model = _stack(list(plants), ReducedModel) if plants is not None else ctrl_model

    dt = sc0.simulation.dt
    n = round(sc0.simulation.duration * sc0.simulation.rate_hz)
    half = 0.5 * dt
    grid = np.arange(2 * n + 1) * half
    table = np.empty((2 * n + 1, b))
    tabulated: dict[tuple[str, float, float], np.ndarray] = {}  # copies sharing k(t)
    for j, sc in enumerate(scenarios):
        d = sc.disturbance
        key = (d.expression, d.t_on, d.t_off)
        if key not in tabulated:
            inside = (grid >= d.t_on) & (grid <= d.t_off)
            f = compile_array_function(d.expression, d.t_on, d.t_off)
            tabulated[key] = np.where(inside, f(grid), 0.0)
        table[:, j] = tabulated[key]
    inv_half = 1.0 / half
    cols: dict[str, np.ndarray] | None = None
    if b == 1:
        # One copy runs on floats: numpy's call overhead makes a 1-element array ~15x dearer
        # per step, and every operation here gives the array path's numbers bit for bit
        # (tests/test_reduced.py), so a copy's numbers still do not depend on its batch.
        column = table[:, 0].tolist()
        ctrl = controller_of(sc0, controller, FLOAT_OPS, model=ctrl_model)
        x0: tuple[Any, ...] = tuple(getattr(sc0.initial, k) for k in STATES)
        try:
            cols, sigma, s3 = _closed_loop(
                sc0, plant_model, ctrl, lambda t: column[round(t * inv_half)], x0, None
            )
        except (ArithmeticError, ValueError):
            cols = None  # diverging: floats raise where arrays go non-finite; arrays below
        else:
            cols = {c: v[None, :] for c, v in cols.items()}
            sigma, s3 = sigma[None, :], s3[None, :]
    if cols is None:
        ctrl = controller_of(sc0, controller, ARRAY_OPS, model=ctrl_model)
        x0 = tuple(np.array([getattr(sc.initial, k) for sc in scenarios]) for k in STATES)
        with np.errstate(all="ignore"):
            cols, sigma, s3 = _closed_loop(
                sc0, plant_model, ctrl, lambda t: table[round(t * inv_half)], x0, b
            )
    t_col = np.arange(n) * dt
    return [
        ReducedRun(
            controller, sc, {"t_s": t_col, **{c: v[j] for c, v in cols.items()}}, sigma[j], s3[j]
        )
        for j, sc in enumerate(scenarios)
    ]


STATES = ("z", "theta", "q")  # the initial-state keys, in the loop's order
RECORD_BLOCK = 256  # steps recorded into a reused buffer before they are copied out


def _closed_loop(
    sc: ReducedScenario,
    model: ReducedModel,
    ctrl: ReducedDepthController,
    k_of_t: Callable[[float], Any],
    x0: tuple[Any, Any, Any],
    batch: int | None,
) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray]:
    """The fixed-step loop (module docstring): `model` is the plant's, `ctrl` holds its own.

    Returns the columns, σ and S₃, each of shape (n,) or, for a batch, (batch, n): one
    contiguous row per copy, so a copy's metrics read contiguous memory. Steps are recorded
    into a small reused buffer and copied out (transposed) every RECORD_BLOCK steps: the
    recording is written once, and each step's stores stay in cache.
    The reference is the same for every copy of a batch, so it runs on floats (broadcast).
    """
    ops = ctrl.ops
    dt = sc.simulation.dt
    n = round(sc.simulation.duration * sc.simulation.rate_hz)
    z, theta, q = x0
    r = sc.reference
    ref = ShapedReference(r.initial, r.ramp_rate, r.prefilter_omega, dt, FLOAT_OPS)
    ref.target = r.target
    ctrl.start(z, theta, q)

    names = (*COLUMNS[1:], "sigma", "s3")
    out = {c: np.empty((n,) if batch is None else (batch, n)) for c in names}
    buf = np.empty((len(names), RECORD_BLOCK) + (() if batch is None else (batch,)))
    z_c, zr_c, th_c, q_c, tau_c, k_c, kh_c, jh_c, sigma_c, s3_c = buf
    core = ctrl.core

    for i in range(n):
        t = i * dt
        j = i % RECORD_BLOCK
        outputs = ref.outputs()
        jh_c[j] = core.j_hat  # the Ĵ this step's control uses (update advances it)
        tau = ctrl.update(z, theta, q, outputs, dt)
        z_c[j] = z
        zr_c[j] = outputs[0]
        th_c[j] = theta
        q_c[j] = q
        tau_c[j] = tau
        k_c[j] = k_of_t(t)
        kh_c[j] = ctrl.k_hat
        sigma_c[j] = core.sigma
        s3_c[j] = ctrl.S[2]
        ref.advance()
        z, theta, q = rk4_step(z, theta, q, tau, k_of_t, t, dt, model, ops)
        if j == RECORD_BLOCK - 1 or i == n - 1:
            for c, rows in zip(names, buf, strict=True):
                out[c][..., i - j : i + 1] = rows[: j + 1].T
    # K̂ and Ĵ are accelerations (rad/s²); as moments, N·m: times I_yy − M_q̇ (per copy)
    inertia = ctrl.model.inertia if batch is None else np.asarray(ctrl.model.inertia)[..., None]
    out["k_hat_Nm"] *= inertia
    out["j_hat_Nm"] *= inertia
    sigma, s3 = out.pop("sigma"), out.pop("s3")
    return out, sigma, s3
