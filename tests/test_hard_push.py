"""The controllers under a hard push (issue 8): anti-windup and the projection of Ĵ in the ASMC
core, the observer on the applied thrust, the channel models from the assembled UVMS, the
pitch-surge kinematics of the heave filter, the free surface, the current's acceleration, the
water density, the loss-of-control alerts, and the kick scenarios that pull it all together."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from sim.control.channel import ChannelController, ChannelGains, ChannelModel
from sim.control.observer import DisturbanceObserver
from sim.control.ops import ARRAY_OPS
from sim.control.pid import pole_placement_gains
from sim.control.smc import AdaptiveSlidingMode
from sim.reduced.simulate import sliding_mode_gains
from sim.scenario import load_scenario, with_seed
from sim.uvms.alerts import AlertThresholds, LossOfControlMonitor
from sim.uvms.config import SlidingModeSection
from sim.uvms.design import DesignModel, ModelError
from sim.uvms.disturbance_specs import PulseSpec
from sim.uvms.estimator import HeaveKalmanFilter
from sim.uvms.metrics import uvms_metrics
from sim.uvms.params import load_params
from sim.uvms.plant import PlantOptions, UVMSPlant
from sim.uvms.simulation import UVMSSimulation, simulate

LIMITS = [9.0, 9.0, 9.0, 5.0]
GAINS = SlidingModeSection().smc_gains()  # the hover channels' defaults
PAPER_GAINS = sliding_mode_gains(load_scenario("paper"))


def _double_integrator(core_factory, push, t_end=40.0, dt=0.01, b=1 / 34.0, tau_max=55.0):
    """ẍ = bτ + K(t) under the ASMC core on S = ẋ + k₁x; returns (t, x, Ĵ, σ-integral)."""
    core = core_factory(tau_max)
    x = v = 0.0
    k1 = 1.5
    out = []
    for i in range(round(t_end / dt)):
        t = i * dt
        S = v + k1 * x
        tau = core.update(S, 0.0, b, -k1 * v, 0.0, dt)
        v += dt * (b * tau + push(t))
        x += dt * v
        out.append((t, x, core.j_hat, core.integral))
    return np.array(out).T


def _kick(t: float) -> float:
    return 120.0 / 34.0 if 5.0 <= t < 7.0 else 0.0  # 120 N for 2 s on 34 kg, m/s²


# --- the ASMC core ---------------------------------------------------------------------------
def test_no_windup_against_a_step_that_saturates():
    """While τ sits at its limit neither ∫φ nor Ĵ grows in the windup direction, and after the
    push the loop comes back without the long oscillation the plain (41)-(42) give."""
    t, x, j, integ = _double_integrator(lambda m: AdaptiveSlidingMode(GAINS, m), _kick)
    during = (t >= 5.2) & (t < 7.0)
    # frozen while saturated: the states do not move in the windup direction (Ĵ > 0, ∫ > 0
    # would push τ further negative)
    assert np.all(np.diff(j[during]) <= 1e-12)
    assert np.all(np.diff(integ[during]) <= 1e-12)
    # an undamped double integrator pushed 8 m off: one undershoot, then settled
    after = t >= 20.0
    assert np.abs(x[after]).max() < 0.05
    # the same push without anti-windup (what the core did before): a growing oscillation
    plain = _double_integrator(lambda m: _PlainCore(GAINS, m), _kick)
    assert np.abs(plain[1][after]).max() > 10.0


class _PlainCore(AdaptiveSlidingMode):
    """(41)-(44) as the paper writes them: integrate always, no bound on Ĵ."""

    def update(self, S, F, b, alpha_dot, k_hat, dt):
        g = self.gains
        from sim.control.smc import sat, signed_power

        phi = signed_power(S, g)
        sigma = S + self.integral
        tau = -(F + self.j_hat + k_hat - alpha_dot + phi + g.eta_plus_gamma * sat(sigma, 0.2)) / b
        self.sigma = sigma
        self.integral += dt * phi
        self.j_hat += dt * g.lam * sigma
        return max(-self.tau_max, min(self.tau_max, tau))


def test_j_hat_stays_in_its_interval():
    """Ĵ is projected onto [−J̄, J̄]: a given bound holds under a push that would take Ĵ past it
    (actuator ample, so no anti-windup freeze), and the default J̄ = |b| τ_max holds under a
    push twice the actuator's authority for 60 s."""
    b = 1 / 34.0
    core = AdaptiveSlidingMode(dataclasses.replace(PAPER_GAINS, lam=5.0), 1000.0, j_max=0.5)
    _, x, j, _ = _double_integrator(lambda m, c=core: c, lambda t: 1.0, t_end=60.0, tau_max=1000)
    assert np.abs(j).max() == pytest.approx(0.5)  # reached and held at the bound
    assert np.abs(x).max() < 1.0  # the rest of (44) still holds the loop
    core = AdaptiveSlidingMode(dataclasses.replace(PAPER_GAINS, lam=5.0), 55.0)
    _, _, j, _ = _double_integrator(lambda m, c=core: c, lambda t: 2 * b * 55.0, t_end=60.0)
    assert np.abs(j).max() <= b * 55.0 + 1e-12


def test_anti_windup_is_elementwise_on_arrays():
    core = AdaptiveSlidingMode(GAINS, 1.0, ARRAY_OPS, np.zeros(2), np.zeros(2))
    tau = core.update(np.array([5.0, 0.001]), 0.0, 1.0, 0.0, 0.0, 0.01)
    assert tau[0] == -1.0 and abs(tau[1]) < 1.0
    assert core.integral[0] == 0.0 and core.j_hat[0] == 0.0  # saturated: frozen
    assert core.integral[1] > 0.0 and core.j_hat[1] > 0.0  # free: integrates as (41), (42)


def test_inverse_of_44_reproduces_tau():
    core = AdaptiveSlidingMode(GAINS, 55.0)
    S, F, b, ad, k = 0.07, -0.3, 1 / 34.0, 0.02, 0.4
    for tau in (-40.0, 0.0, 12.5):
        core.reset(0.0, core.j_hat_for(tau, S, F, b, ad, k))
        assert core.update(S, F, b, ad, k, 0.01) == pytest.approx(tau, abs=1e-9)


# --- the observer on the applied thrust ------------------------------------------------------
def _channel_against_weak_actuator(pass_applied: bool) -> float:
    """A depth channel whose actuator delivers at most 60 % of the channel's limit (as the
    allocator's scaling or a weak thruster would); no disturbance at all. Returns |K̂| at the end,
    m/s²: anything but ≈ 0 is the actuator's shortfall mistaken for a disturbance."""
    b, tau_max, dt = 1 / 34.0, 55.0, 0.01
    g = ChannelGains(1.5, GAINS, 1.0, 1.0, pole_placement_gains(b, 0.15, 1.5))
    ch = ChannelController(ChannelModel("depth", b), g, tau_max, "ndo-asmc")
    x = v = 0.0
    applied = 0.0
    for i in range(3000):
        ref = (2.0 if i * dt > 1.0 else 0.0, 0.0, 0.0)  # a 2 m step: saturates for seconds
        tau = ch.update(x, v, ref, 0.0, dt, applied if pass_applied else None)
        applied = max(-0.6 * tau_max, min(0.6 * tau_max, tau))
        v += dt * b * applied
        x += dt * v
        if 3.0 < i * dt < 4.0:
            peak = abs(ch.out.k_hat)
    return peak


def test_observer_uses_the_applied_thrust():
    on_applied = _channel_against_weak_actuator(True)
    on_command = _channel_against_weak_actuator(False)
    assert on_applied < 0.01  # Euler residual only (0.1 N on 34 kg)
    assert on_command > 10 * on_applied  # on the command it sees the shortfall as a push


def test_observer_estimate_converges_on_applied_input():
    obs = DisturbanceObserver((1.0, 2.0))
    x1 = x2 = 0.0
    K, b, dt = 0.5, 0.1, 0.001
    obs.reset_to((x1, x2))
    for _ in range(5000):
        obs.advance((x1, x2), (x2,), 0.0, b, 1.0, dt)
        x2n = x2 + dt * (b * 1.0 + K)
        x1 += dt * x2
        x2 = x2n
    assert obs.estimate((x1, x2)) == pytest.approx(K, abs=1e-3)


# --- design model, estimator, plant ----------------------------------------------------------
def test_channel_models_come_from_the_assembled_uvms():
    plant = UVMSPlant(rho=1025.0)
    plant.reset(position_ned=(0, 0, 5), joint_angles=np.radians([0, 0, 135, 0]))
    d = DesignModel.from_plant(plant)
    M6 = plant.mass_matrix()[:6, :6]
    b = np.diag(np.linalg.inv(M6))
    assert d.m_eff == pytest.approx(1 / b[2]) and d.i_eff == pytest.approx(1 / b[5])
    p = load_params()
    table = p.vehicle.inertia[2] - p.vehicle.added_mass.N_rdot
    assert d.i_eff > 1.05 * table  # the arm and the CG offset: the table is ~9 % low
    e = DesignModel.from_plant(plant, error=ModelError(heave_mass=0.2, damping=-0.5))
    assert e.m_eff == pytest.approx(1.2 * d.m_eff) and e.Z_w == pytest.approx(0.5 * d.Z_w)
    # fresh water scales added mass (so m_eff) and damping as well as buoyancy
    f = DesignModel.from_plant(UVMSPlant(rho=1000.0), q=plant.q)
    assert f.m_eff < d.m_eff and f.Z_w == pytest.approx(d.Z_w * 1000 / 1025)
    assert f.buoyancy == pytest.approx(d.buoyancy * 1000 / 1025)


def test_scenario_model_error_knob_reaches_every_designed_part():
    sc = load_scenario("kick")
    me = sc.control.model_error.model_copy(update={"heave_mass": 0.25, "yaw_inertia": -0.1})
    sc = sc.model_copy(update={"control": sc.control.model_copy(update={"model_error": me})})
    exact = DesignModel.from_plant(UVMSSimulation(load_scenario("kick")).plant)
    sim = UVMSSimulation(sc)
    assert sim.design.m_eff == pytest.approx(1.25 * exact.m_eff)
    assert sim.hover.heave.m_eff == sim.design.m_eff == sim.estimator.m_eff
    assert sim.hover.yaw.i_eff == pytest.approx(0.9 * exact.i_eff)
    assert sim.hover.depth.model.b == pytest.approx(1 / sim.design.m_eff)
    # the PID is tuned on it too: k_p = 3ω²/b
    assert sim.hover.depth.pid.gains.kp == pytest.approx(3 * 1.5**2 * sim.design.m_eff)


def test_water_density_scales_added_mass_and_damping_in_the_plant():
    sea, pool = UVMSPlant(rho=1025.0), UVMSPlant(rho=1000.0)
    np.testing.assert_allclose(pool.M_A_diag, sea.M_A_diag * 1000 / 1025)
    np.testing.assert_allclose(pool.D_lin, sea.D_lin * 1000 / 1025)
    np.testing.assert_allclose(pool.D_quad, sea.D_quad * 1000 / 1025)


def test_heave_filter_has_the_pitch_surge_term():
    """Surging at 1 m/s pitched 17° nose down with w = u tan θ the depth does not change; the
    filter knowing u holds ẑ and ż ≈ 0; without u it would drift at −u sin θ ≈ 0.3 m/s."""
    theta, u = math.radians(-17.0), 1.0
    w = -u * math.tan(-theta)  # ż = −u sinθ + w cosθ = 0
    kw = dict(mass=34.0, Z_wdot=0.0, Z_w=0.0, Z_ww=0.0, weight=0.0, buoyancy=0.0)
    kf = HeaveKalmanFilter(**kw, depth_noise_std=0.002, z0=1.0, w0=w, estimate_bias=False)
    for _ in range(200):
        kf.predict(0.01, 0.0, 0.0, theta, u=u)
    assert kf.z == pytest.approx(1.0, abs=1e-9)
    assert kf.depth_rate(0.0, theta, u=u) == pytest.approx(0.0, abs=1e-12)
    kf0 = HeaveKalmanFilter(**kw, depth_noise_std=0.002, z0=1.0, w0=w, estimate_bias=False)
    for _ in range(200):
        kf0.predict(0.01, 0.0, 0.0, theta)
    assert abs(kf0.z - 1.0) > 0.4


def test_free_surface_a_buoyant_vehicle_floats():
    """Thrust off, released at 1 m: it rises, breaks the surface and floats with the top of the
    hull out, at the submerged fraction where buoyancy balances weight; it does not fly."""
    p = load_params()
    plant = UVMSPlant(p, rho=1025.0)
    plant.reset(position_ned=(0, 0, 1.0), joint_angles=np.radians([0, 0, 135, 0]))
    zs = []
    for _ in range(40_000):
        plant.step(0.001)
        zs.append(plant.depth)
    zs = np.array(zs)
    s_eq = (p.weight - p.vehicle.arm_buoyancy) / plant.body_buoyancy
    z_eq = (s_eq - 0.5) * plant.hull_height
    assert zs.min() > -plant.hull_height / 2  # never left the water entirely
    assert np.mean(zs[-5000:]) == pytest.approx(z_eq, abs=0.02)
    assert 0.0 < z_eq < plant.hull_height / 2  # the hull's top is out of the water
    assert plant.submerged_fraction() < 1.0
    # deep, nothing changes: full buoyancy, full added mass
    deep = UVMSPlant(p)
    deep.reset(position_ned=(0, 0, 5.0))
    assert deep.submerged_fraction() == 1.0


def test_accelerating_current_pushes_with_added_and_displaced_mass():
    """A uniformly accelerating current adds (M_A + ρV) Rᵀ v̇_c to the body's force (arm
    hydrodynamics off to isolate the vehicle term)."""
    plant = UVMSPlant(options=PlantOptions(arm_hydrodynamics=False))
    plant.reset(position_ned=(0, 0, 5.0), rpy=(0.0, 0.0, 0.4))
    a_c = np.array([0.3, -0.1, 0.05])
    q, v = plant.q, plant.v
    base = plant.accelerations(q, v, current_ned=np.zeros(3))
    pushed = plant.accelerations(q, v, current_ned=np.zeros(3), current_accel_ned=a_c)
    M = plant.mass_matrix(q)
    f = M @ (pushed - base)
    expected = (plant.M_A_diag[:3] + plant.body_buoyancy / plant.g) * (plant.rotation.T @ a_c)
    np.testing.assert_allclose(f[:3], expected, atol=1e-9)


def test_closed_loop_passes_the_current_acceleration():
    """An ambient current's acceleration reaches the plant (held with the current over each
    control period); a water jet's does not (a free jet at ambient pressure, drag only)."""
    sc = load_scenario("pool-depth")  # two water jets from 20 s
    sc = sc.model_copy(update={"simulation": sc.simulation.model_copy(update={"duration": 1})})
    sim = UVMSSimulation(sc)
    sim.add_disturbance({"kind": "current", "mean": [0.2, 0.0, 0.0], "mu": 1.0, "sigma": 0.2})
    seen = []
    for _ in range(300):
        before = sim.disturbances.ambient_current_ned()
        sim.step()
        if sim.k % sim.control_every == 1 and sim.k > 1:  # none at t = 0 (by design)
            now = sim.disturbances.ambient_current_ned()
            seen.append(np.allclose(sim.current_accel, (now - before) / sim.control_dt))
    assert all(seen) and np.abs(sim.current_accel).max() > 0.0
    # pool-depth with its horizontal jet on at 1 s, not 20 s (no need to hover 20 s first):
    # at 1.25 s the jet is half way up its 0.5 s rise, its speed changing fastest
    pool = load_scenario("pool-depth")
    early = [d.model_copy(update={"t_on": 1.0}) if d.id == "jet-horizontal" else d
             for d in pool.disturbances]  # fmt: skip
    jets = UVMSSimulation(pool.model_copy(update={"disturbances": early}))
    jets.run_for(1.25)  # the horizontal jet is rising
    assert np.abs(jets.current).max() > 0.05 and not jets.current_accel.any()


# --- alerts ----------------------------------------------------------------------------------
def test_alert_raised_and_cleared_with_hysteresis():
    m = LossOfControlMonitor(AlertThresholds(depth_error_m=0.5))
    dt = 0.01
    for _ in range(30):  # 0.3 s beyond: too short to raise
        m.update(dt, 0.6, 0, 0, 0, 0.0)
    assert m.active == []
    for _ in range(60):
        m.update(dt, 0.6, 0, 0, 0, 0.0)
    assert m.active == ["depth"]
    for _ in range(500):  # back under the limit but above 80 % of it: stays raised
        m.update(dt, 0.45, 0, 0, 0, 0.0)
    assert m.active == ["depth"]
    for _ in range(150):  # below 80 % for 1.5 s: not yet
        m.update(dt, 0.1, 0, 0, 0, 0.0)
    assert m.active == ["depth"]
    for _ in range(60):
        m.update(dt, 0.1, 0, 0, 0, 0.0)
    assert m.active == []
    for _ in range(100):
        m.update(dt, 0.0, 20.0, 35.0, -25.0, 0.05)
    assert m.active == ["heading", "pitch", "roll", "surfaced"]
    with pytest.raises(ValueError):
        AlertThresholds(depth_error_m=-1.0)


def test_surfaced_alert_on_a_broach():
    """Issue 24.3: hovering at 0.3 m, 80 N up for 5 s puts 60 % of the hull out of the water for
    4.5 s while the CB is above the surface only 0.24 s (under the 0.5 s raise delay). The alert
    watches the hull: raised 0.5 s after any of it is out, up while it stays out, cleared 2 s
    after it is back under."""
    sc = load_scenario("kick")
    up = PulseSpec(kind="pulse", axis="Z", magnitude=-80.0, duration=5.0, t_on=2.0, id="up")
    sc = sc.model_copy(
        update={
            "disturbances": [up.model_copy(update={"frame": "ned"})],
            "initial": sc.initial.model_copy(update={"depth": 0.3}),
            "setpoints": sc.setpoints.model_copy(update={"depth": 0.3}),
            "simulation": sc.simulation.model_copy(update={"duration": 12.0}),
        }
    )
    d = simulate(sc)
    t, out, alert = d["t_s"], d["submerged_fraction"] < 1.0, d["alert_surfaced"] == 1.0
    assert out.mean() * 12.0 > 4.0 and d["submerged_fraction"].min() < 0.5  # the broach
    assert (d["depth_m"] < 0).mean() * 12.0 < 0.5  # the CB alone would never raise it
    first, last = t[out][0], t[out][-1]
    assert t[alert][0] == pytest.approx(first + 0.5, abs=0.02)
    assert alert[(t > first + 0.55) & (t <= last)].all()
    assert t[alert][-1] == pytest.approx(last + 2.0, abs=0.02) and not alert[-1]


# --- the kicks -------------------------------------------------------------------------------
def _settle_after(t, err, t_end, band):
    """Seconds after t_end until |err| stays within band (inf if it never does)."""
    out = np.nonzero((t > t_end) & (np.abs(err) > band))[0]
    if not len(out):
        return 0.0
    return math.inf if out[-1] == len(t) - 1 else float(t[out[-1]] - t_end)


@pytest.fixture(scope="module")
def kick_runs():
    sc = load_scenario("kick")
    sc = sc.model_copy(update={"simulation": sc.simulation.model_copy(update={"duration": 33})})
    return {m: simulate(sc, m, m) for m in ("pid", "asmc", "ndo-asmc")}


def test_heave_kick_all_controllers_recover(kick_runs):
    """120 N down for 2 s (10-12 s): back within ±5 cm within 20 s; NDO-ASMC's peak error no
    worse than PID's; the depth channel's saturation is counted; the alert rose and cleared."""
    peaks = {}
    for mode, d in kick_runs.items():
        t, e = d["t_s"], d["depth_error_m"]
        assert _settle_after(t, e, 12.0, 0.05) <= 20.0, mode
        assert np.abs(e[t > 32.0]).max() < 0.05, mode
        peaks[mode] = np.abs(e[t > 9.0]).max()
        m = uvms_metrics(d, 5.0, LIMITS)
        assert m["channel_saturation_fraction_depth"] > 0.02, mode
        assert d["alert_depth"].max() == 1.0 and d["alert_depth"][-1] == 0.0, mode
    assert peaks["ndo-asmc"] <= peaks["pid"]


def test_yaw_kick_all_controllers_recover():
    """10 N·m about z for 2 s saturates the 5 N·m heading channel: back within ±1° in 20 s."""
    sc = load_scenario("kick")
    kick = PulseSpec(kind="pulse", axis="N", magnitude=10.0, duration=2.0, t_on=3.0, id="yaw")
    sc = sc.model_copy(
        update={
            "disturbances": [kick],
            "simulation": sc.simulation.model_copy(update={"duration": 25.0}),
        }
    )
    peaks = {}
    for mode in ("pid", "asmc", "ndo-asmc"):
        d = simulate(sc, mode, mode)
        t, h = d["t_s"], d["heading_error_deg"]
        assert d["chan_sat_heading"][(t > 3.3) & (t < 5.0)].mean() > 0.8, mode
        assert _settle_after(t, h, 5.0, 1.0) <= 20.0, mode
        peaks[mode] = np.abs(h).max()
    assert peaks["ndo-asmc"] <= peaks["pid"]


@pytest.mark.parametrize(("magnitude", "duration", "turns"), [(30.0, 5.0, 2.0), (8.0, 2.0, 0.0)])
def test_yaw_kick_through_the_wrap_recovers(magnitude, duration, turns):
    """Issue 24.1: a 30 N·m / 5 s yaw kick (the channel has 5 N·m) spins the vehicle more than
    two turns, through the ±180° wrap of the heading error a dozen times; every controller is
    back within ±1° within 10 s of the kick's end, Ĵ and K̂ stay within the channel's authority
    (K̂ projected, the integrators held across the wrap) and the heading alert is down once the
    error is. The 8 N·m / 2 s kick does not wrap and recovers as fast."""
    sc = load_scenario("kick")
    kick = PulseSpec(
        kind="pulse", axis="N", magnitude=magnitude, duration=duration, t_on=2.0, id="yaw"
    )
    end = 2.0 + duration
    sc = sc.model_copy(
        update={
            "disturbances": [kick],
            "simulation": sc.simulation.model_copy(update={"duration": end + 12.0}),
        }
    )
    for mode in ("pid", "asmc", "ndo-asmc"):
        d = simulate(sc, mode, mode)
        t, h = d["t_s"], d["heading_error_deg"]
        spun = np.unwrap(np.radians(d["heading_deg"]))
        assert np.ptp(spun) / (2 * math.pi) >= turns, mode  # the push this test is about
        assert _settle_after(t, h, end, 1.0) <= 10.0, mode
        assert np.abs(d["j_hat_heading_Nm"]).max() < 0.5, mode
        # K̄ = |b| τ_max: the channel's 5 N·m, recorded in N·m
        assert np.abs(d["k_hat_heading_Nm"]).max() <= 5.0 + 1e-9, mode
        assert d["alert_heading"][t > end + 10.0].max() == 0.0, mode


def test_observer_projection_bounds_the_estimate_only_outside():
    obs = DisturbanceObserver((1.0, 1.0))
    obs.reset_to((0.3, 0.1), 0.7)
    obs.project((0.3, 0.1), 1.0)
    assert obs.estimate((0.3, 0.1)) == pytest.approx(0.7)  # inside: untouched
    obs.reset_to((0.3, 0.1), 4.0)
    obs.project((0.3, 0.1), 1.0)
    assert obs.estimate((0.3, 0.1)) == pytest.approx(1.0)
    obs.reset_to((0.3, 0.1), -4.0)
    obs.project((0.3, 0.1), 1.0)
    assert obs.estimate((0.3, 0.1)) == pytest.approx(-1.0)


def test_heading_integrators_hold_far_off_heading():
    """Beyond ±90° of heading error (where the error can wrap) σ's integral, Ĵ and PID's
    integral do not move; inside the band they integrate as (41)-(42)."""
    b, dt = 1 / 2.7, 0.01
    g = ChannelGains(1.5, GAINS, 1.0, 1.0, pole_placement_gains(b, 0.2, 1.5))
    for mode in ("asmc", "pid"):
        far = ChannelController(ChannelModel("heading", b, angular=True), g, 5.0, mode)
        near = ChannelController(ChannelModel("heading", b, angular=True), g, 5.0, mode)
        states = []
        for ch, x1 in ((far, 2.0), (near, 0.02)):
            ch.update(x1, 0.0, (0.0, 0.0, 0.0), 0.0, dt)  # the bumpless start sets the states
            start = (ch.core.integral, ch.core.j_hat, ch.pid.integral)
            for _ in range(50):
                ch.update(x1, 0.0, (0.0, 0.0, 0.0), 0.0, dt)
            states.append((start, (ch.core.integral, ch.core.j_hat, ch.pid.integral)))
        assert states[0][0] == states[0][1], mode  # far: held
        k = 2 if mode == "pid" else 0
        assert states[1][0][k] != states[1][1][k], mode  # near: integrates


def test_with_seed_overrides_a_scenarios_seed():
    sc = load_scenario("sea")
    assert with_seed(sc, 42).seed == 42 and with_seed(sc, None) is sc
    with pytest.raises(ValueError):
        with_seed(sc, -1)
