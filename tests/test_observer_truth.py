"""The observer's "true disturbance" is defined on the channel's own model (docs/model.md,
"The observers' truth"): with the plant's true values in the channel's states, the NDO's error
against it is the observer's own error, which shrinks at the observer's rate f₂."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.scenario import load_scenario
from sim.uvms.hover import HeaveModel, depth_rates
from sim.uvms.simulation import RECORD_COLUMNS, UVMSSimulation


def _quiet_pool(seconds: float, ramp_rate: float | None = None):
    """pool-depth without jets and without sensor noise."""
    sc = load_scenario("pool-depth")
    sim = sc.simulation.model_copy(update={"duration": seconds})
    sensors = sc.sensors.model_copy(update={"noise": False})
    control = sc.control
    if ramp_rate is not None:
        depth = control.depth.model_copy(update={"ramp_rate": ramp_rate})
        control = control.model_copy(update={"depth": depth})
    return sc.model_copy(
        update={"simulation": sim, "sensors": sensors, "control": control, "disturbances": []}
    )


def _record(sim: UVMSSimulation, seconds: float) -> dict[str, np.ndarray]:
    rows = []
    for _ in range(round(seconds / sim.control_dt)):
        for _ in range(sim.control_every):
            sim.step()
        rows.append(sim.record_row())
    return {c: np.array([r[i] for r in rows]) for i, c in enumerate(RECORD_COLUMNS)}


def test_depth_rates_are_the_ned_rows_of_the_body_velocity_and_its_derivative():
    """ż and z̈ against a finite difference of R(t) v(t) for a rotating, accelerating body."""

    def rot(t: float) -> np.ndarray:  # pitch θ(t) = 0.3 t about body y, then yaw 0.2 t
        th, ps = 0.3 * t, 0.2 * t
        ry = np.array(
            [[math.cos(th), 0, math.sin(th)], [0, 1, 0], [-math.sin(th), 0, math.cos(th)]]
        )
        rz = np.array(
            [[math.cos(ps), -math.sin(ps), 0], [math.sin(ps), math.cos(ps), 0], [0, 0, 1]]
        )
        return rz @ ry

    def nu(t: float) -> np.ndarray:
        return np.array([0.5 + 0.1 * t, -0.2, 0.3 - 0.05 * t, 0.0, 0.0, 0.0])

    t, h = 1.3, 1e-5
    omega = np.array([-math.sin(0.3 * t) * 0.2, 0.3, math.cos(0.3 * t) * 0.2])  # body rates
    n = nu(t)
    n[3:] = omega
    nd = (nu(t + h) - nu(t - h)) / (2 * h)
    z_dot, z_ddot = depth_rates(rot(t), n, nd)
    p = [(rot(s) @ nu(s)[:3])[2] for s in (t - h, t, t + h)]
    assert z_dot == pytest.approx(p[1], abs=1e-9)
    assert z_ddot == pytest.approx((p[2] - p[0]) / (2 * h), rel=1e-5)


def test_heave_velocity_inverts_the_channels_kinematics():
    w = HeaveModel.heave_velocity(0.76, 0.05, math.radians(33.0), 0.0)
    assert w * math.cos(math.radians(33.0)) * math.cos(0.05) == pytest.approx(0.76)
    w = HeaveModel.heave_velocity(0.0, 0.0, math.radians(17.0), 1.0)  # level flight, trimmed
    assert w == pytest.approx(math.tan(math.radians(17.0)))


def test_observer_error_vanishes_at_the_observers_rate_on_a_constant_push():
    """No noise, a 15 N constant push down from 10 s: the estimate misses the jump, then the
    error decays as e^(−f₂ t) (f₂ = 1/s here), to < 3 % of the push after 5 time constants."""
    sc = _quiet_pool(25.0)
    f2 = sc.control.depth.f2
    sim = UVMSSimulation(sc, "ndo-asmc", "ndo-asmc")
    sim.add_disturbance(
        {"kind": "step", "axis": "Z", "magnitude": 15.0, "t_on": 10.0, "frame": "ned"}
    )
    d = _record(sim, 25.0)
    t, e = d["t_s"], d["k_hat_depth_N"] - d["k_true_depth_N"]
    at = {s: float(e[np.searchsorted(t, 10.0 + s / f2 - 1e-9)]) for s in (0.05, 1.0, 2.0)}
    assert abs(at[0.05]) > 13.0  # the jump is missed
    assert at[1.0] / at[0.05] == pytest.approx(math.exp(-1.0), abs=0.07)
    assert at[2.0] / at[0.05] == pytest.approx(math.exp(-2.0), abs=0.07)
    late = t > 10.0 + 5.0 / f2
    assert np.max(np.abs(e[late])) < 0.03 * 15.0
    assert np.mean(d["k_true_depth_N"][late]) == pytest.approx(15.0, rel=0.05)


def test_truth_and_estimate_agree_through_a_fast_20m_descent():
    """A 20 m descent at 1 m/s (the channel saturated, the vehicle pitched ~33° and drifting
    forward at ~0.27 m/s while the channel assumes u = 0). On the channel's model the observer
    tracks its truth: once the descent is steady (17-28 s, 5/f₂ after the pitch settles at
    ~12 s) the lumped disturbance is ~−19 N and changes slowly (|K̇| ≲ 1 N/s), so a first-order
    observer at f₂ = 1/s lags it by about |K̇|/f₂ ≲ 1 N; 2 N is that with a margin for the pitch
    oscillation. The old truth (body heave acceleration at the true heave velocity) said ~−5 N
    here, 13 N from the estimate."""
    sc = _quiet_pool(40.0, ramp_rate=1.0)
    sim = UVMSSimulation(sc, "ndo-asmc", "ndo-asmc")
    sim.run_for(5.0)
    sim.set_setpoints(depth=21.0)
    d = _record(sim, 30.0)
    t = d["t_s"]
    steady = (t > 17.0) & (t < 28.0)
    k, k_hat = d["k_true_depth_N"][steady], d["k_hat_depth_N"][steady]
    assert np.mean(d["pitch_deg"][steady]) > 25.0 and np.min(d["chan_sat_depth"][steady]) > 0.5
    assert np.mean(k) < -15.0  # a large disturbance on the channel's model
    assert np.max(np.abs(k_hat - k)) < 2.0
    assert abs(float(np.mean(k_hat - k))) < 0.5
