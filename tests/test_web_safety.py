"""Issue 17.11's smaller holes: two `Host` headers, control characters in a session's name,
and the replay-view pool and its actions bounded per client (17.7)."""

from __future__ import annotations

import asyncio

import pytest
from fastapi.testclient import TestClient
from websockets.datastructures import Headers

from backend import viewer_guard
from backend.app import create_app
from backend.guard import Guard
from backend.recording.synthetic import write_segment
from backend.recording.writer import Recorder
from backend.settings import Settings

EVIL_NAME = "run \x1b]0;owned\x07\x1b[2J one"


def _asgi(app, scope):
    sent: list[dict] = []

    async def receive():
        return {"type": "http.request", "body": b"", "more_body": False}

    async def send(message):
        sent.append(message)

    asyncio.run(app(scope, receive, send))
    return sent


def test_a_request_with_two_host_headers_is_refused():
    async def inner(scope, receive, send):
        await send({"type": "http.response.start", "status": 200, "headers": []})
        await send({"type": "http.response.body", "body": b"passed"})

    guard = Guard(inner, ["localhost"], [])
    one = {"type": "http", "method": "GET", "path": "/", "headers": [(b"host", b"localhost")]}
    assert _asgi(guard, one)[0]["status"] == 200
    two = {**one, "headers": [(b"host", b"evil.example"), (b"host", b"localhost")]}
    sent = _asgi(guard, two)
    assert sent[0]["status"] == 421 and b"2 Host headers" in sent[1]["body"]
    # the 3D views' guard too (viser's websockets headers)
    viewer_guard._policy["hosts"] = frozenset({"localhost"})
    assert viewer_guard.check(Headers([("Host", "localhost")])) is None
    problem = viewer_guard.check(Headers([("Host", "evil.example"), ("Host", "localhost")]))
    assert problem is not None and problem[0] == 421 and "2 Host headers" in problem[2]


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    root = tmp_path_factory.mktemp("names")
    rec = Recorder(root)
    rec.start_session(name=EVIL_NAME)
    write_segment(rec, 0.2, nonfinite=False)
    rec.close()
    return root


def test_uvms_sessions_escapes_control_characters(root, capsys):
    from cli.main import main

    assert main(["sessions", "--dir", str(root)]) == 0
    out = capsys.readouterr().out
    assert "\x1b" not in out and "\x07" not in out
    assert "run \\x1b]0;owned" in out


def test_the_api_refuses_control_characters_in_a_session_name(root):
    app = create_app(Settings(viewer_port=0, start_paused=True, recordings_dir=str(root),
                              record=False))  # fmt: skip
    with TestClient(app) as client:
        r = client.patch("/api/sessions/latest", json={"name": "a\x1b[2Jb"})
        assert r.status_code == 422 and "name" in r.json()["message"], r.text
        r = client.put("/api/recording", json={"enabled": True, "name": "bell\x07"})
        assert r.status_code == 422 and "name" in r.json()["message"], r.text
        r = client.patch("/api/sessions/latest", json={"name": "plain name, ünïcode"})
        assert r.status_code == 200 and r.json()["name"] == "plain name, ünïcode"
