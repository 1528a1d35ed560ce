"""The `uvms openapi` subcommand: write (or check) the API's OpenAPI document."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def cmd_openapi(args: argparse.Namespace) -> int:
    from backend.openapi import DOCUMENT, text

    out = Path(args.out) if args.out else DOCUMENT
    new = text()
    if args.check:
        current = out.read_text(encoding="utf-8") if out.is_file() else ""
        if current != new:
            print(f"uvms: {out} is not current; run `uvms openapi`", file=sys.stderr)
            return 1
        print(f"{out} is current")
        return 0
    out.write_text(new, encoding="utf-8")
    print(f"wrote {out}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add `openapi` to the `uvms` parser."""
    p = sub.add_parser("openapi", help="write the API's OpenAPI document (docs/openapi.json)")
    p.add_argument("--out", help="where to write it (default docs/openapi.json)")
    p.add_argument("--check", action="store_true", help="fail if the file is not current")
    p.set_defaults(func=cmd_openapi)
