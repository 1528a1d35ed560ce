"""`uvms` entry point: one parser, each subcommand group registered by its own module.

uvms paper | run | compare | scenarios    studies on `sim` (cli/study.py)
uvms serve                                the real-time console (cli/serve.py)
uvms campaign | campaigns | claims        campaigns on Dask, the paper's claims (cli/campaign.py)
uvms evaluate                             a policy of uvms/Hover-v0 over seeds (cli/evaluate.py)
uvms tune                                 gain tuning, Pareto fronts (cli/tune.py)
uvms openapi                              the API's OpenAPI document (cli/openapi.py)
uvms sessions | export                    recorded sessions (cli/recordings.py)
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from cli import campaign, evaluate, generate, openapi, recordings, serve, study, tune
from sim.scenario import ScenarioError


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="uvms", description="UVMS console and simulator: paper study, scenarios, console"
    )
    sub = p.add_subparsers(dest="command", required=True)
    for module in (study, serve, campaign, evaluate, tune, openapi, generate, recordings):
        module.register(sub)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except ScenarioError as exc:
        print(f"uvms: scenario error:\n{exc}", file=sys.stderr)
        return 2
    except ValueError as exc:
        print(f"uvms: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
