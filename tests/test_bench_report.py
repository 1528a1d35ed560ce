"""benchmarks/report.py: every benchmark's figures as median and range of its runs, and the
conditions header they print under."""

from __future__ import annotations

import argparse
import importlib.util
import json
import re
import sys
from pathlib import Path

import pytest

# loaded under a name of its own: benchmarks/ is not put on sys.path (its `server` module would
# shadow any other)
_spec = importlib.util.spec_from_file_location(
    "bench_report", Path(__file__).resolve().parents[1] / "benchmarks" / "report.py"
)
report = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(report)
REPEAT, add_repeat, conditions, spread = (
    report.REPEAT, report.add_repeat, report.conditions, report.spread
)  # fmt: skip


def test_spread_is_the_median_and_range_of_the_runs():
    assert spread([3.0, 1.0, 2.0]) == "2.0 (1.0-3.0, 3 runs)"
    assert spread([4, 1, 2, 10], "{:.2f}", " x") == "3.00 x (1.00-10.00, 4 runs)"  # even: mean of 2
    assert spread([5.0]) == "5.0 (1 run)"
    assert spread([]) == "–"
    # a signed range reads as one
    assert spread([-2.0, 1.0, 3.0], "{:+.1f}", " ms") == "+1.0 ms (-2.0 to +3.0, 3 runs)"


def test_repeat_defaults_to_three_runs_and_refuses_fewer_than_one():
    p = argparse.ArgumentParser()
    add_repeat(p)
    assert REPEAT == 3 and p.parse_args([]).repeat == 3
    assert p.parse_args(["--repeat", "5"]).repeat == 5
    with pytest.raises(SystemExit):
        p.parse_args(["--repeat", "0"])


def test_conditions_name_the_host_the_code_and_the_settings():
    text = conditions("bench_x: what it measures", clients=50, seconds_per_mode=60)
    assert text.startswith("== bench_x: what it measures")
    assert "CPUs" in text and "uvms-console" in text and "load average" in text
    assert "settings: clients=50, seconds-per-mode=60" in text


def test_named_figures_are_recorded_with_every_run_and_written_as_json(tmp_path, monkeypatch):
    spec = importlib.util.spec_from_file_location("bench_report_fresh", _spec.origin)
    fresh = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(fresh)
    fresh.conditions("bench_y: a check", runs=3)
    text = fresh.spread([3.0, 1.0, 2.0], "{:.1f}", " ms", "latency p99")
    fresh.spread([5.0])  # unnamed: printed only
    got = fresh.figures()
    assert [f["name"] for f in got["figures"]] == ["latency p99"]
    fig = got["figures"][0]
    assert (fig["median"], fig["min"], fig["max"], fig["runs"]) == (2.0, 1.0, 3.0, 3)
    assert fig["values"] == [1.0, 2.0, 3.0] and fig["unit"] == "ms" and fig["text"] == text
    assert got["conditions"][0][0] == "== bench_y: a check"
    out = tmp_path / "figures.json"
    monkeypatch.setenv("UVMS_BENCH_FIGURES", str(out))
    fresh._write_figures()
    assert json.loads(out.read_text())["figures"][0]["median"] == 2.0


def _run_all():
    spec = importlib.util.spec_from_file_location(
        "bench_run_all", Path(__file__).resolve().parents[1] / "benchmarks" / "run_all.py"
    )
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # its dataclass looks its module up there
    spec.loader.exec_module(mod)
    return mod


def test_make_bench_runs_the_readme_performance_rows_in_their_order():
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    perf = readme.split("## Performance", 1)[1].split("\n## ", 1)[0]
    rows = re.findall(r"^\| `benchmarks/(\w+)\.py` \|", perf, flags=re.M)
    assert rows, "no rows in README.md's performance table"
    assert [b.name for b in _run_all().BENCHES] == rows


def test_the_bench_table_has_one_row_per_benchmark_with_its_conditions_and_figures():
    mod = _run_all()
    md = mod.table([{
        "name": "bench_x", "returncode": 0, "wall_s": 12.0,
        "conditions": [["== bench_x", "host: 2 CPUs (x)", "started now", "settings: runs=3"]],
        "figures": [{"name": "speed", "text": "2.0 x (1.0-3.0, 3 runs)"}],
    }])  # fmt: skip
    lines = md.strip().splitlines()
    assert lines[0].startswith("| benchmark | conditions")
    assert lines[2].startswith("| `benchmarks/bench_x.py` | runs=3; 2 CPUs (x); started now")
    assert lines[2].endswith("| speed: 2.0 x (1.0-3.0, 3 runs) |")


def test_the_busy_note_counts_other_processes_not_the_benchmarks_own(monkeypatch):
    """`others_cpu`: CPU time of every process but the benchmark's, its ancestors' (make,
    run_all.py) and its descendants' (its servers, workers), over the window."""
    me, parent, child, grandchild, stranger = 500, 400, 600, 700, 800
    tree = {1: 0, 300: 1, parent: 300, me: parent, child: me, grandchild: child, stranger: 1}
    before = {p: (pp, 0.0) for p, pp in tree.items()}
    after = {p: (pp, 0.0) for p, pp in tree.items()}
    for p, used in {parent: 0.2, me: 0.9, child: 0.8, grandchild: 0.5, stranger: 0.3}.items():
        after[p] = (tree[p], used)
    after[900] = (1, 0.4)  # a process started during the window: all of its time counts
    snaps = iter([before, after])
    monkeypatch.setattr(report, "_proc_cpu", lambda: next(snaps))
    monkeypatch.setattr(report.time, "sleep", lambda s: None)
    monkeypatch.setattr(report.os, "getpid", lambda: me)
    monkeypatch.setattr(report.os, "getppid", lambda: parent)
    # 300 is an ancestor too (it used nothing): the stranger and the newcomer remain
    assert report.others_cpu(0.5) == pytest.approx((0.3 + 0.4) / 0.5)
