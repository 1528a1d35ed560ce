"""Controller behaviour on the reduced model: the paper's claims, observer rate, Lyapunov."""

from __future__ import annotations

import numpy as np
import pytest

from sim.control.ops import FLOAT_OPS
from sim.control.reference import ShapedReference
from sim.reduced.metrics import paper_claims, reduced_metrics
from sim.reduced.model import rk4_step
from sim.reduced.simulate import controller_of, model_of, run_reduced


def test_paper_claims_hold(paper_runs):
    metrics = {name: reduced_metrics(run) for name, run in paper_runs.items()}
    claims = paper_claims(metrics)
    # ASMC does not overshoot the shaped reference (docs/specification.md) and the trim rate exceeds
    # 5°/s at the disturbance's jump (10.7-11.7°/s): "not reproduced" in docs/claims.md; every
    # other section-4 claim holds on the shipped realisation
    assert claims.pop("asmc_overshoots") is False
    assert claims.pop("trim_rate_within_5_deg_s_in_window") is False
    assert all(claims.values()), (claims, metrics)
    a, n = metrics["asmc"], metrics["ndo-asmc"]
    # the figures behind the claims, with margin, so a regression shows before a claim flips
    assert n["max_abs_depth_error_window_m"] < 0.3 * a["max_abs_depth_error_window_m"]
    assert n["observer_error_2s_after_onset_Nm"] < 0.12 * abs(n["disturbance_2s_after_onset_Nm"])
    assert a["time_to_hold_s"] < 20.0 and n["time_to_hold_s"] < 20.0
    assert max(a["max_abs_pitch_deg"], n["max_abs_pitch_deg"]) < 31.0  # 30° descent, erratum 10
    assert max(a["max_abs_pitch_window_deg"], n["max_abs_pitch_window_deg"]) < 5.0  # Fig 8


def test_asmc_has_no_observer_estimate(paper_runs):
    assert not paper_runs["asmc"]["k_hat_Nm"].any()
    assert paper_runs["ndo-asmc"]["k_hat_Nm"].any()


def test_same_scenario_same_numbers_bit_for_bit(paper_scenario, paper_runs):
    again = run_reduced(paper_scenario, "ndo-asmc")
    for key, col in paper_runs["ndo-asmc"].data.items():
        assert np.array_equal(col, again[key]), key


def test_batch_matches_plain_floats(paper_scenario, paper_runs):
    short = paper_scenario.model_copy(
        update={"simulation": paper_scenario.simulation.model_copy(update={"duration": 25.0})}
    )
    batch = run_reduced(short, "ndo-asmc", batch=1)
    single = paper_runs["ndo-asmc"]
    n = batch["z_m"].shape[0]
    assert np.allclose(batch["z_m"][:, 0], single["z_m"][:n], atol=1e-9)
    assert np.allclose(batch["tau_Nm"][:, 0], single["tau_Nm"][:n], atol=1e-7)


def _hold_with_constant_disturbance(sc, controller, k_const, seconds, f3=None):
    """Start at rest on target (on the sliding surface), apply a constant moment k_const."""
    if f3 is not None:
        sc = sc.model_copy(update={"gains": sc.gains.model_copy(update={"f3": f3})})
    model = model_of(sc)
    ctrl = controller_of(sc, controller)
    dt = sc.simulation.dt
    target = sc.reference.target
    ref = ShapedReference(target, 2.0, 1.5, dt)
    z, th, q = target, 0.0, 0.0
    ctrl.start(z, th, q)
    rows = []
    for i in range(round(seconds / dt)):
        tau = ctrl.update(z, th, q, ref.outputs(), dt)
        K = k_const / model.inertia
        rows.append((i * dt, ctrl.k_hat, K, ctrl.core.sigma, ctrl.core.j_hat, tau, z))
        ref.advance()
        z, th, q = rk4_step(z, th, q, tau, lambda t: k_const, i * dt, dt, model, FLOAT_OPS)
    return np.array(rows), model


@pytest.mark.parametrize("f3", [1.0, 2.5])
def test_observer_error_decays_at_rate_f3(paper_scenario, f3):
    rows, _ = _hold_with_constant_disturbance(paper_scenario, "ndo-asmc", 8.0, 4.0, f3=f3)
    t, k_hat, K = rows[:, 0], rows[:, 1], rows[:, 2]
    err = np.abs(K - k_hat)
    use = (t > 0.05) & (err > 1e-6 * err[0])
    slope, _ = np.polyfit(t[use], np.log(err[use]), 1)
    assert slope == pytest.approx(-f3, rel=0.01)


def test_lyapunov_does_not_increase_on_sliding_surface(paper_scenario):
    """(45) with J constant: ASMC under a constant moment, from rest on the surface (σ = 0)."""
    rows, _ = _hold_with_constant_disturbance(paper_scenario, "asmc", 4.0, 30.0)
    lam = paper_scenario.gains.lam
    K = rows[:, 2]
    sigma, j_hat = rows[:, 3], rows[:, 4]
    V = 0.5 * sigma**2 + (K - j_hat) ** 2 / (2 * lam)
    assert np.max(np.abs(rows[:, 5])) < paper_scenario.actuator.tau_max  # unsaturated
    dV = np.diff(V)
    assert np.max(dV) <= 1e-9 * V[0]
    assert V[-1] < 0.5 * V[0]  # and it does decrease


def test_lyapunov_with_observer_once_observer_has_converged(paper_scenario):
    """NDO-ASMC: V₃ = σ²/2 + K̃²/2 + (J − Ĵ)²/(2λ) with J = K̃ (paper (32)).

    The proof of (48) takes J̇ = 0, but with the observer on J = K̃ decays at f₃, adding
    −f₃K̃(K̃ − Ĵ)/λ to V̇, which is not sign-definite: V₃ may rise slightly during the observer
    transient (found here, up to ~5e-5 per step). Once K̃ has decayed (J constant again), V₃
    must not increase.
    """
    rows, _ = _hold_with_constant_disturbance(paper_scenario, "ndo-asmc", 4.0, 20.0)
    lam = paper_scenario.gains.lam
    t = rows[:, 0]
    k_tilde = rows[:, 2] - rows[:, 1]
    V = 0.5 * rows[:, 3] ** 2 + 0.5 * k_tilde**2 + (k_tilde - rows[:, 4]) ** 2 / (2 * lam)
    converged = np.abs(k_tilde) < 1e-3 * abs(k_tilde[0])
    start = int(np.argmax(converged))
    assert t[start] < 8.0
    assert np.max(np.diff(V[start:])) <= 1e-9 * V[start]
    assert V[-1] < V[start] and V[-1] < 0.05 * V[0]


def test_depth_error_bounded_and_hold_reached_without_disturbance(paper_scenario):
    calm = paper_scenario.model_copy(
        update={"disturbance": paper_scenario.disturbance.model_copy(update={"expression": "0"})}
    )
    run = run_reduced(calm, "asmc")
    err = run["z_m"] - run["z_ref_m"]
    assert np.max(np.abs(err)) < 0.02
    assert abs(run["z_m"][-1] - 30.0) < 1e-3


def _copies(sc, seconds: float):
    """Three copies that differ in every key a batch may vary, and their plants."""
    short = sc.model_copy(
        update={"simulation": sc.simulation.model_copy(update={"duration": seconds})}
    )
    copies, plants = [], []
    for j, (dz, dw, amp) in enumerate(((0.0, 0.0, 1.0), (0.3, 40.0, 0.7), (-0.2, -25.0, 1.3))):
        d = short.disturbance
        copies.append(
            short.model_copy(
                update={
                    "initial": short.initial.model_copy(update={"z": short.initial.z + dz}),
                    "model": short.model.model_copy(update={"W": short.model.W + dw}),
                    "disturbance": d.model_copy(update={"expression": f"{amp}*({d.expression})"}),
                }
            )
        )
        plants.append(short.model.model_copy(update={"z_G": short.model.z_G * (1.0 + 0.1 * j)}))
    return copies, plants


@pytest.mark.parametrize("controller", ["asmc", "ndo-asmc"])
def test_a_copy_alone_gives_its_numbers_in_a_batch_bit_for_bit(paper_scenario, controller):
    """A one-copy batch runs on floats, a bigger one on arrays: a campaign's rows must not
    depend on how its seeds were chunked, so the two give the same bits, on copies that differ
    in model, plant, initial state and disturbance (the disturbance acts from 10 s)."""
    from sim.reduced.simulate import run_reduced_batch

    copies, plants = _copies(paper_scenario, 14.0)
    batch = run_reduced_batch(copies, controller, plants)
    for j, (sc, plant) in enumerate(zip(copies, plants, strict=True)):
        alone = run_reduced_batch([sc], controller, [plant])[0]
        for key, col in batch[j].data.items():
            assert np.array_equal(col, alone[key]), (j, key)
        assert np.array_equal(batch[j].sigma, alone.sigma) and np.array_equal(batch[j].s3, alone.s3)
    assert not np.array_equal(batch[0]["z_m"], batch[1]["z_m"])


def test_a_diverging_copy_alone_ends_non_finite_like_in_a_batch(paper_scenario):
    """Floats raise where arrays overflow to inf/NaN: a one-copy batch that diverges gives the
    non-finite states a batch gives (what the campaign reads as "diverged"), not an error."""
    from sim.reduced.simulate import run_reduced_batch

    sc = paper_scenario.model_copy(
        update={
            "simulation": paper_scenario.simulation.model_copy(update={"duration": 2.0}),
            "gains": paper_scenario.gains.model_copy(update={"f3": 1e6}),
        }
    )
    run = run_reduced_batch([sc], "ndo-asmc")[0]
    assert not np.isfinite(run["z_m"][-1]) or not np.isfinite(run["k_hat_Nm"][-1])


def test_a_copy_whose_float_run_raises_is_run_on_arrays(paper_scenario, monkeypatch):
    """math raises on some overflows (`math.sin(inf)`, `x**a`) where numpy gives inf/NaN: the
    one-copy batch then runs the copy on arrays, so it ends as any batch's copy would."""
    from sim.reduced import simulate

    sc = paper_scenario.model_copy(
        update={"simulation": paper_scenario.simulation.model_copy(update={"duration": 1.0})}
    )
    expected = simulate.run_reduced_batch([sc, sc], "asmc")[0]
    real = simulate._closed_loop

    def floats_overflow(*args):
        if args[-1] is None:  # the float path
            raise OverflowError("math range error")
        return real(*args)

    monkeypatch.setattr(simulate, "_closed_loop", floats_overflow)
    got = simulate.run_reduced_batch([sc], "asmc")[0]
    for key, col in expected.data.items():
        assert np.array_equal(col, got[key]), key
