"""`uvms evaluate`: a policy of uvms/Hover-v0 through the campaign engine (sim/envs/evaluate.py).

uvms evaluate sim.envs.policies:NdoAsmc pool-depth --seeds 5
uvms evaluate out/ppo-pool-depth.zip pool-depth --seeds 5 --algo PPO     (extra `learn`)
uvms evaluate mymodule:make_policy sea --seeds 10 --baselines ndo-asmc --out out/eval
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from cli.campaign import _positive
from sim.campaign.spec import CampaignError
from sim.control.channel import MODES


def _names(text: str) -> list[str]:
    return [s for s in (t.strip() for t in text.split(",")) if s]


def cmd_evaluate(args: argparse.Namespace) -> int:
    from sim.campaign.summary import summary_markdown, write_summary
    from sim.envs.evaluate import evaluate

    baselines = _names(args.baselines)
    bad = [b for b in baselines if b not in MODES]
    if bad:
        print(f"uvms: --baselines: unknown {', '.join(bad)}; choose from {', '.join(MODES)}",
              file=sys.stderr)  # fmt: skip
        return 2
    try:
        doc, rows = evaluate(
            args.policy, args.scenario, args.seeds, baselines, _names(args.metrics), args.algo,
            action=args.action, observer=args.observer,
        )  # fmt: skip
    except CampaignError as exc:
        print(f"uvms: {exc}", file=sys.stderr)
        return 2
    text = summary_markdown(doc)
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        write_summary(doc, out)
        (out / "runs.json").write_text(json.dumps(rows, indent=2) + "\n", encoding="utf-8")
    print(text, end="")
    if args.out:
        print(f"\nwrote summary.md, summary.json and runs.json to {Path(args.out).resolve()}")
    return 0 if doc["runs"]["failed"] == 0 else 1


def register(sub: argparse._SubParsersAction) -> None:
    """Add `evaluate` to the `uvms` parser."""
    from sim.envs.evaluate import DEFAULT_METRICS

    pe = sub.add_parser(
        "evaluate", help="run a policy of uvms/Hover-v0 over seeds, summarised as a campaign"
    )
    pe.add_argument("policy", help="module:callable (called with the env) or a saved SB3 .zip")
    pe.add_argument("scenario", help="scenario TOML file or shipped full-plant scenario name")
    pe.add_argument("--seeds", type=_positive, default=5, help="run seeds 0..N-1 (default 5)")
    pe.add_argument("--baselines", default=",".join(MODES),
                    help="built-in controllers beside it, comma-separated ('' none)")  # fmt: skip
    pe.add_argument("--metrics", default=",".join(DEFAULT_METRICS),
                    help="metrics summarised, comma-separated")  # fmt: skip
    pe.add_argument("--action", choices=("channels", "thrusters"), default="channels",
                    help="the env's action (as the policy was trained)")  # fmt: skip
    pe.add_argument("--observer", action="store_true", help="the env's observer=True")
    pe.add_argument("--algo", default="PPO", help="the saved model's SB3 class (default PPO)")
    pe.add_argument("--out", help="write summary.md/.json and runs.json here")
    pe.set_defaults(func=cmd_evaluate)
