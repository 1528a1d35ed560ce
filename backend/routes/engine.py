"""The physics process itself: restart on request (`Engine.restart`)."""

from __future__ import annotations

import asyncio

from fastapi import APIRouter, Depends
from pydantic import BaseModel, Field

from backend.auth import Role
from backend.errors import responses
from backend.routes.deps import COMMANDS, EngineDep, access

router = APIRouter(prefix="/api", tags=["session"], responses=responses())


class Restarted(BaseModel):
    ok: bool = True
    restarts: int = Field(description="restarts so far")
    physics: str = Field(description="the supervisor's view after the restart: ok, down, stalled")
    joined: bool = Field(
        False, description="true: a restart was already under way; this request waited for it"
    )


@router.post(
    "/engine/restart",
    dependencies=[Depends(access(Role.ADMIN, budget=COMMANDS))],
    name="engine_restart",
    responses=responses(503),
)
async def restart(engine: EngineDep) -> Restarted:
    """Kill the physics process (dead, stalled or running) and start a new one that continues
    from its newest snapshot (taken about every second and after commands; the event
    `physics_restart` says what was lost). One at a time: a request while a restart is under
    way waits for it (`joined`) instead of starting another."""
    started = await asyncio.to_thread(engine.restart, "restart requested")
    engine.broadcast(engine.physics_status())
    return Restarted(restarts=engine.restarts, physics=engine.condition()[0], joined=not started)
