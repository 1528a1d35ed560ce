"""Abuse of the web process (issue 17) while the live session runs at 1x: does the physics keep
real time, does `/healthz` answer, are the pilot's heartbeats answered?

A real server (`server.running`) with a generated recording (`--session-s` of sim time at
100 Hz, three plants: `backend.recording.synthetic`; or, with `--plant`, a real recording of the
console's plant: `plant_session`, made once and cached), a pilot holding a watched lease
(heartbeat every 0.5 s), and one abuse at a time for `--abuse-s` seconds, `--runs` times each:

* `replay`: a viewer's `GET /api/sessions/ID/replay?speed=10&rate=100`, read slowly;
* `exports`: a viewer's parallel Parquet exports (`--exports`, default 3) and as many CSV;
* `campaign`: a pilot's `POST /api/campaigns` of `pool` with 100,000 seeds (600,000 runs).

Meanwhile `Probe` samples every 0.25 s: `/healthz` latency, the heartbeat's round trip, and
`sim_time` of `/api/state` (the real-time factor: sim seconds per wall second over windows of
about a second). Prints per abuse the median and range over the runs of each run's median RTF
and worst `/healthz`, and what the abusive requests got. Goals: RTF >= 0.9, `/healthz` < 200
ms. Figures are meaningful on an idle machine only.

    python benchmarks/bench_abuse.py [--runs 3] [--abuse-s 10] [--session-s 600]
    python benchmarks/bench_abuse.py --plant --session-s 3600 --only replay   # issue 17.1

`--plant` replays a recording of the real plant instead (`sea`, one plant, `--session-s` sim s,
recorded by the console itself: `bench_export.cached_recording`, kept in `--cache`, by default
bench_export's own cache): a one-hour session takes some minutes to make, once.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import httpx
from bench_export import default_cache
from server import free_port, running

VIEWER, PILOT, ADMIN = "abuse-viewer-token", "abuse-pilot-token", "abuse-admin-token"
RTF_GOAL, HEALTHZ_GOAL_S = 0.9, 0.2


def auth(token: str, lease: str | None = None) -> dict[str, str]:
    h = {"Authorization": f"Bearer {token}"}
    if lease:
        h["X-Lease"] = lease
    return h


def generate_session(root: Path, seconds: float, compare: bool = True) -> str:
    """A recorded session of `seconds` at 100 Hz in `root`; its id."""
    from backend.recording.synthetic import write_segment
    from backend.recording.writer import Recorder

    rec = Recorder(root)
    sid = rec.start_session(name="abuse")
    write_segment(rec, seconds, compare=compare, nonfinite=False)
    rec.close()
    return sid


def plant_session(cache: Path, seconds: float, scenario: str = "sea") -> tuple[Path, str]:
    """A real recording of `seconds` sim s of `scenario` (its recordings folder, its id):
    `bench_export`'s, recorded by the console itself and cached under `cache` (the same cache:
    a one-hour recording made for one benchmark serves the other)."""
    from bench_export import cached_recording

    from backend.recording.store import Store

    root, _ = cached_recording(cache, scenario, seconds)
    with Store(root) as st:
        return root, st.session("latest")["id"]


def server_env(recordings: Path, campaigns: Path) -> dict[str, str]:
    return {
        "UVMS_VIEWER_PORT": "0",
        "UVMS_RECORD": "0",
        "UVMS_RECORDINGS_DIR": str(recordings),
        "UVMS_CAMPAIGNS_DIR": str(campaigns),
        "UVMS_VIEWER_TOKEN": VIEWER,
        "UVMS_PILOT_TOKEN": PILOT,
        "UVMS_ADMIN_TOKEN": ADMIN,
    }


class Pilot:
    """A pilot holding a watched lease (taken again by `take`, before each run: between runs
    nobody beats and the failsafe drops it), the session running at 1x."""

    def __init__(self, base: str) -> None:
        self.base = base
        self.take()

    def take(self) -> None:
        base = self.base
        r = httpx.post(f"{base}/api/lease", headers=auth(PILOT),
                       json={"name": "abuse-pilot", "force": True}, timeout=30)  # fmt: skip
        r.raise_for_status()
        self.lease = r.json()["lease"]
        for path, body in (("/api/time-scale", {"scale": 1.0}), ("/api/start", None)):
            method = "PUT" if "scale" in path else "POST"
            r = httpx.request(method, base + path, json=body, timeout=30,
                              headers=auth(PILOT, self.lease))  # fmt: skip
            r.raise_for_status()

    def beat(self, client: httpx.Client) -> bool:
        r = client.post(f"{self.base}/api/lease/heartbeat", headers=auth(PILOT, self.lease))
        return r.status_code == 200

    def holds(self) -> bool:
        r = httpx.get(f"{self.base}/api/lease", headers=auth(VIEWER), timeout=30)
        holder = r.json().get("holder")
        return bool(holder) and holder.get("name") == "abuse-pilot"


class Probe(threading.Thread):
    """Samples `/healthz`, the pilot's heartbeat and the sim time every `every` s."""

    def __init__(self, base: str, pilot: Pilot, every: float = 0.25, timeout: float = 10.0):
        super().__init__(daemon=True)
        self.base, self.pilot, self.every, self.timeout = base, pilot, every, timeout
        self.healthz: list[float] = []  # s; a timeout counts as `timeout`
        self.beats: list[float] = []
        self.beat_failures = 0
        self.sim: list[tuple[float, float]] = []  # (wall s, sim s)
        self._halt = threading.Event()

    def run(self) -> None:
        with httpx.Client(timeout=self.timeout) as c:
            while not self._halt.is_set():
                self.healthz.append(self._timed(lambda: c.get(f"{self.base}/healthz")))
                t0 = time.perf_counter()
                try:
                    self.beat_failures += not self.pilot.beat(c)
                    self.beats.append(time.perf_counter() - t0)
                except httpx.HTTPError:
                    self.beat_failures += 1
                    self.beats.append(self.timeout)
                try:
                    r = c.get(f"{self.base}/api/state", headers=auth(VIEWER))
                    self.sim.append((time.monotonic(), float(r.json()["sim_time"])))
                except (httpx.HTTPError, ValueError, KeyError):
                    pass
                self._halt.wait(self.every)

    def _timed(self, fn: Any) -> float:
        t0 = time.perf_counter()
        try:
            fn()
        except httpx.HTTPError:
            return self.timeout
        return time.perf_counter() - t0

    def stop(self) -> None:
        self._halt.set()
        self.join(30)

    def rtf(self, window_s: float = 1.0) -> list[float]:
        """Sim seconds per wall second over consecutive windows of at least `window_s`."""
        out, i = [], 0
        for j in range(1, len(self.sim)):
            dw = self.sim[j][0] - self.sim[i][0]
            if dw >= window_s:
                out.append((self.sim[j][1] - self.sim[i][1]) / dw)
                i = j
        return out


# the abuses: each runs for about `seconds` and says what the server answered ------------------
def abuse_replay(base: str, sid: str, seconds: float) -> dict[str, Any]:
    """Two viewer replays at 10x, 100 Hz, read slowly, and a third (over the viewer's cap)."""
    url = f"{base}/api/sessions/{sid}/replay"
    params = {"speed": 10, "rate": 100}
    out: dict[str, Any] = {"lines": 0}
    with (
        httpx.Client(timeout=30) as c,
        c.stream("GET", url, params=params, headers=auth(VIEWER)) as a,
        c.stream("GET", url, params=params, headers=auth(VIEWER)) as b,
    ):
        out["status"] = [a.status_code, b.status_code]
        out["third"] = c.get(url, params=params, headers=auth(VIEWER)).status_code
        end = time.monotonic() + seconds
        lines = a.iter_lines()
        out["hello"] = next(lines)
        while time.monotonic() < end:  # a slow reader: the stream falls behind
            next(lines, None)
            out["lines"] += 1
            time.sleep(0.01)
    return out


def abuse_exports(base: str, sid: str, n: int, seconds: float) -> dict[str, Any]:
    """`n` parallel Parquet and `n` CSV exports by a viewer, repeated for `seconds`."""
    url = f"{base}/api/sessions/{sid}/export"
    codes: dict[int, int] = {}
    end = time.monotonic() + seconds

    def one(fmt: str) -> None:
        with httpx.Client(timeout=300) as c:
            while time.monotonic() < end:
                r = c.get(url, params={"format": fmt}, headers=auth(VIEWER))
                codes[r.status_code] = codes.get(r.status_code, 0) + 1
                if r.status_code == 429:
                    time.sleep(0.2)

    with ThreadPoolExecutor(2 * n) as pool:
        list(pool.map(one, ["parquet"] * n + ["csv"] * n))
    return {"status": dict(sorted(codes.items()))}


def abuse_campaign(base: str, seconds: float) -> dict[str, Any]:
    """A pilot planning `pool` with 100,000 seeds (600,000 runs), again and again."""
    codes: dict[int, int] = {}
    worst = 0.0
    end = time.monotonic() + seconds
    with httpx.Client(timeout=600) as c:
        while time.monotonic() < end:
            t0 = time.perf_counter()
            r = c.post(f"{base}/api/campaigns", headers=auth(PILOT),
                       json={"name": "pool", "seeds": 100_000, "id": "abuse"})  # fmt: skip
            worst = max(worst, time.perf_counter() - t0)
            codes[r.status_code] = codes.get(r.status_code, 0) + 1
            time.sleep(0.1)
    return {"status": codes, "slowest_answer_s": round(worst, 3)}


def run_abuse(base: str, pilot: Pilot, kind: str, sid: str, seconds: float, exports: int):
    """(probe, what the abuse got) of one run."""
    pilot.take()
    probe = Probe(base, pilot)
    probe.start()
    time.sleep(1.0)  # a baseline window before the abuse
    if kind == "replay":
        got = abuse_replay(base, sid, seconds)
    elif kind == "exports":
        got = abuse_exports(base, sid, exports, seconds)
    else:
        got = abuse_campaign(base, seconds)
    probe.stop()
    return probe, got


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--runs", type=int, default=3)
    p.add_argument("--abuse-s", type=float, default=10.0, help="each abuse, s")
    p.add_argument("--session-s", type=float, default=600.0, help="the recording, sim s")
    p.add_argument("--exports", type=int, default=3, help="parallel exports per format")
    p.add_argument("--only", choices=("replay", "exports", "campaign"), action="append")
    p.add_argument(
        "--plant",
        action="store_true",
        help="a real recording of the plant (made once, cached), not a synthetic one",
    )
    p.add_argument("--cache", type=Path, default=default_cache(),
                   help="where --plant keeps its recordings")  # fmt: skip
    args = p.parse_args()
    kinds = args.only or ["replay", "exports", "campaign"]
    with tempfile.TemporaryDirectory(prefix="uvms-abuse-") as tmp:
        rec, camp = Path(tmp) / "recordings", Path(tmp) / "campaigns"
        t0 = time.perf_counter()
        if args.plant:
            rec, sid = plant_session(args.cache, args.session_s)
        else:
            sid = generate_session(rec, args.session_s)
        print(f"session {sid} ({'sea, 1 plant' if args.plant else 'synthetic, 3 plants'}): "
              f"{args.session_s:g} sim s, generated or read in "
              f"{time.perf_counter() - t0:.0f} s; {os.cpu_count()} CPUs; {args.runs} runs of "
              f"{args.abuse_s:g} s per abuse")  # fmt: skip
        port = free_port()
        with running(server_env(rec, camp), port) as (_, base):
            pilot = Pilot(base)
            head = (f"{'abuse':<9} {'RTF median':>10} {'RTF range':>13} {'healthz max':>11} "
                    f"{'range':>15} {'beat max':>9} {'beats failed':>12} {'lease':>6}  "
                    "answers")  # fmt: skip
            print(head)
            for kind in kinds:
                rtfs, worst, beats, answers, failed = [], [], [], [], 0
                for _ in range(args.runs):
                    probe, got = run_abuse(base, pilot, kind, sid, args.abuse_s, args.exports)
                    rtfs.append(statistics.median(probe.rtf() or [0.0]))
                    worst.append(max(probe.healthz))
                    beats.append(max(probe.beats))
                    failed += probe.beat_failures
                    answers.append(got)
                held = pilot.holds()  # after the last run
                print(f"{kind:<9} {statistics.median(rtfs):>10.2f} "
                      f"{min(rtfs):>6.2f}-{max(rtfs):<6.2f} "
                      f"{1e3 * statistics.median(worst):>9.0f}ms "
                      f"{1e3 * min(worst):>6.0f}-{1e3 * max(worst):<6.0f}ms "
                      f"{1e3 * max(beats):>7.0f}ms {failed:>12} {'held' if held else 'LOST':>6}  "
                      f"{ {k: v for k, v in answers[-1].items() if k != 'hello'} }")  # fmt: skip
    print(f"goals: RTF >= {RTF_GOAL}, /healthz < {1e3 * HEALTHZ_GOAL_S:.0f} ms")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
