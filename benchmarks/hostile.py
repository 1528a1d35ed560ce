"""The hostile set in one run (issues 10 and 17): every attack found so far against a real server,
one after the other, then a markdown table of what the server did.

A server as a user starts it (`server.running`: recording on, the 3D view and two replay views
on, the three tokens set), a recorded session to export and replay (`bench_abuse`'s synthetic
one), a pilot holding the lease (heartbeats every 0.5 s, as the page), and a probe of `/healthz`
every 0.25 s. Each attack sends its requests and says what came back; after it the server must
answer `/healthz` 200 again (within 30 s: a killed physics process is restarted). Columns:
requests sent (HTTP requests and websocket handshakes), the statuses they got, how many were
500, whether the server was alive after, and `/healthz`'s worst latency during the attack
(meaningful on an idle machine only; the pass/fail columns are meaningful under any load).

The attacks: schemathesis with `--checks all` over the whole OpenAPI document (its own table
row: cases, failures by check); issue 10's killers (expressions, burst schedules, 10,000
disturbances, bad bytes, deep JSON, large bodies, foreign Host/Origin, bad websocket frames);
issue 17's (a replay at 10x read slowly, parallel exports, a 600,000-run campaign, an absurd
segment, a force limit over the wrong window, a long step, concurrent restarts, a seek flood,
a compare that cannot carry a disturbance, the 3D views without a token); the faults (kill -9
and SIGSTOP of the physics process, a read-only recordings folder at start).

    python benchmarks/hostile.py [--examples 20] [--skip-schemathesis]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import bench_abuse as ab
import httpx
from server import descendants, free_port, running

HEALTHZ_EVERY_S = 0.25


class Ctx:
    """What the attacks share: the base URL, a client per role, the pilot's lease, the
    recorded session, the 3D view's port, the server process."""

    def __init__(self, base: str, proc: subprocess.Popen, sid: str) -> None:
        self.base, self.proc, self.sid = base, proc, sid
        self.viewer = httpx.Client(base_url=base, headers=ab.auth(ab.VIEWER), timeout=60)
        self.admin = httpx.Client(base_url=base, headers=ab.auth(ab.ADMIN), timeout=60)
        r = httpx.post(f"{base}/api/lease", headers=ab.auth(ab.PILOT), timeout=60,
                       json={"name": "hostile-pilot", "force": True})  # fmt: skip
        r.raise_for_status()
        self.lease = r.json()["lease"]
        self.pilot = httpx.Client(base_url=base, timeout=60,
                                  headers=ab.auth(ab.PILOT, self.lease))  # fmt: skip
        url = self.viewer.get("/api/state").json()["viewer_url"]
        self.viewer_port = int(url.rsplit(":", 1)[1]) if url else None
        self._halt = threading.Event()
        threading.Thread(target=self._beat, daemon=True).start()

    def _beat(self) -> None:
        while not self._halt.wait(0.5):
            try:
                if self.pilot.post("/api/lease/heartbeat").status_code != 200:
                    self.retake()
            except httpx.HTTPError:
                pass

    def retake(self) -> None:
        """Take the lease again (a restart or a failsafe dropped it)."""
        r = httpx.post(f"{self.base}/api/lease", headers=ab.auth(ab.PILOT), timeout=60,
                       json={"name": "hostile-pilot", "force": True})  # fmt: skip
        if r.status_code == 200:
            self.lease = r.json()["lease"]
            self.pilot.headers["X-Lease"] = self.lease

    def physics_pid(self) -> int:
        return max(descendants(self.proc.pid))  # the newest child: the physics process

    def close(self) -> None:
        self._halt.set()


class Probe(threading.Thread):
    """`/healthz` every `HEALTHZ_EVERY_S`: the latencies (a timeout counts as its 10 s)."""

    def __init__(self, base: str) -> None:
        super().__init__(daemon=True)
        self.base, self.lat, self._halt = base, [], threading.Event()

    def run(self) -> None:
        with httpx.Client(timeout=10) as c:
            while not self._halt.is_set() or not self.lat:  # one sample at least
                t0 = time.perf_counter()
                try:
                    c.get(f"{self.base}/healthz")
                    self.lat.append(time.perf_counter() - t0)
                except httpx.HTTPError:
                    self.lat.append(10.0)
                self._halt.wait(HEALTHZ_EVERY_S)

    def stop(self) -> float:
        self._halt.set()
        self.join(15)
        return max(self.lat, default=float("nan"))


# --------------------------------------------------------------------------- the attacks
# each returns the statuses its requests got (a websocket handshake counts as one; a refused
# handshake as its HTTP status, an accepted one as 101)


def killer_disturbances(c: Ctx) -> list[int]:
    """Issue 10: expressions and burst schedules that once killed the physics process or froze
    the web process, and issue 17.2's force limit checked on the wrong window."""
    specs = [
        {"kind": "pulse", "axis": "Z", "magnitude": 10, "duration": 5e-324},
        {"kind": "water_jet", "direction": [1, 0, 0], "speed": 1, "duration": 1, "period": 5e-324},
        {"kind": "time_function", "axis": "Z", "expression": "1e16*sin(pi*t)"},
        {"kind": "time_function", "axis": "Z", "expression": "sqrt(cos(t)+0.9)"},
        {"kind": "time_function", "axis": "Z", "expression": "9**9**9"},
        {"kind": "time_function", "axis": "Z", "expression": "t" + "+t" * 50_000},
        {"kind": "time_function", "axis": "Z", "expression": "(" * 5000 + "t" + ")" * 5000},
        {"kind": "time_function", "axis": "Z", "expression": "100*t", "t_off": 3},
        {"kind": "time_function", "axis": "Z", "expression": "1/(t-2)", "t_on": 1e300},
    ]
    return [c.pilot.post("/api/disturbances", json=s).status_code for s in specs]


FLOOD = [10_000]  # --flood


def disturbance_flood(c: Ctx) -> list[int]:
    """Issue 10: 10,000 disturbances (at most 64 are kept), then clearing them."""
    spec = {"kind": "step", "axis": "X", "magnitude": 0.1, "t_on": 1e6}
    out = [c.pilot.post("/api/disturbances", json=spec).status_code for _ in range(FLOOD[0])]
    return [*out, c.pilot.delete("/api/disturbances").status_code]


def bad_bodies(c: Ctx) -> list[int]:
    """Issue 10: a lone surrogate, 300- and 3000-deep JSON, not JSON, a 100 MB body declared
    and one streamed, then the event log (once 500 after such a request)."""
    h = {"Content-Type": "application/json"}
    bodies = [b'{"depth": "\\ud800"}', b"[" * 300 + b"]" * 300, b"[" * 3000 + b"]" * 3000,
              b"\xff\xfe not json", b'{"depth": 1e999}']  # fmt: skip
    out = [c.pilot.put("/api/setpoints", content=b, headers=h).status_code for b in bodies]
    big = b"x" * (100 << 20)
    out.append(c.pilot.put("/api/setpoints", content=big, headers=h).status_code)

    def chunks():
        for _ in range(100):
            yield b"x" * (1 << 20)

    out.append(c.pilot.put("/api/setpoints", content=chunks(), headers=h).status_code)
    out.append(c.viewer.get("/api/events").status_code)
    return out


def _raw(port: int, request: bytes) -> int:
    with socket.create_connection(("127.0.0.1", port), timeout=30) as s:
        s.sendall(request)
        line = s.recv(4096).split(b"\r\n", 1)[0]
    return int(line.split()[1])


def host_and_origin(c: Ctx) -> list[int]:
    """Issue 10 and 17.11: a foreign Host (DNS rebinding), two Host headers, a state-changing
    request and a websocket from another Origin."""
    port = int(c.base.rsplit(":", 1)[1])
    out = [c.viewer.get("/api/state", headers={"Host": "evil.example"}).status_code]
    two_hosts = (b"GET /api/state HTTP/1.1\r\nHost: evil.example\r\nHost: 127.0.0.1\r\n"
                 b"Authorization: Bearer " + ab.VIEWER.encode() + b"\r\n\r\n")  # fmt: skip
    out.append(_raw(port, two_hosts))
    out.append(c.pilot.post("/api/pause", headers={"Origin": "http://evil.example"}).status_code)
    out.append(_ws(f"{c.base}/ws/telemetry?token={ab.VIEWER}", "http://evil.example"))
    return out


def _ws(url: str, origin: str | None = None, subprotocols: list[str] | None = None,
        send: Callable[[Any], None] | None = None) -> int:  # fmt: skip
    """Open a websocket: 101 (and `send(ws)`), or the status of the refused handshake."""
    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect

    try:
        with connect(url.replace("http", "ws", 1), origin=origin, open_timeout=30,
                     subprotocols=subprotocols) as ws:  # fmt: skip
            if send is not None:
                send(ws)
            return 101
    except InvalidStatus as exc:
        return exc.response.status_code


def websocket_frames(c: Ctx) -> list[int]:
    """Issue 10: binary, deep, long and undecodable frames on the telemetry websocket: each
    gets an error reply and the socket stays."""
    errors = []

    def send(ws: Any) -> None:
        json.loads(ws.recv(timeout=30))  # hello
        for frame in (b"\x00\xff", "[" * 3000 + "]" * 3000, '{"type": "' + "a" * 100_000 + '"}'):
            ws.send(frame)
            while (msg := json.loads(ws.recv(timeout=30)))["type"] != "error":
                pass
            errors.append(msg)

    status = _ws(f"{c.base}/ws/telemetry?token={ab.VIEWER}", send=send)
    return [status, 200 if len(errors) == 3 else 599]


def views_without_a_token(c: Ctx) -> list[int]:
    """Issue 17.11: both 3D views' websockets without a token, with a wrong one, with one."""
    if c.viewer_port is None:
        return []
    import viser

    proto = [f"viser-v{viser.__version__}"]
    r = c.viewer.post("/api/replay/views", json={"session": c.sid})
    out = [r.status_code]
    ports = [c.viewer_port] + ([int(r.json()["url"].rsplit(":", 1)[1])] if r.is_success else [])
    for port in ports:
        base, origin = f"http://127.0.0.1:{port}/", f"http://127.0.0.1:{port}"
        for query in ("", "?token=guess", f"?token={ab.VIEWER}"):
            out.append(_ws(base + query, origin, proto))
    if r.is_success:
        out.append(c.viewer.delete(f"/api/replay/views/{r.json()['id']}").status_code)
    return out


def replay_abuse(c: Ctx) -> list[int]:
    """Issue 17.1: two viewer replays at 10x, 100 Hz, read slowly for 5 s, and a third."""
    got = ab.abuse_replay(c.base, c.sid, 5.0)
    return [*got["status"], got["third"]]


def export_abuse(c: Ctx) -> list[int]:
    """Issue 17.3: 3 Parquet and 3 CSV exports at once, again and again for 5 s, and an
    absurd segment (17.11)."""
    got = ab.abuse_exports(c.base, c.sid, 3, 5.0)
    codes = [k for k, n in got["status"].items() for _ in range(n)]
    seg = c.viewer.get(f"/api/sessions/{c.sid}/export", params={"segment": "1e20"})
    return [*codes, seg.status_code]


def campaign_abuse(c: Ctx) -> list[int]:
    """Issue 17.10: a pilot plans 600,000 runs, three times."""
    body = {"name": "pool", "seeds": 100_000, "id": "hostile"}
    return [c.pilot.post("/api/campaigns", json=body).status_code for _ in range(3)]


def command_semantics(c: Ctx) -> list[int]:
    """Issue 17.4 and 17.5: a 4000-step step while paused, a compare that cannot carry a
    pending `1/(t-2)`, then running again."""
    out = [c.pilot.post("/api/pause").status_code]
    out.append(c.pilot.post("/api/step", json={"steps": 4000}).status_code)
    # due in 1.5 s (t_on is from now): compare restarts at t = 0 with t = 2 in its window
    pole = {"kind": "time_function", "axis": "Z", "expression": "1/(t-2)", "t_on": 1.5,
            "id": "pole"}  # fmt: skip
    out.append(c.pilot.post("/api/disturbances", json=pole).status_code)
    out.append(c.pilot.put("/api/compare", json={"enabled": True}).status_code)
    out.append(c.pilot.delete("/api/disturbances/pole").status_code)
    out.append(c.pilot.post("/api/start").status_code)
    return out


def seek_flood(c: Ctx) -> list[int]:
    """Issue 17.7: one viewer holds the replay views and seeks 400 times."""
    out, ids = [], []
    for _ in range(3):
        r = c.viewer.post("/api/replay/views", json={"session": c.sid})
        out.append(r.status_code)
        if r.is_success:
            ids.append(r.json()["id"])
    for i in range(400):
        if ids:
            r = c.viewer.put(f"/api/replay/views/{ids[0]}", json={"position": i % 50})
            out.append(r.status_code)
    for vid in ids:
        out.append(c.viewer.delete(f"/api/replay/views/{vid}").status_code)
    return out


def concurrent_restarts(c: Ctx) -> list[int]:
    """Issue 17.11: four `POST /api/engine/restart` at once (one physics process after)."""
    with ThreadPoolExecutor(4) as pool:
        out = list(pool.map(lambda _: c.admin.post("/api/engine/restart").status_code, range(4)))
    c.retake()
    alive = [p for p in descendants(c.proc.pid) if _is_physics(p)]
    return [*out, 200 if len(alive) == 1 else 599]


def _is_physics(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        cmd = Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return False
    return state != "Z" and b"forkserver" not in cmd


def kill_9(c: Ctx) -> list[int]:
    """Fault: SIGKILL of the physics process; the supervisor restarts it."""
    os.kill(c.physics_pid(), signal.SIGKILL)
    return [_until_healthy(c)]


def sigstop(c: Ctx) -> list[int]:
    """Fault: the physics process stopped (SIGSTOP) for 3 s, then continued."""
    pid = c.physics_pid()
    os.kill(pid, signal.SIGSTOP)
    time.sleep(3.0)
    stalled = c.viewer.get("/healthz").status_code  # 503 while stalled
    os.kill(pid, signal.SIGCONT)
    return [stalled, _until_healthy(c)]


def _until_healthy(c: Ctx, timeout: float = 60.0) -> int:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            if (code := c.viewer.get("/healthz").status_code) == 200:
                c.retake()
                return code
        except httpx.HTTPError:
            pass
        time.sleep(0.25)
    return code


ATTACKS: list[tuple[str, Callable[[Ctx], list[int]]]] = [
    ("killer disturbances (10, 17.2)", killer_disturbances),
    ("a flood of disturbances (10)", disturbance_flood),
    ("bad bodies, 100 MB (10)", bad_bodies),
    ("foreign Host / Origin (10, 17.11)", host_and_origin),
    ("bad websocket frames (10)", websocket_frames),
    ("3D views without a token (17.11)", views_without_a_token),
    ("replay 10x read slowly (17.1)", replay_abuse),
    ("parallel exports, segment=1e20 (17.3, 17.11)", export_abuse),
    ("600,000-run campaign (17.10)", campaign_abuse),
    ("long step, compare with a pole (17.4, 17.5)", command_semantics),
    ("replay view seek flood (17.7)", seek_flood),
    ("4 concurrent restarts (17.11)", concurrent_restarts),
    ("kill -9 physics (fault)", kill_9),
    ("SIGSTOP physics 3 s (fault)", sigstop),
]


def schemathesis_row(base: str, examples: int) -> tuple[str, ...]:
    """schemathesis `--checks all` over the OpenAPI document, as an admin (every route)."""
    exe = shutil.which("schemathesis", path=str(Path(sys.executable).parent))
    if exe is None:
        return ("schemathesis --checks all", "-", "not installed", "-", "-", "-")
    probe = Probe(base)
    probe.start()
    cmd = [exe, "run", f"{base}/api/openapi.json", "--checks", "all", "--max-examples",
           str(examples), "-H", f"Authorization: Bearer {ab.ADMIN}", "--no-color",
           "--wait-for-schema", "120", "--request-timeout", "30"]  # fmt: skip
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=3600)
    worst = probe.stop()
    text = run.stdout + run.stderr
    Path(tempfile.gettempdir(), "uvms-hostile-schemathesis.txt").write_text(text)
    cases = re.findall(r"(\d+) (?:generated|test cases)", text)
    failures = sorted(set(re.findall(r"^\s*(?:[-•]|\d+\.)\s*([A-Z][A-Za-z ]+?)\s*$", text, re.M)))
    errors500 = len(re.findall(r"\b500\b", text))
    summary = "; ".join(line.strip() for line in text.splitlines()[-6:] if line.strip())
    return ("schemathesis --checks all", cases[-1] if cases else "?",
            f"exit {run.returncode}: {summary[:160]}" + (f" ({', '.join(failures)})"
            if failures else ""), str(errors500), "", f"{1e3 * worst:.0f} ms")  # fmt: skip


def alive_after(base: str, timeout: float = 30.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            if httpx.get(f"{base}/healthz", timeout=10).status_code == 200:
                return True
        except httpx.HTTPError:
            pass
        time.sleep(0.25)
    return False


def read_only_folder(tmp: Path) -> tuple[str, ...]:
    """Fault (17.9): a server started on a read-only recordings folder, recording off and on."""
    ro = tmp / "read-only"
    ro.mkdir()
    ro.chmod(0o555)
    rows = []
    for record in ("0", "1"):
        env = {**ab.server_env(ro, tmp / "campaigns"), "UVMS_RECORD": record}
        try:
            with running(env, free_port(), start_s=300) as (_, base):
                code = httpx.get(f"{base}/api/recording", headers=ab.auth(ab.VIEWER)).status_code
                rows.append(f"UVMS_RECORD={record}: up, /api/recording {code}")
        except Exception as exc:  # did not start: the row says so
            rows.append(f"UVMS_RECORD={record}: DID NOT START ({exc})")
    ok = all("up" in r for r in rows)
    return ("read-only recordings folder (17.9)", "2 starts", "; ".join(rows), "0",
            "yes" if ok else "NO", "")  # fmt: skip


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--examples", type=int, default=20, help="schemathesis cases per operation")
    p.add_argument("--skip-schemathesis", action="store_true")
    p.add_argument("--flood", type=int, default=10_000, help="disturbances the flood sends")
    p.add_argument("--only-schemathesis", action="store_true", help="no other attack")
    args = p.parse_args()
    FLOOD[0] = args.flood
    rows: list[tuple[str, ...]] = []
    with tempfile.TemporaryDirectory(prefix="uvms-hostile-") as tmp_s:
        tmp = Path(tmp_s)
        sid = ab.generate_session(tmp / "recordings", 60.0)
        env = {**ab.server_env(tmp / "recordings", tmp / "campaigns"), "UVMS_RECORD": "1",
               "UVMS_VIEWER_PORT": str(free_port()), "UVMS_REPLAY_VIEWS": "2"}  # fmt: skip
        with running(env, free_port(), start_s=300) as (proc, base):
            c = Ctx(base, proc, sid)
            c.pilot.post("/api/start")
            for name, attack in [] if args.only_schemathesis else ATTACKS:
                probe = Probe(base)
                probe.start()
                try:
                    codes = attack(c)
                    note = ""
                except Exception as exc:  # the attack itself broke: say so, go on
                    codes, note = [], f" raised {type(exc).__name__}: {str(exc)[:80]}"
                worst = probe.stop()
                alive = alive_after(base)
                hist = ", ".join(f"{k}×{n}" for k, n in sorted(Counter(codes).items()))
                rows.append((name, str(len(codes)), hist + note, str(codes.count(500)),
                             "yes" if alive else "NO", f"{1e3 * worst:.0f} ms"))  # fmt: skip
                print(f"  {rows[-1]}", flush=True)
                if not alive:
                    break
            c.close()
            if not args.skip_schemathesis:
                rows.append(schemathesis_row(base, args.examples))
                rows[-1] = (*rows[-1][:4], "yes" if alive_after(base) else "NO", rows[-1][5])
                print(f"  {rows[-1]}", flush=True)
        if not args.only_schemathesis:
            rows.append(read_only_folder(tmp))
    print()
    print("| attack | requests | result (statuses) | 500s | server alive after | /healthz max |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        print("| " + " | ".join(r) + " |")
    print(f"\n{os.cpu_count()} CPUs; latencies meaningful on an idle machine only")
    bad = [r for r in rows if r[4] == "NO" or r[3] not in ("0", "")]
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
