"""Disturbances: windows, determinism by seed, statistics of the stochastic models, frames."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import welch
from scipy.spatial.transform import Rotation

from sim.expr import ExpressionError
from sim.uvms.disturbances import (
    DisturbanceSet,
    GaussMarkovCurrent,
    Pulse,
    Step,
    TimeFunctionLoad,
    WaterJet,
    WaveForce,
)

I3 = np.eye(3)


def rot(yaw=0.0, pitch=0.0, roll=0.0) -> np.ndarray:
    """R_b^n for ZYX Euler angles (Fossen): body → NED."""
    return Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_matrix()


def test_time_function_window():
    k = TimeFunctionLoad("5*sin(0.1*t) + 6*cos(0.3*t)", axis="M", t_on=20.0, t_off=40.0)
    assert np.all(k.wrench_body(19.999, I3) == 0.0)
    w = k.wrench_body(20.0, I3)
    assert w[4] == pytest.approx(5 * math.sin(2.0) + 6 * math.cos(6.0))
    assert np.count_nonzero(w) == 1
    assert k.wrench_body(40.0, I3)[4] != 0.0
    assert np.all(k.wrench_body(40.001, I3) == 0.0)
    assert k.remaining(25.0) == pytest.approx(15.0)
    with pytest.raises(ExpressionError):
        TimeFunctionLoad("__import__('os')", axis="M")
    with pytest.raises(ValueError, match="axis"):
        TimeFunctionLoad("t", axis="Q")
    with pytest.raises(ValueError, match="t_off"):
        Step("Z", 1.0, t_on=5.0, t_off=1.0)
    with pytest.raises(ValueError, match="finite"):
        Step("Z", math.nan)


def test_pulse_shape_and_repeat():
    p = Pulse("Y", 40.0, duration=2.0, t_on=1.0, rise_time=0.5, period=5.0, t_off=20.0)
    y = [p.wrench_body(t, I3)[1] for t in (0.9, 1.0, 1.25, 1.5, 2.0, 2.75, 3.0, 3.5, 6.25)]
    assert y[0] == 0.0 and y[1] == 0.0
    assert y[2] == pytest.approx(20.0)  # half-way up the raised cosine
    assert y[3] == pytest.approx(40.0) and y[4] == pytest.approx(40.0)
    assert y[5] == pytest.approx(20.0) and y[6] == pytest.approx(0.0, abs=1e-12)
    assert y[7] == 0.0
    assert y[8] == pytest.approx(20.0)  # second burst, from t = 6
    single = Pulse("Z", 10.0, duration=1.0, t_on=2.0, rise_time=0.0)
    assert single.t_off == 3.0 and single.wrench_body(2.5, I3)[2] == 10.0
    with pytest.raises(ValueError, match="period"):
        Pulse("Z", 1.0, duration=2.0, period=1.0)
    with pytest.raises(ValueError, match="rise_time"):
        Pulse("Z", 1.0, duration=1.0, rise_time=0.6)


def test_ned_force_rotates_into_body():
    # 10 N north on a vehicle yawed +90° (facing east): the force is on its port side (−y).
    s = Step("X", 10.0, frame="ned")
    np.testing.assert_allclose(
        s.wrench_body(0.0, rot(yaw=math.pi / 2))[:3], [0, -10, 0], atol=1e-12
    )
    # 10 N down on a vehicle pitched 30° nose up: body x gets −10 sin θ, body z 10 cos θ.
    d = Step("Z", 10.0, frame="ned")
    th = math.radians(30)
    got = d.wrench_body(0.0, rot(pitch=th))
    np.testing.assert_allclose(got[:3], [-10 * math.sin(th), 0, 10 * math.cos(th)], atol=1e-12)
    # a NED moment rotates like a vector as well; body-frame loads do not rotate
    m = Step("N", 2.0, frame="ned")
    np.testing.assert_allclose(
        m.wrench_body(0.0, rot(pitch=th))[3:], [-2 * math.sin(th), 0, 2 * math.cos(th)], atol=1e-12
    )
    b = Step("Z", 10.0, frame="body")
    np.testing.assert_allclose(b.wrench_body(0.0, rot(pitch=th)), [0, 0, 10, 0, 0, 0])
    # general check against R^T
    R = rot(0.3, -0.2, 0.1)
    for axis, i in (("X", 0), ("Y", 1), ("Z", 2)):
        e = np.zeros(3)
        e[i] = 3.0
        got = Step(axis, 3.0, frame="ned").wrench_body(0.0, R)[:3]
        np.testing.assert_allclose(got, R.T @ e, atol=1e-12)
        np.testing.assert_allclose(R @ got, e, atol=1e-12)


def run_current(seed, dt=0.1, steps=200):
    c = GaussMarkovCurrent(mean=[0.2, 0, 0], mu=0.1, sigma=0.05, seed=seed)
    out = []
    for k in range(steps):
        c.advance(k * dt, dt)
        out.append(c.current_ned(k * dt).copy())
    return np.array(out)


def test_determinism_by_seed():
    np.testing.assert_array_equal(run_current(7), run_current(7))
    assert not np.array_equal(run_current(7), run_current(8))

    def set_series(extra: bool):
        ds = DisturbanceSet(seed=3)
        ds.add(WaveForce(axes=("X", "Z"), gain=5.0, id="waves"))
        if extra:
            ds.add(GaussMarkovCurrent(id="cur"))
            ds.add(WaterJet([0, 1, 0], 0.5, duration=1.0, period=2.0, jitter=0.2, id="jet"))
        ds.add(GaussMarkovCurrent(mean=0.1, id="current"))
        rows = []
        for k in range(300):
            t = k * 0.05
            ds.advance(t, 0.05)
            ds.wrench_body(t, I3)
            ds.current_ned(t)
            rows.append(np.concatenate([ds.last_wrench["waves"], ds.last_current["current"]]))
        return np.array(rows)

    a, b = set_series(False), set_series(False)
    np.testing.assert_array_equal(a, b)
    # adding other stochastic disturbances does not change these items' streams
    np.testing.assert_array_equal(a, set_series(True))


def test_gauss_markov_stationary_std():
    mu, sigma, dt = 0.5, 0.2, 0.05
    c = GaussMarkovCurrent(
        mean=[0.3, -0.1, 0.0], mu=mu, sigma=sigma, max_speed=10.0, seed=11, start_stationary=True
    )
    n = 200_000  # 10 000 s, 5 000 correlation times
    v = np.empty((n, 3))
    for k in range(n):
        c.advance(k * dt, dt)
        v[k] = c.velocity
    theory = sigma / math.sqrt(2 * mu)
    std = v.std(axis=0)
    # sampling error of the std over ~5 000 independent times is about 1 %; allow 5 %
    np.testing.assert_allclose(std, theory, rtol=0.05)
    np.testing.assert_allclose(v.mean(axis=0), [0.3, -0.1, 0.0], atol=0.05 * theory * 3)
    # the same std with a 10x larger step (exact discretisation)
    c2 = GaussMarkovCurrent(mu=mu, sigma=sigma, max_speed=10.0, seed=12, start_stationary=True)
    v2 = np.empty((20_000, 3))
    for k in range(20_000):
        c2.advance(k * 0.5, 0.5)
        v2[k] = c2.velocity
    np.testing.assert_allclose(v2.std(axis=0), theory, rtol=0.05)


def test_gauss_markov_clamp():
    c = GaussMarkovCurrent(mean=[0.4, 0, 0], mu=0.01, sigma=1.0, max_speed=0.5, seed=1)
    for k in range(2000):
        c.advance(k * 0.1, 0.1)
        assert np.linalg.norm(c.current_ned(k * 0.1)) <= 0.5 + 1e-12
    with pytest.raises(ValueError, match="mu"):
        GaussMarkovCurrent(mu=0.0)
    with pytest.raises(ValueError, match="max_speed"):
        GaussMarkovCurrent(mean=2.0, max_speed=1.0)


def test_wave_spectrum_peak_and_variance():
    omega_e, lam, gain, dt = 1.2, 0.1, 4.0, 0.05
    w = WaveForce(axes=("Z",), gain=gain, damping=lam, omega_e=omega_e, seed=5)
    n = 2**17  # 6 554 s
    y = np.empty(n)
    for k in range(n):
        w.advance(k * dt, dt)
        y[k] = w.wrench_body(k * dt, I3)[2]
    f, p = welch(y, fs=1 / dt, nperseg=4096)
    peak = 2 * math.pi * f[np.argmax(p)]
    assert abs(peak - omega_e) / omega_e < 0.05
    np.testing.assert_allclose(y.std(), w.stationary_std[0], rtol=0.08)
    # variance independent of dt: a 4x coarser step gives the same std
    w2 = WaveForce(axes=("Z",), gain=gain, damping=lam, omega_e=omega_e, seed=6)
    y2 = np.empty(n // 4)
    for k in range(n // 4):
        w2.advance(k * 4 * dt, 4 * dt)
        y2[k] = w2.load()[0]
    np.testing.assert_allclose(y2.std(), w.stationary_std[0], rtol=0.1)


def test_water_jet_schedule_and_jitter():
    jet = WaterJet([0, 2, 0], 0.8, duration=3.0, t_on=5.0, rise_time=0.5, period=10.0, t_off=40.0)
    assert np.all(jet.current_ned(4.0) == 0.0)
    np.testing.assert_allclose(jet.current_ned(6.0), [0, 0.8, 0])
    assert np.all(jet.current_ned(9.0) == 0.0)
    np.testing.assert_allclose(jet.current_ned(16.5), [0, 0.8, 0])
    assert np.all(jet.current_ned(46.0) == 0.0)
    j1 = WaterJet([1, 0, 0], 1.0, duration=1.0, period=2.0, jitter=0.3, seed=4, rise_time=0.0)
    j2 = WaterJet([1, 0, 0], 1.0, duration=1.0, period=2.0, jitter=0.3, seed=4, rise_time=0.0)
    # the same per-burst speeds whatever the order and density of queries
    coarse = [j1.speed_at(2 * k + 0.5) for k in range(10)]
    fine = [j2.speed_at(t) for t in np.arange(0, 20, 0.01)]
    assert coarse == [j2.speed_at(2 * k + 0.5) for k in range(10)]
    assert len(set(coarse)) == 10 and max(fine) > 0
    with pytest.raises(RuntimeError, match="generator"):
        WaterJet([1, 0, 0], 1.0, duration=1.0, jitter=0.1).speed_at(0.5)


def test_set_composition_and_active():
    ds = DisturbanceSet(seed=0)
    a = ds.add(Step("Z", 5.0, t_on=0.0, t_off=10.0))
    b = ds.add(Step("Z", -2.0, id="down"))
    c = ds.add(TimeFunctionLoad("t", axis="N", t_on=1.0, t_off=3.0))
    ds.add(GaussMarkovCurrent(mean=[0.1, 0, 0], sigma=0.0, id="cur"))
    ds.add(WaterJet([0, 1, 0], 0.5, duration=2.0, t_on=0.0, rise_time=0.0, id="jet"))
    assert (a, b, c) == ("step-1", "down", "time_function-2")
    R = rot(yaw=0.4)
    w = ds.wrench_body(2.0, R).copy()
    np.testing.assert_allclose(w, [0, 0, 3.0, 0, 0, 2.0])
    np.testing.assert_allclose(ds.last_wrench[a], [0, 0, 5, 0, 0, 0])
    np.testing.assert_allclose(sum(ds.last_wrench.values()), w)
    np.testing.assert_allclose(ds.current_ned(1.0), [0.1, 0.5, 0])
    np.testing.assert_allclose(ds.last_current["jet"], [0, 0.5, 0])
    act = {x.id: x.remaining for x in ds.active(2.0)}
    assert act == {a: 8.0, "down": math.inf, c: 1.0, "cur": math.inf, "jet": 0.0}
    ds.remove("down")
    np.testing.assert_allclose(ds.wrench_body(2.0, R), [0, 0, 5.0, 0, 0, 2.0])
    with pytest.raises(KeyError, match="down"):
        ds.remove("down")
    with pytest.raises(ValueError, match="already"):
        ds.add(Step("X", 1.0, id="cur"))


def test_from_params():
    ds = DisturbanceSet.from_params(
        {
            "seed": 2,
            "items": [
                {
                    "kind": "time_function",
                    "expression": "5*sin(0.1*t) + 6*cos(0.3*t)",
                    "axis": "M",
                    "t_on": 20.0,
                    "t_off": 40.0,
                    "id": "k",
                },
                {"kind": "wave", "axes": ["Z"], "gain": 2.0},
            ],
        }
    )
    assert len(ds) == 2 and "k" in ds
    with pytest.raises(ValueError, match="unknown disturbance kind"):
        DisturbanceSet.from_params({"items": [{"kind": "tsunami"}]})
    with pytest.raises(ValueError, match="bad arguments"):
        DisturbanceSet.from_params({"items": [{"kind": "step", "axis": "Z", "size": 1}]})


def test_burst_schedule_survives_the_smallest_periods():
    """A period or duration near the smallest float neither overflows nor allocates per burst
    (the boundary refuses them, the schedule is robust anyway)."""
    from sim.uvms.disturbances import MAX_BURSTS, _BurstSchedule

    tiny = 5e-324
    sched = _BurstSchedule(tiny, 0.0, tiny)
    k, tau = sched.locate(1e6, 0.0)
    assert k == MAX_BURSTS and 0.0 <= tau < tiny
    jet = WaterJet([1, 0, 0], 1.0, duration=tiny, period=tiny, jitter=0.5, seed=1, rise_time=0)
    speeds = [jet.speed_at(t) for t in np.linspace(0.0, 1e9, 50)]
    assert all(np.isfinite(speeds)) and len(jet._factors) <= 8


def test_burst_specs_refuse_unphysical_schedules():
    from pydantic import TypeAdapter, ValidationError

    from sim.uvms.disturbance_specs import MIN_BURST_S, DisturbanceSpec

    ta = TypeAdapter(DisturbanceSpec)
    base = {"kind": "pulse", "axis": "Z", "magnitude": 10.0}
    for bad, field in (
        ({"duration": 5e-324}, "duration"),
        ({"duration": 1.0, "period": 5e-324}, "period"),
        ({"duration": 1.0, "rise_time": 0.6}, "rise_time"),
        ({"duration": 1.0, "period": 0.5}, "period"),
    ):
        with pytest.raises(ValidationError, match=field):
            ta.validate_python({**base, **bad})
    ta.validate_python({**base, "duration": MIN_BURST_S, "rise_time": 0.0, "period": MIN_BURST_S})


def test_clearing_many_disturbances_is_one_refresh():
    ds = DisturbanceSet(seed=0)
    for i in range(2000):
        ds.add(Step("X", 1.0, id=f"s{i}"))
    calls = []
    orig = ds._refresh
    ds._refresh = lambda: (calls.append(1), orig())[1]
    assert len(ds.clear()) == 2000 and len(ds) == 0 and len(calls) == 1
