"""Campaign throughput: the full plant on Dask with 1 and 2 workers, the batched reduced model,
and Dask's overhead per run.

Prints
- full plant (pool-depth, one run per task): runs per minute with 1 and 2 local workers (one
  single-threaded worker process each) and the speed-up (goal on 2 cores: >= 1.7x). The 1- and
  2-worker campaigns take turns (1 2, 2 1, 1 2, ...: `--repeat` pairs), each pair gives one
  speed-up, and the figure is the median and range of those; every run is printed too. On
  CPU-bound work the speed-up cannot exceed the cores: a figure above them is flagged, as it
  means the 1-worker baseline was slowed by something else (the old 2.49x on 2 cores);
- reduced model, one vectorised batch of B seeds (paper scenario, plant M_qdot drawn per
  seed): scenario-steps per second (goal: >= 2 M/s batched), for the loop alone
  (run_reduced_batch) and for a campaign task (loop + divergence check + every metric), at
  B = 1, 100, 1000 and the campaign's own default chunk for these runs (plan.default_chunk),
  each the median and range of `--repeat` runs, in this process;
- Dask overhead per run: campaign wall time with 1 worker minus the runs' own compute time,
  as % of that compute (goal: < 2 %), median and range over the 1-worker runs.

Cluster start-up, each worker's first import (one warm-up task per worker), the process's first
campaign (one untimed 1-run campaign: one-off costs in the client and scheduler) and the
summary written after the last run are excluded. The machine may be shared: the load average is
printed beside the figures.
Run: .venv/bin/python benchmarks/bench_campaign.py [--quick] [--reduced-only] [--runs N]
     [--duration S] [--batch B ...] [--reduced-duration S] [--repeat N]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from report import add_repeat, conditions, footer, load_average, median, spread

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
    over = {**doc["set"], "simulation.duration": duration}
    if "simulation.settle_time" in over:  # statistics from settle_time, which must come first
        over["simulation.settle_time"] = min(over["simulation.settle_time"], duration / 2)
    c = parse_campaign({**doc, "seeds": seeds, "chunk": chunk, "set": over})
    return build_plan(c, Path("bench.toml"))


def _warm(client) -> None:
    """Import the plant on every worker and run one tiny task there."""
    warm = _plan(FULL, 1, 0.05, chunk=1).tasks()[0]
    for addr in client.scheduler_info()["workers"]:
        client.submit(run_task, warm, workers=[addr], pure=False).result()


def full_plant(workers: int, runs: int, duration: float) -> tuple[float, float, float]:
    """(runs per minute, wall s of the run phase, summed per-run compute s) on `workers`
    workers; the run phase is submission to the last stored result (the summary after it is
    the same work serially or on Dask)."""
    plan = _plan(FULL, runs, duration, chunk=1)  # one run per task (batches: bench_batch.py)
    with dask_client(workers=workers) as client, tempfile.TemporaryDirectory() as d:
        _warm(client)
        outcome = run_campaign(plan, Path(d), client=client, progress=None, figures=False)
        rows = read_runs(Path(d))
    assert outcome.done == runs and outcome.failed == 0, outcome
    compute = sum(r["wall_s"] for r in rows)
    return runs / outcome.run_s * 60.0, outcome.run_s, compute


def reduced(batch: int, duration: float) -> tuple[float, float]:
    """Scenario-steps per second of one run each: (the batched loop, a whole campaign task)."""
    plan = _plan(REDUCED, batch, duration, chunk=batch)
    specs = plan.runs
    n = round(duration * specs[0].scenario.simulation.rate_hz)
    t0 = time.perf_counter()
    run_reduced_batch([r.scenario for r in specs], "ndo-asmc", [r.plant for r in specs])
    loop = time.perf_counter() - t0
    t0 = time.perf_counter()
    rows = run_task(Task("bench", tuple(specs)))
    task = time.perf_counter() - t0
    assert all(r["status"] == "ok" for r in rows)
    return n * batch / loop, n * batch / task


def campaign_chunk(duration: float) -> int:
    """The seeds per task a campaign of REDUCED runs takes without `chunk`."""
    return default_chunk(_plan(REDUCED, 1, duration, chunk=None).runs)


def full_plant_pairs(runs: int, duration: float, pairs: int) -> None:
    """`pairs` rounds of a 1-worker and a 2-worker campaign, the order alternating; prints
    each run, then the medians, the speed-up per round and the Dask overhead."""
    cores = os.cpu_count() or 1
    rate: dict[int, list[float]] = {1: [], 2: []}
    overhead: list[float] = []
    per_run_ms: list[float] = []
    speedups: list[float] = []
    print(f"full plant: pool-depth, {runs} runs of {duration:g} s (1 kHz), one per task; "
          f"{pairs} rounds of 1 and 2 workers, alternating order")  # fmt: skip
    # the process's first campaign pays one-off costs (imports and first serialisations in the
    # client and scheduler) that would fall on whichever worker count came first: not counted
    full_plant(1, 1, min(duration, 1.0))
    for i in range(pairs):
        got: dict[int, float] = {}
        for workers in (1, 2) if i % 2 == 0 else (2, 1):
            r, wall, compute = full_plant(workers, runs, duration)
            got[workers] = r
            rate[workers].append(r)
            if workers == 1:
                overhead.append((wall - compute) / compute * 100.0)
                per_run_ms.append((wall - compute) / runs * 1e3)
            print(f"  round {i + 1}, {workers} worker{'s' if workers > 1 else ' '}: "
                  f"{r:8.2f} runs/min   (load average {load_average()})", flush=True)  # fmt: skip
        speedups.append(got[2] / got[1])
        print(f"  round {i + 1} speed-up: {speedups[-1]:.2f}x")
    print(f"  1 worker : {spread(rate[1], '{:.2f}', ' runs/min', 'full plant, 1 worker')}")
    print(f"  2 workers: {spread(rate[2], '{:.2f}', ' runs/min', 'full plant, 2 workers')}")
    up = spread(speedups, "{:.2f}", "x", "speed-up, 2 workers / 1")
    print(f"  speed-up (2 workers / 1, per round): {up} "
          f"(goal >= 1.7x; at most {cores}x on {cores} cores)")  # fmt: skip
    if median(speedups) > cores:
        print(f"  WARNING: a speed-up above the {cores} cores on CPU-bound work: the 1-worker "
              "runs were slowed by something else (load, CPU frequency); not a valid "
              "figure")  # fmt: skip
    pct = spread(overhead, "{:.2f}", " %", "Dask overhead per run")
    ms = spread(per_run_ms, "{:.1f}", " ms", "Dask overhead per run, ms")
    print(f"Dask overhead per run (1 worker): {pct} of its compute ({ms} per run; goal < 2 %)")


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
    add_repeat(p, "each figure (full plant: rounds of 1 and 2 workers)")
    args = p.parse_args()
    runs = args.runs or (4 if args.quick else 8)
    duration = args.duration or (1.0 if args.quick else 20.0)
    red_duration = args.reduced_duration or (3.0 if args.quick else 20.0)
    chunk = campaign_chunk(red_duration)
    batches = args.batch or ([1, 100, chunk] if args.quick else [1, 100, 1000, chunk])
    full = "skipped" if args.reduced_only else f"{runs} runs of {duration:g} s, pool-depth"
    title = "bench_campaign: campaigns on a Dask LocalCluster and the batched reduced model"
    sizes = " ".join(map(str, batches))
    print(conditions(title, full_plant=full, reduced_s=f"{red_duration:g}", batches=sizes,
                     repeat=args.repeat), flush=True)  # fmt: skip

    if not args.reduced_only:
        full_plant_pairs(runs, duration, args.repeat)

    print(f"reduced model, one vectorised batch of B seeds x {red_duration:g} s at 1 kHz "
          f"(campaign default chunk here: {chunk}), in this process; load average "
          f"{load_average()}")  # fmt: skip
    got: dict[int, list[tuple[float, float]]] = {b: [] for b in batches}
    for _ in range(args.repeat):
        for batch in batches:
            got[batch].append(reduced(batch, red_duration))
    print(f"  {'B':>6s}  {'loop M steps/s':>28s}  {'task M steps/s':>28s}")
    for batch in batches:
        loop = spread((x / 1e6 for x, _ in got[batch]), "{:.3f}", " M steps/s",
                      f"reduced B={batch}, loop")  # fmt: skip
        task = spread((x / 1e6 for _, x in got[batch]), "{:.3f}", " M steps/s",
                      f"reduced B={batch}, task")  # fmt: skip
        tag = "  <- campaign chunk" if batch == chunk else ""
        print(f"  {batch:6d}  {loop:>28s}  {task:>28s}{tag}")
    print("  goal: batched >= 2 M scenario-steps/s (task = loop + divergence check + metrics)")
    print(footer())


if __name__ == "__main__":
    main()
