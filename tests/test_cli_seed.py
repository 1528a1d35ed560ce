"""`uvms run|compare --seed N`: the scenario's seed replaced without copying the file."""

from __future__ import annotations

import json

import pytest

from cli.main import main
from sim.scenario import SCENARIO_DIR


def _short_sea(tmp_path):
    text = (SCENARIO_DIR / "sea.toml").read_text()
    text = text.replace("duration = 300.0", "duration = 2.0")
    text = text.replace("settle_time = 30.0", "settle_time = 0.5")
    assert "duration = 2.0" in text and "settle_time = 0.5" in text
    path = tmp_path / "sea-short.toml"
    path.write_text(text)
    return path


def _metrics(capsys, *argv) -> dict:
    assert main(list(argv)) == 0
    return json.loads(capsys.readouterr().out)["pid"]


def test_seed_changes_the_realisation_and_is_reproducible(tmp_path, capsys):
    sc = str(_short_sea(tmp_path))
    run = ("run", sc, "--controller", "pid", "--json")
    a = _metrics(capsys, *run, "--seed", "3")
    b = _metrics(capsys, *run, "--seed", "3")
    c = _metrics(capsys, *run, "--seed", "4")
    assert a == b and all(v == v for v in a.values() if isinstance(v, float))  # no NaN
    assert a["depth_error_rms_m"] != c["depth_error_rms_m"]


def test_compare_header_names_the_seed(tmp_path, capsys):
    out = tmp_path / "cmp"
    assert main(["compare", str(_short_sea(tmp_path)), "--seed", "9", "--out", str(out)]) == 0
    assert "(seed 9)" in (out / "comparison.md").read_text()
    assert json.loads((out / "comparison.json").read_text())["seed"] == 9


@pytest.mark.parametrize("bad", ["-1", "x"])
def test_bad_seed_is_a_usage_error(bad, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["run", "sea", "--controller", "pid", "--json", "--seed", bad])
    assert exc.value.code == 2
    assert "--seed" in capsys.readouterr().err


def test_seed_on_the_deterministic_paper_model_is_refused(capsys):
    assert main(["run", "paper", "--controller", "asmc", "--json", "--seed", "1"]) == 2
    assert "deterministic" in capsys.readouterr().err
