"""Issue 24.5: the modelled vehicle's pitch at speed, as sim/scenarios/pool-heading.toml names it.

The paper's vehicle shows no trim motion at its rated 1.5 m/s; this one (docs/model.md's z_G = 5 cm
below the CB, so a passive pitch stiffness z_G W of about 9 N m/rad) trims nose down at speed,
holds at 1.0 m/s and diverges at 1.5 m/s (past 50° within 3 s). The scenario file states those
figures as the reason it runs at 1.0 m/s; this test holds the statement true, for every
controller, so the deviation cannot drift from what the file says. The runs start from the
scenario as shipped (its seed, jets and gains) with only the surge changed, and look at the
first seconds, where the file says the divergence happens."""

from __future__ import annotations

import numpy as np
import pytest

from sim.scenario import load_scenario
from sim.uvms.params import load_params
from sim.uvms.simulation import UVMSSimulation


def _pitch_trace(surge: float, mode: str, seconds: float) -> np.ndarray:
    sc = load_scenario("pool-heading")
    sc = sc.model_copy(update={
        "initial": sc.initial.model_copy(update={"surge": surge}),
        "setpoints": sc.setpoints.model_copy(update={"surge": surge}),
    })  # fmt: skip
    sim = UVMSSimulation(sc, depth_mode=mode, heading_mode=mode)
    pitch = []
    for _ in range(round(seconds / sim.control_dt)):
        sim.advance(sim.control_every)
        pitch.append(sim.record_values()["pitch_deg"])
    return np.asarray(pitch)


def test_the_passive_pitch_stiffness_is_the_files_9_2_n_m_per_rad():
    """z_G W: the CG 5 cm under the CB (docs/model.md), W the whole UVMS's weight."""
    p = load_params()
    stiffness = p.vehicle.r_G[2] * p.vehicle.mass * p.environment.g
    assert stiffness == pytest.approx(9.2, abs=0.05)


@pytest.mark.parametrize("mode", ["pid", "asmc", "ndo-asmc"])
def test_at_1_0_m_s_every_controller_holds_a_nose_down_trim(mode):
    """The file's "at 1.0 m/s the trim is ~17 deg and all loops hold" (measured: a 17° peak,
    about 11° nose down once settled, for each controller)."""
    pitch = _pitch_trace(1.0, mode, 8.0)
    assert 12.0 < np.abs(pitch).max() < 22.0
    assert pitch[len(pitch) // 2 :].mean() < -5.0  # nose down (NED: pitch < 0), held


@pytest.mark.parametrize("mode", ["pid", "asmc", "ndo-asmc"])
def test_at_the_papers_1_5_m_s_every_controller_passes_50_degrees_within_3_s(mode):
    pitch = _pitch_trace(1.5, mode, 3.0)
    assert np.abs(pitch).max() > 50.0
