"""Export figures: time and peak memory to export a generated session (default one hour at
100 Hz, one plant) to each format, and the recorder's CPU cost while recording at 1x.

    .venv/bin/python benchmarks/bench_export.py [--hours 1] [--live-seconds 10]
        [--physics-seconds 15] [--dir D] [--formats csv,parquet,mcap,mat] [--repeat 1]

Each export runs in its own child process; its peak RSS is the child's VmHWM, printed beside
that of a child that only imports the same modules and opens the store, and its CPU time (all
its threads: the MCAP export compresses on a second one) beside the wall time, which on a
shared machine says more than the wall time alone. Goals
(issue 11): every format under 10 s and 500 MB peak; recording under 3 % of a core at 1x on the
physics process (measured on `uvms serve` with recording off, then on).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
VIEWER_TOKEN = "bench-viewer-token"  # the servers of physics_cost are started with it
sys.path.insert(0, str(REPO))

CHILD = """
import sys, time
from backend.recording.export import Selection, export
from backend.recording.store import Store
root, fmt, out = sys.argv[1:4]
st = Store(root)
t0, c0 = time.perf_counter(), time.process_time()
if fmt != "none":
    export(st, fmt, Selection("latest"), out)
secs, cpu = time.perf_counter() - t0, time.process_time() - c0
hwm = next(line for line in open("/proc/self/status") if line.startswith("VmHWM"))
print(secs, cpu, int(hwm.split()[1]) / 1024.0)  # s, CPU s, MB (peak RSS since exec)
"""


def generate(root: Path, hours: float) -> tuple[float, int]:
    from backend.recording.synthetic import write_segment
    from backend.recording.writer import Recorder

    t0 = time.perf_counter()
    rec = Recorder(root)
    rec.start_session(name="bench")
    n = len(write_segment(rec, hours * 3600.0, markers=[(60.0, "one minute")]))
    rec.close()
    return time.perf_counter() - t0, n


def run_child(root: Path, fmt: str, out: Path) -> tuple[float, float, float]:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(root), fmt, str(out)],
        stdout=subprocess.PIPE, env=env, text=True,
    )  # fmt: skip
    text = proc.stdout.read()
    if proc.wait():
        raise SystemExit(f"export {fmt} failed ({proc.returncode})")
    secs, cpu, mb = text.split()
    return float(secs), float(cpu), float(mb)


def live_cost(seconds: float, root: Path) -> tuple[float, float]:
    """Record `seconds` of one plant at 100 Hz in real time; (caller µs per tick, process CPU
    % of one core: enqueueing plus the writer thread)."""
    from backend.recording.synthetic import row_values
    from backend.recording.writer import Recorder

    rec = Recorder(root)
    rec.start_session(name="live")
    rec.begin_segment("pool-depth", ["asmc"], False)
    rows = [row_values(k / 100.0, 0) for k in range(int(seconds * 100))]
    modes = {"depth": "asmc", "heading": "asmc"}
    cpu0, wall0 = time.process_time(), time.perf_counter()
    enqueue = 0.0
    for k, row in enumerate(rows):
        a = time.perf_counter()
        rec.rows([("asmc", modes, row)])
        enqueue += time.perf_counter() - a
        time.sleep(max(0.0, wall0 + (k + 1) / 100.0 - time.perf_counter()))
    rec.sync()
    cpu = time.process_time() - cpu0
    wall = time.perf_counter() - wall0
    rec.close()
    return enqueue / len(rows) * 1e6, 100.0 * cpu / wall


def physics_cost(seconds: float, work: Path) -> dict[bool, float]:
    """`uvms serve` at 1x (pool-depth, one plant, no client) with recording off and on: the
    physics process's CPU (its own `cpu_physics_pct`, sampled each second, averaged)."""
    import socket
    import statistics

    from backend.client import Console, ConsoleError

    out = {}
    for record in (False, True):
        with socket.socket() as sock:
            sock.bind(("127.0.0.1", 0))
            port = sock.getsockname()[1]
        env = {**os.environ, "PYTHONPATH": str(REPO), "UVMS_PORT": str(port),
               "UVMS_VIEWER_PORT": "0", "UVMS_RECORD": "1" if record else "0",
               "UVMS_RECORDINGS_DIR": str(work / "serve-recordings"),
               "UVMS_VIEWER_TOKEN": VIEWER_TOKEN}  # fmt: skip
        proc = subprocess.Popen(
            [sys.executable, "-m", "cli", "serve", "--log-level", "warning"], env=env,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )  # fmt: skip
        try:
            c = Console(f"http://127.0.0.1:{port}", token=VIEWER_TOKEN, timeout=10)
            end = time.monotonic() + 120
            while True:
                try:
                    c.health()
                    break
                except ConsoleError:
                    if time.monotonic() > end or proc.poll() is not None:
                        raise SystemExit("uvms serve did not start") from None
                    time.sleep(0.3)
            time.sleep(2.0)  # past the start
            samples = []
            for _ in range(int(seconds)):
                time.sleep(1.0)
                samples.append(c.request("GET", "/api/clients")["health"]["cpu_physics_pct"])
            out[record] = statistics.mean(samples)
        finally:
            proc.terminate()
            proc.wait(20)
    return out


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--hours", type=float, default=1.0)
    p.add_argument("--live-seconds", type=float, default=10.0)
    p.add_argument("--physics-seconds", type=float, default=15.0,
                   help="seconds of `uvms serve` at 1x per case (0 = skip)")  # fmt: skip
    p.add_argument("--dir", help="work directory (default: a temporary one)")
    p.add_argument("--formats", default="csv,parquet,mcap,mat",
                   help="comma-separated export formats to time (default: all)")  # fmt: skip
    p.add_argument("--repeat", type=int, default=1, help="runs of each export (default 1)")
    args = p.parse_args()
    formats = [f.strip() for f in args.formats.split(",") if f.strip()]
    unknown = sorted(set(formats) - {"csv", "parquet", "mcap", "mat"})
    if unknown:
        p.error(f"--formats: unknown {', '.join(unknown)} (choose from csv, parquet, mcap, mat)")
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(args.dir) if args.dir else Path(tmp)
        root = work / "recordings"
        gen_s, ticks = generate(root, args.hours)
        size = sum(f.stat().st_size for f in root.rglob("*") if f.is_file())
        print(f"generated {ticks} ticks ({args.hours:g} h at 100 Hz, {ticks * 80} values) in "
              f"{gen_s:.1f} s; stored {size / 1e6:.1f} MB")  # fmt: skip
        _, _, base_mb = run_child(root, "none", work / "none")
        print(f"baseline child (imports, opens the store): {base_mb:.0f} MB peak RSS")
        print(f"{'format':8} {'time s':>7} {'CPU s':>6} {'peak MB':>8} {'file MB':>8}")
        for _ in range(args.repeat):
            for fmt in formats:
                out = work / f"bench.{fmt}"
                secs, cpu, mb = run_child(root, fmt, out)
                size = out.stat().st_size / 1e6
                print(f"{fmt:8} {secs:7.2f} {cpu:6.2f} {mb:8.0f} {size:8.1f}", flush=True)
                out.unlink()
        if args.live_seconds > 0:
            us, pct = live_cost(args.live_seconds, work / "live")
            print(f"recording at 1x (one plant, 100 Hz, {args.live_seconds:g} s): "
                  f"{us:.1f} us per tick to enqueue, {pct:.2f} % of a core in all "
                  f"(feeder loop + writer thread)")  # fmt: skip
        if args.physics_seconds > 0:
            cost = physics_cost(args.physics_seconds, work)
            print(f"physics process at 1x (pool-depth, one plant): {cost[False]:.2f} % of a core "
                  f"not recording, {cost[True]:.2f} % recording: recording adds "
                  f"{cost[True] - cost[False]:.2f} % of a core")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
