"""Compare mode tells (issue 23.5): it starts from the running state (the vehicle, references,
the disturbance just injected), and scores every controller by running RMS and peak depth and
heading error since compare began and since the last disturbance."""

from __future__ import annotations

import math

import numpy as np
import pytest

from backend.commands import CompareBody, SetpointsBody, StepBody
from backend.comparison import ErrorStats, tracking_errors
from backend.messages import Command
from backend.physics import Core
from backend.responses import State
from sim.uvms.disturbance_specs import StepSpec
from sim.uvms.simulation import RECORD_COLUMNS

COL = {c: i for i, c in enumerate(RECORD_COLUMNS)}


def _steps(core: Core, n: int) -> None:
    for i in range(0, n, 1000):
        assert core.apply(Command(0, "step", StepBody(steps=min(1000, n - i)))).ok


def _add(core: Core, spec) -> None:
    from backend.commands import AddDisturbanceArgs

    reply = core.apply(Command(0, "add_disturbance", AddDisturbanceArgs(spec=spec)))
    assert reply.ok, reply


def test_error_stats_are_rms_and_peak():
    s = ErrorStats()
    for d, h in [(0.3, -4.0), (-0.4, 3.0), (0.0, 0.0)]:
        s.add(d, h)
    out = s.as_dict()
    assert out["samples"] == 3
    assert out["depth_rms_m"] == pytest.approx(math.sqrt((0.09 + 0.16) / 3))
    assert out["heading_rms_deg"] == pytest.approx(math.sqrt((16 + 9) / 3))
    assert out["depth_peak_m"] == pytest.approx(0.4) and out["heading_peak_deg"] == 4.0
    assert ErrorStats().as_dict()["depth_rms_m"] is None


def test_compare_starts_from_the_current_state_with_the_injected_disturbance():
    core = Core("pool-depth", start_paused=True)
    s = core.session
    assert core.apply(Command(0, "setpoints", SetpointsBody(depth=3.0))).ok
    _steps(core, 4000)
    _add(core, StepSpec(kind="step", id="kick", axis="Z", magnitude=60.0, t_off=3.0))
    _steps(core, 500)
    before_t = s.t
    before_row = np.array(s.sim.record_row())
    reply = core.apply(Command(0, "compare", CompareBody(enabled=True)))
    assert reply.ok, reply
    assert [label for label, _ in s.plants] == ["pid", "asmc", "ndo-asmc"]
    assert s.t == before_t  # no restart at t = 0
    ids = [d["id"] for d in s.disturbances()]
    assert "kick" in ids and all("kick" in sim.disturbances for _, sim in s.plants)
    for label, sim in s.plants:  # each plant is the vehicle as it was, with its controller
        row = np.array(sim.record_row())
        for col in ("depth_m", "depth_ref_m", "depth_setpoint_m", "heading_deg", "w_mps"):
            assert row[COL[col]] == before_row[COL[col]], (label, col)
        assert sim.modes() == {"depth": label, "heading": label}
    st = State.model_validate(s.state()).comparison
    assert st is not None and st.since_compare.t0_s == before_t
    # the kick, acting when compare began, opens the "since the last disturbance" window
    assert st.since_disturbance is not None and st.since_disturbance.disturbance == "kick"
    # the kick still acts on all three plants: the depth leaves the reference
    _steps(core, 1500)
    for _, sim in s.plants:
        assert sim.t == pytest.approx(before_t + 1.5)
        assert sim.record_row()[COL["dist_Z_N"]] == pytest.approx(60.0)


def test_compare_scores_each_controller_since_compare_and_since_the_last_disturbance():
    core = Core("pool-depth", start_paused=True)
    s = core.session
    _steps(core, 2000)
    assert core.apply(Command(0, "compare", CompareBody(enabled=True))).ok
    t0 = s.t
    assert s.state()["comparison"]["since_disturbance"] is None  # none has acted
    _steps(core, 2000)
    # the score is every control tick's error, recomputed here from the plants' own rows
    errors: dict[str, list[tuple[float, float]]] = {label: [] for label, _ in s.plants}
    _add(core, StepSpec(kind="step", id="heave", axis="Z", magnitude=80.0, t_on=0.5, t_off=2.5))
    every = s.sim.control_every
    for _ in range(4000 // every):
        assert core.apply(Command(0, "step", StepBody(steps=every))).ok
        if s.comparison.since_disturbance is not None:
            for label, sim in s.plants:
                errors[label].append(tracking_errors(sim))
    got = State.model_validate(s.state()).comparison
    since = got.since_disturbance
    assert since is not None and since.disturbance == "heave"
    assert since.t0_s == pytest.approx(t0 + 2.0 + 0.5, abs=s.sim.control_dt)
    assert got.since_compare.t0_s == t0 and got.since_compare.duration_s == pytest.approx(6.0)
    for label, e in errors.items():
        e = np.array(e)
        score = since.plants[label]
        assert score.samples == len(e)
        assert score.depth_rms_m == pytest.approx(np.sqrt(np.mean(e[:, 0] ** 2)))
        assert score.depth_peak_m == pytest.approx(np.abs(e[:, 0]).max())
        assert score.heading_rms_deg == pytest.approx(np.sqrt(np.mean(e[:, 1] ** 2)))
        # the whole compare run holds the kick's window and the quiet time before it
        assert got.since_compare.plants[label].samples > score.samples
        assert got.since_compare.plants[label].depth_peak_m >= score.depth_peak_m
    # an 80 N heave kick moves every vehicle; the best depth RMS is named, and it is the least
    rms = {label: since.plants[label].depth_rms_m for label in errors}
    assert min(rms.values()) > 1e-3
    assert since.best["depth"] == min(rms, key=rms.get)
    # off again: sim time goes on with the controller the single plant had
    t1 = s.t
    assert core.apply(Command(0, "compare", CompareBody(enabled=False))).ok
    assert s.t == t1 and len(s.plants) == 1 and s.state()["comparison"] is None
    assert s.plants[0][0] == "ndo-asmc" and "heave" in s.sim.disturbances
