"""sat, the fractional reaching term, the prefilter and the ASMC core in isolation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.control import (
    ARRAY_OPS,
    AdaptiveSlidingMode,
    DisturbanceObserver,
    ShapedReference,
    sat,
    signed_power,
)
from sim.reduced.simulate import sliding_mode_gains
from sim.scenario import load_scenario

G = sliding_mode_gains(load_scenario("paper"))  # the paper's gains


def test_sat_at_zero_boundary_and_outside():
    d = 0.05
    assert sat(0.0, d) == 0.0
    assert sat(d, d) == pytest.approx(1.0)
    assert sat(-d, d) == pytest.approx(-1.0)
    assert sat(d / 2, d) == pytest.approx(0.5)
    assert sat(10.0, d) == 1.0 and sat(-10.0, d) == -1.0
    # continuous at the boundary layer edge
    eps = 1e-12
    assert abs(sat(d + eps, d) - sat(d - eps, d)) < 1e-9


def test_sat_float_and_array_agree():
    s = np.linspace(-0.2, 0.2, 101)
    assert np.allclose(sat(s, 0.05, ARRAY_OPS), [sat(float(x), 0.05) for x in s])


def test_signed_power_zero_odd_and_boundary_value():
    assert signed_power(0.0, G) == 0.0
    for s in (1e-9, 0.01, 0.05, 0.3):
        assert signed_power(-s, G) == pytest.approx(-signed_power(s, G))
    at_edge = G.m1 * G.Delta**G.a + G.m2 * G.Delta**G.b
    assert signed_power(G.Delta, G) == pytest.approx(at_edge)
    # outside the layer sat = 1, so the term is the plain fractional power law
    assert signed_power(0.5, G) == pytest.approx(G.m1 * 0.5**G.a + G.m2 * 0.5**G.b)
    # finite and continuous through zero (no NaN from a negative base to a fractional power)
    xs = np.linspace(-1e-6, 1e-6, 11)
    vals = signed_power(xs, G, ARRAY_OPS)
    assert np.all(np.isfinite(vals)) and np.max(np.abs(vals)) < 1e-6


def test_control_law_cancels_model_and_sliding_dynamics():
    """With τ from (44), σ̇ = K − K̂ − Ĵ − (η+γ)sat(σ/Δσ): check the algebra at one step."""
    core = AdaptiveSlidingMode(G, tau_max=1e9)
    core.reset(integral=0.02, j_hat=0.3)
    S, F, b, ad, kh = 0.01, -1.2, 0.4, 0.5, 0.7
    tau = core.update(S, F, b, ad, kh, dt=1e-3)
    sdot = F + b * tau - ad + 0.0  # Ṡ without K
    sigma_dot = sdot + signed_power(S, G)
    expected = -0.7 - 0.3 - G.eta_plus_gamma * sat(S + 0.02, G.Delta_sigma)
    assert sigma_dot == pytest.approx(expected)
    assert core.j_hat == pytest.approx(0.3 + 1e-3 * G.lam * (S + 0.02))


def test_control_is_saturated():
    core = AdaptiveSlidingMode(G, tau_max=30.0)
    assert core.update(5.0, 100.0, 0.4, 0.0, 0.0, 1e-3) == -30.0
    assert core.tau_unsat < -30.0


def test_observer_rejects_nonpositive_gains():
    with pytest.raises(ValueError, match="positive"):
        DisturbanceObserver((1.0, 0.0, 1.0))


def test_reference_respects_ramp_and_derivatives_are_consistent():
    dt = 1e-3
    ref = ShapedReference(0.0, rate=2.0, omega=1.5, dt=dt)
    ref.target = 30.0
    out = []
    for _ in range(30000):
        out.append(ref.outputs())
        ref.advance()
    r = np.array(out)
    assert np.max(r[:, 1]) <= 2.0 + 1e-9  # the prefilter never exceeds the ramp rate
    assert np.min(r[:, 0]) >= -1e-12 and np.max(r[:, 0]) <= 30.0 + 1e-9  # no overshoot
    assert r[-1, 0] == pytest.approx(30.0, abs=1e-6)
    for k in range(3):  # each derivative matches the numerical derivative of the one before
        num = np.gradient(r[:, k], dt)
        assert np.max(np.abs(num[5:-5] - r[5:-5, k + 1])) < 2e-2 * max(
            1.0, np.max(np.abs(r[:, k + 1]))
        )


def test_reference_from_rest_at_target_stays_put():
    ref = ShapedReference(5.0, rate=1.0, omega=1.0, dt=0.01)
    for _ in range(100):
        ref.advance()
    assert ref.outputs() == pytest.approx((5.0, 0.0, 0.0, 0.0))
    assert math.isfinite(ref.jerk)


def test_pid_pole_placement_puts_the_poles_at_minus_omega_and_the_damped_pair():
    """s³ + (d + b k_d)s² + b k_p s + b k_i has roots −ω and −ζω ± ω√(ζ² − 1) (issue 21: PID's
    damping is tunable; ζ = 1 is the triple pole at −ω the console had)."""
    import numpy as np

    from sim.control.pid import pole_placement_gains

    b, d, omega = 0.012, 0.4, 1.5
    for zeta in (0.5, 1.0, 1.7):
        g = pole_placement_gains(b, d, omega, zeta)
        roots = np.sort_complex(np.roots([1.0, d + b * g.kd, b * g.kp, b * g.ki]))
        pair = np.roots([1.0, 2 * zeta * omega, omega**2])
        want = np.sort_complex(np.array([-omega, *pair], dtype=complex))
        np.testing.assert_allclose(roots, want, atol=1e-4 * omega)
    assert pole_placement_gains(b, d, omega) == pole_placement_gains(b, d, omega, 1.0)
    g1 = pole_placement_gains(b, d, omega)
    assert (g1.kp, g1.ki, g1.kd) == pytest.approx(
        (3 * omega**2 / b, omega**3 / b, (3 * omega - d) / b)
    )


def test_pid_zeta_reaches_the_running_controller():
    from sim.scenario import load_scenario
    from sim.tune.space import space_of
    from sim.uvms.simulation import UVMSSimulation

    sc = load_scenario("pool-depth")
    sim = UVMSSimulation(sc, "pid", "pid")
    before = sim.hover.depth.pid.gains
    section = sim.gains["depth"].model_copy(update={"pid_zeta": 0.5})
    sim.set_gains("depth", section)
    after = sim.hover.depth.pid.gains
    assert after.ki == pytest.approx(before.ki) and after.kp == pytest.approx(before.kp * 2 / 3)
    assert {"pid_omega", "pid_zeta"} <= {p.name for p in space_of("uvms", "pid")}
