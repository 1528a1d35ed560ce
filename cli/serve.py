"""The `uvms serve` subcommand: the real-time console from `backend`."""

from __future__ import annotations

import argparse


def cmd_serve(args: argparse.Namespace) -> int:
    from backend.server import serve, settings_from_args

    return serve(settings_from_args(args), args.log_level)


def register(sub: argparse._SubParsersAction) -> None:
    """Add `serve` to the `uvms` parser."""
    from backend.server import add_arguments

    pv = sub.add_parser("serve", help="run the real-time console (API, dashboard, 3D view)")
    add_arguments(pv)
    pv.set_defaults(func=cmd_serve)
