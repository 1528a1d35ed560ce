"""Gain tuning (sim/tune/): the declared space checked against every scenario, seeded and
resumable studies on the campaign engine, failed trials, the report and its gains files.
Tiny budgets on a shortened reduced scenario (7 s at 500 Hz), serially in this process."""

from __future__ import annotations

import json
from pathlib import Path

import pyarrow.parquet as pq
import pytest

import sim.tune.study as study_mod
from cli.main import main
from sim.scenario import SCENARIO_DIR, load_scenario
from sim.tune.report import knee, pareto, write_report
from sim.tune.space import CONTROLLERS, SPACES, Param, TuneError, check_space, space_of
from sim.tune.study import StudySpec, open_study, resolve, run_study

SHORT = {
    "simulation.duration": 7.0,
    "simulation.rate_hz": 500.0,
    "disturbance.t_on": 4.0,
    "disturbance.t_off": 6.0,
    "reference.target": 1.0,
}


def _spec(controller: str = "asmc", trials: int = 4, **kw) -> StudySpec:
    return StudySpec("paper", controller, trials=trials, seeds=1, seed=5, overrides=SHORT,
                     batch=2, **kw)  # fmt: skip


def _trials(out: Path, spec: StudySpec) -> list[tuple]:
    st = open_study(resolve(spec), out)
    return [(t.number, t.state.name, tuple(sorted(t.params.items())), t.values)
            for t in st.get_trials(deepcopy=False)]  # fmt: skip


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("tune-ref")
    outcome = run_study(_spec(), out, workers=0, progress=None)
    assert outcome.done == 4 and outcome.evaluated == 4
    return out, _trials(out, _spec())


def test_declared_spaces_hold_in_every_shipped_scenario():
    for path in sorted(SCENARIO_DIR.glob("*.toml")):
        sc = load_scenario(path)
        channels = ("depth",) if sc.kind == "reduced" else ("depth", "heading")
        for ctl in SPACES[sc.kind]:
            for ch in channels:
                check_space(space_of(sc.kind, ctl), sc, ch)
    assert set(SPACES["uvms"]) == set(CONTROLLERS)


@pytest.mark.parametrize(
    ("scenario", "param", "named"),
    [
        ("paper", Param("k9", 1.0, 2.0, False, ""), "gains.k9"),
        ("pool-depth", Param("pid_omegaa", 1.0, 2.0, False, ""), "control.depth.pid_omegaa"),
        ("pool-depth", Param("k1", -1.0, 2.0, False, ""), "k1"),
    ],
)
def test_a_bad_search_space_key_is_an_error_naming_it(scenario, param, named):
    sc = load_scenario(scenario)
    with pytest.raises(TuneError, match=named.replace(".", r"\.")):
        check_space((param,), sc, "depth")


def test_a_bad_key_stops_the_cli_before_anything_runs(tmp_path, capsys):
    rc = main(["tune", "pool-depth", "--controller", "pid", "--trials", "1", "--workers", "0",
               "--out", str(tmp_path / "o"), "--set", "control.depth.k99=1.0"])  # fmt: skip
    assert rc == 2
    assert "control.depth.k99" in capsys.readouterr().err
    assert not (tmp_path / "o" / "pid.journal").exists()


def test_a_run_too_short_for_its_statistics_window_is_refused(tmp_path, capsys):
    # pool-depth scores from 20 s: a 20 s run would score on one row (RMS ~0, no effort)
    rc = main(["tune", "pool-depth", "--controller", "pid", "--trials", "1", "--workers", "0",
               "--out", str(tmp_path / "o"), "--set", "simulation.duration=20"])  # fmt: skip
    assert rc == 2
    err = capsys.readouterr().err
    assert "--set" in err and "settle_time 20 s must be below duration 20 s" in err
    assert not (tmp_path / "o" / "pid.journal").exists()


def test_the_same_seed_gives_the_same_trials(reference, tmp_path):
    _, trials = reference
    run_study(_spec(), tmp_path, workers=0, progress=None)
    assert _trials(tmp_path, _spec()) == trials
    other = _spec()
    other.seed = 6
    run_study(other, tmp_path / "s6", workers=0, progress=None)
    assert [t[2] for t in _trials(tmp_path / "s6", other)] != [t[2] for t in trials]


def test_an_interrupted_study_resumes_without_redoing_trials(reference, tmp_path, monkeypatch):
    _, trials = reference
    real = study_mod.evaluate_many
    calls: list[int] = []

    def interrupted(r, points, seeds, client):
        calls.append(len(points))
        if len(calls) == 2:  # the second batch was asked, then Ctrl-C
            raise KeyboardInterrupt
        return real(r, points, seeds, client)

    monkeypatch.setattr(study_mod, "evaluate_many", interrupted)
    first = run_study(_spec(), tmp_path, workers=0, progress=None)
    assert first.interrupted and first.done == 2
    states = [t[1] for t in _trials(tmp_path, _spec())]
    assert states == ["COMPLETE", "COMPLETE", "RUNNING", "RUNNING"]

    evaluated: list[int] = []

    def counting(r, points, seeds, client):
        evaluated.extend(range(len(points)))
        return real(r, points, seeds, client)

    monkeypatch.setattr(study_mod, "evaluate_many", counting)
    again = run_study(_spec(), tmp_path, workers=0, progress=None)
    assert again.resumed == 2 and again.evaluated == 2 and len(evaluated) == 2
    assert _trials(tmp_path, _spec()) == trials  # what an uninterrupted run gives
    done = run_study(_spec(), tmp_path, workers=0, progress=None)
    assert done.evaluated == 0 and done.done == 4


def test_another_study_in_the_same_folder_is_refused(reference):
    out, _ = reference
    changed = _spec()
    changed.seeds = 2
    with pytest.raises(TuneError, match="seeds"):
        run_study(changed, out, workers=0, progress=None)


def test_a_diverging_trial_is_recorded_failed_and_the_study_goes_on(tmp_path):
    # observer gain f3 up to 1e6 at 500 Hz: explicit Euler is unstable beyond f3 dt = 2
    space = (*space_of("reduced", "ndo-asmc")[:-1], Param("f3", 1.0, 1e6, True, "test"))
    spec = _spec("ndo-asmc", trials=6, space=space)
    outcome = run_study(spec, tmp_path, workers=0, progress=None)
    st = open_study(resolve(spec), tmp_path)
    trials = st.get_trials(deepcopy=False)
    assert outcome.done == 6 and len(trials) == 6
    failed = [t for t in trials if t.state.name == "FAIL"]
    assert failed and all("diverged" in t.user_attrs["failed"] for t in failed)
    assert all(t.params["f3"] * (1 / 500.0) > 2.0 for t in failed)
    assert any(t.state.name == "COMPLETE" for t in trials[trials.index(failed[0]) + 1 :])


def test_pareto_and_knee():
    pts = [(1.0, 5.0), (2.0, 2.0), (5.0, 1.0), (3.0, 3.0), (1.0, 6.0)]
    assert pareto(pts) == [0, 1, 2]
    assert knee([(1.0, 5.0), (2.0, 2.0), (5.0, 1.0)]) == 1


def test_the_report_holds_trials_fronts_gains_and_the_fresh_comparison(reference, tmp_path):
    out, _ = reference
    run_study(_spec("ndo-asmc"), out, workers=0, progress=None)
    doc = write_report(out, fresh=2, workers=0)
    rows = pq.read_table(out / "trials.parquet").to_pylist()
    assert len(rows) == 8 and {r["controller"] for r in rows} == {"asmc", "ndo-asmc"}
    assert all(json.loads(r["per_seed"])[0]["seed"] == 0 for r in rows)
    assert "gain.lambda" in rows[0] and "rms_depth_error_window_m" in rows[0]
    for ctl in ("asmc", "ndo-asmc"):
        front = doc["controllers"][ctl]["front"]
        assert front and (out / f"front-{ctl}.parquet").exists()
        g = json.loads((out / "gains" / f"{ctl}-knee.json").read_text())
        assert g["controller"] == ctl and g["gains"] == doc["controllers"][ctl]["knee"]["gains"]
        assert set(g["gains"]) == {p.name for p in space_of("reduced", ctl)}
    assert (out / "fronts.png").stat().st_size > 0
    md = (out / "summary.md").read_text()
    assert "Equal budgets: every controller 4 trials on the same 1 seeds" in md
    assert "fresh seeds" in md and "Wilcoxon" in md
    for ctl in ("asmc", "ndo-asmc"):  # the wall time the budget took, from the trials' stamps
        c = doc["controllers"][ctl]
        assert 0 < c["tuning_wall_s"] < 600 and 0 < c["fresh_wall_s"] < 600
        assert f"{ctl} {c['tuning_wall_s'] / 60:.1f} min tuning" in md
    again = write_report(out, fresh=2, workers=0)  # cached fresh runs keep their first timing
    walls = {k: v["fresh_wall_s"] for k, v in doc["controllers"].items()}
    assert {k: v["fresh_wall_s"] for k, v in again["controllers"].items()} == walls
    pair = doc["comparison"]["pairs"][0]
    assert pair["n"] == 2 and {pair["a"], pair["b"]} == {"asmc", "ndo-asmc"}


def test_trials_on_a_dask_cluster_are_the_serial_trials(reference, tmp_path):
    from dask.distributed import Client, LocalCluster

    _, trials = reference
    with (
        LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                     dashboard_address="127.0.0.1:0") as lc,
        Client(lc) as client,
    ):  # fmt: skip
        run_study(_spec(), tmp_path, client=client, progress=None)
    assert _trials(tmp_path, _spec()) == trials


def test_constraints_come_from_the_scenarios_alert_limits_and_the_saturation_share():
    from sim.tune.objectives import objectives_of, score

    sc = load_scenario("pool-depth")
    obj = objectives_of("uvms", "depth")
    ok = {"seed": 0, "status": "ok", "depth_error_rms_m": 0.02, "thrust_variation_N": 0.5,
          "depth_error_max_abs_m": 0.1, "heading_error_max_abs_deg": 1.0,
          "max_abs_pitch_deg": 3.0, "max_abs_roll_deg": 2.0,
          "saturation_fraction": 0.0}  # fmt: skip
    s = score([ok, {**ok, "seed": 1, "depth_error_rms_m": 0.04}], sc, obj)
    assert s["failed"] is None and s["error"] == pytest.approx(0.03)
    assert all(v <= 0 for v in s["constraints"].values())
    lost = {**ok, "depth_error_max_abs_m": 2 * sc.alerts.depth_error_m}
    assert score([ok, lost], sc, obj)["constraints"]["loss_of_control"] == pytest.approx(1.0)
    cycling = {**ok, "saturation_fraction": 0.25}
    assert score([cycling], sc, obj)["constraints"]["limit_cycle"] == pytest.approx(0.20)
    failed = {"seed": 2, "status": "failed", "reason": "diverged: non-finite state"}
    assert "diverged" in score([ok, failed], sc, obj)["failed"]


def test_the_summary_says_whether_the_budgets_are_equal_and_comparable():
    from sim.tune.report import _markdown

    def entry(trials, overrides):
        return {"scenario": "pool-depth", "channel": "depth", "trials": trials, "failed": 0,
                "feasible": trials, "front": [], "seeds": [0, 1], "seed": 0,
                "overrides": overrides, "scenario_sha": "abc", "tuning_wall_s": 60.0,
                "objectives": ["depth_error_rms_m", "thrust_variation_N"]}  # fmt: skip

    def md(a, b):
        doc = {"controllers": {"pid": a, "asmc": b}, "fresh_seeds": 0,
               "comparison": {"per_controller": {}, "pairs": []}}  # fmt: skip
        return _markdown(doc)

    assert "Equal budgets: every controller 8 trials on the same 2 seeds" in md(
        entry(8, {}), entry(8, {}))  # fmt: skip
    assert "UNEQUAL budgets" in md(entry(8, {}), entry(6, {}))
    assert "NOT COMPARABLE" in md(entry(8, {}), entry(8, {"simulation.duration": 30.0}))
