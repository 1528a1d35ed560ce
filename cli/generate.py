"""The `uvms generate` subcommand: write (or check) the files generated from the signal
catalogue (backend/generate.py)."""

from __future__ import annotations

import argparse
import sys


def cmd_generate(args: argparse.Namespace) -> int:
    from backend.generate import ROOT, stale, write

    if args.check:
        old = stale()
        for path in old:
            name = path.relative_to(ROOT)
            print(f"uvms: {name} is not current; run `uvms generate`", file=sys.stderr)
        if not old:
            print("generated files are current")
        return 1 if old else 0
    for path in write():
        print(f"wrote {path.relative_to(ROOT)}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add `generate` to the `uvms` parser."""
    p = sub.add_parser(
        "generate",
        help="write the files generated from the signal catalogue (page module, docs tables)",
    )
    p.add_argument("--check", action="store_true", help="fail if a file is not current")
    p.set_defaults(func=cmd_generate)
