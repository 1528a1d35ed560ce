"""Host allow-list (DNS rebinding) and Origin checks on the API, the telemetry websocket and
the 3D view's server; hostile messages on the websocket get an error reply, not a drop; the
event log and error bodies survive whatever a client sent."""

from __future__ import annotations

import socket
import urllib.error
import urllib.request

import pytest
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect
from waiting import assert_viser_guarded

from backend.app import create_app
from backend.settings import Settings


@pytest.fixture(scope="module")
def client():
    app = create_app(
        Settings(viewer_port=0, start_paused=True, allowed_origins=("http://localhost:5173",))
    )
    with TestClient(app) as c:
        yield c


def test_a_foreign_host_header_is_refused(client):
    for path in ("/api/state", "/healthz", "/"):
        r = client.get(path, headers={"Host": "evil.example"})
        assert r.status_code == 421 and r.json()["error"] == "misdirected"
        assert r.json()["message"].startswith("host:")
    assert client.get("/healthz", headers={"Host": "127.0.0.1:8000"}).status_code == 200
    assert client.get("/healthz", headers={"Host": "[::1]:8000"}).status_code == 200
    evil = {"Host": "evil.example"}
    with (
        pytest.raises(WebSocketDisconnect),
        client.websocket_connect("/ws/telemetry", headers=evil) as ws,
    ):
        ws.receive_json()


def test_allowed_hosts_are_configurable():
    s = Settings.from_env({"UVMS_ALLOWED_HOSTS": "rov.lan, console.local"})
    assert {"rov.lan", "console.local", "localhost", "127.0.0.1", "::1"} <= set(s.host_names())
    assert "0.0.0.0" not in Settings(host="0.0.0.0").host_names()


def test_state_changing_requests_from_another_origin_are_refused(client):
    for origin in ("http://evil.example", "null", "http://localhost:9999"):
        r = client.post("/api/pause", headers={"Origin": origin})
        assert r.status_code == 403 and r.json()["error"] == "forbidden", origin
        assert "origin" in r.json()["message"]
    assert client.post("/api/pause", headers={"Origin": "http://localhost"}).status_code != 403
    assert client.post("/api/pause", headers={"Origin": "http://localhost:5173"}).status_code != 403
    # reading is harmless (the other page cannot read the answer): not refused
    assert client.get("/api/state", headers={"Origin": "http://evil.example"}).status_code == 200


def test_the_telemetry_websocket_checks_the_origin(client):
    evil = {"Origin": "http://evil.example"}
    with (
        pytest.raises(WebSocketDisconnect) as exc,
        client.websocket_connect("/ws/telemetry", headers=evil) as ws,
    ):
        ws.receive_json()
    assert exc.value.code == 1008
    with client.websocket_connect("/ws/telemetry", headers={"Origin": "http://localhost"}) as ws:
        assert ws.receive_json()["type"] == "hello"


def test_binary_long_and_deep_messages_get_an_error_reply_and_the_socket_stays(client):
    with client.websocket_connect("/ws/telemetry") as ws:
        assert ws.receive_json()["type"] == "hello"
        for send in (
            lambda: ws.send_bytes(b"\x00\xff"),
            lambda: ws.send_text("[" * 3000 + "]" * 3000),
            lambda: ws.send_text('{"type": "subscribe", "rate": 5, "x": "' + "a" * 5000 + '"}'),
            lambda: ws.send_text("\udcff"),
        ):
            send()
            while (msg := ws.receive_json())["type"] != "error":
                pass
            assert msg["message"].startswith("expected")
        ws.send_text('{"type": "subscribe", "rate": 5}')
        assert ws.receive_json()["type"] in ("telemetry", "state")


def test_odd_input_never_breaks_the_event_log(client):
    bodies = [
        b'{"depth": "\\ud800"}',
        b'{"\\udfff": 1}',
        b'{"depth":' + b"[" * 300 + b"]" * 300 + b"}",
        b'{"depth": 1e999}',
        b"\xff\xfe",
    ]
    for body in bodies:
        r = client.put("/api/setpoints", content=body, headers={"Content-Type": "application/json"})
        assert r.status_code in (400, 422) and r.json()["ok"] is False
    r = client.get("/api/events")
    assert r.status_code == 200 and len(r.json()["events"]) >= len(bodies)


def test_a_large_body_is_413_before_it_is_read(client):
    r = client.post("/api/start", content=b"x" * (64 * 1024 + 1))
    assert r.status_code == 413 and r.json()["error"] == "too_large"

    def chunks():
        for _ in range(1000):
            yield b" " * 1024

    r = client.put("/api/setpoints", content=chunks(), headers={"Content-Type": "application/json"})
    assert r.status_code == 413


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_the_3d_view_checks_host_and_origin():
    from backend import viewer_guard
    from backend.viewer import Viewer

    viewer_guard.install(Settings().host_names(), ())
    port = _free_port()
    v = Viewer("127.0.0.1", port, lambda: None)
    v.start()
    try:
        assert_viser_guarded(port)
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=5) as resp:
            assert resp.status == 200
    finally:
        v.stop()
