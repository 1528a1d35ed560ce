"""Campaigns: the file model, overrides, pure runs, statistics, and execution on a real
LocalCluster (2 worker processes) against the same campaign run serially."""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from cli.main import main
from sim.campaign.execute import Progress, read_runs, run_campaign
from sim.campaign.plan import build_plan
from sim.campaign.runs import run_task, simulate_uvms
from sim.campaign.spec import CAMPAIGN_DIR, CampaignError, load_campaign
from sim.campaign.stats import bootstrap_ci, describe, fraction, paired, wilson_ci
from sim.scenario import load_scenario

# the paper scenario shortened to 4 s at 500 Hz, disturbance drawn per seed, plant model error,
# and a grid over the depth surface gain k1: 2 controllers x 2 grid points x 6 seeds = 24 runs
TINY = """
name = "tiny"
scenarios = ["paper"]
controllers = ["asmc", "ndo-asmc"]
seeds = 6
chunk = {chunk}
metrics = ["max_abs_depth_error_window_m", "observer_error_2s_after_onset_Nm", "time_to_hold_s",
           "disturbance_2s_after_onset_Nm", "max_abs_pitch_deg"]
[set]
"simulation.duration" = 4.0
"simulation.rate_hz" = 500.0
"disturbance.t_on" = 1.0
"disturbance.t_off" = 3.0
"disturbance.expression" = "{{A}}*sin(0.1*t + {{phi}})"
[draws]
"var.A" = {{ uniform = [4.0, 6.0] }}
"var.phi" = {{ uniform = [0.0, 6.28] }}
"plant.M_qdot" = {{ scale = [0.8, 1.2] }}
[grid]
"gains.k1" = [1.5, 2.0]
[[scatter]]
x = "plant.M_qdot"
y = "max_abs_depth_error_window_m"
"""

# the full plant: pool-depth for 1.5 s, 2 seeds, the plant's heave added mass ±20 %
POOL = """
name = "pool-tiny"
scenarios = ["pool-depth"]
controllers = ["pid", "ndo-asmc"]
seeds = 2
[set]
"simulation.duration" = 1.5
"simulation.settle_time" = 0.5
[draws]
"plant.vehicle.added_mass.Z_wdot" = { scale = [0.8, 1.2] }
"disturbances.jet-horizontal.speed" = { uniform = [0.3, 0.9] }
"""


PLANT_DRAW = '"plant.vehicle.added_mass.Z_wdot" = { scale = [0.8, 1.2] }\n'


def _write(tmp: Path, name: str, text: str) -> Path:
    path = tmp / f"{name}.toml"
    path.write_text(text, encoding="utf-8")
    return path


def _plan(path: Path, seeds: int | None = None):
    c, p = load_campaign(path)
    return build_plan(c, p, seeds=seeds)


def _rows_without_time(rows):
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("campaign-files")
    return {
        "tiny": _write(d, "tiny", TINY.format(chunk=4)),
        "tiny1": _write(d, "tiny1", TINY.format(chunk=1)),
        "pool": _write(d, "pool", POOL),
    }


@pytest.fixture(scope="module")
def serial(files, tmp_path_factory):
    """The tiny campaigns run serially in this process: the reference rows."""
    out = {}
    for name in ("tiny", "pool"):
        d = tmp_path_factory.mktemp(f"serial-{name}")
        outcome = run_campaign(_plan(files[name]), d, serial=True, progress=None)
        assert outcome.done == outcome.planned and not outcome.lost
        out[name] = (d, read_runs(d))
    return out


@pytest.fixture(scope="module")
def cluster():
    from dask.distributed import Client, LocalCluster

    with (
        LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
            dashboard_address="127.0.0.1:0",
        ) as lc,
        Client(lc) as client,
    ):  # fmt: skip
        yield client


# -- the file ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("edit", "named"),
    [
        (("[set]\n", '[set]\n"gains.k9" = 1.0\n'), "gains.k9"),
        (("seeds = 6", "seedz = 6"), "seedz"),
        (('controllers = ["asmc", "ndo-asmc"]', 'controllers = ["asmc", "pid"]'), "controllers[1]"),
        (('"var.A" = { uniform = [4.0, 6.0] }', '"var.A" = { uniform = [6.0, 4.0] }'), "var.A"),
        (('"gains.k1" = [1.5, 2.0]', '"gains.k1" = [1.5, -2.0]'), "gains.k1"),
        (('"plant.M_qdot"', '"plant.M_qdotx"'), "plant.M_qdotx"),
        (('x = "plant.M_qdot"', 'x = "gains.k2"'), "scatter"),
        (("[set]\n", '[set]\n"seed" = 3\n'), "set.seed"),
        (("{phi}", "{B}"), "var.B"),
    ],
)
def test_a_bad_campaign_file_names_the_key(tmp_path, edit, named):
    text = TINY.format(chunk=4).replace(*edit)
    path = _write(tmp_path, "bad", text)
    with pytest.raises(CampaignError) as err:
        _plan(path)
    assert str(path) in str(err.value) and named in str(err.value)


def test_cli_reports_a_bad_campaign_with_its_key(tmp_path, capsys):
    path = _write(
        tmp_path, "bad", TINY.format(chunk=4).replace("[set]\n", '[set]\n"gainz.k1" = 1\n')
    )
    assert main(["campaign", str(path), "--out", str(tmp_path / "o"), "--workers", "0"]) == 2
    err = capsys.readouterr().err
    assert "gainz.k1" in err and str(path) in err
    assert main(["campaign", "no-such-campaign", "--out", str(tmp_path / "o")]) == 2
    assert "paper-claims" in capsys.readouterr().err  # the shipped names are listed


def test_shipped_campaigns_validate_against_their_scenarios():
    for path in CAMPAIGN_DIR.glob("*.toml"):
        plan = _plan(path, seeds=2)
        assert plan.runs and all(r.error is None for r in plan.runs)
    plan = _plan(CAMPAIGN_DIR / "paper-claims.toml")
    assert len(plan.runs) == 2 * 200


# -- overrides and draws -----------------------------------------------------------------


def test_draws_are_paired_on_the_seed_and_model_error_reaches_only_the_plant(files):
    plan = _plan(files["tiny"])
    by = {(r.controller, r.grid, r.seed): r for r in plan.runs}
    a, n = by[("asmc", 0, 3)], by[("ndo-asmc", 1, 3)]
    assert a.params["var.A"] == n.params["var.A"]  # same seed: same draws, any controller/grid
    assert by[("asmc", 0, 4)].params["var.A"] != a.params["var.A"]
    nominal = load_scenario("paper").model
    assert a.scenario.model == nominal  # the controller keeps the nominal model
    assert a.plant.M_qdot == pytest.approx(a.params["plant.M_qdot"])
    assert 0.8 * 0.5 <= -a.plant.M_qdot <= 1.2 * 0.5 and a.plant.M_qdot != nominal.M_qdot
    assert f"{a.params['var.A']!r}*sin(0.1*t + " in a.scenario.disturbance.expression
    assert n.scenario.gains.k1 == 2.0 and a.scenario.gains.k1 == 1.5
    # adding a draw does not change the others
    text = TINY.format(chunk=4).replace("[draws]\n", '[draws]\n"var.B" = { normal = [0, 1] }\n')
    other = _plan(_write(files["tiny"].parent, "more", text))
    assert other.runs[7].params["var.A"] == plan.runs[7].params["var.A"]


def test_full_plant_run_is_simulate_and_plant_params_change_it():
    from sim.uvms.params import load_params
    from sim.uvms.simulation import simulate

    base = load_scenario("pool-depth")
    short = base.simulation.model_copy(update={"duration": 0.5})
    sc = base.model_copy(update={"simulation": short})
    ref = simulate(sc, "asmc", "asmc")
    mine = simulate_uvms(sc, "asmc")
    assert all(np.array_equal(ref[k], mine[k]) for k in ref)
    p = load_params()
    heavy = p.model_copy(
        update={"vehicle": p.vehicle.model_copy(update={"mass": 1.2 * p.vehicle.mass})}
    )
    other = simulate_uvms(sc, "asmc", heavy)
    assert not np.array_equal(other["depth_m"], ref["depth_m"])


# -- statistics --------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("seeds", "chunk", "draws", "sizes"),
    [
        (2, "", "", [1, 1]), (31, "", "", [1] * 31), (32, "", "", [16, 16]),
        (50, "", "", [25, 25]), (100, "", "", [50, 50]), (150, "", "", [50, 50, 50]),
        (40, "", PLANT_DRAW, [1] * 40),
        (3, "chunk = 3", "", [3]), (5, "chunk = 2", "", [2, 2, 1]),
        (50, "two", "", [50, 50]), (130, "two", "", [44, 44, 42] * 2),
    ],
)  # fmt: skip
def test_full_plant_tasks_batch_a_large_group_unless_a_chunk_is_asked(
    tmp_path, seeds, chunk, draws, sizes
):
    # a lockstep batch pays from ~8 seeds; a group under UVMS_BATCH_FROM runs one run a task
    # (spread over the workers), a larger one in even batches of at most UVMS_CHUNK, at least
    # two when it is the plan's only group; runs with their own plants one a task; `chunk` as
    # asked ("two": two controllers, two groups)
    controllers = '["pid", "asmc"]' if chunk == "two" else '["pid"]'
    chunk = "" if chunk == "two" else chunk
    text = POOL.replace('controllers = ["pid", "ndo-asmc"]', f"controllers = {controllers}")
    text = text.replace("seeds = 2", f"seeds = {seeds}\n{chunk}").replace(PLANT_DRAW, draws)
    tasks = _plan(_write(tmp_path, "tasks", text)).tasks()
    assert [len(t.runs) for t in tasks] == sizes
    n_controllers = len({r.controller for t in tasks for r in t.runs})
    assert sorted(r.seed for t in tasks for r in t.runs) == sorted(
        list(range(seeds)) * n_controllers
    )


def test_statistics_are_seeded_and_paired():
    x = np.random.default_rng(0).normal(1.0, 0.2, 40)
    lo, hi = bootstrap_ci(x, np.random.default_rng(1), 2000)
    assert lo < x.mean() < hi and hi - lo < 0.2
    assert (lo, hi) == bootstrap_ci(x, np.random.default_rng(1), 2000)
    d = describe([*x, None, float("nan")], np.random.default_rng(1), 500)
    assert d["n"] == 40 and d["missing"] == 2 and d["p5"] < d["median"] < d["p95"]
    better = paired(list(x - 0.3), list(x + np.random.default_rng(2).normal(0, 0.01, 40)))
    assert better["fraction_a_lower"] == 1.0 and better["p_value"] < 1e-6
    same = paired(list(x), list(x))
    assert same["median_diff"] == 0.0 and same["p_value"] is None


def test_claim_fractions_get_a_wilson_interval_not_a_bootstrap():
    # textbook Wilson 95 % intervals (z = 1.95996): 6/6 -> 0.6097-1, 3/6 -> 0.1876-0.8124
    lo, hi = wilson_ci(6, 6)
    assert lo == pytest.approx(0.60967, abs=1e-4) and round(lo, 2) == 0.61 and hi == 1.0
    assert wilson_ci(3, 6) == (pytest.approx(0.18762, abs=1e-4), pytest.approx(0.81238, abs=1e-4))
    # the edges: 0/n and n/n have width, stay inside [0, 1] and mirror each other
    for n in (1, 6, 200):
        (lo0, hi0), (lon, hin) = wilson_ci(0, n), wilson_ci(n, n)
        assert lo0 == 0.0 < hi0 < 1.0 and 0.0 < lon < hin == 1.0
        assert hi0 == pytest.approx(1.0 - lon, abs=1e-12)
    assert wilson_ci(0, 200)[1] < wilson_ci(0, 6)[1]  # more seeds, a tighter bound
    lo, hi = wilson_ci(185, 200)  # the README's paper-claims figure
    assert (lo, hi) == (pytest.approx(0.87996, abs=1e-4), pytest.approx(0.95403, abs=1e-4))
    all_hold = fraction([True] * 6)
    assert all_hold["holds"] == 6 and all_hold["fraction"] == 1.0
    assert all_hold["ci95"] == [pytest.approx(0.60967, abs=1e-4), 1.0]  # not "1.000-1.000"
    none = fraction([])
    assert none["n"] == none["holds"] == 0
    assert all(map(math.isnan, [none["fraction"], *none["ci95"]]))


def test_paired_comparisons_carry_the_median_difference_interval_and_win_counts():
    """8 of 8 seeds lower: the count with its Wilson interval (not "1-1"), the median paired
    difference with a bootstrap interval that holds it, and the Wilcoxon p of 8 pairs."""
    x = np.random.default_rng(0).normal(1.0, 0.2, 8)
    r = paired(list(x - 0.3), list(x + 0.01 * np.arange(8)), np.random.default_rng(1), 2000)
    assert r["n"] == 8 and r["a_lower"] == 8 and r["b_lower"] == 0
    assert r["a_lower_ci95"] == [pytest.approx(wilson_ci(8, 8)[0]), 1.0]
    assert r["a_lower_ci95"][0] == pytest.approx(0.6756, abs=1e-3)
    lo, hi = r["median_diff_ci95"]
    assert lo <= r["median_diff"] <= hi < 0.0
    assert r["p_value"] == pytest.approx(0.0078125)  # exact two-sided, 8 of 8 one way
    # the same rng gives the same interval; no rng, no interval (and no crash)
    again = paired(list(x - 0.3), list(x + 0.01 * np.arange(8)), np.random.default_rng(1), 2000)
    assert again["median_diff_ci95"] == r["median_diff_ci95"]
    assert all(map(math.isnan, paired([1.0, 2.0], [2.0, 3.0])["median_diff_ci95"]))


def test_a_yes_no_metric_is_a_count_with_a_wilson_interval():
    d = describe([1.0] * 8, np.random.default_rng(1), 500)
    assert d["ci95"] == [1.0, 1.0]  # what the page used to show: "[1, 1]"
    assert d["holds"] == 8 and d["wilson95"] == [pytest.approx(0.6756, abs=1e-3), 1.0]
    assert "holds" not in describe([0.5, 1.0, 0.0], np.random.default_rng(1), 500)


def test_the_summary_describes_the_seeds_it_ran_not_the_files(files):
    """A run with --seeds 3 says 3 seeds in its description and design, whatever the file says;
    no shipped campaign's prose names a seed count that a --seeds run would contradict."""
    import re

    from sim.campaign.summary import build_summary

    plan = _plan(files["tiny"], seeds=3)
    doc = build_summary([], plan, len(plan.runs))
    assert doc["design"]["seeds"] == 3 and (
        doc["design"]["seed_min"],
        doc["design"]["seed_max"],
    ) == (0, 2)
    assert (
        "3 seeds (0-2)" in doc["description"] and f"= {len(plan.runs)} runs" in doc["description"]
    )
    for path in sorted(CAMPAIGN_DIR.glob("*.toml")):
        c, _ = load_campaign(path)
        assert not re.search(r"\d+\s+seeds", c.description), (path.name, c.description)


# -- execution ---------------------------------------------------------------------------


def test_serial_campaign_writes_rows_summary_and_figures(serial):
    d, rows = serial["tiny"]
    assert len(rows) == 24 and all(r["status"] == "ok" for r in rows)
    r = rows[0]
    assert {
        "campaign",
        "campaign_id",
        "run_id",
        "seed",
        "var.A",
        "plant.M_qdot",
        "gains.k1",
        "max_abs_depth_error_window_m",
        "time_to_hold_s",
        "wall_s",
        "version",
    } <= set(r)
    assert "max_abs_tau_Nm" not in r  # not in the campaign's `metrics`
    md = (d / "summary.md").read_text()
    assert md.count("ndo_window_error_at_most_third_of_asmc") == 2 and "95 % CI (Wilson)" in md
    claims = json.loads((d / "summary.json").read_text())["claims"]
    assert claims and all(cl["ci95"] == list(wilson_ci(cl["holds"], cl["n"])) for cl in claims)
    for cl in claims:  # the markdown prints the same interval, three decimals
        lo, hi = wilson_ci(cl["holds"], cl["n"])
        assert f"| {cl['holds']} | {cl['holds'] / cl['n']:.3f} | {lo:.3f}–{hi:.3f} |" in md
    figs = {p.name for p in (d / "figures").glob("*.png")}
    assert "paper-g0-max_abs_depth_error_window_m.png" in figs and "paper-g1-claims.png" in figs
    assert any("scatter" in f for f in figs)
    _, pool = serial["pool"]
    assert len(pool) == 4 and all(r["status"] == "ok" for r in pool)
    # every metric the full plant's report computes, the list-valued ones split per joint
    assert {"depth_error_band95_m", "saturation_fraction", "max_abs_joint_torque_Nm_4"} <= set(
        pool[0]
    )


def test_local_cluster_gives_the_serial_rows_bit_for_bit(serial, cluster, files, tmp_path):
    # the rows are compared; the figures drawn from them are the serial run's (checked above)
    for name in ("tiny", "pool"):
        out = tmp_path / name
        plan = _plan(files[name])
        outcome = run_campaign(plan, out, client=cluster, progress=None, figures=False)
        assert outcome.done == outcome.planned and not outcome.lost
        assert _rows_without_time(read_runs(out)) == _rows_without_time(serial[name][1])


def _batched_pool(tmp_path: Path, seconds: float) -> Path:
    """pool-depth, one controller, 2 seeds in one lockstep task (`chunk = 2`), no draws (a
    run's own plant or jet speed would make it a group of its own)."""
    text = POOL.replace('controllers = ["pid", "ndo-asmc"]', 'controllers = ["pid"]')
    text = text.replace("seeds = 2", "seeds = 2\nchunk = 2").replace(PLANT_DRAW, "")
    text = text.replace('"disturbances.jet-horizontal.speed" = { uniform = [0.3, 0.9] }', "")
    text = text.replace('"simulation.duration" = 1.5', f'"simulation.duration" = {seconds}')
    return _write(tmp_path, "batched", text)


def test_a_batched_task_reports_its_runs_as_they_go(tmp_path):
    """A lockstep task tells `report` its runs done each second of sim time (fractions of its
    batch), rising to all of them; the rows are those of the task run without a report."""
    (task,) = _plan(_batched_pool(tmp_path, 3.0)).tasks()
    assert len(task.runs) == 2
    told: list[float] = []
    rows = run_task(task, told.append)
    assert told == sorted(told) and told[-1] == 2.0
    assert [x for x in told if 0.0 < x < 2.0] == pytest.approx([2 / 3, 4 / 3])
    assert _rows_without_time(rows) == _rows_without_time(run_task(task))


def test_the_bar_counts_running_tasks_by_how_far_they_are():
    bar = Progress(total=50, already=0, stream=io.StringIO())
    assert bar.partial("a", 10.0) and bar.partial("b", 2.5)
    assert "0/50 runs (+12.5 running)" in bar.line()
    bar.update([{"status": "ok"}] * 25, "a")
    assert bar.in_progress == 2.5 and "25/50 runs (+2.5 running)" in bar.line()
    assert not bar.partial("a", 24.0)  # a late report of a task that has ended
    assert bar.in_progress == 2.5


def test_a_cluster_campaign_sends_its_tasks_progress_to_the_bar(cluster, tmp_path, monkeypatch):
    """On Dask the workers report a task's progress as events (PROGRESS_TOPIC) and the client
    hands them to the bar; progress.json ends with nothing in progress."""
    import sim.campaign.execute as ex

    seen: list[tuple[str, float]] = []
    real = ex.Progress.partial

    def spy(self, task_id: str, runs: float) -> bool:
        seen.append((task_id, runs))
        return real(self, task_id, runs)

    monkeypatch.setattr(ex.Progress, "partial", spy)
    plan = _plan(_batched_pool(tmp_path, 3.0))
    out = tmp_path / "out"
    outcome = run_campaign(plan, out, client=cluster, progress=None, figures=False)
    assert outcome.done == 2
    deadline = time.monotonic() + 10.0  # events may come after the result
    while not seen and time.monotonic() < deadline:
        time.sleep(0.05)
    (task,) = plan.tasks()
    assert seen and {t for t, _ in seen} == {task.task_id}
    assert all(0.0 < runs <= 2.0 for _, runs in seen)
    doc = json.loads((out / "progress.json").read_text())
    assert doc["state"] == "finished" and doc["in_progress"] == 0.0


def test_resume_skips_finished_runs(files, tmp_path, monkeypatch):
    import sim.campaign.execute as ex

    def run(name, seeds=None):
        plan = _plan(files[name], seeds)
        return run_campaign(plan, tmp_path, serial=True, progress=None, figures=False)

    first = run("tiny", 2)
    assert first.done == 8 and first.resumed == 0
    ran: list[str] = []
    real = ex.run_task

    def counting(task, report=None):
        ran.extend(r.run_id for r in task.runs)
        return real(task, report)

    monkeypatch.setattr(ex, "run_task", counting)
    again = run("tiny", 2)
    assert again.resumed == 8 and ran == []
    more = run("tiny", 3)
    assert more.resumed == 8 and more.done == 12 and len(ran) == 4
    assert all(r.endswith("/s2") for r in ran)
    # other chunking: the same campaign (chunks cannot change a number), nothing to run
    rechunked = _write(tmp_path, "rechunked", TINY.format(chunk=1))
    plan = _plan(rechunked, 3)
    assert run_campaign(plan, tmp_path, serial=True, progress=None, figures=False).resumed == 12
    # another campaign in the same directory is refused, nothing lost
    with pytest.raises(CampaignError, match="use another --out"):
        run("pool")
    assert len(read_runs(tmp_path)) == 12


def test_a_stop_whose_interrupt_was_swallowed_still_stops_the_campaign(
    files, tmp_path, monkeypatch
):
    """SIGINT's handler in `uvms campaign` (`request_stop`) raises KeyboardInterrupt and sets a
    flag: a stop whose interrupt was swallowed where it landed (inside Dask's start-up, as on a
    loaded CI machine: the console's Stop then waited 30 s for the force) still stops the run
    loop at its next look, and what finished is kept."""
    import sim.campaign.execute as ex

    monkeypatch.setattr(ex, "_STOP", threading.Event())
    real = ex.run_task

    def swallowing(task, report=None):
        rows = real(task, report)
        with contextlib.suppress(KeyboardInterrupt):
            ex.request_stop()  # asked while the first task ran; its interrupt lost
        return rows

    monkeypatch.setattr(ex, "run_task", swallowing)
    plan = _plan(files["tiny"], 2)
    first = len(plan.tasks()[0].runs)
    assert first < len(plan.runs)
    outcome = run_campaign(plan, tmp_path, serial=True, progress=None, figures=False)
    assert outcome.interrupted and outcome.done == first
    assert json.loads((tmp_path / "progress.json").read_text())["state"] == "stopped"
    assert len(read_runs(tmp_path)) == first


def test_a_diverging_run_is_recorded_failed_and_the_campaign_goes_on(tmp_path):
    text = TINY.format(chunk=4).replace('"gains.k1" = [1.5, 2.0]', '"gains.f3" = [1.0, 1e6]')
    plan = _plan(_write(tmp_path, "div", text), seeds=2)
    outcome = run_campaign(plan, tmp_path / "o", serial=True, progress=None, figures=False)
    rows = {r["run_id"]: r for r in read_runs(tmp_path / "o")}
    assert outcome.done == 8
    bad = rows["paper/ndo-asmc/g1/s0"]  # observer gain 1e6 at 500 Hz: explicit Euler unstable
    assert bad["status"] == "failed" and bad["reason"].startswith("diverged: non-finite state")
    assert rows["paper/asmc/g1/s0"]["status"] == "ok"  # ASMC has no observer: unaffected
    assert rows["paper/ndo-asmc/g0/s0"]["status"] == "ok"
    assert "paper/ndo-asmc/g1/s0" in (tmp_path / "o" / "summary.md").read_text()


def test_a_worker_killed_mid_campaign_loses_nothing(serial, cluster, files, tmp_path):
    out = tmp_path / "killed"
    result = {}
    # one seed per task: 24 tasks, so the campaign is still running when the worker dies
    plan = _plan(files["tiny1"])

    def go():
        result["o"] = run_campaign(plan, out, client=cluster, progress=None, figures=False)

    runner = threading.Thread(target=go, daemon=True)
    runner.start()
    deadline = time.monotonic() + 60
    while not list((out / "parts").glob("*.parquet")) and time.monotonic() < deadline:
        time.sleep(0.02)
    pids = cluster.run(os.getpid)
    victim = sorted(pids.values())[0]
    at_kill = len(list((out / "parts").glob("*.parquet")))
    with contextlib.suppress(ProcessLookupError):
        os.kill(victim, signal.SIGKILL)
    runner.join(timeout=120)
    assert not runner.is_alive()
    outcome = result["o"]
    assert outcome.done == outcome.planned == 24 and not outcome.lost
    parts_before_end = len(list((out / "parts").glob("*.parquet")))
    assert parts_before_end == 24
    # the rows are the serial ones (chunking does not change a run's numbers)
    assert _rows_without_time(read_runs(out))[0]["run_id"] == "paper/asmc/g0/s0"
    mine = {r["run_id"]: r for r in _rows_without_time(read_runs(out))}
    ref = {r["run_id"]: r for r in _rows_without_time(serial["tiny"][1])}
    assert mine.keys() == ref.keys()
    for k in ref:
        assert {a: b for a, b in mine[k].items() if a != "campaign_id" and a != "campaign"} == {
            a: b for a, b in ref[k].items() if a != "campaign_id" and a != "campaign"
        }
    assert at_kill < 24  # the worker died mid-campaign
    # the worker came back (its nanny restarted it) as a new process
    cluster.wait_for_workers(2, timeout=60)
    assert victim not in cluster.run(os.getpid).values()


def test_a_run_the_report_cannot_evaluate_is_recorded_failed(tmp_path):
    # the observer metric probes 2 s after onset, past the end of this 2.5 s run: IndexError
    text = TINY.format(chunk=4).replace(
        '"simulation.duration" = 4.0', '"simulation.duration" = 2.5'
    )
    plan = _plan(_write(tmp_path, "short", text), seeds=1)
    outcome = run_campaign(plan, tmp_path / "o", serial=True, progress=None, figures=False)
    rows = read_runs(tmp_path / "o")
    assert outcome.done == 4 and all(r["status"] == "failed" for r in rows)
    assert all(r["reason"].startswith("metrics: IndexError") for r in rows)


def test_overrides_walk_tables_lists_by_id_or_index_and_never_add_keys():
    from sim.campaign.overrides import OverrideError, get_path, set_paths, substitute

    doc = {"a": {"b": 1.0}, "items": [{"id": "jet", "v": (1.0, 2.0)}, {"id": "x", "v": 0.0}]}
    new = set_paths(doc, {"a.b": 2.0, "items.jet.v.1": 5.0, "items.1.v": 3.0})
    assert new == {
        "a": {"b": 2.0},
        "items": [{"id": "jet", "v": [1.0, 5.0]}, {"id": "x", "v": 3.0}],
    }
    assert doc["a"]["b"] == 1.0  # a copy: the validated original is untouched
    assert get_path(new, "items.jet.v.1") == 5.0
    for bad, msg in (("a.c", "no 'c'"), ("items.nojet.v", "no item with id"),
                     ("items.5.v", "past the 2 items"), ("a", "table or list"),
                     ("a.b.c", "inside a value")):  # fmt: skip
        with pytest.raises(OverrideError, match=msg):
            set_paths(doc, {bad: 1.0})
    assert substitute("{A}*sin(t)", {"A": 0.1}, "k") == "0.1*sin(t)"
    assert substitute(2.0, {}, "k") == 2.0


def test_a_campaign_without_variations_reproduces_the_paper_study(tmp_path, paper_runs):
    from sim.reduced.metrics import reduced_metrics

    text = (
        'name = "nominal"\nscenarios = ["paper"]\ncontrollers = ["asmc", "ndo-asmc"]\nseeds = 1\n'
    )
    plan = _plan(_write(tmp_path, "nominal", text))
    run_campaign(plan, tmp_path / "o", serial=True, progress=None, figures=False)
    rows = {r["controller"]: r for r in read_runs(tmp_path / "o")}
    for ctl, run in paper_runs.items():  # `uvms paper`'s runs (plain floats, one at a time)
        for k, v in reduced_metrics(run).items():
            assert rows[ctl][k] == pytest.approx(v, rel=1e-9, abs=1e-12), k


def test_cli_runs_a_campaign_and_prints_the_claims(files, tmp_path, capsys):
    out = tmp_path / "cli"
    assert main(["campaign", str(files["tiny"]), "--out", str(out), "--workers", "0",
                 "--seeds", "2"]) == 0  # fmt: skip
    printed = capsys.readouterr().out
    assert "8 runs (0 failed, 0 from before)" in printed
    assert "ndo_window_error_at_most_third_of_asmc" in printed
    assert (out / "runs.parquet").is_file() and (out / "summary.json").is_file()
    assert main(["campaign", str(files["tiny"]), "--out", str(out), "--workers", "0",
                 "--seeds", "2"]) == 0  # fmt: skip
    assert "8 runs (0 failed, 8 from before)" in capsys.readouterr().out
