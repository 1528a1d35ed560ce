"""The Python client against a real server (`uvms serve` in a child process on a free port, no
3D view), and the example script that compares ASMC and NDO-ASMC under the paper's load."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from backend.client import Console, ConsoleError

REPO = Path(__file__).resolve().parents[1]
PILOT_TOKEN = "pilot-token-for-tests-0123456789"
ADMIN_TOKEN = "admin-token-for-tests-0123456789"  # the fixtures' console: may also delete


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server(tmp: Path, **env: str) -> tuple[subprocess.Popen, Console, Path]:
    port = _free_port()
    log = tmp / f"serve-{port}.log"
    full = {**os.environ, "UVMS_HOST": "127.0.0.1", "UVMS_PORT": str(port),
            "UVMS_VIEWER_PORT": "0", "UVMS_RECORDINGS_DIR": str(tmp / "recordings"),
            "UVMS_PILOT_TOKEN": PILOT_TOKEN, "UVMS_ADMIN_TOKEN": ADMIN_TOKEN,
            "PYTHONPATH": str(REPO), **env}  # fmt: skip
    with open(log, "wb") as out:
        proc = subprocess.Popen(
            [sys.executable, "-m", "cli", "serve", "--log-level", "warning"],
            cwd=REPO, env=full, stdout=out, stderr=subprocess.STDOUT,
        )  # fmt: skip
    c = Console(f"http://127.0.0.1:{port}", timeout=20, token=ADMIN_TOKEN)
    end = time.monotonic() + 120
    while True:
        try:
            if c.health()["status"] == "ok":
                c.take_control()  # commands need the pilot's lease
                return proc, c, log
        except ConsoleError:
            pass
        if proc.poll() is not None or time.monotonic() > end:
            proc.kill()
            raise AssertionError(f"server did not start:\n{log.read_text()[-3000:]}")
        time.sleep(0.2)


def stop_server(proc: subprocess.Popen) -> None:
    proc.terminate()
    try:
        proc.wait(20)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(5)


@pytest.fixture(scope="module")
def live(tmp_path_factory):
    proc, c, _ = start_server(tmp_path_factory.mktemp("client"))
    yield c
    stop_server(proc)


def test_client_commands_telemetry_and_errors(live):
    c = live
    c.load_scenario("pool-depth")
    c.pause()
    assert c.state()["running"] is False
    ack = c.set_setpoints(depth=2.0)
    assert ack["ok"] and ack["result"]["depth"] == 2.0
    assert c.set_controller("depth", "asmc")["ok"]
    assert c.controllers()["channels"]["depth"]["mode"] == "asmc"
    with pytest.raises(ConsoleError) as bad:
        c.set_setpoints(depth=1000.0)
    assert bad.value.status == 422 and "depth" in bad.value.message
    assert "less than or equal to 300" in str(bad.value)
    with pytest.raises(ConsoleError, match="404 not_found: id: no disturbance 'nope'"):
        c.remove_disturbance("nope")
    did = c.add_disturbance("step", axis="Z", magnitude=5.0, t_on=0.5)
    assert any(d["id"] == did for d in c.disturbances())
    c.set_time_scale(2.0)  # frames paced by sim time: 50 per sim second
    c.start()
    t0 = c.state()["sim_time"]
    tel = c.telemetry(until_sim_time=t0 + 1.0)
    assert len(tel) >= 3 and tel.values.shape[1:] == (1, len(tel.channels))
    assert tel.sim_time[-1] >= t0 + 1.0 and np.all(np.diff(tel.seq) > 0)
    np.testing.assert_array_equal(tel["t_s"][:, 0], tel.sim_time)
    assert tel.plants == ["asmc/ndo-asmc"]
    assert c.wait_sim_time(t0 + 1.5) >= t0 + 1.5
    c.pause()
    with pytest.raises(KeyError, match="no channel 'depth'"):
        tel["depth"]
    ev = c.events()
    assert any(e["command"] == "setpoints" and not e["ok"] for e in ev["events"])


def test_background_telemetry_while_the_script_commands(live):
    """Console.stream reads frames in a thread while the script commands: a setpoint sent
    meanwhile shows in the stream's frames, and stop() returns everything that arrived."""
    c = live
    c.pause()
    c.set_time_scale(2.0)
    with c.stream() as bg:
        assert "depth_setpoint_m" in bg.channels
        t0 = c.run_for(0.5)  # commands go on while the thread reads
        c.set_setpoints(depth=2.5)
        t1 = c.run_for(1.0)
        last = bg.latest()
        assert last is not None and last["sim_time"] >= t0
        mid = bg.snapshot()
        assert len(mid) >= 3 and np.all(np.diff(mid.seq) > 0)
    tel = bg.stop()  # idempotent after the with block
    assert len(tel) >= len(mid) and tel.sim_time[-1] >= t1 - 0.1
    assert tel["depth_setpoint_m"][-1, 0] == pytest.approx(2.5)
    assert tel["depth_setpoint_m"][0, 0] != pytest.approx(2.5)  # the change arrived meanwhile
    # a bounded buffer keeps the newest frames
    with c.stream(max_frames=2) as small:
        c.run_for(0.3)
        assert len(small) <= 2


def test_commands_need_the_lease_and_a_second_pilot_sees_who_holds_it(live):
    other = Console(live.url, timeout=20, token=PILOT_TOKEN, name="second")
    with pytest.raises(ConsoleError, match="409"):
        other.take_control()  # held by the first console: taken over only with force
    with pytest.raises(ConsoleError, match="lease"):
        other.set_setpoints(depth=1.0)  # a token without the lease does not command
    assert live.set_setpoints(depth=1.5)["ok"]


def test_an_unreachable_server_is_a_clear_error():
    c = Console(f"http://127.0.0.1:{_free_port()}", timeout=2)
    with pytest.raises(ConsoleError, match="unreachable"):
        c.state()


def test_the_paper_disturbance_example_runs_against_a_live_server(live, capsys):
    sys.path.insert(0, str(REPO / "examples"))
    try:
        import paper_disturbance
    finally:
        sys.path.pop(0)
    live.release_control()  # one pilot at a time: the example takes the lease itself
    try:
        code = paper_disturbance.main(
            ["--url", live.url, "--token", PILOT_TOKEN, "--onset", "1", "--duration", "4",
             "--tail", "0.2"]
        )  # fmt: skip
    finally:
        live.take_control()
    out = capsys.readouterr().out
    assert code == 0, out
    rows = {line.split()[0]: line.split()[1:] for line in out.splitlines()[2:4]}
    assert set(rows) == {"asmc", "ndo-asmc"}
    for values in rows.values():
        rms, peak, _, load, frames = map(float, values)
        assert 0 < rms <= peak < 0.5 and load > 1.0 and frames >= 5
    assert "ASMC / NDO-ASMC" in out


def _negotiated_extensions(c: Console) -> str | None:
    """The Sec-WebSocket-Extensions the server accepted, offering permessage-deflate (as
    browsers and the websockets library do)."""
    import asyncio

    import websockets

    async def go() -> str | None:
        url = c.url.replace("http", "ws", 1) + f"/ws/telemetry?token={ADMIN_TOKEN}"
        async with websockets.connect(url, compression="deflate") as ws:
            return ws.response.headers.get("Sec-WebSocket-Extensions")

    return asyncio.run(go())


def test_websocket_compression_is_off_by_default_and_a_setting_turns_it_on(live, tmp_path):
    assert _negotiated_extensions(live) is None  # one compressor per client: off by default
    proc, c, _ = start_server(tmp_path, UVMS_WS_COMPRESSION="1")
    try:
        assert "permessage-deflate" in (_negotiated_extensions(c) or "")
    finally:
        stop_server(proc)
