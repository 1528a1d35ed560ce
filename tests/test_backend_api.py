"""REST round trips for every endpoint of docs/api.md, and the 4xx cases: each rejection names
the field, leaves the session running and appears in the event log."""

from __future__ import annotations

import math

import pytest

MS = 1e-3


@pytest.fixture(scope="module")
def client(paused_client):
    return paused_client


@pytest.fixture(autouse=True)
def _paused_fresh(client):
    client.post("/api/pause")
    client.put("/api/compare", json={"enabled": False})
    client.post("/api/scenarios/load", json={"name": "pool-depth"})


def sim_time(client) -> float:
    return client.get("/api/state").json()["sim_time"]


def test_state_health_docs_and_index(client):
    state = client.get("/api/state").json()
    assert state["scenario"] == "pool-depth" and state["running"] is False
    assert state["plants"] == ["ndo-asmc"] and state["physics_hz"] == 1000
    assert {d["id"] for d in state["disturbances"]} == {"jet-horizontal", "jet-vertical"}
    health = client.get("/healthz").json()
    assert health["status"] == "ok" and health["running"] is False
    spec = client.get("/api/openapi.json").json()
    for path in ("/api/setpoints", "/api/disturbances", "/api/controllers/{channel}/gains"):
        assert path in spec["paths"]
    assert client.get("/api/docs").status_code == 200
    index = client.get("/")
    assert index.status_code == 200 and "text/html" in index.headers["content-type"]


def test_capabilities(client):
    caps = client.get("/api/capabilities").json()
    names = [s["name"] for s in client.get("/api/scenarios").json()["scenarios"]]
    assert caps["scenarios"] == names and "pool-depth" in names
    assert caps["controller_modes"] == ["pid", "asmc", "ndo-asmc"]
    assert caps["channels"] == ["depth", "heading"]
    arm = client.get("/api/arm").json()
    assert [j["lower_deg"] for j in caps["joints"]] == pytest.approx(arm["limits_deg"]["lower"])
    assert [j["effort_Nm"] for j in caps["joints"]] == arm["effort_limit_Nm"]
    assert caps["arm_presets"] == list(arm["presets"])
    ranges = client.get("/api/setpoints").json()["ranges"]
    assert caps["setpoint_limits"]["depth_m"] == [ranges["depth"]["min"], ranges["depth"]["max"]]
    step = next(k for k in caps["disturbance_kinds"] if k["kind"] == "step")
    magnitude = next(f for f in step["fields"] if f["name"] == "magnitude")
    too_big = {"kind": "step", "axis": "Z", "magnitude": magnitude["maximum"] + 1}
    assert client.post("/api/disturbances", json=too_big).status_code == 422
    assert "/api/capabilities" in client.get("/api/openapi.json").json()["paths"]


def test_start_pause_step_reset(client):
    t0 = sim_time(client)
    ack = client.post("/api/step", json={"steps": 250}).json()
    assert ack["ok"] and ack["command"] == "step" and ack["applied_at_sim_time"] == t0
    assert sim_time(client) == pytest.approx(t0 + 250 * MS, abs=1e-9)
    client.post("/api/step", json={"steps": 1})
    assert sim_time(client) == pytest.approx(t0 + 251 * MS, abs=1e-9)

    assert client.post("/api/start").json()["result"] == {"running": True}
    r = client.post("/api/step", json={"steps": 5})
    assert r.status_code == 409 and r.json()["error"] == "conflict"
    assert "steps" in r.json()["message"]
    last = client.get("/api/events").json()["events"][-1]
    assert last["command"] == "step" and last["ok"] is False
    assert client.post("/api/pause").json()["result"] == {"running": False}
    ack = client.post("/api/reset").json()
    assert ack["result"]["sim_time"] == 0.0 and sim_time(client) == 0.0


def test_time_scale(client):
    assert client.put("/api/time-scale", json={"scale": None}).json()["result"] == {
        "time_scale": None
    }
    assert client.get("/api/state").json()["time_scale"] is None
    assert client.put("/api/time-scale", json={"scale": 2.5}).json()["ok"]
    assert client.put("/api/time-scale", json={"scale": 1.0}).json()["ok"]
    assert client.get("/api/state").json()["time_scale"] == 1.0


def test_setpoints_round_trip(client):
    got = client.get("/api/setpoints").json()
    assert got["depth"] == 1.0 and got["ranges"]["depth"]["max"] == 300.0
    ack = client.put("/api/setpoints", json={"depth": 2.5, "heading_deg": 30}).json()
    assert ack["result"] == {"depth": 2.5, "heading_deg": pytest.approx(30.0), "surge": 0.0}
    got = client.get("/api/setpoints").json()
    assert got["depth"] == 2.5 and got["heading_deg"] == pytest.approx(30.0)
    assert client.get("/api/state").json()["setpoints"]["depth"] == 2.5


def test_controllers_and_gains(client):
    ctrl = client.get("/api/controllers").json()
    assert ctrl["channels"]["depth"]["mode"] == "ndo-asmc"
    assert ctrl["channels"]["depth"]["gains"]["lambda"] == 0.1
    ack = client.put("/api/controllers/heading", json={"mode": "pid"}).json()
    assert ack["ok"] and ack["result"] == {"channel": "heading", "mode": "pid"}
    ack = client.put("/api/controllers/depth/gains", json={"k1": 2.0, "lambda": 0.2}).json()
    assert ack["result"]["gains"]["k1"] == 2.0 and ack["result"]["gains"]["lambda"] == 0.2
    ctrl = client.get("/api/controllers").json()
    assert ctrl["channels"]["heading"]["mode"] == "pid"
    assert ctrl["channels"]["depth"]["gains"]["k1"] == 2.0
    assert ctrl["channels"]["depth"]["gains"]["m1"] == 2.1  # untouched gains kept
    assert client.get("/api/state").json()["modes"] == {"depth": "ndo-asmc", "heading": "pid"}


DISTURBANCES = [
    {"kind": "time_function", "expression": "5*sin(0.1*t)", "axis": "M", "t_off": 10},
    {"kind": "step", "axis": "Z", "magnitude": 20, "id": "push"},
    {"kind": "pulse", "axis": "X", "magnitude": 30, "duration": 2, "t_on": 1},
    {"kind": "wave", "axes": ["Z"], "gain": 5},
    {"kind": "current", "mean": [0.1, 0, 0]},
    {"kind": "water_jet", "direction": [1, 0, 0], "speed": 0.5, "duration": 3},
]


def test_disturbances_round_trip(client):
    client.post("/api/step", json={"steps": 500})
    ids = []
    for body in DISTURBANCES:
        ack = client.post("/api/disturbances", json=body).json()
        assert ack["ok"], ack
        ids.append(ack["result"]["id"])
    assert "push" in ids
    listed = {d["id"]: d for d in client.get("/api/disturbances").json()["disturbances"]}
    assert set(ids) <= set(listed)
    # times are relative to the moment the command applied (t = 0.5 s)
    assert listed[ids[2]]["t_on"] == pytest.approx(1.5) and listed[ids[2]]["pending"]
    assert listed[ids[0]]["remaining_s"] == pytest.approx(10.0)
    assert listed["push"]["remaining_s"] is None and listed["push"]["active"]
    assert client.delete("/api/disturbances/push").json()["result"] == {"removed": ["push"]}
    r = client.delete("/api/disturbances/push")
    assert r.status_code == 404 and r.json()["error"] == "not_found"
    assert r.json()["message"].startswith("id:")
    dup = client.post("/api/disturbances", json={**DISTURBANCES[1], "id": ids[0]})
    assert dup.status_code == 409
    assert client.delete("/api/disturbances").json()["ok"]
    assert client.get("/api/disturbances").json()["disturbances"] == []


def test_arm(client):
    arm = client.get("/api/arm").json()
    assert arm["target_deg"] == pytest.approx([0, 0, 135, 0])
    assert (
        set(arm["presets"]) == {"stow", "reach", "grasp"} and len(arm["limits_deg"]["lower"]) == 4
    )
    ack = client.put("/api/arm", json={"joints_deg": [0, -20, 30, 0]}).json()
    assert ack["result"]["target_deg"] == pytest.approx([0, -20, 30, 0])
    ack = client.post("/api/arm/preset", json={"name": "reach"}).json()
    assert ack["result"]["target_deg"] == pytest.approx([0, -30, -20, 0])
    assert client.get("/api/state").json()["arm"]["target_deg"] == pytest.approx([0, -30, -20, 0])


def test_scenarios_and_compare(client):
    listed = client.get("/api/scenarios").json()
    names = {s["name"] for s in listed["scenarios"]}
    assert {"pool-depth", "sea", "grasp"} <= names and "paper" not in names
    client.post("/api/step", json={"steps": 10})
    ack = client.post("/api/scenarios/load", json={"name": "sea"}).json()
    assert ack["result"] == {"scenario": "sea", "sim_time": 0.0}
    assert client.get("/api/state").json()["scenario"] == "sea"
    ack = client.put("/api/compare", json={"enabled": True}).json()
    assert ack["result"]["plants"] == ["pid", "asmc", "ndo-asmc"]
    state = client.get("/api/state").json()
    assert state["compare"] and state["comparison"]["since_compare"]["t0_s"] <= state["sim_time"]
    r = client.put("/api/controllers/depth", json={"mode": "pid"})
    assert r.status_code == 409 and r.json()["message"].startswith("mode:")
    assert client.put("/api/compare", json={"enabled": False}).json()["result"]["plants"] == [
        "ndo-asmc"
    ]


def test_events_since_and_metrics(client):
    last = client.get("/api/events").json()["last_seq"]
    client.put("/api/setpoints", json={"surge": 0.5})
    client.put("/api/setpoints", json={"surge": 5.0})
    events = client.get(f"/api/events?since={last}").json()["events"]
    assert [(e["command"], e["ok"]) for e in events] == [("setpoints", True), ("setpoints", False)]
    assert events[0]["params"] == {"surge": 0.5} and events[0]["sim_time"] >= 0
    assert events[1]["status"] == 422 and "surge" in events[1]["message"]
    text = client.get("/metrics").text
    for name in (
        "uvms_tick_duration_seconds_bucket",
        "uvms_overruns_total",
        "uvms_late_ticks_total",
        "uvms_clients",
        "uvms_dropped_frames_total",
    ):
        assert name in text
    late_help = next(x for x in text.splitlines() if x.startswith("# HELP uvms_late_ticks_total"))
    assert "> 50 ms of wall time after they fell due" in late_help, late_help  # not "1 period"
    assert client.get("/api/clients").json()["clients"] == []


D = "/api/disturbances"
BAD = [
    # (method, path, raw body, field named in the message, status)
    ("put", "/api/setpoints", '{"depth": NaN}', "depth", 422),
    ("put", "/api/setpoints", '{"depth": Infinity}', "depth", 422),
    ("put", "/api/setpoints", '{"heading_deg": -Infinity}', "heading_deg", 422),
    ("put", "/api/setpoints", '{"depth": 1000}', "depth", 422),
    ("put", "/api/setpoints", '{"depth": "deep"}', "depth", 422),
    ("put", "/api/setpoints", '{"depht": 1}', "depht", 422),
    ("put", "/api/setpoints", '{"depth": 1', "body", 400),
    ("put", "/api/setpoints", "not json", "body", 400),
    ("put", "/api/controllers/depth", '{"mode": "lqr"}', "mode", 422),
    ("put", "/api/controllers/pitch", '{"mode": "pid"}', "channel", 422),
    ("put", "/api/controllers/depth/gains", '{"k1": -1}', "k1", 422),
    ("put", "/api/controllers/depth/gains", '{"m1": NaN}', "m1", 422),
    ("put", "/api/controllers/depth/gains", '{"gamma": 1}', "gamma", 422),
    ("post", "/api/step", '{"steps": 0}', "steps", 422),
    ("post", "/api/step", '{"steps": 1.5}', "steps", 422),
    ("put", "/api/time-scale", '{"scale": 0.01}', "scale", 422),
    ("put", "/api/time-scale", '{"scale": NaN}', "scale", 422),
    ("put", "/api/time-scale", "{}", "scale", 422),
    ("post", D, '{"kind": "tornado"}', "kind", 422),
    ("post", D, '{"axis": "Z", "magnitude": 1}', "kind", 422),
    ("post", D, '{"kind": "step", "axis": "Q", "magnitude": 1}', "axis", 422),
    ("post", D, '{"kind": "step", "axis": "Z", "magnitude": NaN}', "magnitude", 422),
    ("post", D, '{"kind": "step", "axis": "Z", "magnitude": 9e9}', "magnitude", 422),
    ("post", D, '{"kind": "water_jet", "direction": [0,0,0], "speed": 1, "duration": 1}',
     "direction", 422),
    ("post", D, '{"kind": "current", "mean": [0, 0, 0], "extra": 1}', "extra", 422),
    ("put", "/api/arm", '{"joints_deg": [0, 0, 0]}', "joints_deg", 422),
    ("put", "/api/arm", '{"joints_deg": [0, 0, NaN, 0]}', "joints_deg.2", 422),
    ("post", "/api/arm/preset", '{"name": "wave_hello"}', "name", 422),
    ("post", "/api/scenarios/load", '{"name": "atlantis"}', "name", 422),
    ("post", "/api/scenarios/load", '{"name": "paper"}', "name", 422),
    ("put", "/api/compare", '{"enabled": "yes"}', "enabled", 422),
    ("put", "/api/compare", "[true]", "body", 422),
]  # fmt: skip


@pytest.mark.parametrize(("method", "path", "body", "field", "status"), BAD)
def test_rejections_name_the_field_and_are_logged(client, method, path, body, field, status):
    before = client.get("/api/state").json()
    last = client.get("/api/events").json()["last_seq"]
    r = client.request(method, path, content=body, headers={"content-type": "application/json"})
    assert r.status_code == status, r.text
    doc = r.json()
    assert doc["ok"] is False
    assert doc["error"] == ("malformed_json" if status == 400 else "validation_error")
    assert "\n" not in doc["message"] and doc["message"].startswith(field), doc["message"]
    # nothing changed, the session is still there and the rejection is in the log
    after = client.get("/api/state").json()
    assert {k: after[k] for k in ("setpoints", "modes", "scenario", "compare", "time_scale")} == {
        k: before[k] for k in ("setpoints", "modes", "scenario", "compare", "time_scale")
    }
    assert client.get("/healthz").json()["status"] == "ok"
    events = client.get(f"/api/events?since={last}").json()["events"]
    assert len(events) == 1 and events[0]["ok"] is False and events[0]["status"] == status
    assert events[0]["message"] == doc["message"]
    t0 = after["sim_time"]
    client.post("/api/step", json={"steps": 3})
    assert math.isclose(sim_time(client), t0 + 3 * MS, abs_tol=1e-9)


def test_rejection_while_running_keeps_running(client):
    client.post("/api/start")
    r = client.put(
        "/api/setpoints", content='{"depth": NaN}', headers={"content-type": "application/json"}
    )
    assert r.status_code == 422
    state = client.get("/api/state").json()
    assert state["running"] is True and state["setpoints"]["depth"] == 1.0
    client.post("/api/pause")


def test_the_event_log_returns_what_it_stored():
    """Entries are kept encoded: since() gives back the very values record() was given."""
    from backend.events import EventLog

    log = EventLog(maxlen=3)
    params = {"depth": 1 / 3, "heading_deg": -0.0, "nested": {"list": [1, 2.5e-300, "é"]}}
    for i in range(5):
        log.record("set_setpoints", i % 2 == 0, 0.1 * i, wall_time=100.0 + i, params=params)
    events = log.since(0)
    assert [e["seq"] for e in events] == [3, 4, 5]  # bounded: the oldest went
    assert events[0] == {"seq": 3, "command": "set_setpoints", "ok": True,
                         "sim_time": 0.1 * 2, "wall_time": 102.0, "params": params}  # fmt: skip
    assert [e["seq"] for e in log.since(4)] == [5]
