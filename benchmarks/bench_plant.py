"""Full-plant throughput: vehicle + arm + hydrodynamics + thrusters + sensors + controllers.

Prints physics steps per second and the real-time factor at 1 kHz for each shipped scenario
(controllers NDO-ASMC), then the profile's hot spots for one of them.
Run: .venv/bin/python benchmarks/bench_plant.py [--seconds 10] [--profile pool-depth]
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import time

from sim.scenario import load_scenario
from sim.uvms.simulation import UVMSSimulation

SCENARIOS = ("pool-depth", "pool-heading", "sea", "grasp")


def measure(name: str, seconds: float, repeats: int = 3) -> float:
    best = float("inf")
    for _ in range(repeats):
        sim = UVMSSimulation(load_scenario(name))
        sim.run_for(1.0)  # past start-up transients
        n = round(seconds / sim.dt)
        t0 = time.perf_counter()
        for _ in range(n):
            sim.step()
        best = min(best, (time.perf_counter() - t0) / n)
    return 1.0 / best


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--seconds", type=float, default=10.0, help="simulated seconds per repeat")
    p.add_argument("--profile", default="sea", help="scenario to profile ('' to skip)")
    args = p.parse_args()
    print(f"{'scenario':14s}{'steps/s':>10s}{'us/step':>10s}{'x real time':>13s}")
    for name in SCENARIOS:
        sps = measure(name, args.seconds)
        print(f"{name:14s}{sps:10.0f}{1e6 / sps:10.1f}{sps / 1000.0:13.1f}")
    print("goal: >= 20000 steps/s (20x real time) on one core")
    if args.profile:
        sim = UVMSSimulation(load_scenario(args.profile))
        sim.run_for(1.0)
        prof = cProfile.Profile()
        prof.enable()
        sim.run_for(5.0)
        prof.disable()
        print(f"\nhot spots ({args.profile}, 5 s simulated, by own time):")
        pstats.Stats(prof).sort_stats("tottime").print_stats(12)


if __name__ == "__main__":
    main()
