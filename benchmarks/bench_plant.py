"""Full-plant throughput: vehicle + arm + hydrodynamics + thrusters + sensors + controllers.

Physics steps per second (1 kHz steps) of the whole closed loop, one run at a time, on the
reference path (Pinocchio and numpy, ``UVMSSimulation(fast=False)``) and the compiled path
(``fast=True``, sim/uvms/fastplant.py) side by side. Each repeat builds the scenario, runs to
``--start`` (untimed: start-up) and times ``--window`` simulated seconds, a span with the
scenario's disturbances acting (pool-depth: its jets at 20 s and 25 s; sea: waves and current
throughout). The two paths alternate repeat by repeat (interleaved, so a change of machine load
hits both alike); printed: median and range over ``--repeats``, and the ratio of the medians.
Then, unless ``--profile ''``, the compiled path's hot spots.

Run: .venv/bin/python benchmarks/bench_plant.py [--window 60] [--repeats 5] [--profile sea]
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import statistics
import time

from report import conditions, footer, spread

from sim.scenario import load_scenario
from sim.uvms.simulation import UVMSSimulation

SCENARIOS = ("pool-depth", "sea")
CONTROLLER = "ndo-asmc"


def once(name: str, fast: bool, start: float, window: float) -> float:
    """Steps per second over ``window`` simulated seconds after ``start``."""
    sim = UVMSSimulation(load_scenario(name), CONTROLLER, CONTROLLER, fast=fast)
    sim.run_for(start)
    n = round(window / sim.dt)
    t0 = time.perf_counter()
    sim.advance(n)
    return n / (time.perf_counter() - t0)


def _fmt(xs: list[float]) -> str:
    return f"{statistics.median(xs):9.0f} [{min(xs):7.0f}-{max(xs):7.0f}]"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--start", type=float, default=10.0, help="untimed sim seconds first")
    p.add_argument("--window", type=float, default=60.0, help="timed sim seconds per repeat")
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--profile", default="sea", help="scenario to profile ('' to skip)")
    args = p.parse_args()
    print(conditions("bench_plant: the full closed loop at 1 kHz in one process, reference "
                     "and compiled plant", controller=CONTROLLER, scenarios=" ".join(SCENARIOS),
                     sim_s=f"{args.start:g}-{args.start + args.window:g}",
                     repeats=args.repeats), flush=True)  # fmt: skip
    once(SCENARIOS[0], True, 0.01, 0.01)  # compile (or load the cache) before timing
    print(
        f"closed loop ({CONTROLLER}), sim {args.start:g}-{args.start + args.window:g} s, "
        f"median [range] of {args.repeats} interleaved repeats, steps/s"
    )
    print(f"{'scenario':12s}{'reference':>26s}{'compiled':>26s}{'ratio':>8s}")
    for name in SCENARIOS:
        ref: list[float] = []
        fast: list[float] = []
        for _ in range(args.repeats):
            ref.append(once(name, False, args.start, args.window))
            fast.append(once(name, True, args.start, args.window))
        ratio = statistics.median(fast) / statistics.median(ref)
        spread(ref, "{:.0f}", " steps/s", f"{name}, reference")  # recorded for run_all.py
        spread(fast, "{:.0f}", " steps/s", f"{name}, compiled")
        print(f"{name:12s}{_fmt(ref):>26s}{_fmt(fast):>26s}{ratio:7.1f}x")
    if args.profile:
        sim = UVMSSimulation(load_scenario(args.profile), CONTROLLER, CONTROLLER)
        sim.run_for(args.start)
        prof = cProfile.Profile()
        prof.enable()
        sim.run_for(5.0)
        prof.disable()
        print(f"\nhot spots of the compiled path ({args.profile}, 5 s simulated, by own time):")
        pstats.Stats(prof).sort_stats("tottime").print_stats(12)
    print(footer())


if __name__ == "__main__":
    main()
