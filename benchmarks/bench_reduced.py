"""Throughput of the reduced paper scenario: plain floats vs numpy batches.

Prints control steps per second and the real-time factor (simulated s per wall s) at 1 kHz.
Run: .venv/bin/python benchmarks/bench_reduced.py [--batches 1 10 100 1000]
"""

from __future__ import annotations

import argparse
import time

from sim.reduced.simulate import run_reduced
from sim.scenario import load_scenario


def measure(controller: str, batch: int | None, repeats: int) -> tuple[float, float]:
    sc = load_scenario("paper")
    n = round(sc.simulation.duration * sc.simulation.rate_hz)
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        run_reduced(sc, controller, batch=batch)
        best = min(best, time.perf_counter() - t0)
    scenarios = 1 if batch is None else batch
    steps_per_s = n * scenarios / best
    return steps_per_s, sc.simulation.duration * scenarios / best


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--batches", type=int, nargs="*", default=[1, 10, 100, 1000])
    p.add_argument("--repeats", type=int, default=3)
    args = p.parse_args()
    print(f"{'mode':24s}{'controller':>10s}{'steps/s':>14s}{'x real time':>14s}")
    for controller in ("asmc", "ndo-asmc"):
        sps, rtf = measure(controller, None, args.repeats)
        print(f"{'plain floats':24s}{controller:>10s}{sps:14.0f}{rtf:14.1f}")
    for b in args.batches:
        sps, rtf = measure("ndo-asmc", b, max(1, args.repeats - 1))
        print(f"{f'numpy batch of {b}':24s}{'ndo-asmc':>10s}{sps:14.0f}{rtf:14.1f}")
    print("steps/s counts control steps summed over the batch; 1 kHz: 1000 steps = 1 s simulated")


if __name__ == "__main__":
    main()
