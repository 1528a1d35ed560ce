"""Scenario files: the shipped one validates; bad ones are rejected naming file and key."""

from __future__ import annotations

import pytest

from sim.scenario import SCENARIO_DIR, ScenarioError, load_scenario

PAPER = (SCENARIO_DIR / "paper.toml").read_text()


def test_paper_scenario_holds_the_reference_values(paper_scenario):
    sc = paper_scenario
    assert (sc.model.u, sc.model.Iyy, sc.model.M_qdot, sc.model.z_G, sc.model.W) == (
        4.0,
        2.0,
        -0.5,
        0.05,
        184.0,
    )
    assert (sc.gains.k1, sc.gains.k2, sc.gains.m1, sc.gains.lam, sc.gains.f3) == (
        1.5,
        2.0,
        2.1,
        0.1,
        1.0,
    )
    assert (sc.disturbance.t_on, sc.disturbance.t_off) == (20.0, 40.0)
    assert sc.simulation.rate_hz == 1000.0 and sc.simulation.duration == 60.0


def _write(tmp_path, text):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    return p


@pytest.mark.parametrize(
    ("edit", "key", "what"),
    [
        (("k1 = 1.5\n", "k1 = -1.5\n"), "gains.k1", "greater than 0"),
        (("k1 = 1.5\n", ""), "gains.k1", "missing"),
        (("k1 = 1.5\n", 'k1 = "fast"\n'), "gains.k1", "number"),
        (("k1 = 1.5\n", "k1 = nan\n"), "gains.k1", "finite"),
        (("k1 = 1.5\n", "k1 = 1.5\nk9 = 2.0\n"), "gains.k9", "unknown key"),
        (("t_off = 40.0", "t_off = 10.0"), "disturbance", "t_off"),
        (
            ('expression = "5*sin(0.1*t) + 6*cos(0.3*t)"', 'expression = "__import__(1)"'),
            "disturbance.expression",
            "only one-argument calls",
        ),
        (
            ('expression = "5*sin(0.1*t) + 6*cos(0.3*t)"', 'expression = "5*sin(0.1*x)"'),
            "disturbance.expression",
            "unknown name 'x'",
        ),
        (("u = 4.0 ", "u = 0.0 "), "model.u", "greater than 0"),
        (("duration = 60.0", "duration = 10.0"), "(top level)", "t_on must be before"),
    ],
)
def test_bad_values_name_the_file_and_key(tmp_path, edit, key, what):
    old, new = edit
    assert old in PAPER
    path = _write(tmp_path, PAPER.replace(old, new, 1))
    with pytest.raises(ScenarioError) as exc:
        load_scenario(path)
    msg = str(exc.value)
    assert str(path) in msg
    assert f"key '{key}'" in msg
    assert what in msg


def test_missing_section_is_named(tmp_path):
    text = PAPER[: PAPER.index("[gains]")] + PAPER[PAPER.index("[initial]") :]
    with pytest.raises(ScenarioError, match=r"key 'gains': required key is missing"):
        load_scenario(_write(tmp_path, text))


def test_malformed_toml_and_unknown_kind(tmp_path):
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario(_write(tmp_path, "kind = \n"))
    with pytest.raises(ScenarioError, match=r"key 'kind': must be one of"):
        load_scenario(_write(tmp_path, PAPER.replace('kind = "reduced"', 'kind = "warp"')))


def test_unknown_shipped_name_lists_the_shipped_ones():
    with pytest.raises(ScenarioError, match=r"shipped: .*paper"):
        load_scenario("no-such-scenario")
