"""The study subcommands of `uvms`: the paper study and scenario files, on `sim` alone.

uvms paper --out DIR        ASMC and NDO-ASMC on the paper scenario: CSV, figures, metrics
uvms paper --json           the metrics JSON on stdout, nothing written
uvms run SCENARIO --controller pid|asmc|ndo-asmc --out DIR [--seed N] [--reference]
uvms compare SCENARIO --out DIR [--seed N] [--reference]
uvms scenarios
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from sim.control.channel import MODES
from sim.reduced.metrics import paper_claims, reduced_metrics
from sim.reduced.simulate import COLUMNS, CONTROLLERS, ReducedRun, run_reduced
from sim.scenario import SCENARIO_DIR, ReducedScenario, ScenarioError, load_scenario, with_seed
from sim.timeseries import write_csv


def _run_reduced(sc: ReducedScenario, controllers: Sequence[str]) -> dict[str, ReducedRun]:
    return {c: run_reduced(sc, c) for c in controllers}


def _write_outputs(runs: dict[str, ReducedRun], out: Path) -> dict[str, dict]:
    from sim.reduced.figures import write_figures  # matplotlib: only when writing them

    out.mkdir(parents=True, exist_ok=True)
    metrics = {name: reduced_metrics(run) for name, run in runs.items()}
    for name, run in runs.items():
        write_csv(out / f"{name}.csv", run.data, COLUMNS)
    write_figures(runs, out)
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n", encoding="utf-8")
    return metrics


def _print_summary(metrics: dict[str, dict], out: Path | None) -> None:
    keys = (
        "max_abs_depth_error_window_m",
        "rms_depth_error_window_m",
        "overshoot_m",
        "time_to_hold_s",
        "max_abs_pitch_deg",
        "observer_error_2s_after_onset_Nm",
    )
    names = list(metrics)
    print(f"{'metric':36s}" + "".join(f"{n:>14s}" for n in names))
    for k in keys:
        cells = "".join(
            f"{'-':>14s}" if metrics[n][k] is None else f"{metrics[n][k]:14.4f}" for n in names
        )
        print(f"{k:36s}{cells}")
    if set(names) >= {"asmc", "ndo-asmc"}:
        print()
        for claim, ok in paper_claims(metrics).items():
            print(f"  [{'ok' if ok else 'NOT MET'}] {claim}")
    if out is not None:
        print(f"\nwrote CSV, PNG figures and metrics.json to {out.resolve()}")


def cmd_paper(args: argparse.Namespace) -> int:
    sc = load_scenario(args.scenario)
    return _finish(sc, CONTROLLERS, args)


def _load(args: argparse.Namespace):
    """The scenario of `args`, its seed replaced by --seed when given."""
    sc = load_scenario(args.scenario)
    if args.seed is not None and isinstance(sc, ReducedScenario):
        raise ScenarioError(f"--seed: scenario {sc.name!r} is deterministic (no random seed)")
    return with_seed(sc, args.seed)


def cmd_run(args: argparse.Namespace) -> int:
    sc = _load(args)
    if isinstance(sc, ReducedScenario):
        if args.controller not in CONTROLLERS:
            print(
                f"uvms: the reduced model runs {' or '.join(CONTROLLERS)}, not {args.controller}",
                file=sys.stderr,
            )
            return 2
        return _finish(sc, [args.controller], args)
    from sim.uvms.report import run_one

    out = None if args.json else Path(args.out)
    metrics, _ = run_one(sc, args.controller, out, fast=not args.reference)
    doc = {args.controller: metrics}
    if args.json:
        json.dump(doc, sys.stdout, indent=2)
        sys.stdout.write("\n")
        return 0
    (out / "metrics.json").write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    print(json.dumps(doc, indent=2))
    print(
        f"\nwrote {args.controller}.csv, figures in {args.controller}/ and metrics.json to "
        f"{out.resolve()}"
    )
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    sc = _load(args)
    if isinstance(sc, ReducedScenario):
        return _finish(sc, CONTROLLERS, args)
    from sim.uvms.report import compare

    out = Path(args.out)
    compare(sc, out, fast=not args.reference)
    print((out / "comparison.md").read_text(encoding="utf-8"))
    print(
        f"wrote comparison.md, comparison.json, overlays and per-controller CSVs to {out.resolve()}"
    )
    return 0


def cmd_scenarios(args: argparse.Namespace) -> int:
    for path in sorted(SCENARIO_DIR.glob("*.toml")):
        sc = load_scenario(path)
        print(f"{path.stem:14s} {sc.kind:8s} {sc.description}")
    return 0


def _finish(sc: ReducedScenario, controllers: Sequence[str], args: argparse.Namespace) -> int:
    runs = _run_reduced(sc, controllers)
    if args.json:
        metrics = {name: reduced_metrics(run) for name, run in runs.items()}
        json.dump(metrics, sys.stdout, indent=2)
        sys.stdout.write("\n")
        return 0
    out = Path(args.out)
    metrics = _write_outputs(runs, out)
    _print_summary(metrics, out)
    return 0


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be an integer >= 0, got {text!r}")
    return value


REFERENCE_HELP = (
    "full plant: run the reference path (Pinocchio and numpy, one step at a time) instead of "
    "the compiled plant; the same numbers to 1e-6, for checking"
)


def register(sub: argparse._SubParsersAction) -> None:
    """Add `paper`, `run`, `compare` and `scenarios` to the `uvms` parser."""
    pp = sub.add_parser("paper", help="reproduce the paper's simulation study (Figs 5-8)")
    pp.add_argument("--scenario", default="paper", help="scenario file or shipped name")
    g = pp.add_mutually_exclusive_group()
    g.add_argument("--out", default="out/paper", help="output folder (default out/paper)")
    g.add_argument("--json", action="store_true", help="print metrics JSON only, write nothing")
    pp.set_defaults(func=cmd_paper)

    pr = sub.add_parser("run", help="run a scenario file with one controller")
    pr.add_argument("scenario", help="scenario TOML file or shipped scenario name")
    pr.add_argument("--controller", required=True, choices=MODES)
    g = pr.add_mutually_exclusive_group(required=True)
    g.add_argument("--out", help="output folder")
    g.add_argument("--json", action="store_true", help="print metrics JSON only, write nothing")
    pr.add_argument("--seed", type=_seed, help="override the scenario's random seed (int >= 0)")
    pr.add_argument("--reference", action="store_true", help=REFERENCE_HELP)
    pr.set_defaults(func=cmd_run)

    pc = sub.add_parser("compare", help="run every controller on the same disturbance realisation")
    pc.add_argument("scenario", help="scenario TOML file or shipped scenario name")
    pc.add_argument("--out", required=True, help="output folder")
    pc.add_argument("--seed", type=_seed, help="override the scenario's random seed (int >= 0)")
    pc.add_argument("--reference", action="store_true", help=REFERENCE_HELP)
    pc.set_defaults(func=cmd_compare, json=False)

    ps = sub.add_parser("scenarios", help="list the shipped scenarios")
    ps.set_defaults(func=cmd_scenarios)
