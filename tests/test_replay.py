"""Replay: the recorded frames in order, with the events where they happened, released on a
timeline paced at the requested speed (checked with a fake clock: tests never time the wall)."""

from __future__ import annotations

import asyncio
import json

import numpy as np
import pytest
from fastapi.testclient import TestClient
from waiting import wait_for

from backend.app import create_app
from backend.recording.export import Selection
from backend.recording.replay import frames, paced
from backend.recording.schema import SIGNALS
from backend.recording.store import Store
from backend.recording.synthetic import write_segment
from backend.recording.writer import Recorder
from backend.settings import Settings


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    root = tmp_path_factory.mktemp("replay")
    rec = Recorder(root)
    rec.start_session(name="to replay")
    write_segment(rec, 1.0, markers=[(0.505, "half")], nonfinite=False)
    write_segment(rec, 0.5, compare=True, reason="reset", nonfinite=False)
    rec.close()
    return root


def test_frames_are_in_order_decimated_and_laid_end_to_end(root):
    with Store(root) as st:
        items = list(frames(st, Selection(st.resolve("latest")), rate_hz=50.0))
    tele = [(p, m) for p, m in items if m["type"] == "telemetry"]
    timeline = [p for p, _ in items]
    assert timeline == sorted(timeline)
    seg0 = [m for _, m in tele if m["segment"] == 0]
    seg1 = [m for _, m in tele if m["segment"] == 1]
    assert len(seg0) == 50 and len(seg1) == 25  # 100 Hz rows kept at 50 Hz
    np.testing.assert_allclose(np.diff([m["sim_time"] for m in seg0]), 0.02)
    assert [p["label"] for p in seg1[0]["plants"]] == ["pid", "asmc", "ndo-asmc"]
    assert tele[50][0] == pytest.approx(0.99)  # segment 1 starts where segment 0 ended
    first = seg0[1]["plants"][0]
    assert list(first["channels"]) == list(SIGNALS) and first["channels"]["t_s"] == 0.02
    marker = next(m for _, m in items if m["type"] == "event" and m["kind"] == "marker")
    assert marker["summary"] == "half"
    after = items[[m for _, m in items].index(marker) + 1][1]
    assert after["sim_time"] >= 0.505  # the marker comes just before the frame that follows


def test_paced_releases_each_message_when_the_timeline_reaches_it_at_speed():
    now = [100.0]
    waits: list[float] = []

    async def sleep(s: float) -> None:
        waits.append(s)
        now[0] += s

    items = [(0.0, {"n": 0}), (1.0, {"n": 1}), (1.0, {"n": 2}), (3.0, {"n": 3})]

    async def run() -> list[tuple[float, int]]:
        return [(now[0], m["n"]) async for m in paced(iter(items), 4.0, lambda: now[0], sleep)]

    got = asyncio.run(run())
    assert got == [(100.0, 0), (100.25, 1), (100.25, 2), (100.75, 3)]
    assert waits == pytest.approx([0.25, 0.5])
    with pytest.raises(ValueError, match="speed"):
        asyncio.run(anext(paced(iter(items), 20.0)))


def test_the_replay_endpoint_streams_the_session(root):
    app = create_app(Settings(viewer_port=0, start_paused=True, recordings_dir=str(root),
                              record=False))  # fmt: skip
    with TestClient(app) as client:
        r = client.get("/api/sessions/latest/replay", params={"speed": 10, "rate": 10})
        assert r.status_code == 200 and r.headers["content-type"] == "application/x-ndjson"
        lines = [json.loads(x) for x in r.text.splitlines()]
        assert lines[0]["type"] == "hello" and lines[-1] == {"type": "end", "skipped": 0}
        tele = [m for m in lines if m["type"] == "telemetry"]
        assert [m["seq"] for m in tele] == list(range(1, len(tele) + 1)) and len(tele) == 15
        assert any(m["type"] == "event" and m["summary"] == "half" for m in lines)
        bad = client.get("/api/sessions/latest/replay", params={"speed": 50})
        assert bad.status_code == 422 and "speed" in bad.json()["message"]
        assert client.get("/api/sessions/nope/replay").status_code == 404


def test_the_client_reads_a_replay_from_a_live_server(tmp_path):
    from test_client import start_server, stop_server

    proc, c, _ = start_server(tmp_path)
    try:
        c.set_time_scale(4.0)
        c.start()
        c.wait_sim_time(1.0)
        c.pause()  # the marker's sim time is the session's when it arrives: pinned, not raced
        mark = c.marker("mark")
        assert mark["sim_time"] >= 1.0, mark
        t_to = round(mark["sim_time"] + 0.9, 2)
        c.start()
        c.wait_sim_time(t_to + 0.1)
        c.pause()
        sid = c.recording()["session"]

        def stored_until() -> float:  # the last stored row's time (its chunk is on disk)
            d = c.request("GET", f"/api/sessions/{sid}")
            return max((g["t_last"] or 0.0 for g in d["segment_list"]), default=0.0)

        wait_for(lambda: stored_until() >= t_to)  # rows reach disk within a flush
        msgs = list(c.replay(sid, speed=10.0, rate=20.0, t_to=t_to))
        assert msgs[0]["type"] == "hello" and msgs[-1]["type"] == "end"
        t = [m["sim_time"] for m in msgs if m["type"] == "telemetry"]
        assert t[0] == 0.0 and t == sorted(t) and t_to - 0.05 <= t[-1] <= t_to
        events = [m for m in msgs if m["type"] == "event"]
        assert any(m["summary"] == "mark" for m in events), (events, c.recording())
    finally:
        stop_server(proc)


def test_a_segment_index_beyond_what_the_store_holds_is_a_422_not_a_500(root):
    """Issue 17.11: `segment=1e20` was a 500 and a reset connection (SQLite's integer)."""
    app = create_app(Settings(viewer_port=0, start_paused=True, recordings_dir=str(root),
                              record=False))  # fmt: skip
    with TestClient(app) as client:
        for path, extra in (("export", {"format": "csv"}), ("replay", {})):
            for seg in ("1e20", str(2**63)):
                r = client.get(f"/api/sessions/latest/{path}", params={"segment": seg, **extra})
                assert r.status_code == 422 and "segment" in r.json()["message"], r.text
        ok = client.get("/api/sessions/latest/export", params={"format": "csv", "segment": 1})
        assert ok.status_code == 200 and ok.text.count("\n") == 1 + 3 * 50
