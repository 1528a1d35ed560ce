"""`uvms serve`: run the API, dashboard and telemetry with uvicorn (and the 3D view)."""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING

from backend import redact
from backend.settings import CampaignSettings, PolicySettings, Settings

GRACEFUL_S = 5.0
"""On SIGTERM, responses still streaming (a replay, a download) get this long to end, then are
cancelled, so that the server stops (uvicorn alone would wait for them)."""

if TYPE_CHECKING:
    from backend.auth import Tokens


def urls(settings: Settings) -> dict[str, str | None]:
    base = f"http://{settings.host}:{settings.port}"
    view = None if settings.viewer_port == 0 else (
        f"http://{settings.viewer_host}:{settings.viewer_port}"
    )  # fmt: skip
    return {
        "dashboard": f"{base}/",
        "api_docs": f"{base}/api/docs",
        "telemetry": f"ws://{settings.host}:{settings.port}/ws/telemetry",
        "view_3d": view,
    }


def token_lines(dashboard: str, tokens: Tokens) -> list[str]:
    """What `uvms serve` prints of the tokens: only those it generated (shown once, nowhere
    else to find them); one given by the environment is named, never printed."""
    lines = []
    pilot = tokens.by_role["pilot"] if "pilot" in tokens.generated else "<UVMS_PILOT_TOKEN>"
    lines.append(f"  pilot URL  {dashboard}?token={pilot}")
    for role in ("viewer", "pilot", "admin"):
        if role in tokens.generated:
            lines.append(f"  {role:<6} token  {tokens.by_role[role]}  (generated, shown once)")
        else:
            lines.append(f"  {role:<6} token  from UVMS_{role.upper()}_TOKEN (not shown)")
    return lines


def serve(settings: Settings, log_level: str = "info") -> int:
    """Print the URLs and serve until interrupted."""
    from backend import subprocs

    subprocs.start_early()  # the physics process's fork server imports beside the app's imports
    import uvicorn

    from backend.app import create_app

    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    app = create_app(settings)
    u = urls(settings)
    print(f"uvms-console: scenario {settings.scenario}, telemetry {settings.telemetry_hz:g} Hz")
    print(f"  dashboard  {u['dashboard']}")
    print(f"  API docs   {u['api_docs']}")
    print(f"  telemetry  {u['telemetry']}")
    print(f"  3D view    {u['view_3d'] or 'disabled (viewer port 0)'}")
    fox = settings.foxglove_port
    print(f"  foxglove   {f'ws://{settings.host}:{fox}' if fox else 'off (--foxglove-port N)'}")
    from backend.recording.store import recordings_dir

    where = settings.recordings_dir or recordings_dir()
    print(f"  recording  {'on' if settings.record else 'off'}, into {where}", flush=True)
    for line in token_lines(u["dashboard"], app.state.tokens):
        print(line)
    sys.stdout.flush()
    config = uvicorn.Config(
        app, host=settings.host, port=settings.port, log_level=log_level,
        ws_per_message_deflate=settings.ws_compression,
        timeout_graceful_shutdown=GRACEFUL_S,
    )  # fmt: skip
    redact.install()  # no token in the access log (the websocket's ?token=...)
    uvicorn.Server(config).run()
    return 0


def settings_help() -> str:
    """The settings (environment variables) and their defaults, for `uvms serve --help`."""
    rows = [*Settings.table(), *CampaignSettings.table(), *PolicySettings.table()]
    width = max(len(var) for var, _, _ in rows)
    lines = [f"  {var:<{width}}  {d}" for var, d, _ in rows]
    return "settings (environment variables; an option above wins), with defaults:\n" + "\n".join(
        lines
    )


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.formatter_class = argparse.RawDescriptionHelpFormatter
    p.epilog = settings_help() + '\n(docs/api.md "Settings" says what each does)'
    p.add_argument("--host", help="API host (UVMS_HOST, default 127.0.0.1)")
    p.add_argument("--port", type=int, help="API port (UVMS_PORT, default 8000)")
    p.add_argument("--viewer-host", help="3D view host (UVMS_VIEWER_HOST)")
    p.add_argument("--viewer-port", type=int, help="3D view port, 0 = off (UVMS_VIEWER_PORT)")
    p.add_argument("--telemetry-hz", type=float, help="telemetry rate (UVMS_TELEMETRY_HZ)")
    p.add_argument("--scenario", help="uvms scenario to load (UVMS_SCENARIO)")
    p.add_argument("--paused", action="store_true", default=None, help="start paused")
    p.add_argument(
        "--reference-plant",
        action="store_true",
        default=None,
        help="run the full plant's reference path, not the compiled one (UVMS_REFERENCE_PLANT=1)",
    )
    p.add_argument(
        "--no-record",
        dest="record",
        action="store_false",
        default=None,
        help="start with recording off (UVMS_RECORD=0)",
    )
    p.add_argument("--recordings-dir", help="where recordings go (UVMS_RECORDINGS_DIR)")
    p.add_argument("--foxglove-port", type=int,
                   help="also serve the Foxglove live protocol on this port, 0 = off "
                        "(UVMS_FOXGLOVE_PORT)")  # fmt: skip
    p.add_argument("--log-level", default="info", help="uvicorn log level")


def settings_from_args(args: argparse.Namespace) -> Settings:
    return Settings.from_env(
        host=args.host,
        port=args.port,
        viewer_host=args.viewer_host,
        viewer_port=args.viewer_port,
        telemetry_hz=args.telemetry_hz,
        scenario=args.scenario,
        start_paused=args.paused,
        reference_plant=args.reference_plant,
        record=args.record,
        recordings_dir=args.recordings_dir,
        foxglove_port=args.foxglove_port,
    )


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="uvms serve", description=__doc__)
    add_arguments(p)
    args = p.parse_args(argv)
    try:
        settings = settings_from_args(args)
    except ValueError as exc:
        print(f"uvms serve: {exc}", file=sys.stderr)
        return 2
    return serve(settings, args.log_level)


if __name__ == "__main__":
    sys.exit(main())
