"""Disturbances: list, add (one typed body per kind), remove one, clear."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Body, Depends, Path

from backend.auth import Role
from backend.commands import AddDisturbanceArgs, DisturbanceIdArgs, DisturbanceSpec
from backend.errors import responses
from backend.responses import Ack, DisturbanceAdded, Disturbances, Removed
from backend.routes.deps import COMMANDS, READ, EngineDep, access

router = APIRouter(prefix="/api", tags=["disturbances"], responses=responses())


@router.get("/disturbances", dependencies=[Depends(READ)], responses=responses(503))
async def get_disturbances(engine: EngineDep) -> Disturbances:
    return Disturbances(disturbances=await engine.call("get_disturbances"))


@router.post(
    "/disturbances",
    dependencies=[Depends(access(Role.PILOT, lease=True, budget=COMMANDS))],
    name="add_disturbance",
    responses=responses(400, 409, 413, 422, 503),
)
async def add_disturbance(
    spec: Annotated[DisturbanceSpec, Body()], engine: EngineDep
) -> Ack[DisturbanceAdded]:
    """Add one; `t_on`/`t_off` count from the moment it applies (409: the id exists)."""
    return await engine.call("add_disturbance", AddDisturbanceArgs(spec=spec))


@router.delete(
    "/disturbances/{id}",
    dependencies=[Depends(access(Role.PILOT, lease=True, budget=COMMANDS))],
    name="remove_disturbance",
    responses=responses(404, 422, 503),
)
async def remove_disturbance(
    id: Annotated[str, Path(max_length=200)], engine: EngineDep
) -> Ack[Removed]:
    return await engine.call("remove_disturbance", DisturbanceIdArgs(id=id))


@router.delete(
    "/disturbances",
    dependencies=[Depends(access(Role.PILOT, lease=True, budget=COMMANDS))],
    name="clear_disturbances",
    responses=responses(503),
)
async def clear_disturbances(engine: EngineDep) -> Ack[Removed]:
    return await engine.call("clear_disturbances")
