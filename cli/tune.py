"""`uvms tune`: tune a controller's gains on a scenario (sim/tune/), resumable and seeded.

uvms tune pool-depth --controller ndo-asmc --trials 60 --seeds 3 --out out/tune-pool-depth
uvms tune pool-depth --controller pid --trials 60 --seeds 3 --out out/tune-pool-depth
    (the same --out: the report then holds every controller's front and the comparison)
uvms tune paper --controller asmc --trials 20 --workers 0 --set simulation.duration=20
"""

from __future__ import annotations

import argparse
import sys
import tomllib
from pathlib import Path

from cli.campaign import _non_negative, _positive
from sim.campaign.spec import CampaignError
from sim.tune.space import CONTROLLERS, TuneError
from sim.tune.study import BATCH, StudySpec


def _assignment(text: str) -> tuple[str, object]:
    key, sep, value = text.partition("=")
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    try:
        parsed = tomllib.loads(f"v = {value}")["v"]
    except tomllib.TOMLDecodeError:
        parsed = value
    return key.strip(), parsed


def cmd_tune(args: argparse.Namespace) -> int:
    from sim.tune.report import write_report  # pyarrow, scipy: not at `uvms` start
    from sim.tune.study import run_study

    out = Path(args.out or f"out/tune-{Path(args.scenario).stem}")
    spec = StudySpec(
        scenario=args.scenario, controller=args.controller, trials=args.trials,
        seeds=args.seeds, seed=args.seed, channel=args.channel,
        overrides=dict(args.set or []), batch=args.batch,
    )  # fmt: skip
    where = (
        "serially in this process" if args.workers == 0
        else f"on {args.scheduler}" if args.scheduler
        else f"on a local Dask cluster of {args.workers or 'one worker per core'}"
    )  # fmt: skip
    print(f"tune {args.controller} on {args.scenario}: {args.trials} trials x {args.seeds} seeds "
          f"{where}, study in {out}", file=sys.stderr)  # fmt: skip
    try:
        outcome = run_study(spec, out, scheduler=args.scheduler, workers=args.workers)
    except (TuneError, CampaignError) as exc:
        print(f"uvms: tune error:\n{exc}", file=sys.stderr)
        return 2
    except (OSError, TimeoutError) as exc:
        print(f"uvms: tune stopped: {exc}; finished trials are kept in {out}", file=sys.stderr)
        return 2
    if outcome.interrupted:
        print(f"\nstopped: {outcome.done} of {args.trials} trials kept in {out}; run the same "
              "command again to go on", file=sys.stderr)  # fmt: skip
        return 130
    print(
        f"{outcome.done} trials ({outcome.resumed} from before, {outcome.evaluated} evaluated "
        f"now, {outcome.failed} of them failed) in {outcome.wall_s:.1f} s",
        file=sys.stderr,
    )
    write_report(out, fresh=args.fresh, workers=args.workers, scheduler=args.scheduler)
    print((out / "summary.md").read_text(encoding="utf-8"))
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add `tune` to the `uvms` parser."""
    p = sub.add_parser("tune", help="tune a controller's gains (multi-objective, Optuna)")
    p.add_argument("scenario", help="scenario TOML file or shipped scenario name")
    p.add_argument("--controller", required=True, choices=CONTROLLERS)
    p.add_argument(
        "--trials",
        type=_positive,
        required=True,
        help="trials the study holds when done (again: goes on to this many)",
    )
    p.add_argument("--seeds", type=_positive, default=3, help="tuning seeds 0..K-1 (default 3)")
    p.add_argument("--seed", type=_non_negative, default=0, help="the sampler's seed")
    p.add_argument("--out", help="study folder (default out/tune-SCENARIO); rerun to resume")
    p.add_argument("--scheduler", help="address of an existing Dask scheduler, tcp://HOST:8786")
    p.add_argument(
        "--workers",
        type=_non_negative,
        help="local worker processes (default: one per core; 0: serially, no Dask)",
    )
    p.add_argument(
        "--channel",
        choices=("depth", "heading"),
        help="channel to tune (default: the one the scenario exercises)",
    )
    p.add_argument(
        "--fresh",
        type=_non_negative,
        default=10,
        help="fresh seeds for the tuned comparison (default 10; 0: none)",
    )
    p.add_argument(
        "--batch",
        type=_positive,
        default=BATCH,
        help=f"trials run together (default {BATCH}; part of the study's identity)",
    )
    p.add_argument(
        "--set",
        action="append",
        type=_assignment,
        metavar="KEY=VALUE",
        help="override a scenario value for every run, e.g. simulation.duration=30",
    )
    p.set_defaults(func=cmd_tune)  # fmt: skip
