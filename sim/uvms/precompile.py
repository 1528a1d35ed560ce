"""Compile (or load from numba's cache) every kernel of the compiled plant once, before the
suite's workers, a campaign's workers or the console first run them: ``python -m
sim.uvms.precompile`` (`make test` does, the Makefile's ``.compiled`` step).

numba keeps each kernel's machine code in ``sim/uvms/__pycache__`` (``cache=True``). On a
fresh clone compiling them all takes 55-75 s of one core, and about a third of that is the
kernel every other one calls: the plant's accelerations (``fastplant.accelerations_into``). So
they compile in two stages. First, alone, building a closed loop on the compiled plant: the
accelerations and the arm's model terms, cached as they compile. Then two processes side by
side, each loading those from the cache rather than compiling them again: the single run's
step (``advance``, ``advance_arm``: ``single``), and the rest (``rest``: the accelerations'
entry point, a recorded tick's coupling wrench, the batched step and the batch's arm terms,
the batches' libm functions).
"""

from __future__ import annotations

import subprocess
import sys
import time

PARTS = ("single", "rest")


def _closed_loop():
    from sim.scenario import load_scenario
    from sim.uvms.simulation import UVMSSimulation

    scenario = load_scenario("pool-depth")
    return scenario, UVMSSimulation(scenario, fast=True)


def compile_part(part: str) -> None:
    """Compile one part (`PARTS`); the closed loop's own kernels come with any of them."""
    scenario, sim = _closed_loop()
    if part == "single":
        sim.run_for(0.01)
    elif part == "rest":
        from sim.uvms.batch import BatchedUVMS

        sim.plant.fast_accelerations(sim.plant.q, sim.plant.v)
        sim.plant.coupling_wrench_on_vehicle()  # a recorded row's, after the first step
        batch = BatchedUVMS(scenario, 2)
        batch.reset([0, 1])
        batch.step(None, 10)
        import sim.control.libm  # its ufuncs compile on import
    else:
        raise ValueError(f"unknown part {part!r}: one of {', '.join(PARTS)}")


def main(argv: list[str]) -> int:
    if argv:
        for part in argv:
            compile_part(part)
        return 0
    t0 = time.perf_counter()
    _closed_loop()
    procs = [subprocess.Popen([sys.executable, "-m", __spec__.name, p]) for p in PARTS]
    codes = [p.wait() for p in procs]
    print(f"compiled plant: kernels ready in {time.perf_counter() - t0:.0f} s")
    return max(codes)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
