"""The `uvms` command end to end."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from cli.main import main
from sim.reduced.simulate import COLUMNS
from sim.scenario import SCENARIO_DIR
from sim.timeseries import read_csv

METRIC_KEYS = {
    "max_abs_depth_error_window_m",
    "rms_depth_error_window_m",
    "rms_depth_error_last10s_m",
    "overshoot_m",
    "time_to_hold_s",
    "max_abs_pitch_deg",
    "max_abs_tau_Nm",
    "observer_error_2s_after_onset_Nm",
    "observer_rms_error_window_Nm",
}


@pytest.fixture(scope="module")
def paper_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    assert main(["paper", "--out", str(out)]) == 0
    return out


def test_paper_writes_csv_figures_and_metrics(paper_out):
    for name in ("asmc", "ndo-asmc"):
        with (paper_out / f"{name}.csv").open() as fh:
            assert fh.readline().strip().split(",") == list(COLUMNS)
        data = read_csv(paper_out / f"{name}.csv")
        assert data["t_s"].shape == (60000,)
        assert data["t_s"][1] - data["t_s"][0] == pytest.approx(1e-3)
    assert not read_csv(paper_out / "asmc.csv")["k_hat_Nm"].any()
    for fig in ("fig5_disturbance", "fig6_depth", "fig7_depth_error", "fig8_pitch"):
        png = paper_out / f"{fig}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    metrics = json.loads((paper_out / "metrics.json").read_text())
    assert set(metrics) == {"asmc", "ndo-asmc"}
    for m in metrics.values():
        assert set(m) >= METRIC_KEYS


def test_paper_json_prints_metrics_and_writes_nothing(tmp_path, paper_out, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["paper", "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed == json.loads((paper_out / "metrics.json").read_text())
    assert list(tmp_path.iterdir()) == []


def test_run_scenario_file_through_console_script(tmp_path):
    text = (SCENARIO_DIR / "paper.toml").read_text().replace("duration = 60.0", "duration = 25.0")
    scenario = tmp_path / "short.toml"
    scenario.write_text(text)
    out = tmp_path / "out"
    uvms = Path(sys.executable).with_name("uvms")
    cmd = [str(uvms)] if uvms.exists() else [sys.executable, "-m", "cli"]
    env = {**os.environ, "MPLBACKEND": "Agg"}
    res = subprocess.run(
        [*cmd, "run", str(scenario), "--controller", "asmc", "--out", str(out)],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert res.returncode == 0, res.stderr
    assert (out / "asmc.csv").exists() and not (out / "ndo-asmc.csv").exists()
    assert read_csv(out / "asmc.csv")["t_s"].shape == (25000,)
    assert set(json.loads((out / "metrics.json").read_text())) == {"asmc"}


def test_bad_scenario_exits_2_with_the_key(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text((SCENARIO_DIR / "paper.toml").read_text().replace("k2 = 2.0", "k2 = -2.0"))
    assert main(["run", str(bad), "--controller", "asmc", "--json"]) == 2
    err = capsys.readouterr().err
    assert "gains.k2" in err and str(bad) in err
