"""The arm: joint state and limits, joint targets, presets."""

from __future__ import annotations

from fastapi import APIRouter, Depends

from backend.auth import Role
from backend.commands import ArmPresetBody, ArmTargetBody
from backend.errors import responses
from backend.responses import Ack, Arm, ArmTarget
from backend.routes.deps import COMMANDS, READ, EngineDep, access

router = APIRouter(prefix="/api", tags=["arm"], responses=responses())


@router.get("/arm", dependencies=[Depends(READ)], responses=responses(503))
async def get_arm(engine: EngineDep) -> Arm:
    return await engine.call("get_arm")


@router.put(
    "/arm",
    dependencies=[Depends(access(Role.PILOT, lease=True, budget=COMMANDS))],
    name="arm",
    responses=responses(400, 413, 422, 503),
)
async def put_arm(body: ArmTargetBody, engine: EngineDep) -> Ack[ArmTarget]:
    """Joint targets, deg (clipped to the limits, followed at most at the velocity limit)."""
    return await engine.call("arm", body)


@router.post(
    "/arm/preset",
    dependencies=[Depends(access(Role.PILOT, lease=True, budget=COMMANDS))],
    name="arm_preset",
    responses=responses(400, 413, 422, 503),
)
async def arm_preset(body: ArmPresetBody, engine: EngineDep) -> Ack[ArmTarget]:
    return await engine.call("arm_preset", body)
