"""Recording on a real server (`uvms serve` in a child process): on by default, 100 Hz rows of
the physics process, commands and markers as events, a reset as a new segment, the REST
session routes, and a server killed with SIGKILL restarting with its session readable and at
most a second missing."""

from __future__ import annotations

import io
import signal
import time

import numpy as np
import pandas as pd
import psutil
import pytest
from test_client import start_server, stop_server

from backend.client import ConsoleError


@pytest.fixture(scope="module")
def recorded_server(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("recsrv")
    proc, c, _ = start_server(tmp)
    yield c, tmp
    stop_server(proc)


def test_a_live_session_is_recorded_with_its_events_markers_and_segments(recorded_server):
    c, tmp = recorded_server
    status = c.recording()
    assert status["enabled"] is True and status["session"]
    sid = status["session"]
    c.set_time_scale(2.0)
    c.start()
    t0 = c.state()["sim_time"]
    c.wait_sim_time(t0 + 1.0)
    c.marker("before the reset")
    with pytest.raises(ConsoleError):
        c.set_setpoints(depth=1000.0)  # rejected: recorded as such
    switched = c.set_controller("depth", "asmc")["applied_at_sim_time"]
    c.wait_sim_time(switched + 0.1)  # some rows under ASMC before the reset
    c.reset()
    c.wait_sim_time(0.8)
    c.marker("after the reset")
    # rows reach disk within a flush (0.25 s of wall time): read until the 0.7 s row is there
    for _ in range(50):
        df = pd.read_csv(c.export("latest", "csv", tmp / "live.csv"))
        ev = pd.read_csv(c.export("latest", "events", tmp / "live.events.csv"))
        seg1 = df[df["segment"] == 1]
        if len(seg1) and seg1["t_s"].iloc[-1] >= 0.7 and (ev["kind"] == "marker").sum() >= 2:
            break
        time.sleep(0.2)
    assert set(df["segment"]) == {0, 1}
    for _, part in df.groupby("segment"):
        t = part["t_s"].to_numpy()
        np.testing.assert_allclose(np.diff(t), 0.01, atol=1e-9)  # every control tick
    seg1 = df[df["segment"] == 1]
    assert seg1["t_s"].iloc[0] == 0.0 and seg1["t_s"].iloc[-1] >= 0.7
    notes = ev[ev["kind"] == "marker"]["summary"].tolist()
    assert notes == ["before the reset", "after the reset"]
    text = ev["kind"] + ": " + ev["summary"]
    seg0_events = " ".join(text[ev["segment"] == 0])
    assert "command: reset" in seg0_events  # in the segment it ended
    events = " ".join(text)
    assert "rejected: setpoints" in events and "controller" in events
    assert set(df[df["segment"] == 0]["depth_mode"]) == {"ndo-asmc", "asmc"}
    info = c.request("GET", f"/api/sessions/{sid}")
    segs = info["segment_list"]
    assert [s["reason"] for s in segs] == ["start", "reset"]
    assert segs[0]["meta"]["scenario"] == "pool-depth" and segs[0]["meta"]["seed"] == 7
    assert "k1" in segs[0]["meta"]["gains"]["depth"]
    assert info["version"].startswith("uvms-console ") and info["status"] == "recording"
    # rename, notes, list with filters, and no delete while it is recorded
    c.request("PATCH", f"/api/sessions/{sid}", {"name": "dive 1", "notes": "jets off"})
    (listed,) = c.sessions(controller="asmc")
    assert listed["name"] == "dive 1" and listed["notes"] == "jets off"
    assert c.sessions(scenario="sea") == []
    with pytest.raises(ConsoleError, match=r"409 conflict: session: .* being recorded"):
        c.request("DELETE", f"/api/sessions/{sid}")
    with pytest.raises(ConsoleError, match="422"):
        c.export("latest", "xlsx", tmp / "x.xlsx")  # type: ignore[arg-type]


def test_recording_switches_off_and_on_and_a_finished_session_is_deleted_in_two_steps(
    recorded_server,
):
    c, _ = recorded_server
    first = c.recording()["session"]
    off = c.set_recording(False)
    assert off["enabled"] is False
    with pytest.raises(ConsoleError, match="409 conflict: recording: off"):
        c.marker("nobody listens")
    on = c.set_recording(True, name="second")
    assert on["enabled"] is True and on["session"] != first
    ask = c.request("DELETE", f"/api/sessions/{first}")
    assert ask["deleted"] is False and ask["confirm"]
    with pytest.raises(ConsoleError, match="not a valid token"):
        c.request("DELETE", f"/api/sessions/{first}", query={"confirm": "guess"})
    done = c.request("DELETE", f"/api/sessions/{first}", query={"confirm": ask["confirm"]})
    assert done == {"deleted": True, "session": first}
    assert [s["id"] for s in c.sessions()] == [on["session"]]


def test_a_server_killed_with_sigkill_restarts_with_its_session_readable(tmp_path):
    proc, c, _ = start_server(tmp_path)
    try:
        sid = c.recording()["session"]
        c.set_time_scale(1.0)
        c.start()
        c.wait_sim_time(2.5)
        t_kill = c.health()["sim_time"]
        children = psutil.Process(proc.pid).children(recursive=True)  # the physics process, ...
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    finally:
        proc.kill()
    _, alive = psutil.wait_procs(children, timeout=30)  # they notice their parent is gone
    assert not alive, f"still running after the server was killed: {alive}"
    proc2, c2, _ = start_server(tmp_path)
    try:
        old = next(s for s in c2.sessions() if s["id"] == sid)
        assert old["status"] == "cut_short"
        data = c2._raw("GET", f"/api/sessions/{sid}/export", query={"format": "csv"})
        df = pd.read_csv(io.BytesIO(data))
        lost = t_kill - df["t_s"].iloc[-1]
        print(f"SIGKILL at sim time {t_kill:.3f} s: {lost:.3f} s lost")
        assert lost <= 1.0, f"lost {lost:.2f} s"
        assert df["t_s"].iloc[0] == 0.0  # recorded from the server's start
        np.testing.assert_allclose(np.diff(df["t_s"]), 0.01, atol=1e-9)
        assert c2.recording()["session"] != sid  # the new run records a new session
    finally:
        stop_server(proc2)
