"""Scenarios and compare mode."""

from __future__ import annotations

from fastapi import APIRouter, Depends

from backend.auth import Role
from backend.commands import CompareBody, ScenarioLoadBody
from backend.errors import responses
from backend.responses import Ack, CompareSet, ScenarioInfo, ScenarioLoaded, Scenarios
from backend.routes.deps import COMMANDS, READ, EngineDep, access
from backend.session import uvms_scenarios

router = APIRouter(prefix="/api", tags=["scenarios"], responses=responses())


@router.get("/scenarios", dependencies=[Depends(READ)], responses=responses())
async def get_scenarios(engine: EngineDep) -> Scenarios:
    """The shipped `uvms` scenarios and the one loaded."""
    listed = [ScenarioInfo(name=n, description=d) for n, d in uvms_scenarios().items()]
    return Scenarios(current=engine.status.scenario, scenarios=listed)


@router.post(
    "/scenarios/load",
    dependencies=[Depends(access(Role.PILOT, lease=True, budget=COMMANDS))],
    name="load_scenario",
    responses=responses(400, 413, 422, 503),
)
async def load_scenario(body: ScenarioLoadBody, engine: EngineDep) -> Ack[ScenarioLoaded]:
    """Load a scenario and reset to its initial state."""
    return await engine.call("load_scenario", body)


@router.put(
    "/compare",
    dependencies=[Depends(access(Role.PILOT, lease=True, budget=COMMANDS))],
    name="compare",
    responses=responses(400, 413, 422, 503),
)
async def put_compare(body: CompareBody, engine: EngineDep) -> Ack[CompareSet]:
    """Compare mode: three plants (PID, ASMC, NDO-ASMC) in lockstep, restarted at t = 0."""
    return await engine.call("compare", body)
