"""The physics loop with a policy that never answers (issue 22, backend/policy_calls.py):
steps per second of a compare session (PID, ASMC, NDO-ASMC and the policy plant) after the
policy has faulted, against the same session flown by a policy that answers.

Policies: ``ndo-asmc`` (answers), ``sleeps`` (blocks in C from 0.5 s: its thread holds no
GIL), ``spins`` (``while True: pass`` from 0.5 s: stopped by the asynchronous PolicyTimeout),
``stubborn`` (spins and swallows that exception: its thread keeps a slice of the GIL for
good, the worst case). Timed: ``--window`` simulated seconds from 1 s (after the fault); also
the wall time of the first second, which holds the one deadline the fault costs. Printed:
median and range over ``--repeat`` runs.

Run: .venv/bin/python benchmarks/bench_policy_hang.py [--window 5] [--repeat 3]
"""

from __future__ import annotations

import argparse
import threading
import time

import numpy as np
from report import add_repeat, conditions, footer, spread

from backend import policy_calls
from backend.session import Session
from sim.envs.policies import NdoAsmc

RELEASE = threading.Event()


class _Later(NdoAsmc):
    def __call__(self, obs: np.ndarray) -> np.ndarray:
        if obs[-1] >= 0.5:
            self.hang()
        return super().__call__(obs)

    def hang(self) -> None:
        raise NotImplementedError


class Sleeps(_Later):
    def hang(self) -> None:
        RELEASE.wait()


class Spins(_Later):
    def hang(self) -> None:
        while True:
            pass


class Stubborn(_Later):
    def hang(self) -> None:
        while not RELEASE.is_set():
            try:
                while not RELEASE.is_set():
                    pass
            except BaseException:  # the PolicyTimeout the runner raises in this thread
                pass


SOURCES = {
    "ndo-asmc": "sim.envs.policies:NdoAsmc",
    "sleeps": "bench_policy_hang:Sleeps",
    "spins": "bench_policy_hang:Spins",
    "stubborn": "bench_policy_hang:Stubborn",
}


def once(policy: str, window: float) -> tuple[float, float]:
    """(wall s of the first simulated second, physics steps/s over `window` s after it)."""
    import bench_policy_hang as loaded  # the module the session imports the policies from

    release = loaded.RELEASE  # (this script runs as __main__, a copy with its own Event)
    release.clear()
    s = Session("pool-depth")
    s.load_policy(SOURCES[policy], "PPO", False, "channels")
    s.set_compare(True)
    t0 = time.perf_counter()
    for _ in range(1000):
        s.step()
    first = time.perf_counter() - t0
    n = round(window / s.sim.dt)
    t0 = time.perf_counter()
    for _ in range(n):
        s.step()
    rate = n / (time.perf_counter() - t0)
    release.set()
    while policy_calls.abandoned():
        time.sleep(0.01)
    return first, rate


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--window", type=float, default=5.0, help="simulated seconds timed")
    add_repeat(p)
    a = p.parse_args()
    print(
        conditions("policy hang: compare loop steps/s", window=a.window, repeat=a.repeat),
        flush=True,
    )
    for policy in SOURCES:
        runs = [once(policy, a.window) for _ in range(a.repeat)]
        first = spread([r[0] for r in runs], "{:.2f}", " s")
        rate = spread([r[1] for r in runs], "{:.0f}", " steps/s", name=f"hang_{policy}")
        print(f"{policy:>9}: first second {first}; after it {rate}", flush=True)
    print(footer())


if __name__ == "__main__":
    main()
