"""Sensors (rates, hold, noise, wrap) and the heave Kalman filter on a simulated trajectory."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from sim.angles import wrap_angle
from sim.uvms.estimator import HeaveKalmanFilter
from sim.uvms.sensors import DepthSensor, SensorSuite

PARAMS = tomllib.loads(
    (Path(__file__).resolve().parents[1] / "sim" / "data" / "uvms.toml").read_text()
)
SENSORS = PARAMS["sensors"]


def run_suite(seed: int, noise: bool = True, t_end: float = 1.0, dt: float = 0.001):
    suite = SensorSuite.from_params(SENSORS, seed=seed, noise=noise)
    rows, flags = [], []
    for k in range(round(t_end / dt)):
        t = k * dt
        m = suite.measure(t, 2.0 + 0.1 * t, [0.01, -0.02, 3.1 + t], [0.1, 0.2, 0.3])
        rows.append([m.depth, *m.rpy, *m.omega])
        flags.append((m.new_depth, m.new_attitude, m.new_gyro))
    return np.array(rows), np.array(flags)


def test_rates_hold_and_flags():
    rows, flags = run_suite(0)
    assert flags.sum(axis=0).tolist() == [50, 100, 100]  # one second at 1 kHz
    assert flags[0].all()
    # sample-and-hold: values only change on a new sample
    changed = np.any(np.diff(rows, axis=0) != 0, axis=1)
    new_any = flags[1:].any(axis=1)
    assert not np.any(changed & ~new_any)
    # depth samples at t = 0, 0.02, ...: held for 20 steps
    depth_idx = np.flatnonzero(flags[:, 0])
    assert np.all(np.diff(depth_idx) == 20)


def test_slow_caller_sees_latest_sample():
    s = DepthSensor(50.0, 0.0, noise=False)
    assert s.read(0.0, 1.0)
    assert not s.read(0.01, 2.0)
    assert s.read(0.1, 3.0) and s.value[0] == 3.0  # 4 samples missed, latest taken
    assert not s.read(0.119, 4.0) and s.read(0.12, 5.0)


def test_noise_statistics_off_and_determinism():
    rows, _ = run_suite(1, noise=True, t_end=20.0, dt=0.01)
    clean, _ = run_suite(1, noise=False, t_end=20.0, dt=0.01)
    err = rows - clean
    depth_err = err[::2, 0]  # one per depth sample (50 Hz, called at 100 Hz)
    assert depth_err.std() == pytest.approx(SENSORS["depth_noise_std"], rel=0.1)
    att = math.radians(SENSORS["attitude_noise_std_deg"])
    assert err[:, 1].std() == pytest.approx(att, rel=0.1)
    assert err[:, 4:].std() == pytest.approx(SENSORS["gyro_noise_std"], rel=0.1)
    # noise off reproduces the truth held at the sample times
    assert clean[0, 0] == 2.0 and np.allclose(clean[:, 4:], [0.1, 0.2, 0.3])
    again, _ = run_suite(1, noise=True, t_end=20.0, dt=0.01)
    np.testing.assert_array_equal(rows, again)
    other, _ = run_suite(2, noise=True, t_end=20.0, dt=0.01)
    assert not np.array_equal(rows, other)


def test_heading_wrap():
    assert wrap_angle(math.pi) == math.pi
    assert wrap_angle(-math.pi) == math.pi
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    rows, _ = run_suite(3, noise=True, t_end=1.0)
    assert np.all(rows[:, 3] > -math.pi) and np.all(rows[:, 3] <= math.pi)
    assert rows[-1, 3] == pytest.approx(wrap_angle(3.1 + 0.99), abs=0.05)


def test_validation():
    with pytest.raises(ValueError, match="rate_hz"):
        DepthSensor(0.0, 0.01)
    with pytest.raises(ValueError, match="noise_std"):
        DepthSensor(10.0, -1.0)
    with pytest.raises(ValueError, match="Z_ẇ"):
        HeaveKalmanFilter(10.0, 20.0, -5, -30, 100, 100, 0.002)


# --- heave filter --------------------------------------------------------------------------

ROLL, PITCH = 0.05, -0.03
C = math.cos(ROLL) * math.cos(PITCH)


def heave_truth(
    kf: HeaveKalmanFilter, w0: float, extra_force: float, t_end: float, lag: float = 0.0
):
    """Truth from model (b) itself: RK4 at 1 ms, τ_Z held over each 10 ms control step.

    Rows (t_k, z(t_k), w(t_k), τ_Z commanded over [t_k, t_k + 0.01]). With `lag` > 0 the
    plant feels the command through a first-order thruster lag the filter does not know.
    """
    dt, per = 0.001, 10
    z, w, tau = 1.0, w0, 0.0
    actual = 6.6
    g = -math.expm1(-dt / lag) if lag > 0 else 1.0
    rows = []
    for k in range(round(t_end / dt)):
        if k % per == 0:
            t = k * dt
            tau = 6.6 + 15.0 * math.sin(0.4 * t) + 8.0 * math.sin(1.3 * t)
            rows.append((t, z, w, tau))
        actual += g * (tau - actual)
        force = actual + extra_force
        k1 = kf.heave_acceleration(w, force, C)
        k2 = kf.heave_acceleration(w + 0.5 * dt * k1, force, C)
        k3 = kf.heave_acceleration(w + 0.5 * dt * k2, force, C)
        k4 = kf.heave_acceleration(w + dt * k3, force, C)
        z += dt * C * (w + dt * (k1 + k2 + k3) / 6.0)
        w += dt * (k1 + 2 * k2 + 2 * k3 + k4) / 6.0
    return rows


def run_filter(
    noise: bool, extra_force: float = 0.0, seed: int = 0, t_end: float = 60.0, lag: float = 0.0
):
    """Filter at 100 Hz on 50 Hz depth samples; RMS errors over t ≥ 5 s."""
    kf = HeaveKalmanFilter.from_params(PARAMS, z0=1.0, w0=0.0)
    truth = heave_truth(kf, w0=0.3, extra_force=extra_force, t_end=t_end, lag=lag)
    sensor = DepthSensor.from_params(SENSORS, seed=seed, noise=noise)
    est = []
    prev_tau = None
    for t, z, _w, tau in truth:
        if prev_tau is not None:
            kf.predict(0.01, prev_tau, ROLL, PITCH)
        if sensor.read(t, z):
            kf.update(float(sensor.value[0]))
        est.append((kf.z, kf.w, kf.d))
        prev_tau = tau
    ts, zs, ws = (np.array([r[i] for r in truth]) for i in range(3))
    est = np.array(est)
    late = ts >= 5.0
    rms_w = float(np.sqrt(np.mean((est[late, 1] - ws[late]) ** 2)))
    rms_z = float(np.sqrt(np.mean((est[late, 0] - zs[late]) ** 2)))
    return rms_w, rms_z, abs(est[0, 1] - ws[0]), est[:, 2], float(np.std(ws))


def test_heave_filter_noise_free_converges():
    rms_w, rms_z, first, _, w_std = run_filter(noise=False)
    assert first > 0.25 and w_std > 0.1  # starts 0.3 m/s off on a trajectory that moves
    assert rms_w < 5e-4  # measured 5.9e-5 m/s
    assert rms_z < 1e-4  # measured 2.1e-6 m


@pytest.mark.parametrize("seed", [4, 5])
def test_heave_filter_noisy(seed):
    rms_w, rms_z, _, _, _ = run_filter(noise=True, seed=seed)
    assert rms_w < 0.02  # measured 0.0128 / 0.0132 m/s, 2 mm depth noise at 50 Hz
    assert rms_z < 0.75 * SENSORS["depth_noise_std"]  # measured 1.18 / 1.22 mm < 2 mm raw


def test_heave_filter_unmodelled_force_and_lag():
    kf = HeaveKalmanFilter.from_params(PARAMS)
    rms_w, _, _, d_hat, _ = run_filter(noise=True, extra_force=10.0, seed=5, lag=0.1)
    assert rms_w < 0.02  # measured 0.0132 m/s
    expected = 10.0 / kf.m_eff  # the bias state learns the unmodelled 10 N
    assert np.mean(d_hat[-1000:]) == pytest.approx(expected, rel=0.05)  # measured 0.9 %


def test_heave_filter_without_bias_state():
    kf = HeaveKalmanFilter.from_params(PARAMS, estimate_bias=False)
    assert kf.n == 2 and len(kf.covariance) == 2
    kf.step(0.01, 6.6, 0.0)
    assert kf.d == 0.0


def test_heave_filter_deterministic():
    a = run_filter(noise=True, seed=9, t_end=10.0)
    b = run_filter(noise=True, seed=9, t_end=10.0)
    assert a[:3] == b[:3] and np.array_equal(a[3], b[3])
