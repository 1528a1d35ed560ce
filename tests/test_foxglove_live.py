"""The Foxglove live server: a protocol client sees the same channels and schemas as the MCAP
export, and a row logged live arrives as the same message."""

from __future__ import annotations

import contextlib
import json
import struct
import time

import numpy as np
import pytest
from waiting import wait_for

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
            row = row_values(0.01, 0)
            before = time.time_ns()
            got: dict[int, tuple[int, dict]] = {}

            def both_arrived() -> bool:
                """Log the row and the marker; read what comes back for a moment. Until the
                subscription has reached the server's threads, nothing does: log again."""
                live.on_rows([("ndo-asmc", {"depth": "ndo-asmc", "heading": "ndo-asmc"}, row)])
                live.on_marker("live marker", 0.01)
                with contextlib.suppress(TimeoutError):
                    while len(got) < 2:
                        data = ws.recv(timeout=0.5)
                        if isinstance(data, bytes) and data[0] == 1:
                            sub_id, log_time = struct.unpack_from("<IQ", data, 1)
                            got[sub_id] = (log_time, json.loads(data[13:]))
                return len(got) == 2

            wait_for(both_arrived)
            after = time.time_ns()
        log_time, body = got[7]
        ts = body["timestamp"]
        assert ts["sec"] * 1_000_000_000 + ts["nsec"] == log_time
        assert body["t_s"] == 0.01 and body["plant"] == "vehicle"
        assert body["depth_mode"] == "ndo-asmc" and body["segment"] == 0
        assert body["depth_m"] == row[1]
        # stamped with the wall clock (the row carried no sample time: when it arrived)
        assert before <= log_time <= after and before <= got[8][0] <= after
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


VIEWER = "viewer-token-for-tests-0123456789"


def test_uvms_serve_with_a_foxglove_port_publishes_the_live_session(tmp_path):
    """With the viewer token, under either name of the protocol: rows every control tick,
    stamped with the wall clock, commands on /events and posted markers on /markers (also
    with recording off, but for markers, which need a recording)."""
    from test_client import _free_port, start_server, stop_server
    from websockets.sync.client import connect

    port = _free_port()
    proc, c, _ = start_server(tmp_path, UVMS_FOXGLOVE_PORT=str(port), UVMS_VIEWER_TOKEN=VIEWER)
    try:
        c.set_time_scale(4.0)
        c.start()
        c.wait_sim_time(6.0)  # the live feed is stamped with the wall clock, not sim time
        c.set_time_scale(1.0)
        for protocol in ("foxglove.websocket.v1", "foxglove.sdk.v1"):
            url = f"ws://127.0.0.1:{port}/?token={VIEWER}"
            with connect(url, subprotocols=[protocol]) as ws:  # type: ignore[list-item]
                assert ws.subprotocol == protocol
                chans: dict[str, int] = {}
                end = time.monotonic() + 20
                while "/vehicle/depth" not in chans:
                    assert time.monotonic() < end, f"advertised only {sorted(chans)}"
                    msg = ws.recv(timeout=10)
                    if isinstance(msg, str) and json.loads(msg)["op"] == "advertise":
                        chans.update({ch["topic"]: ch["id"] for ch in json.loads(msg)["channels"]})
                sub = [{"id": 1, "channelId": chans["/vehicle/depth"]},
                       {"id": 2, "channelId": chans["/events"]},
                       {"id": 3, "channelId": chans["/markers"]}]  # fmt: skip
                ws.send(json.dumps({"op": "subscribe", "subscriptions": sub}))
                time.sleep(0.3)  # the subscription reaches the server's thread
                c.set_setpoints(depth=1.5)
                c.marker(f"marker over {protocol}")
                seen: dict[int, list[tuple[int, dict]]] = {1: [], 2: [], 3: []}
                while len(seen[1]) < 5 or not seen[2] or not seen[3]:
                    assert time.monotonic() < end + 20, f"got {[len(v) for v in seen.values()]}"
                    data = ws.recv(timeout=10)
                    if isinstance(data, bytes) and data[0] == 1:
                        sub_id, log_time = struct.unpack_from("<IQ", data, 1)
                        seen[sub_id].append((log_time, json.loads(data[13:])))
                got_at = time.time()
            t = [m["t_s"] for _, m in seen[1]]
            np.testing.assert_allclose(np.diff(t), 0.01, atol=1e-9)  # every tick, in order
            assert t[0] > 5.0
            for log_time, _ in seen[1]:  # the wall clock, not seconds of sim time behind it
                assert got_at - 2.0 < log_time / 1e9 <= got_at
            assert any(m["message"].startswith("setpoints") for _, m in seen[2])
            assert [m["note"] for _, m in seen[3]] == [f"marker over {protocol}"]
        c.set_recording(False)  # the live server works without recording
        with connect(f"ws://127.0.0.1:{port}/?token={VIEWER}",
                     subprotocols=["foxglove.sdk.v1"]) as ws:  # type: ignore[list-item]  # fmt: skip
            assert json.loads(ws.recv(timeout=10))["op"] == "serverInfo"
    finally:
        stop_server(proc)


def _handshake_status(url: str, headers: dict[str, str]) -> int:
    """The HTTP status of a websocket upgrade with exactly these Host/Origin headers."""
    import socket
    from urllib.parse import urlsplit

    parts = urlsplit(url)
    head = {"Host": parts.netloc, "Upgrade": "websocket", "Connection": "Upgrade",
            "Sec-WebSocket-Key": "dGhlIHNhbXBsZSBub25jZQ==", "Sec-WebSocket-Version": "13",
            "Sec-WebSocket-Protocol": "foxglove.sdk.v1", **headers}  # fmt: skip
    target = parts.path + (f"?{parts.query}" if parts.query else "")
    req = f"GET {target} HTTP/1.1\r\n" + "".join(f"{k}: {v}\r\n" for k, v in head.items())
    with socket.create_connection((parts.hostname, parts.port), timeout=10) as s:
        s.sendall((req + "\r\n").encode())
        return int(s.recv(200).split()[1])


def test_the_live_server_needs_a_token_and_the_servers_host_and_origin(tmp_path):
    """No token, a wrong one, a foreign Origin or Host: refused at the handshake, so a page
    of another site cannot read /events (every command with its parameters)."""
    from test_client import _free_port, start_server, stop_server
    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect

    port = _free_port()
    proc, _, _ = start_server(tmp_path, UVMS_FOXGLOVE_PORT=str(port), UVMS_VIEWER_TOKEN=VIEWER,
                              UVMS_RECORD="0")  # fmt: skip
    base = f"ws://127.0.0.1:{port}/"
    proto = ["foxglove.sdk.v1"]
    try:
        cases = [
            (base, {}, 401),
            (base + "?token=guess", {}, 401),
            (base + f"?token={VIEWER}", {"Origin": "http://evil.example"}, 403),
            (base + f"?token={VIEWER}", {"Host": "evil.example"}, 421),
        ]
        for url, headers, status in cases:
            assert _handshake_status(url, headers) == status, (url, headers)
            with pytest.raises(InvalidStatus) as exc:  # and so a protocol client sees it
                connect(url, subprotocols=proto, additional_headers=headers)  # type: ignore[arg-type]
            assert exc.value.response.status_code in (status, 400), (url, headers)
        # the page's own origin and a bearer token are fine
        own = {"Origin": f"http://127.0.0.1:{port}", "Authorization": f"Bearer {VIEWER}"}
        with connect(base, subprotocols=proto, additional_headers=own) as ws:  # type: ignore[arg-type]
            assert json.loads(ws.recv(timeout=10))["op"] == "serverInfo"
    finally:
        stop_server(proc)
