"""Benchmark of the UVMS plant's dynamics step at 1 kHz (sim/uvms/plant.py).

Prints steps/s and µs/step of ``UVMSPlant.step`` (semi-implicit Euler, one dynamics evaluation)
in still water and in a current, the cost and accuracy of RK2 (midpoint) and RK4 built on the
same ``accelerations`` for comparison, and the profile's top hot spots. One process,
single-threaded; the plant alone (inputs precomputed: no controller, allocator or sensors).
Each timing is the median and range of `--repeat` runs, the cases taking turns (still water,
current, then again), so a change of load falls on both alike.

    .venv/bin/python benchmarks/bench_plant_dynamics.py [--steps 20000] [--repeat 3]
        [--no-profile]
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import time

import numpy as np
import pinocchio as pin
from report import add_repeat, conditions, footer, median, spread

from sim.uvms.plant import UVMSPlant

DT = 1e-3


def _start(plant: UVMSPlant) -> None:
    plant.reset(
        (0.0, 0.0, 5.0),
        (0.02, -0.05, 0.3),
        (0.1, -0.4, 0.7, 0.0),
        nu=(0.2, 0.05, 0.1, 0.02, 0.05, 0.1),
        joint_rates=(0.1, 0.1, -0.1, 0.2),
    )


def _inputs(i: int):
    t = i * DT
    wrench = np.array([4.0 * np.sin(0.2 * t), 0.0, 6.5 + 3.0 * np.sin(0.3 * t), 0.0, 0.0, 0.3])
    tau = np.array([0.2 * np.sin(t), 0.5, 0.3, 0.0])
    return wrench, tau


def time_steps(inputs: list, current=None) -> float:
    """µs per plant step over one run of `inputs` (precomputed, so only the plant is timed)."""
    plant = UVMSPlant()
    _start(plant)
    t0 = time.perf_counter()
    for w, tau in inputs:
        plant.step(DT, w, tau, current)
    return (time.perf_counter() - t0) / len(inputs) * 1e6


def _rk_step(plant: UVMSPlant, dt: float, w, tau, order: int) -> None:
    model = plant.model
    q0, v0 = plant.q, plant.v.copy()

    def f(q, v):
        return plant.accelerations(q, v, w, tau)

    if order == 2:
        a1 = f(q0, v0)
        qm = pin.integrate(model, q0, 0.5 * dt * v0)
        vm = v0 + 0.5 * dt * a1
        a2 = f(qm, vm)
        plant.q = pin.integrate(model, q0, dt * vm)
        plant.v = v0 + dt * a2
    else:
        k1v, k1a = v0, f(q0, v0)
        q2, v2 = pin.integrate(model, q0, 0.5 * dt * k1v), v0 + 0.5 * dt * k1a
        k2v, k2a = v2, f(q2, v2)
        q3, v3 = pin.integrate(model, q0, 0.5 * dt * k2v), v0 + 0.5 * dt * k2a
        k3v, k3a = v3, f(q3, v3)
        q4, v4 = pin.integrate(model, q0, dt * k3v), v0 + dt * k3a
        k4v, k4a = v4, f(q4, v4)
        plant.q = pin.integrate(model, q0, dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v))
        plant.v = v0 + dt / 6 * (k1a + 2 * k2a + 2 * k3a + k4a)
    plant.t += dt


def run_method(method: str, dt: float, T: float) -> tuple[np.ndarray, float]:
    """Integrate T seconds of a driven hover with the arm on a joint PD, with 'euler' (the
    plant's step), 'rk2' or 'rk4'; returns the final position + joint angles and µs/step."""
    plant = UVMSPlant()
    _start(plant)
    n = round(T / dt)
    t0 = time.perf_counter()
    for i in range(n):
        t = i * dt
        w, _ = _inputs(round(t / DT))
        qd = np.array([0.3 * np.sin(0.5 * t), -0.4 + 0.2 * np.sin(0.7 * t), 0.7, 0.3 * t])
        tau = 20.0 * (qd - plant.q[7:]) - 2.0 * plant.v[6:]
        if method == "euler":
            plant.step(dt, w, tau)
        else:
            _rk_step(plant, dt, w, tau, 2 if method == "rk2" else 4)
    us = (time.perf_counter() - t0) / n * 1e6
    return np.concatenate([plant.position_ned, plant.joint_angles]), us


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--steps", type=int, default=20_000, help="plant steps per timed run")
    p.add_argument("--seconds", type=float, default=10.0, help="integrator comparison span, s")
    p.add_argument("--no-profile", action="store_true", help="skip the cProfile listing")
    add_repeat(p, "each timing")
    args = p.parse_args()
    print(conditions("bench_plant_dynamics: UVMSPlant.step alone, one process, single-threaded",
                     steps=args.steps, dt_ms=DT * 1e3, repeat=args.repeat,
                     integrator_span_s=f"{args.seconds:g}"))  # fmt: skip
    inputs = [_inputs(i) for i in range(args.steps)]
    current = np.array([0.3, 0.1, 0.0])
    still: list[float] = []
    flow: list[float] = []
    for _ in range(args.repeat):
        still.append(time_steps(inputs))
        flow.append(time_steps(inputs, current))
    for name, us in (("still water", still), ("a 0.3 m/s current", flow)):
        print(f"plant step (semi-implicit Euler), {name:18s}: {spread(us, unit=' µs/step')}; "
              f"{1e6 / median(us):,.0f} steps/s at the median")  # fmt: skip

    T = args.seconds
    ref, _ = run_method("rk4", DT / 4, T)
    print(f"\nintegrators over {T:g} s (error of position+joint angles vs RK4 at 0.25 ms):")
    costs: dict[str, list[float]] = {m: [] for m in ("euler", "rk2", "rk4")}
    errors: dict[str, float] = {}
    for _ in range(args.repeat):
        for method in costs:
            x, cost = run_method(method, DT, T)
            costs[method].append(cost)
            errors[method] = float(np.abs(x - ref).max())  # deterministic: the same each run
    for method, us in costs.items():
        print(f"  {method:5s} dt=1 ms: {spread(us, unit=' µs/step')}, "
              f"max error {errors[method]:.2e}")  # fmt: skip

    if not args.no_profile:
        plant = UVMSPlant()
        _start(plant)
        prof = cProfile.Profile()
        prof.enable()
        for w, tau in inputs:
            plant.step(DT, w, tau)
        prof.disable()
        s = io.StringIO()
        pstats.Stats(prof, stream=s).sort_stats("tottime").print_stats(12)
        print(f"\nprofile of {args.steps:,} steps (cProfile adds overhead; Pinocchio calls are"
              " counted in their Python caller):")  # fmt: skip
        print("\n".join(s.getvalue().splitlines()[4:24]))
    print(footer())


if __name__ == "__main__":
    main()
