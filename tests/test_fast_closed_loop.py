"""The fast closed loop (compiled plant, UVMSSimulation(fast=True)) against the reference
closed loop on every shipped scenario and controller."""

from __future__ import annotations

import math

import numpy as np
import pytest

from backend.session import uvms_scenarios
from sim.scenario import load_scenario
from sim.uvms.metrics import uvms_metrics
from sim.uvms.params import load_params
from sim.uvms.simulation import UVMSSimulation, simulate

# closed loop: each scenario over a span past its first disturbances (and scheduled events),
# each acting at full strength for a second or more, the three controllers: kick's whole kick
# (10-12 s) and 1.5 s of its recovery; pool-heading's lateral jet (on at 15 s, full from 16 s);
# pool-depth's horizontal jet (20 s, full from 20.5 s) and vertical one (25 s, full from
# 25.5 s); grasp's arm moves (10, 20 s), tide (from 0 s), push (25 s) and cross-flow (on at
# 30 s, full from 30.5 s); sea's waves and current (from 0 s). One run over 60 s (the waves
# and current of "sea" act throughout). The reference path costs ~1.5-2x the compiled one.
SPANS = {"kick": 13.5, "pool-heading": 18.0, "pool-depth": 26.5, "grasp": 31.5, "sea": 10.0}
CONTROLLERS = ("pid", "asmc", "ndo-asmc")


def _short(name: str, seconds: float):
    sc = load_scenario(name)
    sim = sc.simulation.model_copy(update={"duration": seconds})
    return sc.model_copy(update={"simulation": sim})


def _assert_same_run(sc, controller: str) -> None:
    ref = simulate(sc, controller, controller, fast=False)
    fast = simulate(sc, controller, controller, fast=True)
    assert np.max(np.abs(fast["depth_m"] - ref["depth_m"])) <= 1e-6
    dpsi = np.unwrap(np.radians(fast["heading_deg"])) - np.unwrap(np.radians(ref["heading_deg"]))
    assert np.max(np.abs(dpsi)) <= 1e-6
    # the measurements (seeded noise) are the same draw for draw
    assert np.max(np.abs(fast["depth_meas_m"] - ref["depth_meas_m"])) <= 1e-6
    for col, x in ref.items():  # every recorded quantity, to 1e-6 of its range
        assert np.max(np.abs(fast[col] - x)) <= 1e-6 * (1.0 + np.max(np.abs(x))), col
    limits = list(load_params().arm.effort_limit)
    settle = min(sc.simulation.settle_time, 0.5 * sc.simulation.duration)
    m_ref = uvms_metrics(ref, settle, limits)
    m_fast = uvms_metrics(fast, settle, limits)
    assert m_ref.keys() == m_fast.keys()
    for key, a in m_ref.items():
        for x, y in zip(np.atleast_1d(a), np.atleast_1d(m_fast[key]), strict=True):
            if math.isnan(x):
                assert math.isnan(y), key
            else:
                assert y == pytest.approx(x, rel=5e-5, abs=1e-9), key


def test_spans_cover_every_scenario() -> None:
    assert set(SPANS) == set(uvms_scenarios())


@pytest.mark.parametrize("controller", CONTROLLERS)
@pytest.mark.parametrize("name", sorted(SPANS))
def test_closed_loop_fast_equals_reference(name: str, controller: str) -> None:
    _assert_same_run(_short(name, SPANS[name]), controller)


def test_closed_loop_fast_equals_reference_60s() -> None:
    _assert_same_run(_short("sea", 60.0), "ndo-asmc")


def test_step_and_advance_agree() -> None:
    """``advance(n)`` (the compiled runs of quiet steps) gives the numbers of n ``step``s."""
    sc = _short("grasp", 12.0)
    a = UVMSSimulation(sc)
    b = UVMSSimulation(sc)
    a.advance(10_500)
    for _ in range(10_500):
        b.step()
    assert a.k == b.k and a.t == b.t
    assert np.array_equal(a.plant.q, b.plant.q) and np.array_equal(a.plant.v, b.plant.v)
    assert np.array_equal(a.bank.thrust, b.bank.thrust)


def test_console_runs_the_compiled_plant_unless_told_otherwise() -> None:
    """The physics process's session builds compiled plants by default; UVMS_REFERENCE_PLANT
    (or `uvms serve --reference-plant`) selects the reference path, a bad value is refused."""
    from backend.session import Session
    from backend.settings import Settings
    from sim.uvms.fastplant import FastUVMSPlant
    from sim.uvms.plant import UVMSPlant

    assert isinstance(Session("kick").sim.plant, FastUVMSPlant)
    assert type(Session("kick", fast=False).sim.plant) is UVMSPlant
    assert Settings.from_env({}).reference_plant is False
    assert Settings.from_env({"UVMS_REFERENCE_PLANT": "1"}).reference_plant is True
    with pytest.raises(ValueError, match="UVMS_REFERENCE_PLANT"):
        Settings.from_env({"UVMS_REFERENCE_PLANT": "maybe"})
