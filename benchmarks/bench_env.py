"""uvms/Hover-v0 throughput: env steps per second of `HoverEnv` (one env, one process).

One env step = one control tick (100 Hz actions) = 10 physics steps of 1 kHz on the compiled
plant (sim/uvms/fastplant.py), with the sensors, heave filter, observers, references, roll hold,
arm servo and disturbances of the scenario (`UVMSSimulation`). Timed: ``--window`` simulated
seconds after ``--start`` untimed ones (past start-up, the pool-depth jets act from 20 s),
with a fixed policy: zero action (the env's own cost) and the NdoAsmc policy (the env plus the
paper's controller acting on the observation, as `uvms evaluate` runs it). Printed: median and
range over ``--repeats``, env steps/s and the physics steps/s they mean. No vector env yet
(docs/gym.md, "Next").

Run: .venv/bin/python benchmarks/bench_env.py [--scenario pool-depth] [--window 20] [--repeats 3]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import numpy as np

from sim.envs.hover import HoverEnv
from sim.envs.policies import NdoAsmc


def once(scenario: str, policy: str, start: float, window: float) -> float:
    """Env steps per second over `window` simulated seconds after `start`."""
    env = HoverEnv(scenario, terminate_on_loss=False)
    act = NdoAsmc(env) if policy == "ndo-asmc" else (lambda obs: np.zeros(2))
    obs, _ = env.reset(seed=0)
    dt = env.control_dt
    for _ in range(round(start / dt)):
        obs, *_ = env.step(act(obs))
    n = round(window / dt)
    t0 = time.perf_counter()
    for _ in range(n):
        obs, *_ = env.step(act(obs))
    return n / (time.perf_counter() - t0)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--scenario", default="pool-depth")
    p.add_argument("--start", type=float, default=20.0, help="untimed sim seconds first")
    p.add_argument("--window", type=float, default=20.0, help="timed sim seconds per repeat")
    p.add_argument("--repeats", type=int, default=3)
    args = p.parse_args()
    if args.repeats < 3:
        p.error("--repeats must be at least 3 (median and range)")
    env = HoverEnv(args.scenario)
    physics_per_step = env.action_every
    print(
        f"{args.scenario}, sim {args.start:g}-{args.start + args.window:g} s, one env, "
        f"{physics_per_step} physics steps per env step; python {platform.python_version()}, "
        f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.1f}"
    )
    print(f"{'policy':10s}{'env steps/s median [range]':>32s}{'physics steps/s':>18s}")
    for policy in ("zero", "ndo-asmc"):
        xs = [once(args.scenario, policy, args.start, args.window) for _ in range(args.repeats)]
        med = statistics.median(xs)
        print(
            f"{policy:10s}{med:16.0f} [{min(xs):6.0f}-{max(xs):6.0f}]{med * physics_per_step:18.0f}"
        )


if __name__ == "__main__":
    main()
