"""The server under benchmark: `uvms` in its own process on a free port, as a user starts it.

`running(env, port)` starts `backend.server` with the given `UVMS_*` settings on top of this
environment, waits until it answers `probe` (a URL path), yields the process and its base URL,
and stops it (SIGTERM, then SIGKILL after `STOP_S`; then whatever it had started and left
running) however the benchmark ends. The process helpers
read /proc: CPU seconds and RSS of a process and its descendants (the physics process).
"""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


STOP_S = 40.0  # how long a stopping server may take (its campaigns' grace, then their forcing)
CLK_TCK = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100


def proc_cpu(pid: int) -> float:
    """utime + stime of one process (all its threads), s."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def descendants(pid: int) -> list[int]:
    """Every process below `pid`."""
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        for task in Path(f"/proc/{p}/task").glob("*/children"):
            with contextlib.suppress(OSError):
                kids = [int(c) for c in task.read_text().split()]
                out += kids
                todo += kids
    return out


def cpu_split(server: int) -> tuple[float, float]:
    """(physics, web) CPU seconds so far: the server's descendants, and the server itself."""
    return sum(proc_cpu(p) for p in descendants(server)), proc_cpu(server)


def rss_kb(pid: int) -> int:
    with contextlib.suppress(OSError):
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return 0


@contextlib.contextmanager
def running(
    env: dict[str, str], port: int, probe: str = "/healthz", start_s: float | None = None
) -> Iterator[tuple[subprocess.Popen, str]]:
    """(`start_s`: how long it may take to answer `probe`; default the engine's own start time.)"""
    from backend.engine import START_TIMEOUT_S

    cmd = [sys.executable, "-m", "backend.server", "--log-level", "warning"]
    proc = subprocess.Popen(cmd, cwd=ROOT, env={**os.environ, **env, "UVMS_PORT": str(port)},
                            stdout=subprocess.DEVNULL)  # fmt: skip
    base = f"http://127.0.0.1:{port}"
    try:
        # as long as the engine gives its physics process (backend.engine.START_TIMEOUT_S): a
        # first start compiles the plant's kernels, a busy machine is slower still
        end = time.monotonic() + (START_TIMEOUT_S if start_s is None else start_s)
        while True:
            with contextlib.suppress(OSError):
                urllib.request.urlopen(base + probe, timeout=2).read()
                break
            if proc.poll() is not None or time.monotonic() > end:
                raise SystemExit(f"server did not start (exit code {proc.poll()})")
            time.sleep(0.1)
        yield proc, base
    finally:
        # its processes now: a campaign runs in a session of its own (with its Dask workers) and
        # outlives a server that is killed, so what is left of them afterwards is killed too (a
        # hostile run's schemathesis starts campaigns: two of them ran on for over an hour)
        kids = descendants(proc.pid)
        proc.terminate()
        try:  # the server stops its campaigns on the way out (10 s each, then forced)
            proc.wait(STOP_S)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        for pid in kids:
            with contextlib.suppress(OSError):
                os.kill(pid, signal.SIGKILL)
