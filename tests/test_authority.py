"""Command authority: roles and tokens over REST and the websocket, one pilot's lease and its
take-over, per-client rate limits, and the failsafe when the pilot's heartbeat stops (acts
within the timeout + 100 ms of sim time, never replays a command, control returns only when
a pilot takes it again)."""

from __future__ import annotations

import time

import pytest
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect
from waiting import wait_for

from backend.app import create_app
from backend.physics import WALL_CLOCK_REASON
from backend.settings import Settings

PILOT, VIEWER, ADMIN = "pilot-token-123", "viewer-token-123", "admin-token-123"


def _app(**kw):
    base = dict(viewer_port=0, start_paused=True, pilot_token=PILOT, viewer_token=VIEWER,
                admin_token=ADMIN)  # fmt: skip
    return create_app(Settings(**{**base, **kw}))


def _bare(c: TestClient) -> None:
    """Forget the conftest's admin token and lease: this client is anybody."""
    c.headers.pop("Authorization", None)
    c.headers.pop("X-Lease", None)
    c.app.state.engine.authority.holder = None
    c.app.state.limiter.rate, c.app.state.limiter.burst = 20.0, 40.0


def auth(token: str, lease: str | None = None) -> dict[str, str]:
    h = {"Authorization": f"Bearer {token}"}
    if lease:
        h["X-Lease"] = lease
    return h


def take(c: TestClient, name: str, token: str = PILOT, **body) -> str:
    r = c.post("/api/lease", json={"name": name, **body}, headers=auth(token))
    assert r.status_code == 200, r.text
    return r.json()["lease"]


def err(r, status: int, code: str) -> str:
    assert r.status_code == status, r.text
    body = r.json()
    assert body["ok"] is False and body["error"] == code
    return body["message"]


@pytest.fixture(scope="module")
def client():
    with TestClient(_app()) as c:
        _bare(c)
        yield c


def test_no_token_no_command_and_roles_over_rest(client):
    c = client
    assert "token: missing" in err(c.put("/api/setpoints", json={"depth": 1}), 401, "unauthorized")
    err(c.get("/api/state"), 401, "unauthorized")
    err(c.get("/api/state", headers=auth("not-a-token-at-all")), 401, "unauthorized")
    assert c.get("/api/state", headers=auth(VIEWER)).status_code == 200
    msg = err(c.put("/api/setpoints", json={"depth": 1}, headers=auth(VIEWER)), 403, "forbidden")
    assert "viewer" in msg
    # a pilot token without the lease: 409 naming the lease
    msg = err(c.put("/api/setpoints", json={"depth": 1}, headers=auth(PILOT)), 409, "conflict")
    assert msg.startswith("lease:")
    lease = take(c, "alice")
    r = c.put("/api/setpoints", json={"depth": 1.5}, headers=auth(PILOT, lease))
    assert r.status_code == 200
    err(c.post("/api/engine/restart", headers=auth(PILOT, lease)), 403, "forbidden")
    # open: probes and capabilities
    assert c.get("/healthz").status_code == 200 and c.get("/api/capabilities").status_code == 200
    # only an admin may hold a lease without a watchdog
    err(c.post("/api/lease", json={"name": "x", "watchdog": False, "force": True},
               headers=auth(PILOT)), 403, "forbidden")  # fmt: skip
    # booleans are JSON booleans: 0 is not "no watchdog" (schemathesis found it coerced)
    for body in ({"name": "x", "watchdog": 0}, {"name": "x", "force": 1}):
        r = c.post("/api/lease", json=body, headers=auth(PILOT))
        assert "valid boolean" in err(r, 422, "validation_error")
    c.delete("/api/lease", headers=auth(PILOT, lease))


def test_the_websocket_needs_a_token(client):
    with pytest.raises(WebSocketDisconnect) as exc, client.websocket_connect("/ws/telemetry") as ws:
        msg = ws.receive_json()
        assert msg["type"] == "error" and msg["message"].startswith("token")
        ws.receive_json()
    assert exc.value.code == 1008
    with client.websocket_connect(f"/ws/telemetry?token={VIEWER}") as ws:
        assert ws.receive_json()["type"] == "hello"
        assert ws.receive_json()["type"] == "authority"


def test_one_pilot_at_a_time_and_an_explicit_take_over_everyone_sees(client):
    c = client
    a = take(c, "alice")
    with c.websocket_connect(f"/ws/telemetry?token={VIEWER}") as ws:
        ws.receive_json()
        assert ws.receive_json()["holder"]["name"] == "alice"
        r = c.post("/api/lease", json={"name": "bob"}, headers=auth(PILOT))
        assert "held by 'alice'" in err(r, 409, "conflict")
        assert c.get("/api/lease", headers=auth(VIEWER)).json()["holder"]["name"] == "alice"
        b = take(c, "bob", force=True)
        # the first authority message naming bob (one sent before the take-over, still naming
        # alice, may be queued ahead of it)
        for _ in range(500):
            msg = ws.receive_json()
            if msg["type"] == "authority" and (msg["holder"] or {}).get("name") != "alice":
                break
        assert msg["holder"]["name"] == "bob" and "from alice" in msg["last_event"]
    err(c.put("/api/setpoints", json={"depth": 1}, headers=auth(PILOT, a)), 409, "conflict")
    err(c.post("/api/lease/heartbeat", headers=auth(PILOT, a)), 409, "conflict")
    assert c.post("/api/lease/heartbeat", headers=auth(PILOT, b)).status_code == 200
    assert c.put("/api/setpoints", json={"depth": 1}, headers=auth(PILOT, b)).status_code == 200
    c.delete("/api/lease", headers=auth(PILOT, b))


def test_per_client_rate_limit_is_429(client):
    c = client
    lease = take(c, "burst")
    c.app.state.limiter.rate, c.app.state.limiter.burst = 1.0, 3.0
    try:
        codes = [
            c.put("/api/setpoints", json={"depth": 1}, headers=auth(PILOT, lease)).status_code
            for _ in range(5)
        ]
        assert codes[:3] == [200, 200, 200] and 429 in codes[3:]
        r = c.put("/api/setpoints", json={"depth": 1}, headers=auth(PILOT, lease))
        assert "retry in" in err(r, 429, "rate_limited")
    finally:
        c.app.state.limiter.rate, c.app.state.limiter.burst = 20.0, 40.0
        c.delete("/api/lease", headers=auth(PILOT, lease))


@pytest.mark.parametrize("action", ["hold", "surface"])
def test_failsafe_when_the_heartbeat_stops_mid_descent(action):
    timeout = 0.4
    with TestClient(_app(lease_timeout_s=timeout, failsafe_action=action, start_paused=False)) as c:
        _bare(c)
        lease = take(c, "diver")
        h = auth(PILOT, lease)
        # descend: the page sends a deep setpoint, then its heartbeat stops (the page closed)
        assert c.put("/api/setpoints", json={"depth": 4.0}, headers=h).status_code == 200
        state = wait_for(
            lambda: (
                (s := c.get("/api/state", headers=auth(VIEWER)).json())["failsafe"]["state"]
                == "engaged"
                and s
            )
        )
        fs = state["failsafe"]
        assert fs["action"] == action and "heartbeat" in fs["reason"]
        # sim time: the watchdog in the physics fires at the timeout; when the physics runs
        # behind real time (a loaded host) the web process's wall-clock check fires first,
        # at less sim time, and says so
        assert fs["at"] - fs["renewed_at"] <= timeout + 0.1
        if fs["reason"] != WALL_CLOCK_REASON:
            assert fs["at"] - fs["renewed_at"] >= timeout - 1e-9
        sp = state["setpoints"]
        assert sp["surge"] == 0.0
        if action == "surface":
            assert sp["depth"] == 0.0
        else:
            assert 0.0 <= sp["depth"] < 4.0  # where it was, not the last command
        # the lease is gone: the old one is refused, nothing is replayed, control returns
        # only when a pilot takes it again
        wait_for(lambda: c.get("/api/lease", headers=auth(VIEWER)).json()["holder"] is None)
        err(c.put("/api/setpoints", json={"depth": 4.0}, headers=h), 409, "conflict")
        events = c.get("/api/events", headers=auth(VIEWER)).json()["events"]
        assert any(e["command"] == "failsafe" and not e["ok"] for e in events)
        assert c.get("/api/setpoints", headers=auth(VIEWER)).json()["depth"] == sp["depth"]
        again = take(c, "diver")
        r = c.put("/api/setpoints", json={"depth": 2.0}, headers=auth(PILOT, again))
        assert r.status_code == 200


def test_heartbeats_keep_the_lease_and_no_failsafe_acts():
    # 1.0 s timeout, beats every 0.05 s, over 2.5 timeouts of sim time: a loaded 2-core CI
    # machine has stalled this thread past 0.3 s (a 0.3 s timeout failed there once)
    with TestClient(_app(lease_timeout_s=1.0, start_paused=False)) as c:
        _bare(c)
        lease = take(c, "steady")
        t0 = c.get("/api/state", headers=auth(VIEWER)).json()["sim_time"]
        while c.get("/api/state", headers=auth(VIEWER)).json()["sim_time"] < t0 + 2.5:
            assert c.post("/api/lease/heartbeat", headers=auth(PILOT, lease)).status_code == 200
            time.sleep(0.05)
        assert c.get("/api/state", headers=auth(VIEWER)).json()["failsafe"]["state"] == "armed"


def test_a_stall_of_the_web_process_itself_does_not_cost_the_pilot_the_lease():
    """The web process's loop stands still for longer than the timeout right after a beat (a
    loaded host: a clean-clone CI run's page lost control this way): the pilot's beats waited
    unread, so the stall is excused and the lease stands; a real silence afterwards still
    ends it within the timeout. Paused: only the web process's wall-clock check watches."""
    import threading

    timeout = 1.5
    with TestClient(_app(lease_timeout_s=timeout)) as c:
        _bare(c)
        engine = c.app.state.engine
        lease = take(c, "steady")
        assert c.post("/api/lease/heartbeat", headers=auth(PILOT, lease)).status_code == 200
        stalled = threading.Event()
        engine.fanout.loop.call_soon_threadsafe(lambda: (time.sleep(2.5 * timeout), stalled.set()))
        assert stalled.wait(30)
        time.sleep(0.3)  # the supervisor has looked since (every 0.1 s)
        assert c.get("/api/lease", headers=auth(VIEWER)).json()["holder"]["name"] == "steady"
        # the pilot is silent from here: the lease goes on the timeout, as ever
        wait_for(lambda: c.get("/api/lease", headers=auth(VIEWER)).json()["holder"] is None,
                 timeout=10)  # fmt: skip
        events = c.get("/api/events", headers=auth(VIEWER)).json()["events"]
        assert any(e["command"] == "failsafe" and not e["ok"] for e in events)


def test_the_script_client_takes_renews_and_loses_the_lease():
    import socket
    import threading

    import uvicorn

    from backend.lease_client import ApiError, LeaseLost, Pilot

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    # 1.5 s (beats every 0.5 s): a loaded 2-core machine has held a thread past 0.6 s
    app = _app(lease_timeout_s=1.5, start_paused=False)
    srv = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=srv.run, daemon=True)
    thread.start()
    wait_for(lambda: srv.started)
    url = f"http://127.0.0.1:{port}"
    try:
        with Pilot(url, PILOT, name="script") as p:
            t0 = p.get("/api/state")["sim_time"]
            wait_for(lambda: p.get("/api/state")["sim_time"] > t0 + 3.1)  # > 2 timeouts
            assert p.put("/api/setpoints", {"depth": 1.0})["ok"]  # renewed: still ours
            other = Pilot(url, PILOT, name="other")
            with pytest.raises(ApiError) as exc:
                other.take()
            assert exc.value.status == 409 and "script" in exc.value.body["message"]
            other.take(force=True)
            with pytest.raises(LeaseLost):
                p.put("/api/setpoints", {"depth": 2.0})
            other.release()
    finally:
        srv.should_exit = True
        thread.join(10)


def test_get_lease_tells_the_asking_token_its_role(client):
    """The dashboard reads what its token may do (a pilot's page knows it may not delete a
    recording) from GET /api/lease; the broadcast authority message carries no role."""
    _bare(client)
    for token, role in ((VIEWER, "viewer"), (PILOT, "pilot"), (ADMIN, "admin")):
        assert client.get("/api/lease", headers=auth(token)).json()["role"] == role
    err(client.get("/api/lease"), 401, "unauthorized")
    assert "role" not in client.app.state.engine.authority_message()


def test_the_pilot_beats_four_times_per_timeout_so_late_beats_do_not_fire_the_failsafe():
    """Issue 17.11: round trips of 2.4 s under load against one beat a second and a 3 s
    timeout fired the failsafe on a live pilot. The lease asks for a beat every quarter of the
    timeout; beats 2.4 s apart (the issue's round trip) against a 4 s timeout keep it."""
    with TestClient(_app(lease_timeout_s=4.0, start_paused=False)) as c:
        _bare(c)
        r = c.post("/api/lease", json={"name": "slow-link"}, headers=auth(PILOT))
        assert r.status_code == 200, r.text
        assert r.json()["heartbeat_s"] == pytest.approx(4.0 / 4)  # lease_timeout_s / 4
        lease = r.json()["lease"]
        for _ in range(3):  # every beat 2.4 s after the one before, over 1.8 timeouts
            time.sleep(2.4)
            assert c.post("/api/lease/heartbeat", headers=auth(PILOT, lease)).status_code == 200
        assert c.get("/api/state", headers=auth(VIEWER)).json()["failsafe"]["state"] == "armed"
