"""Behaviour of the full closed loop: determinism, bumpless switching, no limit cycles,
observer tracking, setpoint following, arm tracking and the claims on the pool scenario."""

from __future__ import annotations

import numpy as np
import pytest

from sim.scenario import load_scenario
from sim.uvms.metrics import uvms_metrics
from sim.uvms.simulation import RECORD_COLUMNS, UVMSSimulation, simulate

LIMITS = [9.0, 9.0, 9.0, 5.0]


def _short(name: str, seconds: float, **update):
    sc = load_scenario(name)
    sim = sc.simulation.model_copy(update={"duration": seconds})
    return sc.model_copy(update={"simulation": sim, **update})


def test_same_seed_same_run_and_another_seed_differs():
    sc = _short("sea", 4.0)
    a, b = simulate(sc), simulate(sc)
    for col in RECORD_COLUMNS:
        assert np.array_equal(a[col], b[col]), col
    c = simulate(sc.model_copy(update={"seed": sc.seed + 1}))
    assert not np.array_equal(a["dist_X_N"], c["dist_X_N"])
    assert not np.array_equal(a["depth_meas_m"], c["depth_meas_m"])


def test_controllers_see_the_same_disturbance_realisation():
    """Waves act in NED: their NED force is the same realisation whatever the controller (the
    body-frame wrench differs with the attitude); currents are NED velocities."""
    sc = _short("sea", 4.0)
    runs = {m: simulate(sc, m, m) for m in ("pid", "ndo-asmc")}
    for col in ("current_n_mps", "current_e_mps", "current_d_mps", "dist_n_N", "dist_e_N"):
        assert np.allclose(runs["pid"][col], runs["ndo-asmc"][col], rtol=0, atol=1e-12), col
    assert np.abs(runs["pid"]["dist_n_N"]).max() > 1.0
    assert not np.array_equal(runs["pid"]["tau_z_N"], runs["ndo-asmc"]["tau_z_N"])


def _thrust_cmd_trace(sim: UVMSSimulation, seconds: float) -> np.ndarray:
    rows = []
    for _ in range(round(seconds / sim.control_dt)):
        for _ in range(sim.control_every):
            sim.step()
        rows.append(sim.hover.thrust_command.copy())
    return np.array(rows)


@pytest.fixture(scope="module")
def steady_hover():
    """pool-depth without disturbances under NDO-ASMC, 20 s in, and its largest thrust change
    per control step over the last 5 s. Both switch sequences start from this same run: each
    continues a fresh simulation restored from its snapshot (exact, test_sim_snapshot.py)."""
    sc = _short("pool-depth", 60.0, disturbances=[])
    sim = UVMSSimulation(sc, "ndo-asmc", "ndo-asmc")
    sim.run_for(15.0)
    normal = np.abs(np.diff(_thrust_cmd_trace(sim, 5.0), axis=0)).max()
    return sc, sim.snapshot(), normal


@pytest.mark.parametrize(
    ("channel", "sequence"),
    [("depth", ("pid", "asmc", "ndo-asmc")), ("heading", ("asmc", "pid", "ndo-asmc"))],
)
def test_controller_switch_is_bumpless(steady_hover, channel, sequence):
    """A switch causes no thrust step above one control step's normal change."""
    sc, state, normal = steady_hover
    sim = UVMSSimulation(sc, "ndo-asmc", "ndo-asmc")
    sim.restore(state)
    assert sim.t == pytest.approx(20.0)
    for mode in sequence:
        before = sim.hover.thrust_command.copy()
        sim.set_mode(channel, mode)
        after = _thrust_cmd_trace(sim, 0.5)
        jump = np.abs(after[0] - before).max()
        assert sim.modes()[channel] == mode
        assert jump <= normal, (mode, jump, normal)


@pytest.mark.parametrize("mode", ["pid", "asmc", "ndo-asmc"])
def test_steady_hover_with_noise_does_not_limit_cycle(mode):
    sc = _short("pool-depth", 30.0, disturbances=[])
    assert sc.sensors.noise
    m = uvms_metrics(simulate(sc, mode, mode), 10.0, LIMITS)
    assert m["saturation_fraction"] < 0.01
    assert m["thrust_variation_N"] < 1.5  # N per 10 ms record, against ±36/29 N limits
    assert m["depth_error_band95_m"] < 0.02
    assert m["heading_error_band95_deg"] < 1.0


def test_limit_cycle_detector_flags_a_chattering_loop():
    """The metric catches chattering: a 1 cm boundary layer with a large switching gain."""
    sc = _short("pool-depth", 20.0, disturbances=[])
    depth = sc.control.depth.model_copy(
        update={"Delta": 0.01, "Delta_sigma": 0.01, "eta_plus_gamma": 3.0}
    )
    sc = sc.model_copy(update={"control": sc.control.model_copy(update={"depth": depth})})
    m = uvms_metrics(simulate(sc, "ndo-asmc", "ndo-asmc"), 10.0, LIMITS)
    # with the heave filter predicting on the lagged applied thrust the chatter is smaller
    # than it was (16 N per record with the commanded thrust) but still flagged twice over:
    # > 2x the variation of a normal loop (< 1.5 N) and saturating > 5 % of the time
    assert m["thrust_variation_N"] > 3.0
    assert m["saturation_fraction"] > 0.05


def test_setpoint_change_moves_depth_and_heading():
    sc = _short("pool-depth", 30.0, disturbances=[])
    sim = UVMSSimulation(sc)
    sim.run_for(5.0)
    sim.set_setpoints(depth=2.0, heading_deg=30.0)
    sim.run_for(20.0)
    assert sim.plant.depth == pytest.approx(2.0, abs=0.02)
    assert np.degrees(sim.plant.rpy[2]) == pytest.approx(30.0, abs=1.0)


def test_observer_tracks_a_step_heave_load():
    """A 15 N vertical push: the NDO's estimate reaches it within a few time constants."""
    spec = {"kind": "step", "axis": "Z", "magnitude": 15.0, "t_on": 10.0, "frame": "ned"}
    sc = _short("pool-depth", 20.0, disturbances=[])
    sim = UVMSSimulation(sc, "ndo-asmc", "ndo-asmc")
    sim.add_disturbance(spec)
    rows = []
    for _ in range(2000):
        for _ in range(10):
            sim.step()
        rows.append(sim.record_row())
    d = {c: np.array([r[i] for r in rows]) for i, c in enumerate(RECORD_COLUMNS)}
    late = d["t_s"] > 16.0
    assert np.mean(d["k_true_depth_N"][late]) == pytest.approx(15.0, rel=0.1)
    assert np.mean(d["k_hat_depth_N"][late]) == pytest.approx(15.0, rel=0.1)
    assert np.max(np.abs(d["depth_error_m"][late])) < 0.03


def test_arm_reaches_its_target_within_limits():
    sc = _short("grasp", 25.0)
    d = simulate(sc)
    t = d["t_s"]
    at = (t > 18.5) & (t < 20.0)  # "reach" ordered at 10 s: 155° of elbow at ≤ 0.5 rad/s
    for i in range(1, 5):
        err = d[f"joint_{i}_deg"][at] - d[f"joint_target_{i}_deg"][at]
        assert np.max(np.abs(err)) < 1.0, i
        assert np.max(np.abs(d[f"joint_torque_{i}_Nm"])) <= LIMITS[i - 1] + 1e-9
        assert np.max(np.abs(d[f"joint_rate_{i}_dps"])) <= np.degrees(0.5) * 1.1
    # the arm's motion loads the vehicle: a coupling moment appears while it moves
    moving = (t > 10.0) & (t < 15.0)
    assert np.max(np.abs(d["coupling_M_Nm"][moving] - d["coupling_M_Nm"][t < 9.0].mean())) > 0.05


@pytest.fixture(scope="module")
def pool_depth_metrics():
    sc = load_scenario("pool-depth")
    return {m: uvms_metrics(simulate(sc, m, m), sc.simulation.settle_time, LIMITS)
            for m in ("pid", "asmc", "ndo-asmc")}  # fmt: skip


def test_pool_depth_ndo_asmc_beats_asmc_and_pid(pool_depth_metrics):
    """The paper's pool claim, as measured here (see the compare table for the numbers)."""
    m = pool_depth_metrics
    assert m["ndo-asmc"]["depth_error_rms_m"] < 0.7 * m["asmc"]["depth_error_rms_m"]
    assert m["ndo-asmc"]["depth_error_rms_m"] < 0.7 * m["pid"]["depth_error_rms_m"]
    assert m["ndo-asmc"]["depth_error_band95_m"] < 0.05  # the paper's ±0.05 m is the whole
    # range (depth_error_max_abs_m), judged over 50 seeds in docs/claims.md
    for mm in m.values():
        assert mm["saturation_fraction"] < 0.05
