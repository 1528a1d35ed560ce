"""The failsafe's `hold` holds what the vehicle measures, like every controller: with biased
depth and heading sensors it holds the biased values (the heave estimator's depth and the
attitude sensor's heading), never the plant's true state, which no controller sees."""

from __future__ import annotations

import dataclasses
import math

import pytest

from backend.session import Session
from sim.angles import wrap_angle

BIAS_Z = 0.8  # m: the depth sensor reads deeper than the vehicle is
BIAS_PSI = math.radians(12.0)  # rad: the attitude sensor's heading reads to starboard


def _biased(session: Session) -> None:
    for _, sim in session.plants:
        measure = sim.sensors.measure

        def biased(t, depth, rpy, omega, _measure=measure):
            m = _measure(t, depth, rpy, omega)
            rpy_m = m.rpy.copy()
            rpy_m[2] = wrap_angle(float(rpy_m[2]) + BIAS_PSI)
            return dataclasses.replace(m, depth=m.depth + BIAS_Z, rpy=rpy_m)

        sim.sensors.measure = biased


def test_hold_holds_the_measured_depth_and_heading_not_the_true_ones():
    s = Session("pool-depth")
    s.pause()
    _biased(s)
    s.step_n(3000)  # 3 s: the estimator has followed the biased depth sensor
    sim = s.sim
    true_depth, true_heading = float(sim.plant.q[2]), float(sim.plant.rpy[2])
    measured_depth = float(sim.estimator.state[0])
    measured_heading = float(sim.meas.rpy[2])
    assert measured_depth - true_depth == pytest.approx(BIAS_Z, abs=0.15)
    s.arm_watchdog(1, 3.0, "hold")
    s.engage_failsafe("the pilot's heartbeat stopped")
    held = s.setpoints()
    assert held["depth"] == pytest.approx(measured_depth, abs=1e-9)
    assert abs(held["depth"] - true_depth) > 0.5  # not the truth
    assert math.radians(held["heading_deg"]) == pytest.approx(measured_heading, abs=1e-9)
    off = abs(wrap_angle(math.radians(held["heading_deg"]) - true_heading))
    assert off == pytest.approx(BIAS_PSI, abs=math.radians(2.0))
    assert held["surge"] == 0.0
