"""A simulation restored from a snapshot continues exactly as the uninterrupted run: same
numbers, every random generator draw for draw (the physics restart relies on it)."""

from __future__ import annotations

import pickle

import numpy as np

from sim.scenario import load_scenario
from sim.uvms.config import ChannelSection
from sim.uvms.simulation import UVMSSimulation


def _busy(scenario: str) -> UVMSSimulation:
    """A run with operator changes of every kind, 2 s in: waves, current and sensor noise
    from the scenario, a time function and a gust of its own, new gains and setpoints, a
    moving arm."""
    sim = UVMSSimulation(load_scenario(scenario))
    sim.run_for(1.0)
    sim.set_setpoints(depth=sim.hover.depth_ref.target + 1.5, heading_deg=70.0, surge=0.2)
    section = sim.gains["depth"].model_copy(update={"k1": sim.gains["depth"].k1 * 1.3})
    sim.set_gains("depth", ChannelSection.model_validate(section.model_dump()))
    sim.add_disturbance({"kind": "time_function", "axis": "N", "expression": "3*sin(0.7*t)",
                         "t_on": 1.5, "t_off": 30.0})  # fmt: skip
    sim.add_disturbance({"kind": "wave", "axes": ["Y"], "gain": 2.0, "damping": 0.1,
                         "omega_e": 0.9})  # fmt: skip
    sim.set_arm_target([20.0, -30.0, 40.0, 10.0])
    sim.run_for(1.0)
    return sim


def _rows(sim: UVMSSimulation, seconds: float) -> np.ndarray:
    rows = []
    for k in range(round(seconds / sim.dt)):
        sim.step()
        if k % sim.control_every == 0:
            rows.append(sim.record_row())
    return np.array(rows, dtype=float)


def test_a_restored_simulation_continues_bit_for_bit_with_every_generator():
    sim = _busy("sea")
    snap = pickle.loads(pickle.dumps(sim.snapshot(), protocol=pickle.HIGHEST_PROTOCOL))
    fresh = UVMSSimulation(load_scenario("sea"))
    fresh.restore(snap)
    assert fresh.t == sim.t and fresh.k == sim.k
    ahead = _rows(sim, 10.0)
    again = _rows(fresh, 10.0)
    np.testing.assert_array_equal(again, ahead)
    # the run went somewhere: the vehicle moved, the noise and the waves drew numbers
    assert np.ptp(ahead[:, 1]) > 0.1 and np.ptp(ahead[:, 8]) > 1.0
    # and the state stays reusable: a second restore from the same snapshot agrees too, into
    # a simulation that has run a different course meanwhile (a restart reuses its plants)
    other = UVMSSimulation(load_scenario("sea"))
    other.set_setpoints(depth=3.0)
    other.add_disturbance({"kind": "step", "axis": "X", "magnitude": 40.0})
    other.run_for(1.0)
    other.restore(snap)
    first = _rows(other, 2.0)
    assert len(first) == 200
    np.testing.assert_array_equal(first, ahead[:200])


def test_the_snapshot_is_independent_of_the_run_it_came_from():
    sim = _busy("pool-depth")
    snap = sim.snapshot()
    q = snap.plant["q"].copy()
    sim.run_for(0.5)
    assert np.array_equal(snap.plant["q"], q) and snap.k == 2000
    fresh = UVMSSimulation(load_scenario("pool-depth"))
    fresh.restore(snap)
    assert fresh.modes() == sim.modes() and fresh.gains["depth"].k1 == sim.gains["depth"].k1
    assert fresh.hover.estimator is fresh.estimator  # shared objects stay shared
    assert fresh.hover.allocator is fresh.allocator
    assert sorted(d.id for d in fresh.disturbances) == sorted(d.id for d in sim.disturbances)
