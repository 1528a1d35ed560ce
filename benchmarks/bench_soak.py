"""Soak benchmark: the server in its own process for `--seconds` (default 600) while 50
websocket clients connect and disconnect at random, a pilot (with the lease and its 1 Hz
heartbeat, `backend.lease_client.Pilot`) changes setpoints several times a second and injects
and clears disturbances. Prints the memory growth of the web and the physics process (RSS,
from the end of a warm-up to the end), the sim-time drift, the server's late frames and the
frames it dropped (for slow clients, and in the pipe between the processes), and what the
clients saw: frames, and sequence gaps within a connection (frames lost on the way).
Goals: memory growth < 5 % for each process, 0 late frames, nothing lost (0 gaps, 0 drops).
Recording is on (the server's default), into a temporary directory; the 3D view is off. One
long run, not repeated: its figures are counts and growths over the whole soak, not rates.

    .venv/bin/python benchmarks/bench_soak.py                  # 10 minutes
    .venv/bin/python benchmarks/bench_soak.py --seconds 60     # a shorter look
"""

from __future__ import annotations

import argparse
import asyncio
import json
import random
import shutil
import sys
import tempfile
import threading
import time
from pathlib import Path

import websockets

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from bench_realtime import metrics
from report import conditions, footer, record
from server import descendants, free_port, rss_kb, running

from backend.lease_client import ApiError, Pilot

PILOT, VIEWER = "soak-pilot-token", "soak-viewer-token"


def physics_pid(server: int) -> int:
    """The largest descendant of the server: the physics process (the fork server is tiny)."""
    kids = descendants(server)
    return max(kids, key=rss_kb) if kids else 0


class Tally:
    def __init__(self) -> None:
        self.frames = self.gaps = self.connections = self.errors = 0


async def client(url: str, stop: float, tally: Tally, rng: random.Random) -> None:
    while time.monotonic() < stop:
        try:
            async with websockets.connect(url, open_timeout=10) as ws:
                tally.connections += 1
                last = None
                until = min(stop, time.monotonic() + rng.uniform(0.3, 4.0))
                while time.monotonic() < until:
                    msg = json.loads(await asyncio.wait_for(ws.recv(), 5))
                    if msg.get("type") != "telemetry":
                        continue
                    tally.frames += 1
                    if last is not None and msg["seq"] != last + 1:
                        tally.gaps += msg["seq"] - last - 1
                    last = msg["seq"]
        except (OSError, TimeoutError, websockets.WebSocketException):
            tally.errors += 1
        await asyncio.sleep(rng.uniform(0.0, 1.0))


def pilot_loop(base: str, stop: float, counts: dict[str, int]) -> None:
    rng = random.Random(2)
    with Pilot(base, PILOT, name="soak-pilot") as p:
        n = 0
        while time.monotonic() < stop:
            n += 1
            try:
                sp = {"depth": round(rng.uniform(0.5, 3.0), 2),
                      "heading_deg": round(rng.uniform(-90, 90), 1)}  # fmt: skip
                p.put("/api/setpoints", sp)
                counts["setpoints"] += 1
                if n % 5 == 0:
                    p.post("/api/disturbances", {"kind": "pulse", "axis": "Z",
                           "magnitude": 20.0, "duration": 0.5, "rise_time": 0.1})  # fmt: skip
                    counts["disturbances"] += 1
                if n % 50 == 0:
                    p.delete("/api/disturbances")
            except ApiError as exc:
                counts["rejected"] += 1
                if exc.status == 409 and "lease" in exc.body.get("message", ""):
                    p.take(force=True)
            except OSError:  # a timeout or a refused connection: counted, and the pilot goes on
                counts["failed"] += 1
            time.sleep(0.2)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=600.0, help="soak duration, s")
    ap.add_argument("--clients", type=int, default=50)
    ap.add_argument("--rate", type=float, default=50.0, help="telemetry rate, Hz")
    args = ap.parse_args()
    port = free_port()
    rec = tempfile.mkdtemp(prefix="uvms-soak-rec-")
    env = {"UVMS_VIEWER_PORT": "0", "UVMS_TELEMETRY_HZ": str(args.rate),
           "UVMS_PILOT_TOKEN": PILOT, "UVMS_VIEWER_TOKEN": VIEWER,
           "UVMS_RECORDINGS_DIR": rec}  # fmt: skip
    url = f"ws://127.0.0.1:{port}/ws/telemetry?token={VIEWER}"
    print(conditions("bench_soak: `backend.server` in its own process, clients coming and going",
                     seconds=f"{args.seconds:g}", clients=args.clients,
                     telemetry_hz=f"{args.rate:g}", scenario="pool-depth (the default)",
                     time_scale=1, recording="on", viewer="off"), flush=True)  # fmt: skip
    with running(env, port) as (proc, base):
        phys = physics_pid(proc.pid)
        start = time.monotonic()
        stop = start + args.seconds
        warm = start + min(30.0, 0.1 * args.seconds)
        counts = {"setpoints": 0, "disturbances": 0, "rejected": 0, "failed": 0}
        pilot = threading.Thread(target=pilot_loop, args=(base, stop, counts), daemon=True)
        pilot.start()
        tally = Tally()
        mem: dict[str, tuple[int, int]] = {}

        async def run() -> None:
            rng = random.Random(1)
            tasks = [asyncio.create_task(client(url, stop, tally, random.Random(rng.random())))
                     for _ in range(args.clients)]  # fmt: skip
            await asyncio.sleep(max(0.0, warm - time.monotonic()))
            mem["start"] = (rss_kb(proc.pid), rss_kb(phys))
            m0 = metrics(base)
            mem["m0"] = m0  # type: ignore[assignment]
            await asyncio.gather(*tasks)
            mem["end"] = (rss_kb(proc.pid), rss_kb(phys))

        asyncio.run(run())
        pilot.join(10)
        m0, m1 = mem["m0"], metrics(base)  # type: ignore[misc]
        (w0, p0), (w1, p1) = mem["start"], mem["end"]

        def growth(a: int, b: int) -> float:
            return 100.0 * (b - a) / a if a else float("nan")

        def delta(key: str) -> float:
            return m1.get(key, 0.0) - m0.get(key, 0.0)  # type: ignore[union-attr]

        print(f"soak {args.seconds:g} s, {args.clients} clients at {args.rate:g} Hz; "
              f"{tally.connections} connections, {tally.frames} frames received, "
              f"{tally.errors} connection errors")  # fmt: skip
        print(f"pilot: {counts['setpoints']} setpoints, {counts['disturbances']} disturbances, "
              f"{counts['rejected']} rejected, {counts['failed']} failed (no answer)")  # fmt: skip
        print(f"memory (from the end of the warm-up): web {w0 / 1024:.1f} -> {w1 / 1024:.1f} MB "
              f"({growth(w0, w1):+.1f} %), physics {p0 / 1024:.1f} -> {p1 / 1024:.1f} MB "
              f"({growth(p0, p1):+.1f} %)")  # fmt: skip
        print(f"drift now {m1.get('uvms_sim_drift_seconds', float('nan')) * 1e3:+.2f} ms; "
              f"late frames {delta('uvms_late_frames_total'):.0f}; dropped for slow clients "
              f"{delta('uvms_dropped_frames_total'):.0f}; dropped in the pipe "
              f"{delta('uvms_ipc_dropped_messages_total'):.0f}; gaps seen by clients "
              f"{tally.gaps}; physics up {m1.get('uvms_physics_up', -1):.0f}")  # fmt: skip
        for name, value, unit in (  # one soak: each figure is over its whole span (1 run)
            ("connections", tally.connections, ""),
            ("frames received", tally.frames, ""),
            ("connection errors", tally.errors, ""),
            ("web memory growth", growth(w0, w1), "%"),
            ("physics memory growth", growth(p0, p1), "%"),
            ("drift", m1.get("uvms_sim_drift_seconds", float("nan")) * 1e3, "ms"),
            ("late frames", delta("uvms_late_frames_total"), ""),
            ("dropped for slow clients", delta("uvms_dropped_frames_total"), ""),
            ("dropped in the pipe", delta("uvms_ipc_dropped_messages_total"), ""),
            ("gaps", tally.gaps, ""),
        ):
            record(name, [value], unit, f"{value:.6g}{' ' + unit if unit else ''} (1 run)")
        print("goals: memory growth < 5 % each, 0 late frames, 0 dropped, 0 gaps")
        print(footer())
    shutil.rmtree(rec, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
