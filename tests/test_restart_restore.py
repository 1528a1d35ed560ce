"""A physics process killed with SIGKILL mid-run comes back where it was: the supervisor's
restart continues from the newest snapshot (vehicle, arm, thrusters, controllers, observers,
references, estimator, sensors and disturbances with their generators, sim time), the
recording goes on from the snapshot's sim time (no segment from 0.0), the event log says how
much sim time was lost, and concurrent restart requests leave one physics process."""

from __future__ import annotations

import dataclasses
import os
import re
import signal
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import psutil
import pytest
from fastapi.testclient import TestClient
from waiting import wait_for

from backend import physics
from backend.app import create_app
from backend.commands import SetpointsBody
from backend.messages import Command
from backend.physics import Core
from backend.settings import Settings
from sim.uvms.simulation import RECORD_COLUMNS


class Capture:
    """A recording sink: the segments (reason, rows) as the engine dispatches them; rows are
    {label: record row} per control tick."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.segments: list[tuple[str, list[dict[str, np.ndarray]]]] = [("before", [])]

    def on_segment(self, scenario, labels, compare, reason, meta) -> None:
        with self.lock:
            self.segments.append((reason, []))

    def on_rows(self, rows) -> None:
        with self.lock:
            self.segments[-1][1].append({label: np.array(row) for label, _, row in rows})

    def on_event(self, *args) -> None:
        pass

    def last(self) -> tuple[str, list[dict[str, np.ndarray]]]:
        with self.lock:
            reason, rows = self.segments[-1]
            return reason, list(rows)


def _last_reported(message: str) -> float:
    """Where the killed process was, from the restart's event: the newest sim time it reported
    (its status or rows). A snapshot rides on a status report, the rows go every
    `RECORD_SHIP_S`, so the restored instant may be past the last row received. The message
    gives it to the millisecond (the physics step): compare with half a step's slack."""
    m = re.search(r"the process last reported t = ([\d.]+) s", message)
    assert m, message
    return float(m.group(1))


def _t(rows: list[dict[str, np.ndarray]]) -> float:
    return float(next(iter(rows[-1].values()))[0]) if rows else -1.0


def _by_time(rows: list[dict[str, np.ndarray]]) -> dict[int, dict[str, np.ndarray]]:
    return {round(float(next(iter(r.values()))[0]) * 1e6): r for r in rows}


@pytest.mark.parametrize("compare", [False, True], ids=["single", "compare"])
def test_kill_9_mid_run_continues_from_the_last_snapshot(compare):
    app = create_app(Settings(viewer_port=0, start_paused=True, stall_s=1.0))
    with TestClient(app) as c:
        engine = app.state.engine
        cap = Capture()
        engine.sinks.append(cap)
        if compare:
            assert c.put("/api/compare", json={"enabled": True}).status_code == 200
        depth = c.get("/api/setpoints").json()["depth"] + 1.5
        assert c.put("/api/setpoints", json={"depth": depth, "heading_deg": 20}).status_code == 200
        k1 = c.get("/api/controllers").json()["channels"]["depth"]["gains"]["k1"]
        r = c.put("/api/controllers/depth/gains", json={"k1": k1 * 1.3})
        assert r.status_code == 200, r.text
        push = {"kind": "step", "axis": "Z", "magnitude": 30.0, "t_on": 0.0}
        r = c.post("/api/disturbances", json=push)
        assert r.status_code == 200, r.text
        added = r.json()["result"]["id"]
        assert c.post("/api/start").status_code == 200
        last_cmd = max(i for i, _ in engine._acked)
        # a snapshot 3 s in, taken after every command, and rows recorded after it
        snap = wait_for(
            lambda: (s := engine._snapshot) is not None and s.sim_time > 3.0
            and s.command_id >= last_cmd and s,
            timeout=60,
        )  # fmt: skip
        wait_for(lambda: _t(cap.last()[1]) > snap.sim_time + 0.3, timeout=30)
        os.kill(engine.pid, signal.SIGKILL)
        wait_for(lambda: engine.restarts == 1 and c.get("/healthz").status_code == 200)
        # the new process's first rows carry its segment start: wait until they have come
        wait_for(lambda: cap.segments and cap.segments[-1][0] == "restore", timeout=30)
        assert [reason for reason, _ in cap.segments[-2:]] == [
            "compare" if compare else "before",
            "restore",
        ]
        before = cap.segments[-2][1]
        t_before = _t(before)
        event = [e for e in c.get("/api/events").json()["events"]
                 if e["command"] == "physics_restart"][-1]  # fmt: skip
        t_last = _last_reported(event["message"])
        assert t_before <= t_last + 5e-4
        # sim time goes on: the new segment starts at the snapshot's time, within 1 s of
        # where the killed process was, never at 0
        wait_for(lambda: _t(cap.last()[1]) > t_last + 0.5, timeout=30)
        reason, rows = cap.last()
        t0 = float(next(iter(rows[0].values()))[0])
        assert t0 > 3.0 and t_last - 1.0 < t0 <= t_last + 5e-4
        assert reason == "restore" and len(cap.segments) == (3 if compare else 2)
        # and it continues the same run: the rows both processes recorded are the same numbers
        old, new = _by_time(before), _by_time(rows)
        common = sorted(set(old) & set(new))
        assert common, "no sim time recorded by both processes"
        labels = set(next(iter(old.values())))
        assert len(labels) == (3 if compare else 1)
        n = len(RECORD_COLUMNS)  # a row's signals; the wall time it was taken follows them
        for key in common:
            for label in labels:
                np.testing.assert_array_equal(new[key][label][:n], old[key][label][:n])
        # the operator's changes are all there
        assert c.get("/api/setpoints").json()["depth"] == pytest.approx(depth)
        gains = c.get("/api/controllers").json()["channels"]["depth"]["gains"]
        assert gains["k1"] == pytest.approx(k1 * 1.3)
        dist = {d["id"]: d for d in c.get("/api/disturbances").json()["disturbances"]}
        assert dist[added]["active"]
        assert c.get("/api/state").json()["compare"] is compare
        # the event log says what was lost: the sim time between the snapshot and the kill
        m = re.search(r"at sim time ([\d.]+) s; ([\d.]+) s of sim time lost", event["message"])
        assert m, event["message"]
        assert float(m.group(1)) == pytest.approx(t0, abs=1e-3)
        # (a newer snapshot than the one waited for may have come meanwhile: any up to the
        # kill counts) at least what the old segment recorded past the restored instant
        assert t_before - t0 - 1e-6 <= float(m.group(2)) < 1.0


def _physics_processes() -> list[psutil.Process]:
    """Live processes forked by this process's multiprocessing fork server (the physics
    processes: `backend.engine` starts them that way)."""
    me = psutil.Process()
    out = []
    for child in me.children():
        if "forkserver" in " ".join(child.cmdline()):
            out += [p for p in child.children() if p.status() != psutil.STATUS_ZOMBIE]
    return out


def test_concurrent_restart_requests_leave_one_physics_process():
    app = create_app(Settings(viewer_port=0, start_paused=True))
    with TestClient(app) as c:
        engine = app.state.engine
        others = {p.pid for p in _physics_processes()} - {engine.pid}  # other tests' apps
        with ThreadPoolExecutor(4) as pool:
            answers = list(pool.map(lambda _: c.post("/api/engine/restart"), range(4)))
        assert [r.status_code for r in answers] == [200] * 4
        assert all(r.json()["physics"] == "ok" for r in answers)
        # each restart killed and reaped the process before it: one is left, at once
        alive = {p.pid for p in _physics_processes()} - others
        assert len(alive) == 1 and alive == {engine.pid}
        assert sum(not r.json()["joined"] for r in answers) == engine.restarts >= 1
        assert c.get("/healthz").status_code == 200


def test_a_snapshot_that_does_not_restore_is_dropped_and_the_scenario_starts_again():
    app = create_app(Settings(viewer_port=0, start_paused=True, stall_s=1.0))
    with TestClient(app) as c:
        engine = app.state.engine
        wait_for(lambda: engine._snapshot is not None)
        engine._snapshot = dataclasses.replace(engine._snapshot, data=b"not a pickle")
        os.kill(engine.pid, signal.SIGKILL)
        wait_for(lambda: engine.restarts == 1 and c.get("/healthz").status_code == 200)

        def restart_events() -> list[dict]:  # logged once the new process runs, after the count
            return [e for e in c.get("/api/events").json()["events"]
                    if e["command"] == "physics_restart"]  # fmt: skip

        wait_for(restart_events)
        assert "could not be restored" in restart_events()[-1]["message"]
        assert c.get("/api/state").json()["sim_time"] == 0.0
        # and the next snapshot is good again
        wait_for(lambda: engine._snapshot is not None and engine._snapshot.data[:1] == b"\x80")


def test_the_loop_snapshots_every_second_soon_after_a_command_and_not_while_the_pipe_is_full(
    monkeypatch,
):
    core = Core("pool-depth", start_paused=True)

    class Out:
        def __init__(self) -> None:
            self.dropped, self.ok, self.sent = 0, True, []

        def put(self, msg) -> bool:
            if self.ok:
                self.sent.append(msg)
            return self.ok

    out = core.out = Out()
    clock = [100.0]
    monkeypatch.setattr(physics.time, "perf_counter", lambda: clock[0])

    def report(dt: float) -> int:
        clock[0] += dt
        core._report()
        return len([m for m in out.sent if m.snapshot is not None])

    assert report(0.0) == 1  # the first report has one
    assert report(0.5) == 1 and report(0.6) == 2  # then every second
    deadline = time.time() + 5.0
    assert core.apply(Command(7, "setpoints", SetpointsBody(depth=2.0), deadline)).ok
    assert report(0.1) == 2  # a command: soon after it, not at once
    assert report(0.15) == 3
    snap = out.sent[-1].snapshot
    assert snap.command_id == 7 and snap.disturbances == 0
    assert snap.load().plants[0][1].loop["hover"].depth_ref.target == 2.0
    out.ok = False
    report(1.0)  # the pipe is full: the report and its snapshot are dropped...
    out.ok = True
    assert report(0.05) == 3  # ...and it is not pickled again at every report
    assert report(0.2) == 4


def test_kill_9_with_a_pending_pole_disturbance_carried_into_compare():
    """Issue 17.5 with kill -9: `1/(t-2)` pending from t = 3 s; compare at t = 1.5 s goes on
    from the current state and carries the pending disturbance into every plant (issue 23.5;
    it used to restart at t = 0 with the pole in the window, and half-applied a 422); then
    SIGKILL of the physics process while the disturbance is still pending: the first restart
    succeeds, continues within 1 s of sim time of where the process was, says in the event
    log what became of the disturbance by its id, and the session runs on past t = 3 s with
    it acting (no second restart)."""
    app = create_app(Settings(viewer_port=0, start_paused=True, stall_s=1.0))
    with TestClient(app) as c:
        engine = app.state.engine
        cap = Capture()
        engine.sinks.append(cap)
        pole = {"kind": "time_function", "id": "pole", "expression": "1/(t-2)", "axis": "Z",
                "t_on": 3.0}  # fmt: skip
        r = c.post("/api/disturbances", json=pole)
        assert r.status_code == 200, r.text
        for steps in (1000, 500):
            assert c.post("/api/step", json={"steps": steps}).status_code == 200
        before = c.get("/api/state").json()
        r = c.put("/api/compare", json={"enabled": True})
        assert r.status_code == 200, r.text
        after = c.get("/api/state").json()
        assert after["compare"] is True and len(after["plants"]) == 3
        assert after["sim_time"] == before["sim_time"] == pytest.approx(1.5)
        dist = {d["id"]: d for d in c.get("/api/disturbances").json()["disturbances"]}
        assert "pole" in dist and not dist["pole"]["active"]  # pending, as before
        # run slowly (a quarter of real time): the kill comes while it is still pending
        assert c.put("/api/time-scale", json={"scale": 0.25}).status_code == 200
        assert c.post("/api/start").status_code == 200
        last_cmd = max(i for i, _ in engine._acked)
        snap = wait_for(
            lambda: (s := engine._snapshot) is not None and s.sim_time > 1.6
            and s.command_id >= last_cmd and s,
            timeout=60,
        )  # fmt: skip
        assert snap.disturbance_ids == ("pole",)
        wait_for(lambda: _t(cap.last()[1]) > snap.sim_time + 0.1, timeout=30)
        os.kill(engine.pid, signal.SIGKILL)
        wait_for(lambda: engine.restarts == 1 and c.get("/healthz").status_code == 200, 60)
        wait_for(lambda: cap.segments[-1][0] == "restore" and cap.last()[1], timeout=30)
        rows = cap.last()[1]
        t0 = float(next(iter(rows[0].values()))[0])
        event = [e for e in c.get("/api/events").json()["events"]
                 if e["command"] == "physics_restart"][-1]  # fmt: skip
        t_last = _last_reported(event["message"])
        assert t_last < 3.0  # the disturbance was pending when the process died
        assert t_last - 1.0 < t0 <= t_last + 5e-4
        assert _t(cap.segments[-2][1]) <= t_last + 5e-4
        assert "1 disturbance(s) restored (pole)" in event["message"], event["message"]
        # and it goes on past the disturbance's start with it acting, in the same process
        pid = engine.pid
        wait_for(lambda: c.get("/api/state").json()["sim_time"] > 3.3, timeout=60)
        dist = {d["id"]: d for d in c.get("/api/disturbances").json()["disturbances"]}
        assert dist["pole"]["active"]
        assert engine.restarts == 1 and engine.pid == pid
        assert c.get("/api/state").json()["compare"] is True
