"""Both 3D views (the live one and a replay view) need a token of the API on their websocket
(issue 17.11): none or a wrong one is refused with 401 before viser sees the connection, the
viewer's (any role) connects; the token never reaches a log line."""

from __future__ import annotations

import logging
import socket

import pytest
import viser
from fastapi.testclient import TestClient
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect

from backend.app import create_app
from backend.recording.synthetic import write_segment
from backend.recording.writer import Recorder
from backend.settings import Settings

VIEWER, PILOT, ADMIN = "viewer-token-vt", "pilot-token-vt", "admin-token-vt"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    root = tmp_path_factory.mktemp("view-tokens")
    rec = Recorder(root)
    rec.start_session(name="short")
    write_segment(rec, 1.0, nonfinite=False)
    rec.close()
    app = create_app(Settings(viewer_port=_free_port(), start_paused=True, record=False,
                              recordings_dir=str(root), replay_views=2, viewer_token=VIEWER,
                              pilot_token=PILOT, admin_token=ADMIN))  # fmt: skip
    with TestClient(app) as c:
        c.headers.pop("X-Lease", None)
        c.headers["Authorization"] = f"Bearer {VIEWER}"
        yield c


def _ws(port: int, query: str = "") -> None:
    """Open and close the view's websocket as its page does (same origin, viser's subprotocol)."""
    connect(f"ws://127.0.0.1:{port}/{query}", origin=f"http://127.0.0.1:{port}",
            subprotocols=[f"viser-v{viser.__version__}"], open_timeout=10).close()  # fmt: skip


def _refused(port: int, query: str = "") -> str:
    with pytest.raises(InvalidStatus) as exc:
        _ws(port, query)
    assert exc.value.response.status_code == 401
    return exc.value.response.body.decode()


def assert_needs_a_token(port: int) -> None:
    assert "token: missing" in _refused(port)
    assert "not a token of this server" in _refused(port, "?token=guess")
    _ws(port, f"?token={VIEWER}")  # any role may view
    _ws(port, f"?token={ADMIN}")


def test_the_live_view_needs_a_token(client, caplog):
    url = client.get("/api/state").json()["viewer_url"]
    port = int(url.rsplit(":", 1)[1])
    with caplog.at_level(logging.DEBUG, logger="websockets.server"):
        assert_needs_a_token(port)
    lines = [r.getMessage() for r in caplog.records if r.name == "websockets.server"]
    server_lines = "\n".join(lines)
    assert "token=***" in server_lines  # the request line is logged, redacted
    assert VIEWER not in server_lines and ADMIN not in server_lines and "guess" not in server_lines


def test_a_replay_view_needs_a_token(client):
    sid = client.get("/api/sessions").json()["sessions"][0]["id"]
    r = client.post("/api/replay/views", json={"session": sid, "position": 0.5})
    assert r.status_code == 200, r.text
    try:
        assert_needs_a_token(int(r.json()["url"].rsplit(":", 1)[1]))
    finally:
        client.delete(f"/api/replay/views/{r.json()['id']}")
