"""Real-time benchmark: the server in its own process with the 3D view on, N websocket clients.

For one plant and then for compare mode (three plants), with `--clients` clients at `--rate` Hz
over `--seconds` each, it prints:

* CPU % (of one core) of the physics process and of the web process (from /proc: the server's
  own threads, and its descendants: the physics process and the idle fork server);
* sim-time drift: sim time elapsed minus wall time elapsed over the run, from the frames' own
  `sim_time` and `wall_time` (the server's clock when it built each frame);
* frame interval p50/p99: wall time between consecutive frames as built (`wall_time`);
* latency p50/p99: from `wall_time` to the client's receipt;
* late frames (the server's count: built > one frame period after due), frames dropped for
  slow clients, and the server's tick p99 (from the /metrics histogram over the run);

then the highest time scale one plant reaches (time scale 100, the API's maximum, requested for
`--scale-seconds`; sim seconds per wall second). Goals on a 2-core machine at 1x with 50 clients
at 50 Hz: physics ≤ 15 % of a core with one plant and ≤ 35 % in compare mode, drift < 5 ms over
60 s, frame interval p99 < 30 ms, 0 late frames, latency p99 < 20 ms, ≥ 15x with one plant.

    .venv/bin/python benchmarks/bench_realtime.py                # 60 s per mode
    .venv/bin/python benchmarks/bench_realtime.py --seconds 10   # a quick look
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import re
import sys
import time
import urllib.request

import numpy as np
import websockets
from server import cpu_split, free_port, running

ADMIN_TOKEN = "bench-admin-token"  # the server is started with it (UVMS_ADMIN_TOKEN)
AUTH = {"Authorization": f"Bearer {ADMIN_TOKEN}"}  # + X-Lease once `take_control` ran


def take_control(base: str) -> None:
    """An admin lease without a watchdog (a scripted run: no heartbeat, no failsafe)."""
    r = request("POST", f"{base}/api/lease", {"name": "bench", "watchdog": False, "force": True})
    AUTH["X-Lease"] = r["lease"]


def request(method: str, url: str, body: dict | None = None) -> dict:
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(url, data=data, method=method, headers=AUTH)
    req.add_header("content-type", "application/json")
    with urllib.request.urlopen(req, timeout=30) as r:
        return json.loads(r.read().decode())


def metrics(base: str) -> dict[str, float]:
    out: dict[str, float] = {}
    with urllib.request.urlopen(f"{base}/metrics", timeout=10) as r:
        text = r.read().decode()
    for line in text.splitlines():
        if line.startswith("#") or not line.strip():
            continue
        name, value = line.rsplit(" ", 1)
        out[name] = float(value)
    return out


def histogram_p(before: dict, after: dict, name: str, q: float) -> float:
    """Percentile `q` of a Prometheus histogram between two readings (linear in the bucket)."""
    pat = re.compile(name + r'_bucket\{le="([^"]+)"\}')
    bounds, counts = [], []
    for key, value in after.items():
        m = pat.fullmatch(key)
        if m:
            bounds.append(float(m.group(1)))
            counts.append(value - before.get(key, 0.0))
    order = np.argsort(bounds)
    bounds, counts = np.asarray(bounds)[order], np.asarray(counts)[order]
    if not len(counts) or counts[-1] == 0:
        return float("nan")
    target = counts[-1] * q / 100
    i = int(np.searchsorted(counts, target))
    lo_b = 0.0 if i == 0 else bounds[i - 1]
    lo_c = 0.0 if i == 0 else counts[i - 1]
    hi_b = bounds[i] if np.isfinite(bounds[i]) else lo_b
    frac = 0.0 if counts[i] == lo_c else (target - lo_c) / (counts[i] - lo_c)
    return float(lo_b + frac * (hi_b - lo_b))


SEQ = re.compile(r'"seq":(\d+)')
SIM = re.compile(r'"sim_time":([0-9.eE+-]+)')
WALL = re.compile(r'"wall_time":([0-9.eE+-]+)')


async def client(url: str, seconds: float, out: dict[str, list]) -> None:
    """Receive for `seconds`; the numbers needed are cut out of the text (cheaper than a full
    parse, so 50 clients in one process measure the server rather than themselves)."""
    frames: list[tuple[int, float, float]] = []
    async with websockets.connect(url, max_size=2**22) as ws:
        json.loads(await ws.recv())  # hello
        end = time.time() + seconds
        while time.time() < end:
            msg = await ws.recv()
            now = time.time()
            if not isinstance(msg, str) or not msg.startswith('{"type":"telemetry"'):
                continue
            wall = float(WALL.search(msg).group(1))
            out["latency"].append(now - wall)
            frames.append((int(SEQ.search(msg).group(1)), float(SIM.search(msg).group(1)), wall))
    out["frames"].append(frames)


def run_clients(url: str, n: int, seconds: float) -> dict[str, list]:
    out: dict[str, list] = {"latency": [], "frames": []}

    async def main() -> None:
        await asyncio.gather(*(client(url, seconds, out) for _ in range(n)))

    asyncio.run(main())
    return out


def measure(base: str, ws_url: str, server: int, clients: int, seconds: float) -> dict:
    m0, (p0, w0), t0 = metrics(base), cpu_split(server), time.perf_counter()
    got = run_clients(ws_url, clients, seconds)
    m1, (p1, w1), t1 = metrics(base), cpu_split(server), time.perf_counter()
    wall = t1 - t0
    frames = max(got["frames"], key=len)  # one client's frames, in order
    seq = np.array([f[0] for f in frames])
    sim = np.array([f[1] for f in frames])
    fwall = np.array([f[2] for f in frames])
    consecutive = np.diff(seq) == 1
    intervals = np.diff(fwall)[consecutive]
    lat = np.asarray(got["latency"])
    d = {k: m1.get(k, 0.0) - m0.get(k, 0.0) for k in m1}
    return {
        "cpu_physics": 100 * (p1 - p0) / wall,
        "cpu_web": 100 * (w1 - w0) / wall,
        "drift_ms": 1e3 * ((sim[-1] - sim[0]) - (fwall[-1] - fwall[0])),
        "span_s": float(fwall[-1] - fwall[0]),
        "interval_ms": np.percentile(intervals, (50, 99)) * 1e3,
        "latency_ms": np.percentile(lat, (50, 99)) * 1e3,
        "late_frames": d.get("uvms_late_frames_total", 0.0),
        "dropped": d.get("uvms_dropped_frames_total", 0.0),
        "tick_p99_us": histogram_p(m0, m1, "uvms_tick_duration_seconds", 99) * 1e6,
        "frames_per_client_s": len(lat) / clients / seconds,
    }


def highest_scale(base: str, seconds: float) -> float:
    """Sim seconds per wall second with time scale 100 requested (one plant)."""
    request("PUT", f"{base}/api/time-scale", {"scale": 100.0})
    time.sleep(0.5)
    s0, t0 = request("GET", f"{base}/api/state")["sim_time"], time.perf_counter()
    time.sleep(seconds)
    s1, t1 = request("GET", f"{base}/api/state")["sim_time"], time.perf_counter()
    request("PUT", f"{base}/api/time-scale", {"scale": 1.0})
    return (s1 - s0) / (t1 - t0)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--clients", type=int, default=50, help="websocket clients")
    p.add_argument("--seconds", type=float, default=60.0, help="duration per mode, s")
    p.add_argument("--scale-seconds", type=float, default=5.0, help="time-scale test, s")
    p.add_argument("--rate", type=float, default=50.0, help="telemetry rate, Hz")
    p.add_argument("--scenario", default="pool-depth")
    p.add_argument("--no-viewer", action="store_true", help="do not start the 3D view")
    args = p.parse_args()

    port = free_port()
    vport = 0 if args.no_viewer else free_port()
    env = {
        "UVMS_VIEWER_PORT": str(vport),
        "UVMS_TELEMETRY_HZ": str(args.rate),
        "UVMS_SCENARIO": args.scenario,
        "UVMS_ADMIN_TOKEN": ADMIN_TOKEN,
    }
    ws_url = f"ws://127.0.0.1:{port}/ws/telemetry?rate={args.rate:g}&token={ADMIN_TOKEN}"
    with running(env, port) as (proc, base):
        print(
            f"server pid {proc.pid}; 3D view {'on' if vport else 'off'}; {args.clients} clients "
            f"at {args.rate:g} Hz; {args.seconds:g} s per mode; {os.cpu_count()} CPUs"
        )
        take_control(base)
        request("PUT", f"{base}/api/time-scale", {"scale": 1.0})
        request("POST", f"{base}/api/start")
        head = (
            f"{'mode':<8} {'phys CPU':>8} {'web CPU':>8} {'drift':>8} {'intv p50':>8} "
            f"{'intv p99':>8} {'lat p50':>8} {'lat p99':>8} {'late':>5} {'drops':>6} "
            f"{'tick p99':>9} {'Hz/cli':>6}"
        )
        print(head)
        for mode, compare in (("1 plant", False), ("compare", True)):
            request("PUT", f"{base}/api/compare", {"enabled": compare})
            time.sleep(1.5)  # the restart, the clients' first frames
            r = measure(base, ws_url, proc.pid, args.clients, args.seconds)
            print(
                f"{mode:<8} {r['cpu_physics']:>7.1f}% {r['cpu_web']:>7.1f}% "
                f"{r['drift_ms']:>6.2f}ms {r['interval_ms'][0]:>6.1f}ms "
                f"{r['interval_ms'][1]:>6.1f}ms {r['latency_ms'][0]:>6.1f}ms "
                f"{r['latency_ms'][1]:>6.1f}ms {r['late_frames']:>5.0f} {r['dropped']:>6.0f} "
                f"{r['tick_p99_us']:>7.0f}us {r['frames_per_client_s']:>6.1f}",
                flush=True,
            )
        request("PUT", f"{base}/api/compare", {"enabled": False})
        time.sleep(1.0)
        rtf = highest_scale(base, args.scale_seconds)
        print(f"highest time scale, 1 plant (100x requested): {rtf:.1f}x real time")
        print("drift: sim time minus wall time over the run (frames' own clocks); goals: "
              "physics <= 15 % (1 plant), <= 35 % (compare); |drift| < 5 ms / 60 s; "
              "interval p99 < 30 ms; 0 late; latency p99 < 20 ms; >= 15x")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
