"""Thruster layout, allocation with saturation and priorities, and the thrust lag."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from sim.axes import AXIS_INDEX
from sim.uvms.thrusters import Allocator, ThrusterBank, ThrusterLayout

PARAMS = tomllib.loads(
    (Path(__file__).resolve().parents[1] / "sim" / "data" / "uvms.toml").read_text()
)
SECTION = PARAMS["thrusters"]
FWD, REV = SECTION["max_forward"], SECTION["max_reverse"]  # N, the rated limits
LIMITS = {"max_forward": FWD, "max_reverse": REV}
CONTROLLED = [AXIS_INDEX[a] for a in ("X", "Z", "K", "N")]


@pytest.fixture
def layout() -> ThrusterLayout:
    return ThrusterLayout.from_params(SECTION)


def test_matrix_columns_are_direction_and_moment(layout):
    B = layout.matrix
    assert B.shape == (6, 4)
    for i in range(4):
        np.testing.assert_allclose(B[:3, i], layout.directions[i])
        np.testing.assert_allclose(B[3:, i], np.cross(layout.positions[i], layout.directions[i]))
    # vertical thrusters push up (−z in NED) and the horizontals forward
    assert np.all(B[0, :2] > 0) and np.all(B[2, 2:] < 0)


def test_rank_four_and_paper_flaw_gone(layout):
    B = layout.matrix
    assert np.linalg.matrix_rank(B) == 4
    assert np.linalg.matrix_rank(B[CONTROLLED]) == 4
    # Paper (4): N row ∝ X row and K row ∝ Z row. Here neither holds:
    for a, b in (("N", "X"), ("K", "Z")):
        pair = B[[AXIS_INDEX[a], AXIS_INDEX[b]]]
        assert np.linalg.matrix_rank(pair) == 2
    # pure yaw and pure roll are each achievable with zero X, Z (and zero of the other)
    alloc = Allocator(B, **LIMITS)
    for axis in ("K", "N"):
        tau = np.zeros(6)
        tau[AXIS_INDEX[axis]] = 1.0
        got = alloc.solve(tau).achieved
        np.testing.assert_allclose(got[CONTROLLED], tau[CONTROLLED], atol=1e-12)


def test_feasible_wrenches_reproduced(layout):
    alloc = Allocator.from_params(SECTION)
    rng = np.random.default_rng(1)
    worst = 0.0
    count = 0
    for _ in range(2000):
        tau = rng.uniform(-1, 1, 6) * np.array([40, 20, 40, 4, 4, 6])
        thrust = alloc.pinv @ tau[CONTROLLED]
        if thrust.max() > FWD or thrust.min() < -REV:
            continue
        count += 1
        res = alloc.solve(tau)
        assert not any(res.saturated) and res.scales == (1.0, 1.0)
        worst = max(worst, float(np.max(np.abs(res.achieved[CONTROLLED] - tau[CONTROLLED]))))
    assert count > 200
    assert worst < 1e-9


def test_infeasible_wrench_saturates_and_keeps_priority(layout):
    alloc = Allocator.from_params(SECTION)
    tau = np.array([200.0, 0.0, -30.0, 1.0, 0.0, 2.0])  # surge far beyond two thrusters
    res = alloc.solve(tau)
    assert any(res.saturated)
    assert res.thrust.max() <= FWD + 1e-12 and res.thrust.min() >= -REV - 1e-12
    # Z and N (first priority) kept exactly, X and K scaled by the same factor (direction kept)
    z, n, x, k = (AXIS_INDEX[a] for a in "ZNXK")
    np.testing.assert_allclose(res.achieved[[z, n]], tau[[z, n]], atol=1e-9)
    s = res.scales[1]
    assert 0.0 < s < 1.0
    np.testing.assert_allclose(res.achieved[[x, k]], s * tau[[x, k]], atol=1e-9)


def test_infeasible_first_level_uses_uniform_scaling(layout):
    alloc = Allocator.from_params(SECTION)
    tau = np.array([10.0, 0.0, -500.0, 0.0, 0.0, 1.0])  # heave beyond the vertical thrusters
    res = alloc.solve(tau)
    # the vertical thrusters saturate; the surge demand, on the free horizontals, is kept
    assert res.scales[0] < 1.0 and res.scales[1] == 1.0
    assert sum(res.saturated) >= 1
    assert res.thrust.max() <= FWD + 1e-12
    expected = np.array([10.0, res.scales[0] * -500, 0.0, res.scales[0] * 1.0])
    np.testing.assert_allclose(res.achieved[CONTROLLED], expected, atol=1e-9)


def test_reverse_limit_is_smaller(layout):
    alloc = Allocator.from_params(SECTION)
    fwd = alloc.solve([1000.0, 0, 0, 0, 0, 0])
    rev = alloc.solve([-1000.0, 0, 0, 0, 0, 0])
    assert np.allclose(fwd.thrust[:2], FWD) and np.allclose(rev.thrust[:2], -REV)
    assert all(fwd.saturated[:2]) and all(rev.saturated[:2])


def test_single_level_and_validation(layout):
    alloc = Allocator(layout.matrix, priorities=None, **LIMITS)
    res = alloc.solve([200.0, 0, -30, 1, 0, 2])
    tau = np.array([200.0, -30, 1, 2])
    np.testing.assert_allclose(res.achieved[CONTROLLED], res.scales[0] * tau, atol=1e-9)
    with pytest.raises(ValueError, match="not independent"):
        Allocator(layout.matrix, controlled=("X", "Y", "Z", "K", "N"), **LIMITS)
    with pytest.raises(ValueError, match="partition"):
        Allocator(layout.matrix, priorities=(("Z",), ("X", "K")), **LIMITS)
    with pytest.raises(ValueError, match="max_reverse"):
        Allocator(layout.matrix, max_forward=FWD, max_reverse=-1.0)
    with pytest.raises(ValueError, match="finite"):
        alloc.allocate([math.nan, 0, 0, 0, 0, 0])
    with pytest.raises(ValueError, match="unit"):
        ThrusterLayout([[0, 0, 0]], [[1, 1, 0]])


def test_lag_step_response():
    tc = SECTION["time_constant"]
    bank = ThrusterBank.from_params(SECTION)
    dt = 0.001
    cmd = np.array([10.0, -10.0, 20.0, 0.0])
    steps = round(tc / dt)
    for _ in range(steps):
        bank.step(cmd, dt)
    np.testing.assert_allclose(
        bank.thrust / np.where(cmd == 0, 1, cmd), [0.632121] * 3 + [0.0], atol=1e-6
    )
    np.testing.assert_allclose(bank.wrench, bank.B @ bank.thrust)
    # exact discretisation: one step of tc gives the same as 100 steps of tc/100
    big = ThrusterBank.from_params(SECTION)
    big.step(cmd, tc)
    np.testing.assert_allclose(big.thrust, bank.thrust, rtol=1e-9)
    assert math.isclose(big.thrust[0], 10.0 * (1 - math.exp(-1)), rel_tol=1e-12)
