"""The physics restart snapshot: its size and what taking one costs the physics loop.

For one plant and for compare mode (three plants), in the shipped `sea` scenario (waves,
current, sensor noise) with an operator disturbance: the pickled size of
`Session.snapshot()`, the time to take and pickle it (what `backend.physics.Core` does about
once a second, and 0.2 s after a command), and the time to restore it into a fresh session
(what a restarted physics process does once). Median and range of several runs.
Run: .venv/bin/python benchmarks/bench_snapshot.py [--runs 20]
"""

from __future__ import annotations

import argparse
import pickle
import statistics
import time

from backend.session import Session
from sim.uvms.disturbance_specs import StepSpec


def _session(scenario: str, compare: bool) -> Session:
    s = Session(scenario)
    if compare:
        s.set_compare(True)
    s.add_disturbance(StepSpec(kind="step", axis="Z", magnitude=20.0))
    for _ in range(2000):
        s.step()
    return s


def _figures(xs: list[float]) -> str:
    return f"{statistics.median(xs) * 1e3:7.3f} ms [{min(xs) * 1e3:.3f}, {max(xs) * 1e3:.3f}]"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--runs", type=int, default=20)
    p.add_argument("--scenario", default="sea")
    args = p.parse_args()
    for compare in (False, True):
        s = _session(args.scenario, compare)
        take, load = [], []
        size = 0
        for _ in range(args.runs):
            t0 = time.perf_counter()
            data = pickle.dumps(s.snapshot(copies=False), protocol=pickle.HIGHEST_PROTOCOL)
            take.append(time.perf_counter() - t0)
            size = len(data)
            s.step()
        for _ in range(max(1, args.runs // 5)):
            fresh = Session(args.scenario)
            t0 = time.perf_counter()
            fresh.restore(pickle.loads(data))
            load.append(time.perf_counter() - t0)
        label = "compare (3 plants)" if compare else "one plant"
        print(f"{label:20s} size {size / 1024:6.1f} kB   take+pickle {_figures(take)}   "
              f"restore {_figures(load)}")  # fmt: skip


if __name__ == "__main__":
    main()
