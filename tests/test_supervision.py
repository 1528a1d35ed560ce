"""Nothing a client sends stops the simulation: a plant's numerical fault stops that plant
only, the loop survives any exception, the physics process is supervised (dead → 503, a
status message, a restart from the newest snapshot; stalled → 503), commands carry a deadline,
and the disturbance count is capped."""

from __future__ import annotations

import os
import signal

import numpy as np
import pytest
from fastapi.testclient import TestClient
from waiting import wait_for

from backend.app import create_app
from backend.session import MAX_DISTURBANCES, Session
from backend.settings import Settings


def test_a_fault_in_one_plant_stops_only_that_plant_and_reset_restores_it():
    s = Session("pool-depth")
    s.set_compare(True)
    labels = [label for label, _ in s.plants]
    bad = dict(s.plants)["asmc"]

    def boom(n: int = 1) -> None:
        raise FloatingPointError("allocator: singular matrix")

    bad.advance = bad.step = boom
    for _ in range(50):
        s.step()
    assert s.faults == {"asmc": "FloatingPointError: allocator: singular matrix"}
    assert s.state()["faults"] == s.faults and not s.halted
    others = [sim for label, sim in s.plants if label != "asmc"]
    assert all(sim.k == 50 for sim in others) and s.t == pytest.approx(0.05)
    # a diverged (NaN) state is a fault too
    others[0].plant.v[2] = float("nan")
    s.step()
    assert "non-finite" in s.faults[labels[0]] and len(s.faults) == 2
    s.reset()
    assert s.faults == {} and not s.halted
    s.step()
    assert s.k == 1


def test_a_single_plant_fault_halts_time_without_ending_the_loop():
    s = Session("pool-depth")
    s.running = False
    s.sim.plant.q[2] = float("inf")
    out = s.step_n(100)
    assert s.halted and out["sim_time"] == 0.0 and s.k == 0


def _settings(**kw) -> Settings:
    return Settings(viewer_port=0, start_paused=True, **kw)


def _snapshot_after_last_command(engine) -> bool:
    """The engine holds a snapshot taken after every command it saw applied."""
    snap = engine._snapshot
    return snap is not None and snap.command_id >= max((i for i, _ in engine._acked), default=0)


def _kill_and_wait_for_restart(c, engine, restarts: int) -> None:
    os.kill(engine.pid, signal.SIGKILL)
    wait_for(lambda: engine.restarts == restarts and c.get("/healthz").status_code == 200)


def test_a_restart_restores_gains_thresholds_and_disturbances_and_a_quick_second_death_drops_them():
    app = create_app(_settings(stall_s=1.0))
    with TestClient(app) as c:
        engine = app.state.engine
        scenario_ids = [d["id"] for d in c.get("/api/disturbances").json()["disturbances"]]
        k1 = c.get("/api/controllers").json()["channels"]["depth"]["gains"]["k1"]
        assert c.put("/api/controllers/depth/gains", json={"k1": k1 * 1.5}).status_code == 200
        assert c.put("/api/alerts", json={"depth_error_m": 1.25}).status_code == 200
        pulse = {"kind": "pulse", "axis": "Z", "magnitude": 20.0, "duration": 2.0, "t_on": 300.0}
        r = c.post("/api/disturbances", json=pulse)
        assert r.status_code == 200, r.text
        added = r.json()["result"]["id"]
        if scenario_ids:
            assert c.delete(f"/api/disturbances/{scenario_ids[0]}").status_code == 200
        wait_for(lambda: _snapshot_after_last_command(engine))
        assert engine._snapshot.disturbances == 1
        _kill_and_wait_for_restart(c, engine, 1)
        gains = c.get("/api/controllers").json()["channels"]["depth"]["gains"]
        assert gains["k1"] == pytest.approx(k1 * 1.5)
        assert c.get("/api/alerts").json()["thresholds"]["depth_error_m"] == 1.25
        ids = [d["id"] for d in c.get("/api/disturbances").json()["disturbances"]]
        assert added in ids and (not scenario_ids or scenario_ids[0] not in ids)
        events = c.get("/api/events").json()["events"]
        restart = [e for e in events if e["command"] == "physics_restart"]
        assert "1 disturbance(s) restored" in restart[-1]["message"]
        # dead again at once: a disturbance may be the cause, so the next restart leaves them out
        wait_for(lambda: engine._snapshot.disturbances == 1 and engine._snapshot.command_id)
        _kill_and_wait_for_restart(c, engine, 2)
        ids = [d["id"] for d in c.get("/api/disturbances").json()["disturbances"]]
        assert added not in ids
        assert c.get("/api/alerts").json()["thresholds"]["depth_error_m"] == 1.25
        restart = [
            e for e in c.get("/api/events").json()["events"] if e["command"] == "physics_restart"
        ]
        assert "were left out" in restart[-1]["message"]


def test_kill_9_of_the_physics_process_is_reported_and_restarted_from_its_snapshot():
    app = create_app(_settings(stall_s=1.0))
    with TestClient(app) as c:
        engine = app.state.engine
        assert c.put("/api/setpoints", json={"depth": 2.5}).status_code == 200
        wait_for(lambda: _snapshot_after_last_command(engine))
        with c.websocket_connect("/ws/telemetry") as ws:
            assert ws.receive_json()["type"] == "hello"
            pid = engine.pid
            os.kill(pid, signal.SIGKILL)
            seen = []
            while not (seen and seen[-1].get("physics") == "ok"):
                msg = ws.receive_json()
                if msg["type"] == "status":
                    seen.append(msg)
            assert seen[0]["physics"] == "down" and "exited" in seen[0]["reason"]
        assert engine.pid != pid and engine.restarts == 1
        assert c.get("/healthz").status_code == 200
        assert c.get("/api/setpoints").json()["depth"] == 2.5  # restored
        names = [e["command"] for e in c.get("/api/events").json()["events"]]
        assert "physics_down" in names and "physics_restart" in names
        assert "uvms_physics_restarts_total 1.0" in c.get("/metrics").text


def test_a_stalled_physics_process_is_503_on_healthz_and_down_on_metrics():
    app = create_app(_settings(stall_s=0.3, auto_restart=False))
    with TestClient(app) as c:
        engine = app.state.engine
        os.kill(engine.pid, signal.SIGSTOP)
        try:
            r = wait_for(lambda: (r := c.get("/healthz")).status_code == 503 and r)
            body = r.json()
            assert body["error"] == "unavailable" and "stalled" in body["message"]
            assert "uvms_physics_up 0.0" in c.get("/metrics").text
            assert c.get("/api/clients").status_code == 200  # the web process still answers
        finally:
            os.kill(engine.pid, signal.SIGCONT)
        wait_for(lambda: c.get("/healthz").status_code == 200)
        assert "uvms_physics_up 1.0" in c.get("/metrics").text
        # and on request, a restart
        r = c.post("/api/engine/restart")
        assert r.status_code == 200 and r.json()["physics"] == "ok"


def test_a_command_past_its_deadline_is_rejected_not_applied_late():
    app = create_app(_settings(command_timeout_s=0.2))
    with TestClient(app) as c:
        engine = app.state.engine
        before = c.get("/api/setpoints").json()["depth"]
        engine.stall(0.8)
        r = c.put("/api/setpoints", json={"depth": before + 1.0})
        assert r.status_code == 504 and r.json()["error"] == "timeout"
        # until the engine answers again (past its stall: the late setpoint is behind it, in order)
        wait_for(lambda: c.post("/api/step", json={"steps": 1}).status_code == 200)
        assert c.get("/api/setpoints").json()["depth"] == before
        ev = wait_for(
            lambda: [
                e for e in c.get("/api/events").json()["events"] if e["command"] == "setpoints"
            ]
        )
        assert ev[-1]["ok"] is False and ev[-1]["error"] == "timeout"


def test_the_disturbance_count_is_capped():
    app = create_app(_settings())
    with TestClient(app) as c:
        c.delete("/api/disturbances")
        body = {"kind": "step", "axis": "X", "magnitude": 1.0}
        for _ in range(MAX_DISTURBANCES):
            assert c.post("/api/disturbances", json=body).status_code == 200
        r = c.post("/api/disturbances", json=body)
        assert r.status_code == 409 and "disturbances: at most" in r.json()["message"]
        assert len(c.delete("/api/disturbances").json()["result"]["removed"]) == MAX_DISTURBANCES
        assert c.post("/api/step", json={"steps": 10}).status_code == 200


def test_an_exception_from_a_disturbance_stops_that_plant_with_the_cause():
    from sim.uvms.disturbances import Step

    class Raising(Step):
        def wrench_body(self, t, rot):
            if t > 0.02:
                raise ValueError("math domain error")
            return super().wrench_body(t, rot)

    s = Session("pool-depth")
    s.set_compare(True)
    dict(s.plants)["pid"].disturbances.add(Raising("X", 1.0, id="bad"))
    for _ in range(100):
        s.step()
    assert list(s.faults) == ["pid"] and "math domain error" in s.faults["pid"]
    assert s.t == pytest.approx(0.1) and not s.halted


@pytest.mark.parametrize("compare", [False, True])
def test_the_loops_calls_of_several_steps_are_the_single_steps(compare):
    """The physics loop advances the session up to the next control-rate boundary in one call
    (`quiet_steps`, `advance`): the same states, rows and failsafe as single steps, the pilot's
    watchdog running out at the same step (its timeout mid-way between two boundaries)."""
    one, many = Session("pool-depth"), Session("pool-depth")
    for s in (one, many):
        s.set_compare(compare)
        s.record_rows = True
        s.arm_watchdog(1, 0.2345, "hold")
    n = 600
    for _ in range(n):
        one.step()
    sizes = []
    while many.k < n:
        m = min(n - many.k, many.quiet_steps(many.time_scale))
        sizes.append(m)
        many.advance(m)
    assert max(sizes) == many.sim.control_every and len(sizes) < n / 5  # calls of many steps
    assert one.k == many.k == n
    for (_, a), (_, b) in zip(one.plants, many.plants, strict=True):
        assert np.array_equal(a.plant.q, b.plant.q) and np.array_equal(a.plant.v, b.plant.v)
    assert one.failsafe.state == many.failsafe.state == "engaged"
    assert one.failsafe.at == many.failsafe.at == pytest.approx(0.235)

    def rows(s: Session) -> list[list[bytes]]:  # every plant's, without wall_s (the clock's)
        return [[bytes(r[:-1]) for _, _, r in rec] for rec in s.recorded if isinstance(rec, list)]

    assert rows(one) == rows(many) and len(rows(one)) == n // many.sim.control_every
