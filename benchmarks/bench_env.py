"""uvms/Hover-v0 throughput: env steps per second of `HoverEnv` (one env, one process).

One env step = one control tick (100 Hz actions) = 10 physics steps of 1 kHz on the compiled
plant (sim/uvms/fastplant.py), with the sensors, heave filter, observers, references, roll hold,
arm servo and disturbances of the scenario (`UVMSSimulation`). Timed: ``--window`` simulated
seconds after ``--start`` untimed ones (past start-up, the pool-depth jets act from 20 s),
with a fixed policy: zero action (the env's own cost) and the NdoAsmc policy (the env plus the
paper's controller acting on the observation, as `uvms evaluate` runs it). Printed: median and
range over ``--repeat`` runs (report.py, with the conditions header), env steps/s and the
physics steps/s they mean. Then the vector env on the batched plant (sim/uvms/batch.py):
the vector env (`HoverVectorEnv`, ``--batch`` members, zero action): env steps/s summed over the
members. The three are interleaved, one of each per round.

Run: .venv/bin/python benchmarks/bench_env.py [--scenario pool-depth] [--window 20] [--repeat 3]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from report import add_repeat, conditions, footer, median, spread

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


def once_vector(scenario: str, batch: int, start: float, window: float) -> float:
    """Env steps per second (all members) of `HoverVectorEnv`, zero action."""
    from sim.envs.vector import HoverVectorEnv

    venv = HoverVectorEnv(batch, scenario, terminate_on_loss=False)
    venv.reset(seed=0)
    dt = venv.env.control_dt
    zero = np.zeros(venv.action_space.shape)
    for _ in range(round(start / dt)):
        venv.step(zero)
    n = round(window / dt)
    t0 = time.perf_counter()
    for _ in range(n):
        venv.step(zero)
    return n * batch / (time.perf_counter() - t0)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--scenario", default="pool-depth")
    p.add_argument("--start", type=float, default=20.0, help="untimed sim seconds first")
    p.add_argument("--window", type=float, default=20.0, help="timed sim seconds per run")
    p.add_argument("--batch", type=int, default=8, help="vector env members")
    add_repeat(p)
    args = p.parse_args()
    per_step = HoverEnv(args.scenario).action_every
    print(conditions(
        "bench_env: uvms/Hover-v0 env steps/s, one env", scenario=args.scenario,
        sim_s=f"{args.start:g}-{args.start + args.window:g}", physics_per_env_step=per_step,
        batch=args.batch, repeat=args.repeat,
    ))  # fmt: skip
    runs: dict[str, list[float]] = {"zero": [], "ndo-asmc": [], "vector": []}
    for _ in range(args.repeat):  # interleaved: one of each per round
        for policy in ("zero", "ndo-asmc"):
            runs[policy].append(once(args.scenario, policy, args.start, args.window))
        runs["vector"].append(once_vector(args.scenario, args.batch, args.start, args.window))
    for policy in ("zero", "ndo-asmc"):
        xs = runs[policy]
        print(
            f"{policy:10s} env steps/s {spread(xs, '{:.0f}', name=f'one env, {policy}')}; "
            f"physics steps/s {median(xs) * per_step:.0f}"
        )
    xs = runs["vector"]
    name = f"vector env B={args.batch}, zero, summed over members"
    print(
        f"vector B={args.batch} env steps/s {spread(xs, '{:.0f}', name=name)}; "
        f"physics steps/s {median(xs) * per_step:.0f} (goal 500 k env steps/s: docs/gym.md)"
    )
    print(footer())


if __name__ == "__main__":
    main()
