"""`make bench`: every benchmark whose figures README.md's "Performance" table reports, with the
settings its conditions column states, one after another; then that table, as markdown to
paste, and every figure as JSON.

Each benchmark runs in a child process (its own start-up and memory, as a user runs it), its
output shown as it comes and kept in `<out>/<name>.txt`; `benchmarks/report.py` writes the
conditions it printed and its named figures (median, range, the values of every run) to
`<out>/<name>.json`. Then `<out>/figures.json` holds them all, with each command and its wall
time, and `<out>/table.md` the README's rows in its order: the benchmark, the conditions it ran
under (settings, host, load average), its figures as median (range, runs).

`--quick` runs every benchmark on tiny sizes (seconds instead of minutes): a check that the
whole chain runs end to end, not figures. `--only NAME` runs some of them.

Run: .venv/bin/python benchmarks/run_all.py [--quick] [--only bench_plant ...] [--out out/bench]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent


@dataclass(frozen=True)
class Bench:
    """One row of README.md "Performance": its script, its settings, and tiny ones for --quick."""

    name: str
    args: tuple[str, ...]
    quick: tuple[str, ...]
    minutes: float  # expected wall time on an idle 2-core machine, full settings


# README.md "Performance", in its order, with the settings its conditions column states
BENCHES: tuple[Bench, ...] = (
    Bench("bench_reduced", ("--batches", "1", "10", "100", "1000", "--repeat", "3"),
          ("--batches", "1", "10", "--repeat", "3"), 1.5),
    Bench("bench_plant", ("--start", "10", "--window", "60", "--repeats", "5"),
          ("--start", "1", "--window", "1", "--repeats", "3", "--profile", ""), 3.0),
    Bench("bench_batch", ("--start", "20", "--window", "5", "--sizes", "1,16,64", "--repeat", "3"),
          ("--start", "0", "--window", "0.2", "--sizes", "1,4", "--repeat", "3"), 3.0),
    Bench("bench_realtime", ("--clients", "50", "--rate", "50", "--seconds", "60",
                             "--scale-seconds", "10", "--repeat", "3"),
          ("--clients", "5", "--rate", "50", "--seconds", "3", "--scale-seconds", "2",
           "--repeat", "3"), 7.5),
    Bench("bench_soak", ("--seconds", "600", "--clients", "50", "--rate", "50"),
          ("--seconds", "20", "--clients", "5", "--rate", "50"), 10.5),
    Bench("bench_export", ("--scenario", "sea", "--hours", "1", "--repeat", "3"),
          ("--scenario", "sea", "--hours", "0.005", "--repeat", "3", "--live-seconds", "2",
           "--physics-seconds", "3"), 3.0),
    Bench("bench_campaign", ("--runs", "8", "--duration", "20", "--repeat", "3"),
          ("--quick", "--repeat", "3"), 2.5),
    Bench("bench_env", ("--window", "10", "--batch", "16", "--repeat", "3"),
          ("--start", "0.5", "--window", "0.2", "--batch", "2", "--repeat", "3"), 2.5),
    Bench("bench_startup", ("--repeat", "5"), ("--repeat", "3"), 1.0),
)  # fmt: skip


def run(bench: Bench, quick: bool, out: Path) -> dict[str, object]:
    """Run one benchmark in a child process; its output, its recorded figures, its wall time."""
    args = bench.quick if quick else bench.args
    cmd = [sys.executable, str(HERE / f"{bench.name}.py"), *args]
    fig_path = out / f"{bench.name}.json"
    fig_path.unlink(missing_ok=True)
    env = {**os.environ, "UVMS_BENCH_FIGURES": str(fig_path)}
    print(f"\n### {' '.join(cmd[1:])}", flush=True)
    t0 = time.monotonic()
    lines: list[str] = []
    with subprocess.Popen(cmd, cwd=REPO, env=env, stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True) as proc:  # fmt: skip
        assert proc.stdout is not None
        for line in proc.stdout:
            print(line, end="", flush=True)
            lines.append(line)
    wall = time.monotonic() - t0
    (out / f"{bench.name}.txt").write_text("".join(lines))
    got = json.loads(fig_path.read_text()) if fig_path.exists() else {}
    return {"name": bench.name, "command": " ".join(cmd[1:]), "returncode": proc.returncode,
            "wall_s": round(wall, 1), "conditions": got.get("conditions", []),
            "figures": got.get("figures", [])}  # fmt: skip


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def table(results: list[dict[str, object]]) -> str:
    """README.md's "Performance" rows: benchmark | conditions | figures (median (range, runs))."""
    rows = ["| benchmark | conditions (`make bench`) | figures |", "| --- | --- | --- |"]
    for r in results:
        cond = [line for block in r["conditions"] for line in block]  # type: ignore[union-attr]
        settings = [c.removeprefix("settings: ") for c in cond if c.startswith("settings: ")]
        host = [c.removeprefix("host: ") for c in cond if c.startswith("host: ")]
        started = [c for c in cond if c.startswith("started ")]
        notes = [c for c in cond if c.startswith("note: ")]
        conditions = "; ".join([*settings, *host[:1], *started[:1], *notes[:1]])
        figs = "; ".join(f"{f['name']}: {f['text']}" for f in r["figures"])  # type: ignore[union-attr, index]
        if r["returncode"] != 0:
            figs = f"FAILED (exit {r['returncode']}); {figs}"
        rows.append(f"| `benchmarks/{r['name']}.py` | {_cell(conditions)} (wall {r['wall_s']} s) "
                    f"| {_cell(figs or 'no figures recorded')} |")  # fmt: skip
    return "\n".join(rows) + "\n"


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--quick", action="store_true",
                   help="tiny sizes: check that every benchmark runs, not figures")  # fmt: skip
    p.add_argument("--only", action="append", choices=[b.name for b in BENCHES])
    p.add_argument("--out", type=Path, default=REPO / "out" / "bench")
    args = p.parse_args()
    out = args.out / "quick" if args.quick else args.out
    out.mkdir(parents=True, exist_ok=True)
    chosen = [b for b in BENCHES if not args.only or b.name in args.only]
    expected = sum(b.minutes for b in chosen)
    print(
        f"make bench: {len(chosen)} benchmarks"
        f"{' (quick: tiny sizes, not figures)' if args.quick else ''}; "
        f"about {expected:.0f} min on an idle 2-core machine with the full settings "
        "(+ ~5 min the first time: bench_export records its one-hour session)",
        flush=True,
    )
    results = [run(b, args.quick, out) for b in chosen]
    (out / "figures.json").write_text(json.dumps({"quick": args.quick, "benchmarks": results},
                                                 indent=1) + "\n")  # fmt: skip
    md = table(results)
    (out / "table.md").write_text(md)
    print(f"\n{md}\nwritten: {out / 'table.md'}, {out / 'figures.json'}, {out}/<name>.txt")
    failed = [r["name"] for r in results if r["returncode"] != 0]
    if failed:
        print(f"FAILED: {', '.join(map(str, failed))}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
