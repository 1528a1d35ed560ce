"""benchmarks/report.py: every benchmark's figures as median and range of its runs, and the
conditions header they print under."""

from __future__ import annotations

import argparse
import importlib.util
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
