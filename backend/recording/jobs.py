"""Exports for the web process, each in a process of its own (issue 17).

An export is seconds of CPU (Arrow kernels, zstd, CSV text) and up to twice `MAT_BUDGET_BYTES`
of memory. Run on the web process's threads it shared their GIL with the event loop (telemetry,
the pilot's heartbeats) and, three at once, took both cores from the physics process (real-time
factor 0.80 -> 0.16). Here each runs in a child process (the engine's multiprocessing context)
at a lower CPU priority (`NICE`): the physics process and the web process's loop win the CPU,
its memory is returned when it exits, and it is killed as soon as the client that asked for it
is gone (`export_job(..., gone=...)`), or the server stops.
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import time
from collections.abc import Awaitable, Callable
from pathlib import Path
from typing import Any

from backend.recording.export import Selection
from backend.recording.store import RecordingError

NICE = 10
POLL_S = 0.1
JOIN_S = 5.0


class ClientGone(Exception):
    """The client that asked for the work disconnected: the work was stopped."""


def _run(conn: Any, root: str, fmt: str, sel: tuple, out_dir: str, nice: int) -> None:
    """The child: export and send ("ok", path) or ("error", status, message)."""
    with contextlib.suppress(OSError):  # not permitted: run at the parent's priority
        os.nice(nice)
    from backend.recording.export import export
    from backend.recording.store import Store

    try:
        with Store(root, recover=False) as st:
            path = export(st, fmt, Selection(*sel), Path(out_dir))
        conn.send(("ok", str(path)))
    except RecordingError as exc:
        conn.send(("error", exc.status, exc.message))
    except Exception as exc:  # one line for the client; the server log has the rest
        conn.send(("error", 500, f"export: failed ({type(exc).__name__}: {exc})"[:300]))
    finally:
        conn.close()


async def export_job(
    root: Path,
    fmt: str,
    sel: Selection,
    out_dir: Path,
    gone: Callable[[], Awaitable[bool]],
    nice: int = NICE,
) -> Path:
    """Export `sel` into `out_dir` in a child process; the file's path. `RecordingError` as the
    export raised it; `ClientGone` (the child killed) when `gone()` turns true first."""
    from backend.subprocs import context  # one multiprocessing context for the web process

    ctx = context()
    recv, send = ctx.Pipe(duplex=False)
    args = (send, str(root), fmt, (sel.session, sel.segment, sel.t_from, sel.t_to),
            str(out_dir), nice)  # fmt: skip
    proc = ctx.Process(target=_run, args=args, name="uvms-export", daemon=True)
    await asyncio.to_thread(proc.start)
    send.close()
    try:
        while True:
            if recv.poll():
                try:
                    msg = recv.recv()
                except EOFError:
                    msg = None
                break
            if not proc.is_alive() and not recv.poll():
                msg = None
                break
            if await gone():
                raise ClientGone()
            await asyncio.sleep(POLL_S)
    finally:
        recv.close()
        if proc.is_alive():
            proc.kill()
        await asyncio.to_thread(_join, proc)
    if msg is None:
        raise RecordingError(500, f"export: the export process ended (exit code {proc.exitcode})")
    if msg[0] == "ok":
        return Path(msg[1])
    raise RecordingError(msg[1], msg[2])


def _join(proc: Any) -> None:
    end = time.monotonic() + JOIN_S
    proc.join(JOIN_S)
    if proc.is_alive() and time.monotonic() >= end:  # pragma: no cover - kill did not take
        proc.kill()
        proc.join(1.0)
