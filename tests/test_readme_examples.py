"""The README's curl examples and every script in examples/ run as written against a real
server (issue 23.7), and the client says "paused" instead of waiting for a sim time a paused
session never reaches."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time

import pytest
from test_client import ADMIN_TOKEN, PILOT_TOKEN, REPO, start_server, stop_server

from backend.client import ConsoleError


def readme_curl_block() -> str:
    """The README's first shell block that calls the API with curl."""
    text = (REPO / "README.md").read_text()
    for block in re.findall(r"```sh\n(.*?)```", text, re.S):
        if "curl" in block and "/api/" in block:
            return block
    raise AssertionError("README.md has no curl example of the API")


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    proc, c, _ = start_server(tmp_path_factory.mktemp("readme"))
    c.release_control()  # the examples take control themselves
    yield c
    stop_server(proc)


def test_the_readmes_curl_examples_work_as_written(server):
    c = server
    port = c.url.rsplit(":", 1)[1]
    block = readme_curl_block().replace("localhost:8000", f"localhost:{port}")
    block = block.replace("export UVMS_TOKEN=...", f"export UVMS_TOKEN={ADMIN_TOKEN}")
    env = {**os.environ, "UVMS_TOKEN": ADMIN_TOKEN}
    out = subprocess.run(["bash", "-e", "-c", block], capture_output=True, text=True, env=env,
                         timeout=120)  # fmt: skip
    assert out.returncode == 0, out.stderr + out.stdout
    applied = {e["command"]: e for e in c.events()["events"] if e["ok"]}
    assert {"setpoints", "controller", "add_disturbance", "compare"} <= set(applied)
    assert c.setpoints()["depth"] == 2.5
    assert c.state()["compare"] is True
    assert c.request("GET", "/api/lease")["holder"] is None  # control given back
    c.take_control()
    c.set_compare(False)
    c.clear_disturbances()
    c.release_control()


OFFLINE = {"train_sb3.py"}
"""Examples that talk to no console: train_sb3.py trains with the optional extra `learn`
(Stable-Baselines3), which `make test` never needs."""


@pytest.mark.parametrize(
    "script", sorted(p.name for p in (REPO / "examples").glob("*.py") if p.name not in OFFLINE)
)
def test_every_example_runs_as_written_and_leaves_the_server_as_it_was(server, script):
    c = server
    c.take_control()
    c.start()
    c.release_control()
    env = {**os.environ, "UVMS_TOKEN": PILOT_TOKEN, "PYTHONPATH": str(REPO)}
    # at 10x, not the fastest: frames come at the telemetry rate in wall time, so a 3 s window
    # run as fast as the plant goes is a handful of frames on a fast machine (it gave 3 once)
    args = {"paper_disturbance.py": ["--onset", "1", "--duration", "3", "--tail", "0.2",
                                     "--scale", "10"]}  # fmt: skip
    out = subprocess.run(
        [sys.executable, str(REPO / "examples" / script), "--url", c.url, *args.get(script, [])],
        capture_output=True, text=True, env=env, timeout=600,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr + out.stdout
    st = c.state()
    assert st["running"] is True and st["time_scale"] == 1.0  # not left paused or fast
    usage = (REPO / "examples" / script).read_text().split('"""')[1]
    assert "token" in usage.lower()  # the usage line says how to give the token


def test_waiting_for_a_sim_time_while_paused_says_paused_and_run_for_runs(server):
    c = server
    c.take_control()
    try:
        c.pause()
        t = c.state()["sim_time"]
        start = time.monotonic()
        with pytest.raises(ConsoleError, match="paused") as exc:
            c.telemetry(until_sim_time=t + 5.0)
        assert exc.value.status == 409 and time.monotonic() - start < 10
        reached = c.run_for(0.5)
        st = c.state()
        assert st["running"] is False and t + 0.5 <= reached == st["sim_time"] < t + 5.0
    finally:
        c.start()
        c.release_control()
