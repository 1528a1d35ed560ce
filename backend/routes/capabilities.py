"""What a client builds its controls from (`backend.capabilities`)."""

from __future__ import annotations

from fastapi import APIRouter, Depends

from backend.capabilities import Capabilities, capabilities
from backend.errors import responses
from backend.routes.deps import OPEN
from backend.session import uvms_scenarios

router = APIRouter(prefix="/api", tags=["session"], responses=responses())


@router.get("/capabilities", dependencies=[Depends(OPEN)], responses=responses())
async def get_capabilities() -> Capabilities:
    """Controller modes, channels, disturbance kinds and their fields, thrust, joint and
    setpoint limits, arm presets and scenarios, each from its one source on the server."""
    return capabilities(tuple(uvms_scenarios()))
