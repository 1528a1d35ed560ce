"""Shared fixtures: the paper runs are computed once per session (each takes ~0.5 s); a paused
console app behind a test client, one per test module (its own physics process)."""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile

import pytest

# Servers started by the tests record (recording is on by default): into a temporary
# directory, never the user's data directory.
if "UVMS_RECORDINGS_DIR" not in os.environ:
    _REC = tempfile.mkdtemp(prefix="uvms-test-recordings-")
    os.environ["UVMS_RECORDINGS_DIR"] = _REC
    atexit.register(shutil.rmtree, _REC, True)
from fastapi.testclient import TestClient

from backend.app import create_app
from backend.settings import Settings
from sim.reduced.simulate import run_reduced
from sim.scenario import load_scenario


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
