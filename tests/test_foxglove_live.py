"""The Foxglove live server: a protocol client sees the same channels and schemas as the MCAP
export, and a row logged live arrives as the same message."""

from __future__ import annotations

import json
import struct
import time

import numpy as np
import pytest

from backend.recording.export import Selection, export
from backend.recording.live import FoxgloveLive
from backend.recording.store import Store
from backend.recording.synthetic import row_values, write_segment
from backend.recording.writer import Recorder

MODES = {"depth": "asmc", "heading": "asmc"}


def _mcap_channels(tmp_path) -> dict[str, tuple[str, str]]:
    from mcap.reader import make_reader

    rec = Recorder(tmp_path / "rec")
    rec.start_session()
    write_segment(rec, 0.2, markers=[(0.1, "m")])
    rec.close()
    with Store(tmp_path / "rec") as st:
        path = export(st, "mcap", Selection("latest"), tmp_path / "x.mcap")
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    schemas = summary.schemas
    return {
        c.topic: (schemas[c.schema_id].name, schemas[c.schema_id].data.decode())
        for c in summary.channels.values()
    }


def test_live_channels_and_messages_match_the_mcap_export(tmp_path):
    from websockets.sync.client import connect

    live = FoxgloveLive(port=0)
    try:
        live.on_segment("pool-depth", ["ndo-asmc"], False, "start", {})
        live.on_rows([("ndo-asmc", {"depth": "ndo-asmc", "heading": "ndo-asmc"},
                       row_values(0.0, 0))])  # fmt: skip
        url = f"ws://127.0.0.1:{live.port}"
        with connect(url, subprotocols=["foxglove.sdk.v1"]) as ws:
            advertised: dict[str, dict] = {}
            end = time.monotonic() + 10
            while "/vehicle/depth" not in advertised or "/markers" not in advertised:
                assert time.monotonic() < end, f"advertised only {sorted(advertised)}"
                msg = json.loads(ws.recv(timeout=5))
                if msg["op"] == "advertise":
                    advertised.update({c["topic"]: c for c in msg["channels"]})
            exported = _mcap_channels(tmp_path)
            live_view = {t: (c["schemaName"], c["schema"]) for t, c in advertised.items()}
            assert live_view == exported
            assert {c["encoding"] for c in advertised.values()} == {"json"}
            assert {c["schemaEncoding"] for c in advertised.values()} == {"jsonschema"}
            sub = {"op": "subscribe", "subscriptions": [
                {"id": 7, "channelId": advertised["/vehicle/depth"]["id"]},
                {"id": 8, "channelId": advertised["/markers"]["id"]}]}  # fmt: skip
            ws.send(json.dumps(sub))
            time.sleep(0.3)  # the subscription reaches the server's threads
            row = row_values(0.01, 0)
            before = time.time_ns()
            live.on_rows([("ndo-asmc", {"depth": "ndo-asmc", "heading": "ndo-asmc"}, row)])
            live.on_marker("live marker", 0.01)
            after = time.time_ns()
            got: dict[int, tuple[int, dict]] = {}
            while len(got) < 2:
                data = ws.recv(timeout=5)
                if isinstance(data, bytes) and data[0] == 1:
                    sub_id, log_time = struct.unpack_from("<IQ", data, 1)
                    got[sub_id] = (log_time, json.loads(data[13:]))
        log_time, body = got[7]
        ts = body["timestamp"]
        assert ts["sec"] * 1_000_000_000 + ts["nsec"] == log_time
        assert body["t_s"] == 0.01 and body["plant"] == "vehicle"
        assert body["depth_mode"] == "ndo-asmc" and body["segment"] == 0
        assert body["depth_m"] == row[1]
        # stamped with the wall clock (the row carried no sample time: when it arrived)
        assert before <= log_time <= got[8][0] <= after
        assert got[8][1]["note"] == "live marker" and got[8][1]["t_s"] == 0.01
    finally:
        live.stop()


def test_a_busy_port_is_a_clear_error():
    live = FoxgloveLive(port=0)
    try:
        with pytest.raises(Exception, match=r"(?i)address|in use|bind"):
            FoxgloveLive(port=live.port)
    finally:
        live.stop()


def test_uvms_serve_with_a_foxglove_port_publishes_the_live_session(tmp_path):
    from test_client import _free_port, start_server, stop_server
    from websockets.sync.client import connect

    port = _free_port()
    proc, c, _ = start_server(tmp_path, UVMS_FOXGLOVE_PORT=str(port), UVMS_RECORD="0")
    try:
        assert c.recording()["enabled"] is False  # the live server works without recording
        c.start()
        with connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"]) as ws:
            chans: dict[str, int] = {}
            end = time.monotonic() + 20
            while "/vehicle/depth" not in chans:
                assert time.monotonic() < end, f"advertised only {sorted(chans)}"
                msg = ws.recv(timeout=10)
                if isinstance(msg, str) and json.loads(msg)["op"] == "advertise":
                    chans.update({ch["topic"]: ch["id"] for ch in json.loads(msg)["channels"]})
            sub = [{"id": 1, "channelId": chans["/vehicle/depth"]},
                   {"id": 2, "channelId": chans["/events"]}]  # fmt: skip
            ws.send(json.dumps({"op": "subscribe", "subscriptions": sub}))
            c.set_setpoints(depth=1.5)
            seen: dict[int, list[dict]] = {1: [], 2: []}
            while len(seen[1]) < 5 or not seen[2]:
                assert time.monotonic() < end + 20, f"got {[len(v) for v in seen.values()]}"
                data = ws.recv(timeout=10)
                if isinstance(data, bytes) and data[0] == 1:
                    sub_id = struct.unpack_from("<I", data, 1)[0]
                    seen[sub_id].append(json.loads(data[13:]))
        t = [m["t_s"] for m in seen[1]]
        np.testing.assert_allclose(np.diff(t), 0.01, atol=1e-9)  # every control tick, in order
        assert any(m["message"].startswith("setpoints") for m in seen[2])
    finally:
        stop_server(proc)
