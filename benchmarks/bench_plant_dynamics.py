"""Benchmark of the UVMS plant's dynamics step at 1 kHz (sim/uvms/plant.py).

Prints steps/s and µs/step of ``UVMSPlant.step`` (semi-implicit Euler, one dynamics evaluation)
in still water and in a current, the cost and accuracy of RK2 (midpoint) and RK4 built on the
same ``accelerations`` for comparison, and the profile's top hot spots.

    .venv/bin/python benchmarks/bench_plant_dynamics.py
"""

from __future__ import annotations

import cProfile
import io
import pstats
import time

import numpy as np
import pinocchio as pin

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


def time_steps(n: int = 20_000, current=None, repeats: int = 5) -> float:
    """Best-of-``repeats`` µs per plant step (inputs precomputed, so only the plant is timed)."""
    plant = UVMSPlant()
    inputs = [_inputs(i) for i in range(n)]
    best = np.inf
    for _ in range(repeats):
        _start(plant)
        t0 = time.perf_counter()
        for w, tau in inputs:
            plant.step(DT, w, tau, current)
        best = min(best, (time.perf_counter() - t0) / n)
    return best * 1e6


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
    us = time_steps()
    print(
        f"plant step (semi-implicit Euler), still water: {us:.1f} µs/step, {1e6 / us:,.0f} steps/s"
    )
    us_c = time_steps(current=np.array([0.3, 0.1, 0.0]))
    print(
        f"plant step in a 0.3 m/s current:              {us_c:.1f} µs/step, "
        f"{1e6 / us_c:,.0f} steps/s"
    )

    T = 10.0
    ref, _ = run_method("rk4", DT / 4, T)
    print(f"\nintegrators over {T:.0f} s (error of position+joint angles vs RK4 at 0.25 ms):")
    for method in ("euler", "rk2", "rk4"):
        x, cost = run_method(method, DT, T)
        err = np.abs(x - ref).max()
        print(f"  {method:5s} dt=1 ms: {cost:6.1f} µs/step, max error {err:.2e}")

    plant = UVMSPlant()
    _start(plant)
    inputs = [_inputs(i) for i in range(20_000)]
    prof = cProfile.Profile()
    prof.enable()
    for w, tau in inputs:
        plant.step(DT, w, tau)
    prof.disable()
    s = io.StringIO()
    pstats.Stats(prof, stream=s).sort_stats("tottime").print_stats(12)
    print(
        "\nprofile of 20 000 steps (cProfile adds overhead; Pinocchio calls are counted in their"
        " Python caller):"
    )
    print("\n".join(s.getvalue().splitlines()[4:24]))


if __name__ == "__main__":
    main()
