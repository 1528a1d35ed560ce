"""Export figures on a real recorded session: time and peak memory to export it to each format,
and the recorder's CPU cost while recording at 1x.

The session is recorded by the console itself: `backend.server` in its own process with
`--scenario` (default `sea`: waves, current, sensor noise; its own seed), recording on from
sim time 0, the full plant stepped through the API for `--hours` of sim time (default 1), as
a user's recording of that long. Real telemetry compresses worse than smooth synthetic signals,
so these are the figures a user meets. An hour takes minutes, so the recording is kept in a
cache directory (`--cache-dir`, default `$XDG_CACHE_HOME/uvms-console/bench-export`) under a
key of scenario, seed, duration and a hash of the code under `sim/` and `backend/`: a change to
the code records it again.

    .venv/bin/python benchmarks/bench_export.py [--hours 1] [--scenario sea] [--repeat 3]
        [--live-seconds 10] [--physics-seconds 15] [--dir D] [--cache-dir C]
        [--formats csv,parquet,mcap,mat]
    .venv/bin/python benchmarks/bench_export.py --hours 0.01 --repeat 1   # a quick check

Each export runs in its own child process; its peak RSS is the child's VmHWM, printed beside
that of a child that only imports the same modules and opens the store, and its CPU time (all
its threads: the MCAP export compresses on a second one) beside the wall time, which on a
shared machine says more than the wall time alone. The formats take turns (csv parquet mcap
mat, then again) `--repeat` times; each figure is the median and range. The live cost feeds
the recorder rows the plant produced (a `backend.session.Session` of the same scenario) at
100 Hz in real time; the physics cost runs `uvms serve` at 1x with recording off and on, in
turns, `--repeat` times. Goals (issue 11): every format under 10 s and 500 MB peak; recording
under 3 % of a core at 1x on the physics process.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from report import add_repeat, conditions, footer, spread

from backend.commands import MAX_STEPS

REPO = Path(__file__).resolve().parents[1]
VIEWER_TOKEN = "bench-viewer-token"  # the servers of physics_cost are started with it
FORMATS = ("csv", "parquet", "mcap", "mat")
FLUSH_WAIT = 1.5  # s between two reads of rows_written: more than the writer's flush period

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


def code_hash() -> str:
    """SHA-256 (12 hex digits) of every source file under sim/ and backend/: what a recording
    of the plant depends on."""
    h = hashlib.sha256()
    for top in ("sim", "backend"):
        for f in sorted((REPO / top).rglob("*")):
            if f.is_file() and "__pycache__" not in f.parts and f.suffix != ".pyc":
                h.update(str(f.relative_to(REPO)).encode() + b"\0" + f.read_bytes())
    return h.hexdigest()[:12]


def scenario_seed(name: str) -> int | None:
    from sim.scenario import load_scenario

    return getattr(load_scenario(name), "seed", None)


def default_cache() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "uvms-console" / "bench-export"


def record_session(root: Path, scenario: str, seconds: float) -> float:
    """Record `seconds` of `scenario` from sim time 0 with the console's own server into the
    store at `root`; returns the wall time it took. The plant is paused and stepped through
    POST /api/step, so the run is as long as it is, whatever the machine's speed, and the same
    numbers as at 1x (a run is deterministic given scenario and seed)."""
    import bench_realtime as api
    from server import free_port, running

    from backend.recording.store import Store
    from sim.scenario import load_scenario

    sc = load_scenario(scenario)
    steps = round(seconds * sc.simulation.rate_hz)
    port = free_port()
    env = {"UVMS_SCENARIO": scenario, "UVMS_RECORD": "0", "UVMS_RECORDINGS_DIR": str(root),
           "UVMS_VIEWER_PORT": "0", "UVMS_ADMIN_TOKEN": api.ADMIN_TOKEN,
           "UVMS_COMMAND_TIMEOUT_S": "60", "UVMS_STALL_S": "60"}  # fmt: skip
    t0 = time.perf_counter()
    with running(env, port) as (_, base):
        api.take_control(base)
        api.request("POST", f"{base}/api/pause")
        api.request("POST", f"{base}/api/reset")
        name = f"bench-export {scenario} {seconds:g} s"
        api.request("PUT", f"{base}/api/recording", {"enabled": True, "name": name})
        done, shown = 0, 0.0
        while done < steps:
            n = min(MAX_STEPS, steps - done)
            api.request("POST", f"{base}/api/step", {"steps": n})
            done += n
            if done / steps >= shown + 0.1 or done == steps:
                shown = done / steps
                wall = time.perf_counter() - t0
                print(f"  recorded {done / sc.simulation.rate_hz:7.0f} s of {seconds:g} s sim "
                      f"in {wall:6.0f} s ({done / wall:,.0f} steps/s)", flush=True)  # fmt: skip
        expected = None
        end = time.monotonic() + 120
        while time.monotonic() < end:  # the last rows reach the recorder, and are written
            status = api.request("GET", f"{base}/api/recording")
            if expected is None:
                expected = status["rows_written"]  # unknown yet: wait until it stops growing
            elif status["rows_written"] == expected:
                break
            else:
                expected = status["rows_written"]
            time.sleep(FLUSH_WAIT)
        api.request("PUT", f"{base}/api/recording", {"enabled": False})
    st = Store(root)
    info = st.session("latest")
    st.close()
    every = round(sc.simulation.rate_hz / 100.0)
    want = steps // every + 1  # a row at t = 0, then every control tick
    if info["rows"] != want or info["segments"] != 1:
        raise SystemExit(f"recording incomplete: {info['rows']} rows in {info['segments']} "
                         f"segment(s), expected {want} in 1")  # fmt: skip
    return time.perf_counter() - t0


def cached_recording(cache: Path, scenario: str, seconds: float) -> tuple[Path, bool]:
    """The store holding the recording (recorded now unless cached); (root, was cached)."""
    key = f"{scenario}-seed{scenario_seed(scenario)}-{seconds:g}s-{code_hash()}"
    root = cache / key
    if (root / "COMPLETE").is_file():
        return root, True
    partial = cache / f"{key}.partial"
    shutil.rmtree(partial, ignore_errors=True)
    partial.mkdir(parents=True)
    wall = record_session(partial, scenario, seconds)
    (partial / "COMPLETE").write_text(f"recorded in {wall:.0f} s\n")
    shutil.rmtree(root, ignore_errors=True)
    partial.rename(root)
    return root, False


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


def plant_rows(scenario: str, seconds: float) -> list:
    """What the physics process records for `seconds` of `scenario` (the control ticks' rows,
    as it ships them), from a `backend.session.Session`."""
    from backend.messages import SegmentStart, SessionEvent
    from backend.session import Session

    s = Session(scenario)
    s.record_rows = True
    s.mark_segment("start")
    while s.t < seconds:
        s.step()
    return [x for x in s.recorded if not isinstance(x, (SegmentStart, SessionEvent))]


def live_cost(rows: list, root: Path, scenario: str) -> tuple[float, float]:
    """Feed `rows` (one control tick each) to a Recorder at 100 Hz in real time; (caller µs
    per tick, process CPU % of one core: enqueueing plus the writer thread)."""
    from backend.recording.writer import Recorder

    rec = Recorder(root)
    rec.start_session(name="live")
    rec.begin_segment(scenario, [label for label, _, _ in rows[0]], False)
    cpu0, wall0 = time.process_time(), time.perf_counter()
    enqueue = 0.0
    for k, tick in enumerate(rows):
        a = time.perf_counter()
        rec.rows(tick)
        enqueue += time.perf_counter() - a
        time.sleep(max(0.0, wall0 + (k + 1) / 100.0 - time.perf_counter()))
    rec.sync()
    cpu = time.process_time() - cpu0
    wall = time.perf_counter() - wall0
    rec.close()
    return enqueue / len(rows) * 1e6, 100.0 * cpu / wall


def physics_cost(seconds: float, work: Path, record: bool, scenario: str) -> float:
    """`uvms serve` at 1x (`scenario`, one plant, no client) with recording off or on: the
    physics process's CPU, % of a core (its own `cpu_physics_pct`, sampled each second,
    averaged)."""
    import socket
    import statistics

    from backend.client import Console, ConsoleError

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    env = {**os.environ, "PYTHONPATH": str(REPO), "UVMS_PORT": str(port),
           "UVMS_VIEWER_PORT": "0", "UVMS_RECORD": "1" if record else "0",
           "UVMS_RECORDINGS_DIR": str(work / "serve-recordings"), "UVMS_SCENARIO": scenario,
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
        for _ in range(max(1, int(seconds))):
            time.sleep(1.0)
            samples.append(c.request("GET", "/api/clients")["health"]["cpu_physics_pct"])
        return statistics.mean(samples)
    finally:
        proc.terminate()
        proc.wait(20)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--hours", type=float, default=1.0, help="sim time recorded (default 1 h)")
    p.add_argument("--scenario", default="sea", help="scenario recorded (default sea)")
    p.add_argument("--live-seconds", type=float, default=10.0,
                   help="seconds of rows fed to the recorder at 1x (0 = skip)")  # fmt: skip
    p.add_argument("--physics-seconds", type=float, default=15.0,
                   help="seconds of `uvms serve` at 1x per case (0 = skip)")  # fmt: skip
    p.add_argument("--dir", help="work directory (default: a temporary one)")
    p.add_argument("--cache-dir", type=Path, default=default_cache(),
                   help="where recordings are kept between runs (default %(default)s)")  # fmt: skip
    p.add_argument("--formats", default=",".join(FORMATS),
                   help="comma-separated export formats to time (default: all)")  # fmt: skip
    add_repeat(p, "each export and each physics case (formats and cases take turns)")
    args = p.parse_args()
    formats = [f.strip() for f in args.formats.split(",") if f.strip()]
    unknown = sorted(set(formats) - set(FORMATS))
    if unknown:
        p.error(f"--formats: unknown {', '.join(unknown)} (choose from {', '.join(FORMATS)})")
    if args.hours <= 0:
        p.error("--hours: must be > 0")
    seconds = args.hours * 3600.0
    print(conditions("bench_export: a recorded session exported to each format, and the "
                     "recorder's cost at 1x", scenario=args.scenario,
                     seed=scenario_seed(args.scenario), hours=f"{args.hours:g}",
                     formats=",".join(formats), repeat=args.repeat,
                     live_seconds=f"{args.live_seconds:g}",
                     physics_seconds=f"{args.physics_seconds:g}"), flush=True)  # fmt: skip
    root, cached = cached_recording(args.cache_dir, args.scenario, seconds)
    from backend.recording.store import Store

    st = Store(root)
    info = st.session("latest")
    st.close()
    size = sum(f.stat().st_size for f in root.rglob("*") if f.is_file())
    print(f"recording: {'cached' if cached else 'recorded now'} in {root}\n"
          f"  {args.scenario}, {info['duration_s']:g} s of sim time, {info['rows']} rows "
          f"(control ticks at 100 Hz, one plant), {info['segments']} segment; stored "
          f"{size / 1e6:.1f} MB; {info['version']}")  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(args.dir) if args.dir else Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        _, _, base_mb = run_child(root, "none", work / "none")
        print(f"baseline child (imports, opens the store): {base_mb:.0f} MB peak RSS")
        print(f"{'run':>3} {'format':8} {'time s':>7} {'CPU s':>6} {'peak MB':>8} {'file MB':>8}")
        got: dict[str, list[tuple[float, float, float]]] = {f: [] for f in formats}
        sizes: dict[str, float] = {}
        for i in range(args.repeat):
            for fmt in formats:
                out = work / f"bench.{fmt}"
                secs, cpu, mb = run_child(root, fmt, out)
                sizes[fmt] = out.stat().st_size / 1e6
                got[fmt].append((secs, cpu, mb))
                print(f"{i + 1:>3} {fmt:8} {secs:7.2f} {cpu:6.2f} {mb:8.0f} {sizes[fmt]:8.1f}",
                      flush=True)  # fmt: skip
                out.unlink()
        print("median (range, runs):")
        for fmt in formats:
            t = spread((x[0] for x in got[fmt]), "{:.2f}", " s", f"{fmt} wall")
            c = spread((x[1] for x in got[fmt]), "{:.2f}", " s", f"{fmt} CPU")
            m = spread((x[2] for x in got[fmt]), "{:.0f}", " MB", f"{fmt} peak RSS")
            print(f"  {fmt:8} time {t}; CPU {c}; peak {m}; file {sizes[fmt]:.1f} MB")
        if args.live_seconds > 0:
            rows = plant_rows(args.scenario, args.live_seconds)
            live = [live_cost(rows, work / f"live{i}", args.scenario) for i in range(args.repeat)]
            us = spread((u for u, _ in live), unit=" us", name="recorder enqueue per tick")
            pct = spread((c for _, c in live), "{:.2f}", " %", "recorder CPU at 1x")
            print(f"recording at 1x ({args.scenario}, one plant, 100 Hz, {args.live_seconds:g} s"
                  f" of the plant's own rows): {us} per "
                  f"tick to enqueue, {pct} of a core "
                  f"in all (feeder loop + writer thread)")  # fmt: skip
        if args.physics_seconds > 0:
            cost: dict[bool, list[float]] = {False: [], True: []}
            for i in range(args.repeat):
                for record in (False, True) if i % 2 == 0 else (True, False):
                    pct = physics_cost(args.physics_seconds, work, record, args.scenario)
                    cost[record].append(pct)
                    print(f"  physics at 1x, run {i + 1}, recording {'on ' if record else 'off'}"
                          f": {pct:.2f} % of a core", flush=True)  # fmt: skip
            added = [on - off for off, on in zip(cost[False], cost[True], strict=True)]
            off = spread(cost[False], "{:.2f}", " %", "physics CPU, recording off")
            on = spread(cost[True], "{:.2f}", " %", "physics CPU, recording on")
            add = spread(added, "{:.2f}", " %", "recording adds (per pair of runs)")
            print(f"physics process at 1x ({args.scenario}, one plant): {off} of a core not "
                  f"recording, {on} recording: recording adds {add} of a core "
                  "(per pair of runs)")  # fmt: skip
    print("goals: every format < 10 s and < 500 MB peak; recording < 3 % of a core at 1x")
    print(footer())
    return 0


if __name__ == "__main__":
    sys.exit(main())
