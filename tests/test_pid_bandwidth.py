"""What PID's "equal bandwidth" is, as physics (issue 24.7, sim/control/pid.py).

All on the depth channel's linear model ẍ = −dẋ + bτ (b, d, gains from the pool-depth
scenario's design model), the channel controller's own code at 100 Hz, the plant integrated
at 1 kHz between control steps; a 1 cm start error, fixed reference. Short loops of floats:
well under a second each.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.control.channel import ChannelController, ChannelModel
from sim.scenario import load_scenario
from sim.uvms.hover import ChannelSetup
from sim.uvms.simulation import UVMSSimulation

DT, SUB = 0.01, 10  # control period, s; plant sub-steps per period
REF = (0.0, 0.0, 0.0)


@pytest.fixture(scope="module")
def channel() -> tuple[float, float, ChannelSetup]:
    """(b 1/kg, d 1/s, the depth channel's setup) of pool-depth, as the simulation builds it."""
    sim = UVMSSimulation(load_scenario("pool-depth"), "pid", "pid")
    return sim.hover.heave.b, -sim.design.Z_w / sim.design.m_eff, sim.hover.setup.depth


def _plant(x: float, v: float, tau: float, b: float, d: float, K: float = 0.0):
    """One control period of ẍ = −dẋ + bτ + K (m, m/s) with τ held."""
    h = DT / SUB
    for _ in range(SUB):
        v += h * (-d * v + b * tau + K)
        x += h * v
    return x, v


def _run(mode, b, d, setup, e0=0.01, t_end=20.0, K=0.0):
    """The channel from x = e0 at rest; arrays t, e, Ĵ, σ's ∫φ, σ, PID's integral."""
    ch = ChannelController(ChannelModel("depth", b), setup.gains, setup.tau_max, mode)
    x, v = e0, 0.0
    rows = []
    for i in range(round(t_end / DT)):
        tau = ch.update(x, v, REF, -d * v, DT)
        rows.append((i * DT, x, ch.core.j_hat, ch.core.integral, ch.core.sigma, ch.pid.integral))
        x, v = _plant(x, v, tau, b, d, K)
    return tuple(np.array(c) for c in zip(*rows, strict=True))


def _rate(t, e, t0, t1):
    """Mean decay rate of |e| over [t0, t1], 1/s."""
    i0, i1 = np.searchsorted(t, t0), np.searchsorted(t, t1)
    return -math.log(abs(e[i1] / e[i0])) / (t[i1] - t[i0])


def _sliding_poles(setup: ChannelSetup) -> np.ndarray:
    """The sliding-mode loop's linearised poles from its gains (pid.py): −k₁ (ė = −k₁e + S₂),
    the σ–Ĵ pair, roots of s² + ((η+γ)/Δσ)s + λ (σ̇ = −((η+γ)/Δσ)σ − J̃, dĴ/dt = λσ), and 0
    (σ's ∫φ: φ(S) = o(S), φ'(0) = 0)."""
    g = setup.gains
    c = g.smc.eta_plus_gamma / g.smc.Delta_sigma
    return np.sort(np.real(np.r_[-g.k1, np.roots([1.0, c, g.smc.lam]), 0.0]))


def test_pid_poles_sit_at_k1_and_the_switching_loops_rate(channel):
    """PID's closed loop s³ + (d + bk_d)s² + bk_p s + bk_i has its triple root at −ω, ω = k₁:
    the sliding-mode loops' outer pole, and (paper's gains) the switching loop's (η+γ)/Δσ."""
    b, d, setup = channel
    g = setup.gains.pid
    roots = np.roots([1.0, d + b * g.kd, b * g.kp, b * g.ki])
    poles = _sliding_poles(setup)
    omega = setup.gains.k1
    np.testing.assert_allclose(roots, -omega, atol=1e-3 * omega)  # a triple root: loose-ish
    assert -omega in poles  # the outer pole
    c = setup.gains.smc.eta_plus_gamma / setup.gains.smc.Delta_sigma
    assert c == pytest.approx(omega)  # the switching loop without adaptation


def test_sliding_mode_linearisation_of_the_code_has_the_poles_from_the_gains(channel):
    """Finite differences of the ASMC channel's own closed-loop step (state x, ẋ, ∫φ, Ĵ at the
    equilibrium) give exp(p·dt) for p in −k₁, the σ–Ĵ pair and 0: the slowest non-zero pole is
    the adaptive loop's, ≈ λΔσ/(η+γ), twenty times below PID's ω, so "equal bandwidth" can only
    mean PID's poles at k₁ and (η+γ)/Δσ, never at the sliding-mode loops' slowest mode."""
    b, d, setup = channel

    def step(X: np.ndarray) -> np.ndarray:
        ch = ChannelController(ChannelModel("depth", b), setup.gains, setup.tau_max, "asmc")
        ch.update(0.0, 0.0, REF, 0.0, DT)  # started (bumpless start at rest: states zero)
        x, v, ch.core.integral, ch.core.j_hat = X
        tau = ch.update(x, v, REF, -d * v, DT)
        x, v = _plant(x, v, tau, b, d)
        return np.array([x, v, ch.core.integral, ch.core.j_hat])

    eps = 1e-7
    A = np.column_stack([(step(eps * u) - step(-eps * u)) / (2 * eps) for u in np.eye(4)])
    s = np.sort_complex(np.log(np.linalg.eigvals(A).astype(complex)) / DT)
    want = _sliding_poles(setup)
    # −k₁ and the fast root of the pair are close (1.5, 1.43 /s), so the 100 Hz hold splits
    # them a little: compare the characteristic polynomials, and the two slow modes one by one
    np.testing.assert_allclose(np.real(np.poly(s)[1:4]), np.poly(want)[1:4], rtol=0.03)
    assert abs(s[-1]) < 1e-2  # σ's ∫φ: marginal
    slowest = -want[-2]  # the largest non-zero pole, from the gains
    assert -np.real(s[-2]) == pytest.approx(slowest, rel=0.02)
    assert setup.gains.k1 / slowest > 10


def test_pid_small_error_decays_at_a_rate_approaching_omega(channel):
    """A triple pole at −ω: e = (A + Bt + Ct²)e^(−ωt), whose decay rate ω − O(1/t) climbs
    toward ω."""
    b, d, setup = channel
    t, e, *_ = _run("pid", b, d, setup, t_end=11.0)
    omega = setup.gains.k1
    rates = [_rate(t, e, *w) for w in ((2, 5), (4, 8), (6, 10))]
    assert rates == sorted(rates)
    assert 0.6 * omega < rates[0] < rates[-1]
    assert 0.9 * omega < rates[-1] <= 1.0 * omega


@pytest.mark.parametrize("mode", ["asmc", "ndo-asmc"])
def test_sliding_mode_small_error_decays_then_holds_on_the_adaptive_mode(channel, mode):
    """~0.8 /s over 2-5 s, then a 1-2 mm hold. The law explains it: the bumpless start (τ = 0
    from a 1 cm error) sets Ĵ = −φ(S₂) − (η+γ)S₂/Δσ, an error of the adaptive gain (on this model
    the true residual is 0); σ then sits near −Ĵ/c (c = (η+γ)/Δσ) and Ĵ unwinds on the σ–Ĵ
    pair's slow pole; S₂ = σ − ∫φ, and the error follows e ≈ S₂/k₁ = (σ − ∫φ)/k₁, both integrator
    states decaying on that slow mode (∫φ slower still: φ'(0) = 0)."""
    b, d, setup = channel
    t, e, j_hat, integral, sigma, _ = _run(mode, b, d, setup)
    assert 0.7 < _rate(t, e, 2, 5) < 0.9
    tail = (t >= 8) & (t <= 19.9)
    assert np.all((np.abs(e[tail]) > 1e-3) & (np.abs(e[tail]) < 2e-3))  # the hold
    g = setup.gains
    c = g.smc.eta_plus_gamma / g.smc.Delta_sigma
    late = t >= 12  # where ė is small beside k₁e
    np.testing.assert_allclose(e[late], (sigma[late] - integral[late]) / g.k1, rtol=0.1)
    np.testing.assert_allclose(sigma[late], -j_hat[late] / c, rtol=0.1)
    slow = -_sliding_poles(setup)[-2]
    assert _rate(t, j_hat, 10, 19.9) == pytest.approx(slow, rel=0.03)
    assert _rate(t, e, 10, 19.9) < slow  # no faster tail than the adaptive mode


def test_pid_has_no_buoyancy_feedforward_and_its_integral_holds_the_net_weight(channel):
    """The drift F (which carries the net weight (W − B) cos θ cos φ / m) reaches the
    sliding-mode law (τ shifts by −ΔF/b) and not PID's (pid.py: no plant model, deliberately);
    PID's integral holds a constant net weight instead: against W − B = −6.6 N (sea water) the
    error returns to zero and k_i ∫e supplies the 6.6 N."""
    b, d, setup = channel
    net = -6.6  # N, W − B
    dF = net * b  # the net weight's part of F, m/s²
    for mode, shift in (("pid", 0.0), ("asmc", -dF / b)):
        taus = []
        for extra in (0.0, dF):
            ch = ChannelController(ChannelModel("depth", b), setup.gains, setup.tau_max, mode)
            ch.update(0.01, 0.0, REF, 0.0, DT)  # the same bumpless start for both
            taus.append(ch.update(0.01, 0.0, REF, extra, DT))
        assert taus[1] - taus[0] == pytest.approx(shift, abs=1e-9), mode
    _, e, *_, pid_integral = _run("pid", b, d, setup, e0=0.0, t_end=15.0, K=net * b)
    assert np.max(np.abs(e)) > 1e-3  # the weight pushed it first
    assert abs(e[-1]) < 1e-4
    assert setup.gains.pid.ki * pid_integral[-1] == pytest.approx(-net, rel=0.01)
