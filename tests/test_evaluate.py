"""`uvms evaluate`: a policy through the campaign engine, with the campaign's summary."""

from __future__ import annotations

import json

import pytest

from cli.main import main
from sim.scenario import SCENARIO_DIR


@pytest.fixture
def short_scenario(tmp_path):
    text = (SCENARIO_DIR / "pool-depth.toml").read_text(encoding="utf-8")
    text = text.replace('name = "pool-depth"', 'name = "pool-depth-short"')
    text = text.replace("duration = 120.0", "duration = 2.0")
    text = text.replace("settle_time = 20.0", "settle_time = 0.5")
    path = tmp_path / "short.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_a_baseline_policy_summarises_as_its_campaign_runs(short_scenario, tmp_path, capsys):
    out = tmp_path / "eval"
    code = main([
        "evaluate", "sim.envs.policies:Pid", str(short_scenario), "--seeds", "2",
        "--baselines", "pid,ndo-asmc", "--out", str(out),
    ])  # fmt: skip
    assert code == 0
    text = capsys.readouterr().out
    assert "# Campaign evaluate-policy-pid" in text and "## Metrics per controller" in text
    doc = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert doc["runs"] == {"planned": 6, "done": 6, "ok": 6, "failed": 0}
    means = {
        (g["controller"], m): d["mean"] for g in doc["groups"] for m, d in g["metrics"].items()
    }
    # the policy "policy-pid" (the Pid class acting on the env) and the engine's pid runs
    for m in ("depth_error_rms_m", "heading_error_rms_deg", "thrust_variation_N"):
        assert means[("policy-pid", m)] == pytest.approx(means[("pid", m)], rel=1e-9)
    assert means[("pid", "depth_error_rms_m")] != pytest.approx(
        means[("ndo-asmc", "depth_error_rms_m")], rel=1e-3
    )
    rows = json.loads((out / "runs.json").read_text(encoding="utf-8"))
    assert sorted({r["seed"] for r in rows}) == [0, 1]


def test_a_policy_that_raises_is_a_failed_row_not_a_crash(short_scenario, capsys):
    code = main([
        "evaluate", "tests.test_evaluate:broken_policy", str(short_scenario), "--seeds", "1",
        "--baselines", "",
    ])  # fmt: skip
    assert code == 1
    assert "RuntimeError: no action" in capsys.readouterr().out


def broken_policy(env):
    def act(obs):
        raise RuntimeError("no action")

    return act


@pytest.mark.parametrize(
    ("spec", "msg"),
    [("nosuchmodule:X", "nosuchmodule"), ("sim.envs.policies", "module:callable"),
     ("missing.zip", "does not exist")],
)  # fmt: skip
def test_bad_policy_specs_are_one_line_errors(spec, msg, short_scenario, capsys):
    assert main(["evaluate", spec, str(short_scenario), "--seeds", "1"]) == 2
    err = capsys.readouterr().err
    assert msg in err and err.count("\n") == 1
