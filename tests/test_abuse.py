"""Issue 17.1, 17.3, 17.10 on a real server: while a viewer replays at 10x, exports in
parallel, and a pilot plans a 600,000-run campaign, `/healthz` answers, the pilot's heartbeats
are answered (it keeps the lease), and each abusive request is bounded, capped or stopped.
The short version of `benchmarks/bench_abuse.py`, which prints the figures (real-time factor,
latencies); the bounds here are liveness bounds for a loaded machine, not speed claims."""

from __future__ import annotations

import signal
import socket
import sys
from pathlib import Path

import httpx
import pytest
from waiting import wait_for

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

import bench_abuse as ab  # noqa: E402
from server import descendants, free_port, running  # noqa: E402

LIVE_S = 5.0  # the most /healthz or a heartbeat may take here (a loaded 2-core machine)


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("abuse")
    sid = ab.generate_session(tmp / "recordings", 60.0)
    with running(ab.server_env(tmp / "recordings", tmp / "campaigns"), free_port()) as (p, base):
        yield p, base, sid, ab.Pilot(base)


def assert_live(probe: ab.Probe, pilot: ab.Pilot) -> None:
    assert probe.healthz and max(probe.healthz) < LIVE_S, probe.healthz
    assert probe.beat_failures == 0 and max(probe.beats) < LIVE_S, probe.beats
    assert pilot.holds()
    assert len(probe.sim) >= 2 and probe.sim[-1][1] > probe.sim[0][1]  # the session runs


def test_a_replay_that_falls_behind_leaves_the_server_live_and_is_capped(server):
    _, base, sid, pilot = server
    probe, got = ab.run_abuse(base, pilot, "replay", sid, 4.0, 0)
    assert_live(probe, pilot)
    assert got["status"] == [200, 200] and got["third"] == 429  # a viewer's 2 at once
    hello = httpx.Response(200, content=got["hello"]).json()
    assert hello["rate_hz"] == 20.0 and hello["rate_asked_hz"] == 100.0  # 200 frames/s at 10x
    # the clients went: their slots are free again
    url = f"{base}/api/sessions/{sid}/replay"

    def both_free() -> bool:
        with (
            httpx.Client(timeout=30) as c,
            c.stream("GET", url, headers=ab.auth(ab.VIEWER)) as a,
            c.stream("GET", url, headers=ab.auth(ab.VIEWER)) as b,
        ):
            return a.status_code == b.status_code == 200

    wait_for(both_free, timeout=15.0, every=0.5)


def test_parallel_exports_are_capped_and_the_server_stays_live(server):
    _, base, sid, pilot = server
    probe, got = ab.run_abuse(base, pilot, "exports", sid, 3.0, 3)
    assert_live(probe, pilot)
    assert got["status"].get(200, 0) >= 1 and got["status"].get(429, 0) >= 1, got
    assert set(got["status"]) <= {200, 429}, got
    r = httpx.get(f"{base}/api/sessions/{sid}/export", params={"format": "csv", "segment": "1e20"},
                  headers=ab.auth(ab.VIEWER), timeout=30)  # fmt: skip
    assert r.status_code == 422 and "segment" in r.json()["message"]


def test_an_export_stops_when_its_client_goes(server):
    proc, base, sid, _ = server
    before = set(descendants(proc.pid))
    url = f"{base}/api/sessions/{sid}/export"
    host, port = base.removeprefix("http://").split(":")
    sock = socket.create_connection((host, int(port)), timeout=30)
    sock.sendall(f"GET /api/sessions/{sid}/export?format=csv HTTP/1.1\r\nHost: {host}\r\n"
                 f"Authorization: Bearer {ab.VIEWER}\r\n\r\n".encode())  # fmt: skip
    worker = wait_for(lambda: set(descendants(proc.pid)) - before, timeout=30.0, every=0.01)
    sock.close()  # the client goes while its export is being made
    wait_for(lambda: not (worker & set(descendants(proc.pid))), timeout=5.0, every=0.05)
    # and its slot is free: the viewer's one export at a time can be asked for again
    r = httpx.get(url, params={"format": "parquet"}, headers=ab.auth(ab.VIEWER), timeout=120)
    assert r.status_code == 200 and r.content[:4] == b"PAR1"


def test_a_huge_campaign_is_refused_at_once_and_the_server_stays_live(server):
    _, base, _, pilot = server
    probe, got = ab.run_abuse(base, pilot, "campaign", "", 3.0, 0)
    assert_live(probe, pilot)
    assert set(got["status"]) == {403} and got["slowest_answer_s"] < 30.0, got


def test_sigterm_stops_a_server_that_streams_a_replay(server):
    """Last in the module: the server is stopped."""
    proc, base, sid, _ = server
    with httpx.Client(timeout=30) as c:
        url = f"{base}/api/sessions/{sid}/replay"
        with c.stream("GET", url, params={"speed": 0.1}, headers=ab.auth(ab.VIEWER)) as r:
            assert r.status_code == 200
            next(r.iter_lines())
            proc.send_signal(signal.SIGTERM)
            # the stream lasts 600 s; the server gives it GRACEFUL_S, then stops
            proc.wait(timeout=60)
    assert proc.returncode is not None
