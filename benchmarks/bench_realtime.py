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
`--scale-seconds`; sim seconds per wall second) with the same clients connected and receiving,
as a user meets it (the frames still have to be built and sent). The 3D view is on and one
client of it (viser's websocket, as a browser's 3D panel) reads every scene message throughout.
Each run measures 1 plant, compare mode, then the time scale; `--repeat` runs (default 3), and
each figure is printed per run and as the median and range over the runs. Goals on a 2-core
machine at 1x with 50 clients at 50 Hz: physics ≤ 15 % of a core with one plant and ≤ 35 % in
compare mode, drift < 5 ms over 60 s, frame interval p99 < 30 ms, 0 late frames, latency p99
< 20 ms, ≥ 15x with one plant.

    .venv/bin/python benchmarks/bench_realtime.py                # 3 runs of 60 s per mode
    .venv/bin/python benchmarks/bench_realtime.py --seconds 10 --repeat 1   # a quick look
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import re
import sys
import tempfile
import threading
import time
import urllib.request

import numpy as np
import websockets
from report import add_repeat, conditions, footer, spread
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


def highest_scale(base: str, seconds: float, settle: float) -> float:
    """Sim seconds per wall second with time scale 100 (the API's maximum) requested, after
    `settle` s (the clients connect first); back to 1x after."""
    time.sleep(settle)
    request("PUT", f"{base}/api/time-scale", {"scale": 100.0})
    time.sleep(0.5)
    s0, t0 = request("GET", f"{base}/api/state")["sim_time"], time.perf_counter()
    time.sleep(seconds)
    s1, t1 = request("GET", f"{base}/api/state")["sim_time"], time.perf_counter()
    request("PUT", f"{base}/api/time-scale", {"scale": 1.0})
    return (s1 - s0) / (t1 - t0)


def scale_with_clients(base: str, ws_url: str, clients: int, seconds: float) -> tuple[float, float]:
    """(highest time scale, frames per client per second meanwhile): the clients stay connected
    (and the 3D view's, if on) while the scale is measured, as a user meets it."""
    out: dict[str, list] = {"latency": [], "frames": []}
    settle, span = 1.0, seconds + 0.5

    async def main() -> float:
        got = await asyncio.gather(
            *(client(ws_url, settle + span + 1.0, out) for _ in range(clients)),
            asyncio.to_thread(highest_scale, base, seconds, settle),
        )
        return got[-1]

    rtf = asyncio.run(main())
    return rtf, len(out["latency"]) / clients / (settle + span + 1.0)


class ViewerClient:
    """One client of the 3D view (viser's websocket, as a browser's 3D panel opens it) in a
    thread of its own, reading every scene message for as long as the benchmark runs."""

    def __init__(self, port: int) -> None:
        self.port = port
        self.messages = 0
        self.bytes = 0
        self.error: str | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self) -> ViewerClient:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(10)

    def _run(self) -> None:
        import viser
        from websockets.sync.client import connect

        # with a token, as the page opens it (backend/viewer_guard.py: a view needs one)
        url = f"ws://127.0.0.1:{self.port}/?token={ADMIN_TOKEN}"
        origin = f"http://127.0.0.1:{self.port}"
        protocol = f"viser-v{viser.__version__}"  # viser refuses another version's client
        try:
            with connect(url, origin=origin, subprotocols=[protocol], open_timeout=30,
                         max_size=None) as ws:  # fmt: skip
                while not self._stop.is_set():
                    try:
                        msg = ws.recv(timeout=0.5)
                    except TimeoutError:
                        continue
                    self.messages += 1
                    self.bytes += len(msg)
        except Exception as exc:  # reported beside the figures: they were taken without it
            self.error = f"{type(exc).__name__}: {exc}"


FIGURES = (  # key, label, format, unit
    ("cpu_physics", "physics CPU", "{:.1f}", " %"),
    ("cpu_web", "web CPU", "{:.1f}", " %"),
    ("drift_ms", "drift", "{:+.2f}", " ms"),
    ("interval_p50", "frame interval p50", "{:.1f}", " ms"),
    ("interval_p99", "frame interval p99", "{:.1f}", " ms"),
    ("latency_p50", "latency p50", "{:.1f}", " ms"),
    ("latency_p99", "latency p99", "{:.1f}", " ms"),
    ("late_frames", "late frames", "{:.0f}", ""),
    ("dropped", "frames dropped", "{:.0f}", ""),
    ("tick_p99_us", "tick p99", "{:.0f}", " us"),
    ("frames_per_client_s", "frames per client", "{:.1f}", " /s"),
)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--clients", type=int, default=50, help="websocket clients")
    p.add_argument("--seconds", type=float, default=60.0, help="duration per mode and run, s")
    p.add_argument("--scale-seconds", type=float, default=10.0,
                   help="time-scale measurement per run, s")  # fmt: skip
    p.add_argument("--rate", type=float, default=50.0, help="telemetry rate, Hz")
    p.add_argument("--scenario", default="pool-depth")
    p.add_argument("--no-viewer", action="store_true", help="do not start the 3D view")
    add_repeat(p, "each mode and of the time-scale measurement (interleaved)")
    args = p.parse_args()

    port = free_port()
    vport = 0 if args.no_viewer else free_port()
    recordings = tempfile.TemporaryDirectory(prefix="uvms-bench-rec-")
    env = {
        "UVMS_VIEWER_PORT": str(vport),
        "UVMS_TELEMETRY_HZ": str(args.rate),
        "UVMS_SCENARIO": args.scenario,
        "UVMS_ADMIN_TOKEN": ADMIN_TOKEN,
        "UVMS_RECORDINGS_DIR": recordings.name,  # recording on (the default), not in ~
    }
    ws_url = f"ws://127.0.0.1:{port}/ws/telemetry?rate={args.rate:g}&token={ADMIN_TOKEN}"
    print(conditions(
        "bench_realtime: `backend.server` in its own process, websocket clients in this one",
        scenario=args.scenario, clients=args.clients, telemetry_hz=f"{args.rate:g}",
        seconds_per_mode=f"{args.seconds:g}", scale_seconds=f"{args.scale_seconds:g}",
        repeat=args.repeat, viewer="on, 1 client connected" if vport else "off",
        recording="on (the server's default), into a temporary directory",
    ), flush=True)  # fmt: skip
    with running(env, port) as (proc, base), contextlib.ExitStack() as stack:
        viewer = stack.enter_context(ViewerClient(vport)) if vport else None
        take_control(base)
        request("PUT", f"{base}/api/time-scale", {"scale": 1.0})
        request("POST", f"{base}/api/start")
        print(f"server pid {proc.pid}; each run: 1 plant, compare (3 plants), then the highest "
              f"time scale with one plant and the {args.clients} clients connected")  # fmt: skip
        head = (
            f"{'run':<4} {'mode':<8} {'phys CPU':>8} {'web CPU':>8} {'drift':>8} {'intv p50':>8} "
            f"{'intv p99':>8} {'lat p50':>8} {'lat p99':>8} {'late':>5} {'drops':>6} "
            f"{'tick p99':>9} {'Hz/cli':>6}"
        )
        print(head)
        runs: dict[str, list[dict]] = {"1 plant": [], "compare": []}
        scales: list[float] = []
        scale_hz: list[float] = []
        for i in range(args.repeat):
            for mode, compare in (("1 plant", False), ("compare", True)):
                request("PUT", f"{base}/api/compare", {"enabled": compare})
                time.sleep(1.5)  # the restart, the clients' first frames
                r = measure(base, ws_url, proc.pid, args.clients, args.seconds)
                r["interval_p50"], r["interval_p99"] = r.pop("interval_ms")
                r["latency_p50"], r["latency_p99"] = r.pop("latency_ms")
                runs[mode].append(r)
                print(
                    f"{i + 1:<4} {mode:<8} {r['cpu_physics']:>7.1f}% {r['cpu_web']:>7.1f}% "
                    f"{r['drift_ms']:>6.2f}ms {r['interval_p50']:>6.1f}ms "
                    f"{r['interval_p99']:>6.1f}ms {r['latency_p50']:>6.1f}ms "
                    f"{r['latency_p99']:>6.1f}ms {r['late_frames']:>5.0f} {r['dropped']:>6.0f} "
                    f"{r['tick_p99_us']:>7.0f}us {r['frames_per_client_s']:>6.1f}",
                    flush=True,
                )
            request("PUT", f"{base}/api/compare", {"enabled": False})
            time.sleep(1.0)
            rtf, hz = scale_with_clients(base, ws_url, args.clients, args.scale_seconds)
            scales.append(rtf)
            scale_hz.append(hz)
            print(f"{i + 1:<4} highest time scale, 1 plant, {args.clients} clients connected "
                  f"(100x requested): {rtf:.1f}x real time; {hz:.1f} frames per client "
                  f"per s meanwhile", flush=True)  # fmt: skip
        print("\nmedian (range, runs) over the runs:")
        print(f"{'':20s} {'1 plant':>30s} {'compare (3 plants)':>30s}")
        for key, label, fmt, unit in FIGURES:
            cells = [spread((r[key] for r in runs[m]), fmt, unit, f"{label}, {m}") for m in runs]
            print(f"{label:20s} {cells[0]:>30s} {cells[1]:>30s}")
        top = spread(scales, unit="x", name="highest time scale, 1 plant, clients connected")
        print(f"highest time scale, 1 plant, {args.clients} clients and the 3D view "
              f"{'connected' if viewer else 'off'}: {top}")  # fmt: skip
        if viewer is not None:
            state = "connected" if viewer.error is None else f"FAILED ({viewer.error})"
            print(f"3D view client: {state}; {viewer.messages} scene messages, "
                  f"{viewer.bytes / 1e6:.1f} MB received over the benchmark")  # fmt: skip
        print("drift: sim time minus wall time over the run (frames' own clocks); goals: "
              "physics <= 15 % (1 plant), <= 35 % (compare); |drift| < 5 ms / 60 s; "
              "interval p99 < 30 ms; 0 late; latency p99 < 20 ms; >= 15x")  # fmt: skip
        print(footer())
    recordings.cleanup()
    return 0


if __name__ == "__main__":
    sys.exit(main())
