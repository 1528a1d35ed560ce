"""Campaign throughput: the full plant on Dask with 1 and 2 workers, the batched reduced model,
and Dask's overhead per run.

Prints
- full plant (pool-depth, one run per task): runs per minute with 1 and 2 local workers and
  the speed-up (goal on 2 cores: >= 1.7x);
- reduced model, one vectorised batch of B seeds (paper scenario, plant M_qdot drawn per
  seed): scenario-steps per second (goal: >= 2 M/s batched), for the loop alone
  (run_reduced_batch) and for a campaign task (loop + divergence check + every metric), at
  B = 1, 100, 1000 and the campaign's own default chunk for these runs (plan.default_chunk);
- Dask overhead per run: campaign wall time with 1 worker minus the runs' own compute time,
  as % of that compute (goal: < 2 %).

Cluster start-up, each worker's first import (one warm-up task per worker) and the summary
written after the last run are excluded. The machine may be shared: the load average is
printed beside the figures.
Run: .venv/bin/python benchmarks/bench_campaign.py [--quick] [--reduced-only] [--runs N]
     [--duration S] [--batch B ...] [--reduced-duration S] [--repeats N]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from sim.campaign.execute import dask_client, read_runs, run_campaign
from sim.campaign.plan import Task, build_plan, default_chunk
from sim.campaign.runs import run_task
from sim.campaign.spec import parse_campaign
from sim.reduced.simulate import run_reduced_batch

FULL = {
    "name": "bench-full",
    "scenarios": ["pool-depth"],
    "controllers": ["ndo-asmc"],
    "set": {"simulation.settle_time": 1.0},
}
REDUCED = {
    "name": "bench-reduced",
    "scenarios": ["paper"],
    "controllers": ["ndo-asmc"],
    "set": {"disturbance.t_on": 0.5, "disturbance.t_off": 2.5},
    "draws": {"plant.M_qdot": {"scale": [0.8, 1.2]}},
}


def _plan(doc: dict, seeds: int, duration: float, chunk: int | None = 32):
    c = parse_campaign({**doc, "seeds": seeds, "chunk": chunk,
                        "set": {**doc["set"], "simulation.duration": duration}})  # fmt: skip
    return build_plan(c, Path("bench.toml"))


def _warm(client) -> None:
    """Import the plant on every worker and run one tiny task there."""
    warm = _plan(FULL, 1, 0.05).tasks()[0]
    for addr in client.scheduler_info()["workers"]:
        client.submit(run_task, warm, workers=[addr], pure=False).result()


def full_plant(workers: int, runs: int, duration: float) -> tuple[float, float, float]:
    """(runs per minute, wall s of the run phase, summed per-run compute s) on `workers`
    workers; the run phase is submission to the last stored result (the summary after it is
    the same work serially or on Dask)."""
    plan = _plan(FULL, runs, duration)
    with dask_client(workers=workers) as client, tempfile.TemporaryDirectory() as d:
        _warm(client)
        outcome = run_campaign(plan, Path(d), client=client, progress=None, figures=False)
        rows = read_runs(Path(d))
    assert outcome.done == runs and outcome.failed == 0, outcome
    compute = sum(r["wall_s"] for r in rows)
    return runs / outcome.run_s * 60.0, outcome.run_s, compute


def reduced(batch: int, duration: float, repeats: int) -> tuple[float, float]:
    """Scenario-steps per second, best of `repeats`: (the batched loop, a whole campaign
    task)."""
    plan = _plan(REDUCED, batch, duration, chunk=batch)
    specs = plan.runs
    n = round(duration * specs[0].scenario.simulation.rate_hz)
    loop = task = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        run_reduced_batch([r.scenario for r in specs], "ndo-asmc", [r.plant for r in specs])
        loop = min(loop, time.perf_counter() - t0)
        t0 = time.perf_counter()
        rows = run_task(Task("bench", tuple(specs)))
        task = min(task, time.perf_counter() - t0)
        assert all(r["status"] == "ok" for r in rows)
    return n * batch / loop, n * batch / task


def campaign_chunk(duration: float) -> int:
    """The seeds per task a campaign of REDUCED runs takes without `chunk`."""
    return default_chunk(_plan(REDUCED, 1, duration, chunk=None).runs)


def _load() -> str:
    """The 1, 5 and 15 min load averages (other jobs may share the machine)."""
    try:
        return " ".join(Path("/proc/loadavg").read_text().split()[:3])
    except OSError:
        return "?"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--quick", action="store_true", help="tiny sizes: check that it runs")
    p.add_argument("--reduced-only", action="store_true", help="skip the full plant and Dask")
    p.add_argument("--runs", type=int, help="full-plant runs per measurement (default 8)")
    p.add_argument("--duration", type=float, help="full-plant run length, s (default 20)")
    p.add_argument(
        "--batch",
        type=int,
        nargs="*",
        help="reduced-model batch sizes (default 1, 100, 1000 and the campaign's chunk)",
    )
    p.add_argument("--reduced-duration", type=float, help="reduced run length, s (default 20)")
    p.add_argument("--repeats", type=int, default=2, help="reduced model: best of (default 2)")
    args = p.parse_args()
    runs = args.runs or (4 if args.quick else 8)
    duration = args.duration or (1.0 if args.quick else 20.0)
    red_duration = args.reduced_duration or (3.0 if args.quick else 20.0)
    chunk = campaign_chunk(red_duration)
    batches = args.batch or ([1, 100, chunk] if args.quick else [1, 100, 1000, chunk])

    if not args.reduced_only:
        print(f"full plant: pool-depth, {runs} runs of {duration:g} s (1 kHz), one per task")
        rate1, wall1, compute1 = full_plant(1, runs, duration)
        print(f"  1 worker : {rate1:8.2f} runs/min")
        rate2, _, _ = full_plant(2, runs, duration)
        print(f"  2 workers: {rate2:8.2f} runs/min   speed-up {rate2 / rate1:.2f}x (goal >= 1.7x)")
        overhead = (wall1 - compute1) / compute1 * 100.0
        print(f"Dask overhead per run (1 worker): {overhead:.2f} % of its compute "
              f"({(wall1 - compute1) / runs * 1e3:.1f} ms per run; goal < 2 %)")  # fmt: skip

    print(f"reduced model, one vectorised batch of B seeds x {red_duration:g} s at 1 kHz "
          f"(campaign default chunk here: {chunk}); load average {_load()}")  # fmt: skip
    print(f"  {'B':>6s}  {'loop M steps/s':>15s}  {'task M steps/s':>15s}")
    for batch in batches:
        loop, task = reduced(batch, red_duration, max(1, args.repeats))
        tag = "  <- campaign chunk" if batch == chunk else ""
        print(f"  {batch:6d}  {loop / 1e6:15.3f}  {task / 1e6:15.3f}{tag}")
    print("  goal: batched >= 2 M scenario-steps/s (task = loop + divergence check + metrics);"
          f" load average now {_load()}")  # fmt: skip


if __name__ == "__main__":
    main()
