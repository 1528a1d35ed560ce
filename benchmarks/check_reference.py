"""A finished campaign's full-plant rows against the reference path: a subset of its runs run
again with Pinocchio's calls and numpy one step at a time (`simulate(..., fast=False)`), their
metrics computed as the campaign computes them, and compared to the rows in runs.parquet to 4
significant digits (issue 19: the fast, batched path's results equal the reference's).

Conditions: the campaign file and `--seeds` it ran with (the plan gives each run's scenario,
controller and plant); `--runs` runs, spread over its groups (scenario × controller) and seeds;
this process, one run at a time. Printed: per run, the metrics compared, the largest relative
difference and the metric it is in; a metric is equal when both are None (not computed) or
they agree to 4 significant digits (|a − b| ≤ 5e-5 max(|a|, |b|), or both below 1e-12).
Exits 1 if any metric differs.

Run: .venv/bin/python benchmarks/check_reference.py pool --seeds 50 --out /tmp/camp50 [--runs 12]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq

from sim.campaign.plan import build_plan
from sim.campaign.runs import uvms_run_metrics
from sim.campaign.spec import load_campaign
from sim.campaign.summary import BASE_COLUMNS
from sim.uvms.simulation import simulate


def _equal(a, b) -> tuple[bool, float]:
    """(equal to 4 significant digits, the relative difference)."""
    if a is None or b is None:
        return a is None and b is None, 0.0
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True, 0.0
    scale = max(abs(a), abs(b))
    if scale < 1e-12:
        return True, 0.0
    rel = abs(a - b) / scale
    return rel <= 5e-5, rel


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("campaign", help="the campaign file or shipped name it ran")
    ap.add_argument("--seeds", type=int, default=None, help="the --seeds it ran with")
    ap.add_argument("--out", type=Path, required=True, help="its output folder")
    ap.add_argument("--runs", type=int, default=12, help="how many of its runs to check")
    args = ap.parse_args()

    plan = build_plan(*load_campaign(args.campaign), seeds=args.seeds)
    rows = {r["run_id"]: r for r in pq.read_table(args.out / "runs.parquet").to_pylist()}
    groups: dict[tuple, list] = {}
    for r in plan.runs:
        if r.kind == "uvms" and r.run_id in rows and rows[r.run_id]["status"] == "ok":
            groups.setdefault((r.scenario_name, r.grid, r.controller), []).append(r)
    picked = []
    i = 0
    while len(picked) < args.runs and any(i < len(g) for g in groups.values()):
        picked += [g[i] for g in groups.values() if i < len(g)]  # seed i of every group
        i += 1
    picked = picked[: args.runs]
    print(f"{len(picked)} of {len(rows)} runs of {args.out}, on the reference path", flush=True)
    worst = 0.0
    bad = 0
    for r in picked:
        t0 = time.perf_counter()
        data = simulate(r.scenario, r.controller, r.controller, r.plant, fast=False)
        ref = uvms_run_metrics(r, data, tuple(plan.campaign.metrics))
        skip = set(BASE_COLUMNS) | set(plan.campaign.varied_keys())
        got = {k: v for k, v in rows[r.run_id].items() if k not in skip}
        keys = sorted(set(ref) | {k for k, v in got.items() if v is not None})
        diffs = [(k, *_equal(got.get(k), ref.get(k))) for k in keys]
        differ = [k for k, ok, _ in diffs if not ok]
        rel, key = max(((d, k) for k, _, d in diffs), default=(0.0, ""))
        worst = max(worst, rel)
        bad += bool(differ)
        note = f"; DIFFER: {', '.join(differ)}" if differ else ""
        took = time.perf_counter() - t0
        print(f"{r.run_id}: {len(keys)} metrics, largest relative difference {rel:.1e} ({key})"
              f"{note}  [{took:.0f} s]", flush=True)  # fmt: skip
    print(
        f"{len(picked) - bad} of {len(picked)} runs equal to 4 significant digits; "
        f"largest relative difference {worst:.1e}"
    )
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
