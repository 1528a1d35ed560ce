"""The telemetry websocket: hello and frames validate against docs/telemetry.schema.json, the
requested rate holds in sim time, binary frames decode to the JSON values, and (over a real
uvicorn server) a client that never reads loses frames while the others do not."""

from __future__ import annotations

import asyncio
import json
import math
import socket
import threading
import time
from pathlib import Path

import jsonschema
import numpy as np
import pytest
import uvicorn
import websockets
from fastapi.testclient import TestClient

from backend.app import create_app
from backend.settings import Settings
from backend.telemetry import decode_binary
from sim.uvms.simulation import RECORD_COLUMNS

SCHEMA = json.loads((Path(__file__).parents[1] / "docs" / "telemetry.schema.json").read_text())
VALIDATOR = jsonschema.Draft202012Validator(SCHEMA)


@pytest.fixture(scope="module")
def client():
    app = create_app(Settings(viewer_port=0))
    with TestClient(app) as c:
        yield c


def telemetry(ws) -> dict:
    """The next telemetry frame (skipping state messages)."""
    while True:
        msg = json.loads(ws.receive_text())
        VALIDATOR.validate(msg)
        if msg["type"] == "telemetry":
            return msg


def test_schema_is_valid_draft_2020_12():
    jsonschema.Draft202012Validator.check_schema(SCHEMA)


def test_hello_and_frames_validate_at_the_requested_rate(client):
    client.put("/api/time-scale", json={"scale": 1.0})
    client.post("/api/start")
    with client.websocket_connect("/ws/telemetry?rate=10") as ws:
        hello = json.loads(ws.receive_text())
        VALIDATOR.validate(hello)
        assert hello["type"] == "hello" and hello["rate_hz"] == 10 and hello["encoding"] == "json"
        assert hello["channels"] == list(RECORD_COLUMNS)
        frames = [telemetry(ws) for _ in range(6)]
    times = [f["sim_time"] for f in frames]
    np.testing.assert_allclose(np.diff(times), 0.1, atol=1e-9)  # 10 frames per sim-second
    f = frames[-1]
    assert f["running"] and not f["compare"] and f["plants"][0]["label"] == "ndo-asmc"
    assert set(f["plants"][0]["channels"]) == set(RECORD_COLUMNS)
    assert f["plants"][0]["channels"]["t_s"] == pytest.approx(f["sim_time"])
    assert f["health"]["clients"] >= 1 and f["wall_time"] == pytest.approx(time.time(), abs=60)


def test_subscribe_message_changes_the_rate(client):
    client.post("/api/start")
    with client.websocket_connect("/ws/telemetry?rate=25") as ws:
        json.loads(ws.receive_text())
        a, b = telemetry(ws), telemetry(ws)
        assert b["sim_time"] - a["sim_time"] == pytest.approx(0.04, abs=1e-9)
        ws.send_text(json.dumps({"type": "subscribe", "rate": 5}))
        frames = [telemetry(ws) for _ in range(12)]  # some queued at the old rate, then 5 Hz
        assert frames[-1]["sim_time"] - frames[-2]["sim_time"] == pytest.approx(0.2, abs=1e-9)
        ws.send_text("nonsense")
        assert json.loads(ws.receive_text())["type"] in ("error", "telemetry")


def test_bad_query_is_refused_with_a_message(client):
    with client.websocket_connect("/ws/telemetry?rate=1000") as ws:
        msg = json.loads(ws.receive_text())
        VALIDATOR.validate(msg)
        assert msg["type"] == "error" and msg["message"].startswith("rate:")
    with client.websocket_connect("/ws/telemetry?encoding=xml") as ws:
        assert json.loads(ws.receive_text())["message"].startswith("encoding:")


def test_binary_frames_decode_to_the_json_values(client):
    client.post("/api/start")
    client.put("/api/compare", json={"enabled": True})
    try:
        with (
            client.websocket_connect("/ws/telemetry?encoding=binary") as wb,
            client.websocket_connect("/ws/telemetry") as wj,
        ):
            hello = json.loads(wb.receive_text())
            assert hello["encoding"] == "binary"
            state = json.loads(wb.receive_text())
            VALIDATOR.validate(state)
            assert state["type"] == "state" and state["plants"] == ["pid", "asmc", "ndo-asmc"]
            json.loads(wj.receive_text())
            binary = {}
            for _ in range(10):
                msg = wb.receive()
                if msg.get("bytes") is not None:
                    frame = decode_binary(msg["bytes"])
                    binary[frame["seq"]] = frame
                else:
                    VALIDATOR.validate(json.loads(msg["text"]))
            frames = [telemetry(wj) for _ in range(10)]
    finally:
        client.put("/api/compare", json={"enabled": False})
    common = [f for f in frames if f["seq"] in binary]
    assert common, "the two clients saw no frame in common"
    for f in common:
        b = binary[f["seq"]]
        assert b["sim_time"] == f["sim_time"] and b["wall_time"] == f["wall_time"]
        assert b["running"] and b["compare"] and b["values"].shape == (3, len(RECORD_COLUMNS))
        for i, plant in enumerate(f["plants"]):
            for j, name in enumerate(hello["channels"]):
                v = plant["channels"][name]
                assert (math.isnan(b["values"][i, j]) and v is None) or b["values"][i, j] == v


# a real server ---------------------------------------------------------------------------------
def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def server():
    port = _free_port()
    app = create_app(Settings(port=port, viewer_port=0, telemetry_hz=200))
    srv = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=srv.run, daemon=True)
    thread.start()
    end = time.monotonic() + 20
    while not srv.started:
        assert time.monotonic() < end and thread.is_alive(), "server did not start"
        time.sleep(0.02)
    yield app, port
    srv.should_exit = True
    thread.join(10)


def _stuck_client(port: int, token: str) -> socket.socket:
    """A websocket handshake, then never a read, with a tiny receive buffer."""
    s = socket.socket()
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 2048)
    s.connect(("127.0.0.1", port))
    s.sendall(
        f"GET /ws/telemetry?token={token} HTTP/1.1\r\n".encode()
        + b"Host: 127.0.0.1\r\nUpgrade: websocket\r\n"
        b"Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
        b"Sec-WebSocket-Version: 13\r\n\r\n"
    )
    return s


def test_a_slow_client_loses_frames_not_the_engines_time(server):
    app, port = server
    engine = app.state.engine
    token = app.state.tokens.by_role["viewer"]
    stuck = _stuck_client(port, token)

    async def reader() -> list[dict]:
        # 10 Hz of the 200 Hz stream: its queue (fanout.SUBSCRIBER_QUEUE, 8 frames) covers a
        # 0.8 s stall of this process (the server shares it, in a thread), so on a loaded CI
        # host only the fan-out, not the reader, can lose a frame here (at 50 Hz a 0.3 s
        # stall of a 2-core VM in a slow spell lost 8 frames once)
        url = f"ws://127.0.0.1:{port}/ws/telemetry?rate=10&token={token}"
        async with websockets.connect(url) as ws:
            json.loads(await ws.recv())
            frames = []
            end = time.monotonic() + 30
            # read until the stuck client has lost frames, then a little longer
            while time.monotonic() < end:
                msg = json.loads(await ws.recv())
                if msg["type"] == "telemetry":
                    frames.append(msg)
                dropped = msg["type"] == "telemetry" and msg["health"]["dropped_frames"] > 20
                if dropped and len(frames) >= 20:
                    break
            return frames

    try:
        frames = asyncio.run(reader())
    finally:
        stuck.close()
    assert frames[-1]["health"]["dropped_frames"] > 20
    # the reading client got every 20th frame of the 200 Hz stream: none lost
    seqs = np.array([f["seq"] for f in frames])
    assert np.all(np.diff(seqs) == 20)
    np.testing.assert_allclose(np.diff([f["sim_time"] for f in frames]), 0.1, atol=1e-9)
    assert frames[-1]["sim_time"] > frames[0]["sim_time"]
    metrics = {
        line.split(" ")[0]: float(line.split(" ")[1])
        for line in _get(port, "/metrics").splitlines()
        if line and not line.startswith("#")
    }
    assert metrics["uvms_dropped_frames_total"] > 20
    assert engine.status.running and engine.alive


def _get(port: int, path: str) -> str:
    import httpx

    return httpx.get(f"http://127.0.0.1:{port}{path}", timeout=10).text
