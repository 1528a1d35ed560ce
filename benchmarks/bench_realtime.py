"""Real-time benchmark: the server in its own process, N websocket clients at 50 Hz.

For each N it reports tick duration p50/p99 (from the /metrics histogram over the run), the
worst sliding-window p99 seen in the frames, overruns, late ticks and resyncs during the run,
the frame latency from snapshot (frame `wall_time`) to client receipt p50/p99, the frames per
client per second, and the CPU use of the server and its child processes (the physics
process). The 3D view runs too if backend.viewer exists (it serves on its own port; nobody
connects a browser).

    .venv/bin/python benchmarks/bench_realtime.py --seconds 20
    .venv/bin/python benchmarks/bench_realtime.py --clients 1,10,50 --seconds 60

Goals at N = 50: tick p99 < 1 ms, no overruns, frame latency p99 < 20 ms.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import importlib.util
import json
import os
import re
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import websockets

ROOT = Path(__file__).resolve().parents[1]
CLK_TCK = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def cpu_seconds(pid: int) -> float:
    """utime + stime of a process and its descendants (the physics process, the fork server),
    from psutil if installed, else /proc."""
    try:
        import psutil

        procs = [psutil.Process(pid)]
        procs += procs[0].children(recursive=True)
        total = 0.0
        for p in procs:
            with contextlib.suppress(psutil.Error):
                t = p.cpu_times()
                total += t.user + t.system
        return total
    except ImportError:
        return sum(_proc_cpu(p) for p in _descendants(pid))


def _proc_cpu(pid: int) -> float:
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def _descendants(pid: int) -> list[int]:
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        for task in Path(f"/proc/{p}/task").glob("*/children"):
            with contextlib.suppress(OSError):
                todo += [int(c) for c in task.read_text().split()]
    return out


def get(url: str) -> str:
    with urllib.request.urlopen(url, timeout=10) as r:
        return r.read().decode()


def metrics(base: str) -> dict[str, float]:
    out: dict[str, float] = {}
    for line in get(f"{base}/metrics").splitlines():
        if line.startswith("#") or not line.strip():
            continue
        name, value = line.rsplit(" ", 1)
        out[name] = float(value)
    return out


def histogram_percentiles(before: dict, after: dict, qs=(50, 99)) -> list[float]:
    """Percentiles (µs) from the difference of two cumulative histogram readings."""
    pat = re.compile(r'uvms_tick_duration_seconds_bucket\{le="([^"]+)"\}')
    bounds, counts = [], []
    for key, value in after.items():
        m = pat.fullmatch(key)
        if m:
            bounds.append(float(m.group(1)))
            counts.append(value - before.get(key, 0.0))
    order = np.argsort(bounds)
    bounds, counts = np.asarray(bounds)[order], np.asarray(counts)[order]
    total = counts[-1]
    out = []
    for q in qs:
        target = total * q / 100
        i = int(np.searchsorted(counts, target))
        lo_b = 0.0 if i == 0 else bounds[i - 1]
        lo_c = 0.0 if i == 0 else counts[i - 1]
        hi_b = bounds[i] if np.isfinite(bounds[i]) else lo_b
        frac = 0.0 if counts[i] == lo_c else (target - lo_c) / (counts[i] - lo_c)
        out.append((lo_b + frac * (hi_b - lo_b)) * 1e6)
    return out


WALL = re.compile(r'"wall_time":([0-9.eE+-]+)')
P99 = re.compile(r'"tick_p99_us":([0-9.eE+-]+)')


async def client(url: str, seconds: float, lat: list[float], win_p99: list[float]) -> int:
    """Receive for `seconds`; the two numbers needed are cut out of the text (cheaper than a
    full parse, so 50 clients in one process measure the server rather than themselves)."""
    n = 0
    async with websockets.connect(url, max_size=2**22) as ws:
        json.loads(await ws.recv())  # hello
        end = time.time() + seconds
        while time.time() < end:
            msg = await ws.recv()
            now = time.time()
            m = WALL.search(msg)
            if m is None or not msg.startswith('{"type":"telemetry"'):
                continue
            lat.append(now - float(m.group(1)))
            win_p99.append(float(P99.search(msg).group(1)))
            n += 1
    return n


async def run_clients(url: str, n: int, seconds: float):
    lat: list[float] = []
    win: list[float] = []
    counts = await asyncio.gather(*(client(url, seconds, lat, win) for _ in range(n)))
    return counts, np.asarray(lat), np.asarray(win)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--clients", default="1,10,50", help="comma-separated client counts")
    p.add_argument("--seconds", type=float, default=60.0, help="duration per client count")
    p.add_argument("--rate", type=float, default=50.0, help="telemetry rate, Hz")
    p.add_argument("--scenario", default="pool-depth")
    p.add_argument("--no-viewer", action="store_true", help="do not start the 3D view")
    args = p.parse_args()

    port = free_port()
    has_viewer = importlib.util.find_spec("backend.viewer") is not None and not args.no_viewer
    vport = free_port() if has_viewer else 0
    env = {
        **os.environ,
        "UVMS_PORT": str(port),
        "UVMS_VIEWER_PORT": str(vport),
        "UVMS_TELEMETRY_HZ": str(args.rate),
        "UVMS_SCENARIO": args.scenario,
    }
    cmd = [sys.executable, "-m", "backend.server", "--log-level", "warning"]
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, text=True)
    base = f"http://127.0.0.1:{port}"
    try:
        for _ in range(200):
            with contextlib.suppress(OSError):
                get(f"{base}/healthz")
                break
            time.sleep(0.1)
        else:
            raise SystemExit("server did not start")
        print(f"server pid {proc.pid} on {base}; 3D view {'on :' + str(vport) if vport else 'off'}")
        print(
            f"{args.seconds:g} s per client count, telemetry {args.rate:g} Hz, "
            f"{os.cpu_count()} CPUs"
        )
        time.sleep(1.0)
        head = (
            f"{'N':>3} {'tick p50':>9} {'tick p99':>9} {'win p99':>8} {'overrun':>7} {'late':>5} "
            f"{'resync':>6} {'lat p50':>8} {'lat p99':>8} {'Hz/cli':>7} {'drops':>6} {'CPU %':>6}"
        )
        print(head)
        for n in [int(x) for x in args.clients.split(",")]:
            m0, c0, w0 = metrics(base), cpu_seconds(proc.pid), time.time()
            counts, lat, win = asyncio.run(
                run_clients(f"ws://127.0.0.1:{port}/ws/telemetry", n, args.seconds)
            )
            m1, c1, w1 = metrics(base), cpu_seconds(proc.pid), time.time()
            p50, p99 = histogram_percentiles(m0, m1)
            d = {k: m1.get(k, 0) - m0.get(k, 0) for k in m1}
            lat_ms = np.percentile(lat, (50, 99)) * 1e3 if len(lat) else (np.nan, np.nan)
            print(
                f"{n:>3} {p50:>7.0f}us {p99:>7.0f}us {win.max() if len(win) else 0:>6.0f}us "
                f"{d.get('uvms_overruns_total', 0):>7.0f} "
                f"{d.get('uvms_late_ticks_total', 0):>5.0f} "
                f"{d.get('uvms_resyncs_total', 0):>6.0f} {lat_ms[0]:>6.1f}ms {lat_ms[1]:>6.1f}ms "
                f"{np.mean(counts) / args.seconds:>7.1f} "
                f"{d.get('uvms_dropped_frames_total', 0):>6.0f} "
                f"{100 * (c1 - c0) / (w1 - w0):>6.1f}",
                flush=True,
            )
    finally:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
    return 0


if __name__ == "__main__":
    sys.exit(main())
