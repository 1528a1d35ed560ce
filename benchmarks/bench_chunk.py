"""Full-plant campaign tasks: B seeds stepped in lockstep (`chunk = B`) against the same B runs
as single tasks (`chunk = 1`), as the campaign engine runs them (`run_task`: the closed loop,
its 100 Hz recording and the run's metrics), in this process, one after another.

Conditions: pool-depth (the jets from 20 s), NDO-ASMC on both channels, ``--duration`` s runs,
B in ``--sizes``; each round runs every configuration, batched then single (interleaved);
printed: the wall time of each, median and range over ``--repeat`` rounds, and the ratio.
Why a campaign batches a full-plant group of `UVMS_BATCH_FROM` seeds or more, in batches of
at most `UVMS_CHUNK` (sim/campaign/plan.py, docs/choices.md).

Run: .venv/bin/python benchmarks/bench_chunk.py [--duration 40] [--sizes 2,4,8,16] [--repeat 3]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from report import add_repeat, conditions, footer, median, spread

from sim.campaign.plan import build_plan
from sim.campaign.runs import run_task
from sim.campaign.spec import load_campaign

CAMPAIGN = """
name = "bench-chunk"
scenarios = ["pool-depth"]
controllers = ["ndo-asmc"]
seeds = {b}
chunk = {chunk}
[set]
"simulation.duration" = {duration}
"""


def tasks(folder: Path, b: int, chunk: int, duration: float) -> list:
    path = folder / f"c{b}-{chunk}.toml"
    path.write_text(CAMPAIGN.format(b=b, chunk=chunk, duration=duration), encoding="utf-8")
    c, p = load_campaign(path)
    return build_plan(c, p).tasks()


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--duration", type=float, default=40.0, help="sim seconds per run (> 20)")
    p.add_argument("--sizes", default="2,4,8,16", help="seeds per group, comma separated")
    add_repeat(p)
    args = p.parse_args()
    sizes = [int(x) for x in args.sizes.split(",")]
    print(conditions("bench_chunk: full-plant campaign tasks, lockstep batch against single runs",
                     scenario="pool-depth", controller="ndo-asmc", duration_s=args.duration,
                     sizes=args.sizes, repeat=args.repeat))  # fmt: skip
    walls: dict[tuple[int, str], list[float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        run_task(tasks(folder, 1, 1, args.duration)[0])  # warm: compiled code loaded,
        run_task(tasks(folder, 2, 2, args.duration)[0])  # the batch's kernels too
        for _ in range(args.repeat):
            for b in sizes:
                for how, chunk in (("batched", b), ("single", 1)):
                    t0 = time.perf_counter()
                    for task in tasks(folder, b, chunk, args.duration):
                        run_task(task)
                    walls.setdefault((b, how), []).append(time.perf_counter() - t0)
    for b in sizes:
        bt, st = walls[(b, "batched")], walls[(b, "single")]
        print(f"B={b:3d}: batched {spread(bt, '{:.1f}', ' s', name=f'B={b} batched')}; "
              f"single runs {spread(st, '{:.1f}', ' s', name=f'B={b} single runs')}; "
              f"batched/single {median(bt) / median(st):.2f}")  # fmt: skip
    print(footer())


if __name__ == "__main__":
    main()
