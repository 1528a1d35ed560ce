"""The signal catalogue (sim/uvms/signals.py): the row is built by name (each named signal is
its physical source, so two same-unit entries swapped fail), the catalogue's units agree with
the names' suffixes, and the files generated from it are current."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from backend import generate
from cli.main import main
from sim.control.channel import wrap_angle
from sim.scenario import load_scenario
from sim.uvms import signals
from sim.uvms.alerts import ALERTS
from sim.uvms.params import load_params
from sim.uvms.simulation import DEG, RECORD_COLUMNS, UVMSSimulation


@pytest.fixture(scope="module")
def sim() -> UVMSSimulation:
    """The sea scenario 3 s in, away from every setpoint, with the arm moving and an explicit
    wrench on: (almost) every signal has a value of its own."""
    s = UVMSSimulation(load_scenario("sea"), "ndo-asmc", "asmc")
    s.set_setpoints(depth=2.3, heading_deg=47.0, surge=0.21)
    s.set_arm_target([12.0, -25.0, 33.0, -41.0])
    for axis, load in zip("XYZKMN", (3.1, -4.3, 5.7, 0.7, -1.3, 1.9), strict=True):
        s.add_disturbance({"kind": "step", "axis": axis, "magnitude": load})
    s.run_for(3.0)
    return s


def _expected(s: UVMSSimulation) -> dict[str, float]:
    """Every signal from where it physically lives in the simulation, by name."""
    p, hv = s.plant, s.hover
    d, h = hv.depth.out, hv.heading.out
    q, v, rpy = p.q, p.v, p.rpy
    m_eff, i_eff = hv.heave.m_eff, hv.yaw.i_eff
    out = {
        "t_s": s.k * s.dt,
        "depth_m": q[2], "north_m": q[0], "east_m": q[1],
        "u_mps": v[0], "v_mps": v[1], "w_mps": v[2], "r_dps": v[5] / DEG,
        "roll_deg": rpy[0] / DEG, "pitch_deg": rpy[1] / DEG, "heading_deg": rpy[2] / DEG,
        "depth_ref_m": hv.depth_ref.x0, "depth_setpoint_m": 2.3,
        "depth_meas_m": s.meas.depth, "depth_hat_m": s.estimator.state[0], "w_hat_mps": hv.w_hat,
        "heading_ref_deg": wrap_angle(hv.heading_ref.x0) / DEG, "heading_setpoint_deg": 47.0,
        "heading_meas_deg": s.meas.rpy[2] / DEG, "surge_setpoint_mps": 0.21,
        "depth_error_m": q[2] - hv.depth_ref.x0,
        "heading_error_deg": wrap_angle(rpy[2] - hv.heading_ref.x0) / DEG,
        "tau_x_N": hv.wrench[0], "tau_z_N": hv.wrench[2],
        "tau_k_Nm": hv.wrench[3], "tau_n_Nm": hv.wrench[5],
        "sigma_depth": d.sigma, "sigma_heading": h.sigma,
        "j_hat_depth_N": d.j_hat * m_eff, "j_hat_heading_Nm": h.j_hat * i_eff,
        "k_hat_depth_N": d.k_hat * m_eff, "k_hat_heading_Nm": h.k_hat * i_eff,
        "k_true_depth_N": s.k_true[0] * m_eff, "k_true_heading_Nm": s.k_true[1] * i_eff,
        "chan_sat_depth": float(d.saturated), "chan_sat_heading": float(h.saturated),
        "submerged_fraction": p.submerged_fraction(),
    }  # fmt: skip
    for i in range(signals.THRUSTERS):
        out[f"thrust_cmd_{i + 1}_N"] = hv.thrust_command[i]
        out[f"thrust_{i + 1}_N"] = s.bank.thrust[i]
        out[f"sat_{i + 1}"] = float(hv.allocator.saturated[i])
    for i in range(signals.JOINTS):
        out[f"joint_{i + 1}_deg"] = q[7 + i] / DEG
        out[f"joint_rate_{i + 1}_dps"] = v[6 + i] / DEG
        out[f"joint_target_{i + 1}_deg"] = s.arm.target[i] / DEG
        out[f"joint_torque_{i + 1}_Nm"] = s.joint_torque[i]
    coupling = p.coupling_wrench_on_vehicle()
    for i, axis in enumerate("XYZKMN"):
        u = "N" if i < 3 else "Nm"
        out[f"coupling_{axis}_{u}"] = coupling[i]
        out[f"dist_{axis}_{u}"] = s.ext_wrench[i]
    drag = s.current_drag_body()
    for i, axis in enumerate("ned"):
        out[f"dist_{axis}_N"] = s.ext_force_ned[i]
        out[f"current_{axis}_mps"] = s.current[i]
        out[f"current_drag_{'XYZ'[i]}_N"] = drag[i]
    for name, flag in zip(ALERTS, s.monitor.flags(), strict=True):
        out[f"alert_{name}"] = flag
    return out


def test_every_signal_of_the_row_is_its_physical_source_by_name(sim):
    row = dict(zip(RECORD_COLUMNS, sim.record_row(), strict=True))
    expected = _expected(sim)
    assert set(expected) == set(row) == set(signals.NAMES)
    wrong = {n: (row[n], x) for n, x in expected.items() if row[n] != pytest.approx(x)}
    assert not wrong, f"signals not their source: {wrong}"


def test_the_state_tells_same_unit_signals_apart(sim):
    """Two same-unit signals swapped in the row fail the test above only if their values
    differ: in this state every pair of same-unit, non-flag signals does (flags that are 0
    together are equal whichever way round)."""
    row = dict(zip(RECORD_COLUMNS, sim.record_row(), strict=True))
    alike = []
    for a, b in itertools.combinations(signals.CATALOGUE, 2):
        if a.unit == b.unit and a.unit != "1" and math.isclose(row[a.name], row[b.name]):
            alike.append((a.name, b.name))
    assert alike == [], alike


def test_a_wrong_source_vector_length_is_refused(sim):
    values = sim.record_values()
    assert set(values) == set(signals.SOURCES)
    values["thrust_N"] = list(values["thrust_N"])[:3]
    with pytest.raises(ValueError, match="catalogue has"):
        signals.row(values)
    del values["thrust_N"]
    with pytest.raises(KeyError):
        signals.row(values)


_SUFFIX_UNITS = {"_s": "s", "_m": "m", "_mps": "m/s", "_deg": "deg", "_dps": "deg/s",
                 "_N": "N", "_Nm": "N*m"}  # fmt: skip


def test_units_agree_with_the_names_and_groups_and_rates_are_known():
    for s in signals.CATALOGUE:
        suffix = "_" + s.name.rsplit("_", 1)[-1]
        assert s.unit == _SUFFIX_UNITS.get(suffix, s.unit), s.name
        if suffix not in _SUFFIX_UNITS:
            assert s.unit in ("1", "m/s", "rad/s"), s.name  # flags, fractions, sliding variables
        assert s.group in signals.GROUPS and s.rate in signals.RATES and s.description, s.name


def test_thruster_and_joint_counts_are_the_vehicle_s():
    params = load_params()
    assert np.asarray(params.thrusters.positions).shape[0] == signals.THRUSTERS
    assert len(params.arm.joints) == signals.JOINTS


def test_generated_files_are_current():
    assert generate.stale() == [], "run `uvms generate` and commit"


def test_uvms_generate_check_fails_when_a_file_is_stale(monkeypatch, tmp_path, capsys):
    page = tmp_path / "signals.ts"
    monkeypatch.setitem(generate.FILES, page, generate.page_module)
    monkeypatch.setattr(generate, "ROOT", tmp_path)
    for path in list(generate.FILES):
        if path != page:
            monkeypatch.delitem(generate.FILES, path)
    assert main(["generate", "--check"]) == 1
    assert "not current" in capsys.readouterr().err
    assert main(["generate"]) == 0 and page.read_text() == generate.page_module()
    assert main(["generate", "--check"]) == 0
    page.write_text(page.read_text().replace('"depth_m"', '"depth_x"'))
    assert main(["generate", "--check"]) == 1
