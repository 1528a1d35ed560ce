"""Recording faults (issue 17.9): a recordings folder that cannot be written does not stop the
server from starting (it runs without recording and says why: an event, a page alert,
`GET /api/recording`); a full disk stops recording with an event and an alert, not silently;
switching recording on again then answers 503 saying why, not 500."""

from __future__ import annotations

import errno
import sqlite3

import pytest
from fastapi.testclient import TestClient
from waiting import wait_for

import backend.recording.writer as writer
from backend.app import create_app
from backend.settings import Settings


def _app(recordings_dir, record: bool = True):
    return create_app(
        Settings(
            viewer_port=0, start_paused=False, record=record, recordings_dir=str(recordings_dir)
        )
    )


def _recording_message(c: TestClient) -> dict:
    """The first `recording` message a new telemetry client gets."""
    token = c.app.state.tokens.by_role["viewer"]
    with c.websocket_connect(f"/ws/telemetry?token={token}") as ws:
        for _ in range(10):
            msg = ws.receive_json()
            if msg.get("type") == "recording":
                return msg
    raise AssertionError("no recording message")


@pytest.mark.parametrize("record", [True, False])
def test_a_folder_that_cannot_be_written_starts_the_server_without_recording(tmp_path, record):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory")
    with TestClient(_app(blocker / "recordings", record)) as c:  # started: no exception
        status = c.get("/api/recording").json()
        assert status["enabled"] is False and "cannot write" in status["error"]
        events = c.get("/api/events").json()["events"]
        assert any(e["command"] == "recording_stopped" and not e["ok"] for e in events)
        assert "cannot write" in _recording_message(c)["error"]
        r = c.put("/api/recording", json={"enabled": True})
        assert r.status_code == 503 and "cannot write" in r.json()["message"], r.text
        assert c.get("/api/state").status_code == 200  # the console runs


def test_a_read_only_database_starts_the_server_without_recording(tmp_path, monkeypatch):
    def readonly(*a, **k):
        raise sqlite3.OperationalError("attempt to write a readonly database")

    monkeypatch.setattr("backend.recording.store.connect", readonly)
    with TestClient(_app(tmp_path / "rec")) as c:
        status = c.get("/api/recording").json()
        assert status["enabled"] is False and "readonly database" in status["error"]


def test_a_full_disk_stops_recording_loudly_and_restarting_says_why(tmp_path, monkeypatch):
    with TestClient(_app(tmp_path / "rec")) as c:
        assert c.get("/api/recording").json()["enabled"] is True

        def full(*a, **k):
            raise OSError(errno.ENOSPC, "No space left on device")

        monkeypatch.setattr(writer.Recorder, "_flush", full)
        wait_for(lambda: c.get("/api/recording").json()["enabled"] is False, timeout=20)
        status = c.get("/api/recording").json()
        assert "No space left" in status["error"]
        events = c.get("/api/events").json()["events"]
        stopped = [e for e in events if e["command"] == "recording_stopped"]
        assert stopped and "No space left" in stopped[-1]["message"]
        assert "No space left" in _recording_message(c)["error"]
        # switching it on again while the disk is still full: 503 and why, not 500

        def no_db(*a, **k):
            raise sqlite3.OperationalError("database or disk is full")

        monkeypatch.setattr(writer, "connect", no_db)
        r = c.put("/api/recording", json={"enabled": True})
        assert r.status_code == 503, r.text
        assert "disk is full" in r.json()["message"]
        assert c.get("/api/recording").json()["enabled"] is False
