"""Shared fixtures: the paper runs are computed once per session (each takes ~0.5 s)."""

from __future__ import annotations

import pytest

from sim.reduced.simulate import run_reduced
from sim.scenario import load_scenario


@pytest.fixture(scope="session")
def paper_scenario():
    return load_scenario("paper")


@pytest.fixture(scope="session")
def paper_runs(paper_scenario):
    return {c: run_reduced(paper_scenario, c) for c in ("asmc", "ndo-asmc")}
