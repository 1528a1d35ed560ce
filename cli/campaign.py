"""`uvms campaign`: a Monte Carlo campaign on Dask (sim/campaign/).

uvms campaign paper-claims --out out/paper-claims [--seeds 50]
uvms campaign FILE.toml --out DIR --scheduler tcp://HOST:8786
uvms campaign pool --out out/pool --workers 2      (0: serially in this process, no Dask)
uvms campaigns                                     the shipped campaigns
uvms claims out/paper-claims out/paper-pool out/paper-pool-rated --out docs/claims.md
                                                   the paper's claims table from campaigns
"""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

from sim.campaign.spec import CAMPAIGN_DIR, CampaignError, load_campaign


def _positive(text: str) -> int:
    n = int(text)
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1 (got {n})")
    return n


def _non_negative(text: str) -> int:
    n = int(text)
    if n < 0:
        raise argparse.ArgumentTypeError(f"must be 0 or more (got {n})")
    return n


def cmd_campaign(args: argparse.Namespace) -> int:
    from sim.campaign.execute import (  # scipy, pandas, matplotlib: not for `serve`
        request_stop,
        run_campaign,
    )
    from sim.campaign.plan import build_plan

    # SIGINT is how a campaign is stopped (Ctrl-C, and the console's Stop: backend/campaigns.py),
    # keeping what finished; without this a stop asked while the Dask cluster started could be
    # lost (execute.request_stop), or ignored in a process started with SIGINT ignored, and the
    # console's Stop would end it only when it is forced 30 s later, without runs.parquet
    signal.signal(signal.SIGINT, request_stop)
    try:
        campaign, path = load_campaign(args.campaign)
        plan = build_plan(campaign, path, seeds=args.seeds)
    except CampaignError as exc:
        print(f"uvms: campaign error:\n{exc}", file=sys.stderr)
        return 2
    out = Path(args.out)
    where = (
        "serially in this process" if args.workers == 0
        else f"on {args.scheduler}" if args.scheduler
        else f"on a local Dask cluster of {args.workers or 'one worker per core'}"
    )  # fmt: skip
    print(f"campaign {campaign.name} ({plan.campaign_id}): {len(plan.runs)} runs {where}",
          file=sys.stderr)  # fmt: skip
    try:
        outcome = run_campaign(
            plan, out, scheduler=args.scheduler, workers=args.workers or None,
            serial=args.workers == 0,
        )  # fmt: skip
    except CampaignError as exc:
        print(f"uvms: {exc}", file=sys.stderr)
        return 2
    except (OSError, TimeoutError) as exc:  # no scheduler there, it went away, or --out
        print(f"uvms: campaign stopped: {exc}; finished runs are kept in {out}", file=sys.stderr)
        return 2
    for lost in outcome.lost:
        print(f"uvms: task not done (run again to retry): {lost}", file=sys.stderr)
    if outcome.interrupted:
        print(
            f"\nstopped: {outcome.done} of {outcome.planned} runs kept in {out / 'runs.parquet'};"
            " run the same command again to resume",
            file=sys.stderr,
        )
        return 130
    print(f"{outcome.done} runs ({outcome.failed} failed, {outcome.resumed} from before) in "
          f"{outcome.wall_s:.1f} s; wrote runs.parquet, summary.md, summary.json and figures/ "
          f"to {out.resolve()}")  # fmt: skip
    summary = (out / "summary.md").read_text(encoding="utf-8")
    print(summary.split("## Metrics per controller")[0].rstrip())
    return 0 if not outcome.lost else 1


def cmd_campaigns(args: argparse.Namespace) -> int:
    for path in sorted(CAMPAIGN_DIR.glob("*.toml")):
        c, _ = load_campaign(path)
        print(f"{path.stem:14s} {c.description}")
    return 0


def cmd_claims(args: argparse.Namespace) -> int:
    from sim.campaign.claims_table import claims_markdown, evaluate, read_campaign_rows

    dirs = [Path(d) for d in args.dirs]
    missing = [str(d) for d in dirs if not (d / "runs.parquet").is_file()
               and not any((d / "parts").glob("*.parquet"))]  # fmt: skip
    if missing:
        print(f"uvms: no campaign results in {', '.join(missing)}", file=sys.stderr)
        return 2
    rows, sources = read_campaign_rows(dirs)
    command = "uvms claims " + " ".join(args.dirs) + (f" --out {args.out}" if args.out else "")
    text = claims_markdown(evaluate(rows), sources, command)
    if args.out:
        Path(args.out).write_text(text, encoding="utf-8")
        print(f"wrote {args.out}")
    else:
        print(text, end="")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add `campaign` and `campaigns` to the `uvms` parser."""
    pc = sub.add_parser("campaign", help="run a campaign (many seeds, gains, models) on Dask")
    pc.add_argument("campaign", help="campaign TOML file or shipped campaign name")
    pc.add_argument("--out", required=True, help="output folder (rerun the same to resume)")
    pc.add_argument("--seeds", type=_positive, help="run seeds 0..N-1 instead of the file's")
    pc.add_argument("--scheduler", help="address of an existing Dask scheduler, tcp://HOST:8786")
    pc.add_argument(
        "--workers", type=_non_negative,
        help="local worker processes (default: one per core; 0: serially, no Dask)",
    )  # fmt: skip
    pc.set_defaults(func=cmd_campaign)
    pl = sub.add_parser("campaigns", help="list the shipped campaigns")
    pl.set_defaults(func=cmd_campaigns)
    pk = sub.add_parser("claims", help="the paper's claims table from campaign results")
    pk.add_argument("dirs", nargs="+", help="campaign output folders (each with runs.parquet)")
    pk.add_argument("--out", help="write the markdown here (default: stdout)")
    pk.set_defaults(func=cmd_claims)
