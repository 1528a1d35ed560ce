"""Shared fixtures: the paper runs are computed once per session (each takes ~0.5 s); a paused
console app behind a test client, one per test module (its own physics process).

Test clients talk to `http://localhost` (not starlette's default `testserver`, which the Host
allow-list of `backend.guard` refuses, as it would any name that is not the server's). A test
client of the console app, once started (`with TestClient(app) as c`), sends the app's admin
token and holds an admin lease without a watchdog (`backend.auth`), so tests that are not about
authority command as before; `tests/test_authority.py` clears these headers to test the rules.
"""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile

import pytest

# Servers started by the tests record (recording is on by default) and list campaigns: into
# temporary directories, never the user's data directory nor the repo's out/, and one of each per
# process, so pytest-xdist's workers (`make test` runs two) never share one.
if "UVMS_RECORDINGS_DIR" not in os.environ:
    os.environ["UVMS_RECORDINGS_DIR"] = tempfile.mkdtemp(prefix="uvms-test-recordings-")
    atexit.register(shutil.rmtree, os.environ["UVMS_RECORDINGS_DIR"], True)
if "UVMS_CAMPAIGNS_DIR" not in os.environ:
    os.environ["UVMS_CAMPAIGNS_DIR"] = tempfile.mkdtemp(prefix="uvms-test-campaigns-")
    atexit.register(shutil.rmtree, os.environ["UVMS_CAMPAIGNS_DIR"], True)
from fastapi.testclient import TestClient
from starlette import testclient as _starlette_testclient

from backend.app import create_app
from backend.settings import Settings
from sim.reduced.simulate import run_reduced
from sim.scenario import load_scenario

_init = _starlette_testclient.TestClient.__init__


def _local_init(self, app, base_url: str = "http://localhost", *args, **kwargs):
    _init(self, app, base_url, *args, **kwargs)


_ws_connect = _starlette_testclient.TestClient.websocket_connect


def _local_ws_connect(self, url: str, *args, **kwargs):
    return _ws_connect(
        self, "ws://localhost" + url if url.startswith("/") else url, *args, **kwargs
    )


_enter = _starlette_testclient.TestClient.__enter__


def _enter_with_authority(self):
    client = _enter(self)
    tokens = getattr(getattr(self.app, "state", None), "tokens", None)
    if tokens is not None:
        client.headers["Authorization"] = f"Bearer {tokens.by_role['admin']}"
        r = client.post("/api/lease", json={"name": "pytest", "watchdog": False, "force": True})
        assert r.status_code == 200, r.text
        client.headers["X-Lease"] = r.json()["lease"]
        client.app.state.limiter.rate = client.app.state.limiter.burst = 1e6
    return client


_starlette_testclient.TestClient.__init__ = _local_init
_starlette_testclient.TestClient.__enter__ = _enter_with_authority
_starlette_testclient.TestClient.websocket_connect = _local_ws_connect


@pytest.fixture(scope="session")
def paper_scenario():
    return load_scenario("paper")


@pytest.fixture(scope="session")
def paper_runs(paper_scenario):
    return {c: run_reduced(paper_scenario, c) for c in ("asmc", "ndo-asmc")}


@pytest.fixture(scope="module")
def paused_client():
    """The console API with the 3D view off, started paused."""
    app = create_app(Settings(viewer_port=0, start_paused=True))
    with TestClient(app) as c:
        yield c


# Where the suite's time goes, per file: under `make test` pytest-xdist keeps a file on one
# worker (`--dist loadfile`), so the longest file bounds the wall time. The controller adds up
# each file's setup, call and teardown times (module fixtures included) from the reports the
# workers send, and prints the longest files at the end.
_FILE_SECONDS: dict[str, float] = {}


def pytest_runtest_logreport(report: pytest.TestReport) -> None:
    path = report.nodeid.split("::", 1)[0]
    _FILE_SECONDS[path] = _FILE_SECONDS.get(path, 0.0) + report.duration


def pytest_terminal_summary(terminalreporter, exitstatus, config) -> None:
    if getattr(config, "workerinput", None) is not None or len(_FILE_SECONDS) < 2:
        return  # a worker's own summary, or one file: nothing to compare
    total = sum(_FILE_SECONDS.values())
    longest = sorted(_FILE_SECONDS.items(), key=lambda kv: -kv[1])[:15]
    terminalreporter.write_sep("-", f"longest files ({total:.0f} s of tests in all)")
    for path, seconds in longest:
        terminalreporter.write_line(f"{seconds:8.1f} s  {path}")


# The order pytest-xdist hands files to its workers in (`make test`: `--dist loadfile
# --no-loadscope-reorder`): the longest files first, so no long file starts last and leaves the
# other workers idle at the end (xdist's own order, by number of tests, started the 3-test,
# 37 s test_recording_server.py among the last). Seconds on an idle 2-core machine, from the
# list above (`make test` on main at 233eac0, 2026-12-21: the compiled arm servo cut
# test_hard_push from 73 s to 15 s); the other files follow in their usual order. Only when
# each file starts changes: every test still runs, a file's tests in their own order.
LONGEST_FILES = {
    "tests/test_batch.py": 77.5,
    "tests/test_command_semantics.py": 72.4,
    "tests/test_fast_closed_loop.py": 62.5,
    "tests/test_campaign.py": 37.3,
    "tests/test_closed_loop.py": 30.2,
    "tests/test_authority.py": 28.1,
    "tests/test_recording_server.py": 27.6,
    "tests/test_restart_restore.py": 25.4,
    "tests/test_abuse.py": 22.1,
    "tests/test_replay_views.py": 20.6,
    "tests/test_session_meta.py": 20.2,
    "tests/test_backend_engine.py": 18.9,
    "tests/test_campaigns_api.py": 17.2,
    "tests/test_supervision.py": 16.4,
    "tests/test_client.py": 15.7,
}


def pytest_collection_modifyitems(session, config, items) -> None:
    def seconds(item: pytest.Item) -> float:
        return LONGEST_FILES.get(item.nodeid.split("::", 1)[0], 0.0)

    items.sort(key=lambda item: -seconds(item))  # stable: the rest keep their order
