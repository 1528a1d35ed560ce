"""Setpoints and controllers: follow a setpoint from here to `COMMANDS["setpoints"]`, i.e.
`Session.set_setpoints`, then `UVMSSimulation.set_setpoints`."""

from __future__ import annotations

from fastapi import APIRouter, Depends

from backend.auth import Role
from backend.capabilities import setpoint_ranges
from backend.commands import (
    AlertsArgs,
    AlertsBody,
    Channel,
    ControllerGainsArgs,
    ControllerModeArgs,
    GainsBody,
    ModeBody,
    SetpointsBody,
)
from backend.errors import responses
from backend.responses import Ack, Alerts, Controllers, GainsSet, ModeSet, Setpoints, SetpointsView
from backend.routes.deps import COMMANDS, READ, EngineDep, access

router = APIRouter(prefix="/api", tags=["control"], responses=responses())


@router.get("/setpoints", dependencies=[Depends(READ)], responses=responses(503))
async def get_setpoints(engine: EngineDep) -> SetpointsView:
    return SetpointsView(**await engine.call("get_setpoints"), ranges=setpoint_ranges())


@router.put(
    "/setpoints",
    dependencies=[Depends(access(Role.PILOT, lease=True, budget=COMMANDS))],
    name="setpoints",
    responses=responses(400, 413, 422, 503),
)
async def put_setpoints(body: SetpointsBody, engine: EngineDep) -> Ack[Setpoints]:
    """New setpoints (any subset); the shaped references follow."""
    return await engine.call("setpoints", body)


@router.get("/controllers", dependencies=[Depends(READ)], responses=responses(503))
async def get_controllers(engine: EngineDep) -> Controllers:
    return await engine.call("get_controllers")


@router.put(
    "/controllers/{channel}",
    dependencies=[Depends(access(Role.PILOT, lease=True, budget=COMMANDS))],
    name="controller",
    responses=responses(400, 409, 413, 422, 503),
)
async def put_controller(channel: Channel, body: ModeBody, engine: EngineDep) -> Ack[ModeSet]:
    """Switch a channel's controller, bumpless (409 in compare mode)."""
    return await engine.call("controller", ControllerModeArgs(channel=channel, mode=body.mode))


@router.put(
    "/controllers/{channel}/gains",
    dependencies=[Depends(access(Role.PILOT, lease=True, budget=COMMANDS))],
    name="gains",
    responses=responses(400, 413, 422, 503),
)
async def put_gains(channel: Channel, body: GainsBody, engine: EngineDep) -> Ack[GainsSet]:
    """New gains (any subset; the others and the controller states are kept)."""
    return await engine.call("gains", ControllerGainsArgs(channel=channel, gains=body))


@router.get("/alerts", dependencies=[Depends(READ)], responses=responses(503))
async def get_alerts(engine: EngineDep) -> Alerts:
    """Loss-of-control thresholds and the alerts raised now, per plant."""
    return await engine.call("get_alerts")


@router.put(
    "/alerts",
    dependencies=[Depends(access(Role.PILOT, lease=True, budget=COMMANDS))],
    name="alerts",
    responses=responses(400, 413, 422, 503),
)
async def put_alerts(body: AlertsBody, engine: EngineDep) -> Ack[Alerts]:
    """New loss-of-control thresholds (any subset; the others are kept), on every plant."""
    return await engine.call("alerts", AlertsArgs(thresholds=body))
