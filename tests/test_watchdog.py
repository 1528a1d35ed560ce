"""The pilot's watchdog in the physics process (`Session.arm_watchdog`): its timeout is wall
time, so a change of time scale between two heartbeats neither fires it early nor postpones it,
and a failsafe that has engaged is not undone by a heartbeat already on its way."""

from __future__ import annotations

import math

from backend.session import Session


def _run(s: Session, sim_seconds: float) -> None:
    for _ in range(round(sim_seconds / s.sim.dt)):
        s.step()


def test_a_faster_time_scale_stretches_what_is_left_of_the_timeout():
    s = Session("pool-depth")
    s.arm_watchdog(1, 3.0, "hold")
    _run(s, 1.0)  # 1 s of the 3 s spent at real time
    s.set_time_scale(4.0)
    _run(s, 7.6)  # 1.9 s of wall time at 4x: 2.9 s spent, not yet
    assert s.failsafe.state == "armed"
    _run(s, 0.8)  # 0.2 s more: past 3 s of wall time
    assert s.failsafe.state == "engaged"
    assert math.isclose(s.failsafe.at - s.failsafe.renewed_at, 1.0 + 4.0 * 2.0, abs_tol=0.05)


def test_a_slower_time_scale_does_not_stretch_it():
    s = Session("pool-depth")
    s.set_time_scale(0.25)  # slower than real time: the timeout stays in sim seconds
    s.arm_watchdog(1, 0.5, "warn")
    _run(s, 0.45)
    assert s.failsafe.state == "armed"
    _run(s, 0.1)
    assert s.failsafe.state == "engaged"


def test_as_fast_as_possible_leaves_it_to_the_wall_clock():
    s = Session("pool-depth")
    s.set_time_scale(None)
    s.arm_watchdog(1, 0.2, "hold")
    _run(s, 2.0)
    assert s.failsafe.state == "armed"


def test_an_engaged_failsafe_stays_engaged_when_a_late_heartbeat_rearms_it():
    s = Session("pool-depth")
    s.set_setpoints(depth=4.0)
    s.arm_watchdog(7, 0.2, "hold")
    _run(s, 0.3)
    assert s.failsafe.state == "engaged"
    held = s.setpoints()["depth"]
    assert held < 4.0
    s.arm_watchdog(7, 0.2, "hold")  # the heartbeat that was in flight
    assert s.failsafe.state == "engaged" and s.failsafe.epoch == 7
    s.arm_watchdog(8, 0.2, "hold")  # a new lease: armed again
    assert s.failsafe.state == "armed" and s.failsafe.epoch == 8
