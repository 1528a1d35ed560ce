"""A recorded session carries how it was made, however it was started, and its MCAP log times
are the wall clock's (issue 23.2, 23.3): on a real server with the Foxglove live server on (it
takes the physics process's rows before any recording does), recording switched off and on
again late in sim time, as the page's REC switch does."""

from __future__ import annotations

import json
import socket
import time

import pyarrow.parquet as pq
import pytest
from scipy.io import loadmat
from test_client import start_server, stop_server

from backend.physics import MAX_BEHIND_S


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def late_session(tmp_path_factory):
    """(console, tmp dir, session id, wall time recording was switched on, sim time then)."""
    tmp = tmp_path_factory.mktemp("meta")
    proc, c, _ = start_server(tmp, UVMS_FOXGLOVE_PORT=str(_free_port()))
    try:
        c.set_time_scale(4.0)
        c.start()
        c.set_recording(False)
        c.wait_sim_time(8.0)  # recording starts late in sim time
        wall_on = time.time()
        on = c.set_recording(True, name="from the REC switch")
        sim_on = c.state()["sim_time"]
        c.set_time_scale(1.0)
        c.marker("late marker")
        c.wait_sim_time(sim_on + 1.5)
        yield c, tmp, on["session"], wall_on, sim_on
    finally:
        stop_server(proc)


def _check_meta(meta: dict) -> None:
    assert meta["scenario"] == "pool-depth" and meta["seed"] == 7
    assert "k1" in meta["gains"]["depth"] and meta["parameters"]
    assert meta["scenario_config"]["simulation"]["rate_hz"] == meta["physics_hz"]


def test_a_session_switched_on_from_the_page_carries_scenario_seed_gains_and_version(
    late_session,
):
    c, tmp, sid, _, _ = late_session
    info = c.request("GET", f"/api/sessions/{sid}")
    assert info["scenarios"] == ["pool-depth"]
    assert info["version"].startswith("uvms-console ")
    _check_meta(info["meta"])
    segs = info["segment_list"]
    assert segs and all(s["scenario"] == "pool-depth" for s in segs)
    _check_meta(segs[0]["meta"])
    (listed,) = [s for s in c.sessions() if s["id"] == sid]
    assert listed["scenarios"] == ["pool-depth"] and listed["meta"]["seed"] == 7
    # and in every export that carries metadata
    kv = pq.read_schema(c.export(sid, "parquet", tmp / "s.parquet")).metadata
    _check_meta(json.loads(kv[b"uvms.session"])["meta"])
    _check_meta(json.loads(kv[b"uvms.segments"])[0]["meta"])
    m = loadmat(c.export(sid, "mat", tmp / "s.mat"), squeeze_me=True)
    _check_meta(json.loads(str(m["metadata"]["session"].item()))["meta"])
    from mcap.reader import make_reader

    with open(c.export(sid, "mcap", tmp / "s.mcap"), "rb") as f:
        records = {r.name: r.metadata for r in make_reader(f).iter_metadata()}
    _check_meta(json.loads(records["uvms.session"]["meta"]))
    _check_meta(json.loads(records["uvms.segment.0"]["meta"]))


def test_mcap_log_times_are_the_wall_time_each_sample_was_taken(late_session):
    from mcap.reader import make_reader

    c, tmp, sid, wall_on, sim_on = late_session
    assert sim_on > 7.0
    path = c.export(sid, "mcap", tmp / "t.mcap")
    wall_export = time.time()
    depth: list[tuple[float, float]] = []
    markers: list[float] = []
    with open(path, "rb") as f:
        for _, channel, msg in make_reader(f).iter_messages():
            if channel.topic == "/vehicle/depth":
                depth.append((msg.log_time / 1e9, json.loads(msg.data)["t_s"]))
            elif channel.topic == "/markers":
                markers.append(msg.log_time / 1e9)
    assert depth and markers
    first_log, first_t = depth[0]
    assert first_t >= sim_on - 0.5  # the session starts late in sim time ...
    # ... and its first sample was taken when recording was switched on (not t_s later)
    # (a sample is stamped when its step was due: a loop behind real time on a loaded host runs
    # due steps late, up to MAX_BEHIND_S before it re-anchors its clock)
    early = MAX_BEHIND_S + 0.5
    assert wall_on - early < first_log < wall_on + 1.5, (first_log - wall_on, first_t)
    assert all(log <= wall_export for log, _ in depth)
    # at 1x a second of sim time takes a second of wall time between the stamps, or more
    # when the loop fell behind and re-anchored its clock (a loaded host): never less
    (log_a, t_a), (log_b, t_b) = depth[len(depth) // 2], depth[-1]
    assert (t_b - t_a) - 0.2 < log_b - log_a <= wall_export - wall_on, (log_b - log_a, t_b - t_a)
    assert wall_on - 0.5 < markers[0] < wall_export
