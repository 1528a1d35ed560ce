"""Throughput of the reduced paper scenario: plain floats vs numpy batches.

The paper scenario (`sim/scenarios/paper.toml`, its own duration at 1 kHz) run by
`sim.reduced.simulate.run_reduced` in this one process, single-threaded: on plain floats with
ASMC and NDO-ASMC, then NDO-ASMC on numpy arrays of B copies. Prints control steps per second
(summed over the batch) and the real-time factor (simulated s per wall s, summed over the
batch), each the median and range of `--repeat` runs; the cases take turns (one run of each,
then again), so a change of load falls on every case alike.

    .venv/bin/python benchmarks/bench_reduced.py [--batches 1 10 100 1000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import time

from report import add_repeat, conditions, footer, median, spread

from sim.reduced.simulate import run_reduced
from sim.scenario import load_scenario


def once(controller: str, batch: int | None) -> tuple[float, float]:
    """(control steps per second, real-time factor) of one run; both summed over the batch."""
    sc = load_scenario("paper")
    n = round(sc.simulation.duration * sc.simulation.rate_hz)
    t0 = time.perf_counter()
    run_reduced(sc, controller, batch=batch)
    wall = time.perf_counter() - t0
    scenarios = 1 if batch is None else batch
    return n * scenarios / wall, sc.simulation.duration * scenarios / wall


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--batches", type=int, nargs="*", default=[1, 10, 100, 1000])
    add_repeat(p, "each case")
    args = p.parse_args()
    sc = load_scenario("paper")
    print(conditions("bench_reduced: the reduced paper model, one process, single-threaded",
                     scenario="paper", duration_s=f"{sc.simulation.duration:g}",
                     rate_hz=f"{sc.simulation.rate_hz:g}", repeat=args.repeat,
                     batches=" ".join(map(str, args.batches))))  # fmt: skip
    cases = [("plain floats", "asmc", None), ("plain floats", "ndo-asmc", None)]
    cases += [(f"numpy batch of {b}", "ndo-asmc", b) for b in args.batches]
    got: dict[int, list[tuple[float, float]]] = {i: [] for i in range(len(cases))}
    for _ in range(args.repeat):
        for i, (_, controller, batch) in enumerate(cases):
            got[i].append(once(controller, batch))
    print(f"{'mode':22s}{'controller':>10s}  {'k steps/s: median (range, runs)':>36s}  "
          f"{'x real time':>12s}")  # fmt: skip
    for i, (mode, controller, _) in enumerate(cases):
        sps = spread((s / 1e3 for s, _ in got[i]), "{:.3g}", " k steps/s", f"{mode}, {controller}")
        rtf = f"{median(r for _, r in got[i]):.1f}"
        print(f"{mode:22s}{controller:>10s}  {sps:>36s}  {rtf:>12s}")
    print("steps/s counts control steps summed over the batch; 1 kHz: 1000 steps = 1 s simulated;"
          " x real time: the median")  # fmt: skip
    print(footer())


if __name__ == "__main__":
    main()
