"""`uvms sessions` (the recordings, filtered, with their disk use) and `uvms export SESSION
--format csv|events|parquet|mcap|mat [--from S --to S] [--segment N] [--out PATH]` (SESSION: an
id, a unique id prefix, or `latest`). Recordings live in `UVMS_RECORDINGS_DIR` (default
`~/.local/share/uvms-console/recordings`); `--recordings-dir` (the name `serve` uses; `--dir`
is its old alias) overrides it."""

from __future__ import annotations

import argparse
import datetime as dt
import json
import sys

DIR_HELP = "recordings directory (UVMS_RECORDINGS_DIR; as `uvms serve --recordings-dir`)"


def _date(text: str) -> float:
    """YYYY-MM-DD or an ISO date-time (UTC unless it says otherwise) as Unix time."""
    try:
        d = dt.datetime.fromisoformat(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a date: {text!r} (use YYYY-MM-DD)") from None
    if d.tzinfo is None:
        d = d.replace(tzinfo=dt.UTC)
    return d.timestamp()


def _size(n: float) -> str:
    for unit in ("B", "kB", "MB", "GB"):
        if n < 1000 or unit == "GB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1000
    return f"{n:.1f} GB"  # pragma: no cover


def printable(text: str) -> str:
    """`text` with every character a terminal would act on (ESC, BEL, CR, ...) written as its
    escape (`\\x1b`): a session's name is anyone's input."""
    return "".join(c if c.isprintable() else c.encode("unicode_escape").decode() for c in text)


def cmd_sessions(args: argparse.Namespace) -> int:
    from backend.recording.store import Store

    with Store(args.dir) as st:
        rows = st.sessions(args.since, args.until, args.scenario, args.controller)
        total = st.disk_use()
        root = st.root
    if args.json:
        print(json.dumps({"dir": str(root), "bytes": total, "sessions": rows}, indent=1))
        return 0
    if not rows:
        print(f"no recordings in {root}")
        return 0
    head = ("id", "name", "started (UTC)", "sim s", "seg", "scenario", "controllers",
            "markers", "status", "size")  # fmt: skip
    table = [head]
    for s in rows:
        started = dt.datetime.fromtimestamp(s["started"], dt.UTC).strftime("%Y-%m-%d %H:%M:%S")
        table.append(tuple(map(printable, (
            s["id"], s["name"][:24], started, f"{s['duration_s']:.1f}", str(s["segments"]),
            ",".join(s["scenarios"]) or "-", ",".join(s["controllers"]) or "-",
            str(s["markers"]), s["status"], _size(s["bytes"]),
        ))))  # fmt: skip
    widths = [max(len(r[i]) for r in table) for i in range(len(head))]
    for r in table:
        print("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip())
    print(f"{len(rows)} session(s) shown; {_size(total)} in {printable(str(root))}")
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    from backend.recording.export import Selection, export
    from backend.recording.store import RecordingError, Store

    try:
        with Store(args.dir) as st:
            sel = Selection(args.session, args.segment, args.t_from, args.t_to)
            path = export(st, args.format, sel, args.out)
    except RecordingError as exc:
        print(f"uvms export: {exc.message}", file=sys.stderr)
        return 2 if exc.status < 500 else 1
    print(f"{path} ({_size(path.stat().st_size)})")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add `sessions` and `export` to the `uvms` parser."""
    from backend.recording.export import FORMATS

    ps = sub.add_parser("sessions", help="list the recorded sessions")
    ps.add_argument("--since", type=_date, help="started on or after this date (UTC)")
    ps.add_argument("--until", type=_date, help="started before this date (UTC)")
    ps.add_argument("--scenario", help="with a segment of this scenario")
    ps.add_argument("--controller", help="with a plant run by this controller (pid, asmc, ...)")
    ps.add_argument("--json", action="store_true", help="print JSON")
    ps.add_argument("--recordings-dir", "--dir", dest="dir", help=DIR_HELP)
    ps.set_defaults(func=cmd_sessions)

    pe = sub.add_parser("export", help="export a recorded session to a file")
    pe.add_argument("session", help="session id, unique id prefix, or `latest`")
    pe.add_argument("--format", required=True, choices=FORMATS)
    pe.add_argument("--from", dest="t_from", type=float, help="from this sim time, s")
    pe.add_argument("--to", dest="t_to", type=float, help="up to this sim time, s")
    pe.add_argument("--segment", type=int, help="only this segment (default: all)")
    pe.add_argument("--out", help="file or directory (default: <id>.<format> here)")
    pe.add_argument("--recordings-dir", "--dir", dest="dir", help=DIR_HELP)
    pe.set_defaults(func=cmd_export)
