"""The physics process itself: restart on request (`Engine.restart`)."""

from __future__ import annotations

import asyncio

from fastapi import APIRouter
from pydantic import BaseModel, Field

from backend.errors import responses
from backend.routes.deps import EngineDep

router = APIRouter(prefix="/api", tags=["session"], responses=responses())


class Restarted(BaseModel):
    ok: bool = True
    restarts: int = Field(description="restarts so far")
    physics: str = Field(description="the supervisor's view after the restart: ok, down, stalled")


@router.post("/engine/restart", name="engine_restart", responses=responses(503))
async def restart(engine: EngineDep) -> Restarted:
    """Kill the physics process (dead, stalled or running) and start a new one from the last
    known operator state; the plant starts again at t = 0."""
    await asyncio.to_thread(engine.restart, "restart requested")
    engine.broadcast(engine.physics_status())
    return Restarted(restarts=engine.restarts, physics=engine.condition()[0])
