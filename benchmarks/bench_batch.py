"""Batched closed loop throughput: scenario-steps per second of B seeds in lockstep
(sim/uvms/batch.py `BatchedUVMS.advance`) against one run at a time (`UVMSSimulation.advance`,
the compiled plant).

Conditions: pool-depth (its water-jet bursts at 20 s and 25 s, sensor noise on), NDO-ASMC on
both channels, 1 kHz physics, 100 Hz control, 250 Hz arm servo; the timed window is sim
``--start``..``--start + --window`` s (default 0-30 s: the jets are in it; the members start at
t = 0 so that no untimed run-up of B members is needed). Construction is not timed. A
scenario-step is one 1 kHz step of one member, so a batch of B over N steps counts B·N. The
configurations alternate repeat by repeat (interleaved, so a change of machine load hits all
alike); printed: median [range] over ``--repeats``, and each one's ratio to the single run,
from wall-clock time and from the process's CPU time (``time.process_time``: on a machine
shared with other jobs the CPU figure is the one that says what the code costs).

Run: .venv/bin/python benchmarks/bench_batch.py [--window 30] [--repeat 3] [--sizes 1,16,64,256]
"""

from __future__ import annotations

import argparse
import time

from report import add_repeat, conditions, footer, median, spread

from sim.scenario import load_scenario
from sim.uvms.batch import BatchedUVMS
from sim.uvms.simulation import UVMSSimulation

SCENARIO = "pool-depth"
CONTROLLER = "ndo-asmc"


def single(start: float, window: float) -> tuple[float, float]:
    """(steps/s by wall clock, by CPU time) of one run."""
    sim = UVMSSimulation(load_scenario(SCENARIO), CONTROLLER, CONTROLLER)
    sim.run_for(start)
    n = round(window / sim.dt)
    t0, c0 = time.perf_counter(), time.process_time()
    sim.advance(n)
    return n / (time.perf_counter() - t0), n / (time.process_time() - c0)


def batched(size: int, start: float, window: float) -> tuple[float, float]:
    """(scenario-steps/s by wall clock, by CPU time) of a lockstep batch of ``size``."""
    sc = load_scenario(SCENARIO)
    batch = BatchedUVMS(sc, size, CONTROLLER, CONTROLLER, seeds=list(range(size)))
    batch.advance(round(start / batch.dt))
    n = round(window / batch.dt)
    t0, c0 = time.perf_counter(), time.process_time()
    batch.advance(n)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    if batch.failed.any():
        raise SystemExit(f"B={size}: {int(batch.failed.sum())} members failed")
    return size * n / wall, size * n / cpu


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--start", type=float, default=0.0, help="untimed sim seconds first")
    p.add_argument("--window", type=float, default=30.0, help="timed sim seconds per repeat")
    add_repeat(p, "each configuration")
    p.add_argument("--sizes", default="1,16,64,256", help="batch sizes, comma separated")
    args = p.parse_args()
    sizes = [int(s) for s in args.sizes.split(",") if s]
    batched(1, 0.0, 0.01)  # compile (or load the cache) before timing
    print(conditions(
        f"batched closed loop: {SCENARIO}, {CONTROLLER} on both channels, water jets and sensor "
        f"noise on, sim {args.start:g}-{args.start + args.window:g} s, scenario-steps/s",
        start=args.start, window=args.window, repeat=args.repeat, sizes=args.sizes,
    ))  # fmt: skip
    configs = ["single", *(f"B={b}" for b in sizes)]
    figures: dict[str, list[tuple[float, float]]] = {c: [] for c in configs}
    for _ in range(args.repeat):  # interleaved: every configuration once per round
        figures["single"].append(single(args.start, args.window))
        for b in sizes:
            figures[f"B={b}"].append(batched(b, args.start, args.window))
    for k, clock in ((0, "wall clock"), (1, "CPU time")):
        print(f"by {clock}:")
        base = median([f[k] for f in figures["single"]])
        for c in configs:
            values = [f[k] for f in figures[c]]
            ratio = median(values) / base
            text = spread(values, "{:.0f}", " steps/s", name=f"{c}, {clock}" if k == 0 else "")
            print(f"  {c:8s} {text:>44s}  {ratio:5.2f}x single")
    print(footer())


if __name__ == "__main__":
    main()
