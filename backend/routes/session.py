"""Session and time: state, run/pause/reset/step, time scale, the event log."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Query, Request

from backend.auth import Role
from backend.commands import StepBody, TimeScaleBody
from backend.errors import responses
from backend.responses import Ack, Events, Running, SimTime, State, Stepped, TimeScale
from backend.routes.deps import COMMANDS, READ, EngineDep, access

router = APIRouter(prefix="/api", tags=["session"], responses=responses())


@router.get("/state", dependencies=[Depends(READ)], responses=responses(503))
async def get_state(engine: EngineDep, request: Request) -> State:
    state = await engine.call("get_state")
    viewer = getattr(request.app.state, "viewer", None)
    return State(
        **state,
        viewer_url=viewer.url if viewer is not None else None,
        viewer_legend=viewer.legend_text if viewer is not None else None,
    )


@router.post(
    "/start",
    dependencies=[Depends(access(Role.PILOT, lease=True, budget=COMMANDS))],
    name="start",
    responses=responses(503),
)
async def start(engine: EngineDep) -> Ack[Running]:
    return await engine.call("start")


@router.post(
    "/pause",
    dependencies=[Depends(access(Role.PILOT, lease=True, budget=COMMANDS))],
    name="pause",
    responses=responses(503),
)
async def pause(engine: EngineDep) -> Ack[Running]:
    return await engine.call("pause")


@router.post(
    "/reset",
    dependencies=[Depends(access(Role.PILOT, lease=True, budget=COMMANDS))],
    name="reset",
    responses=responses(503),
)
async def reset(engine: EngineDep) -> Ack[SimTime]:
    return await engine.call("reset")


@router.post(
    "/step",
    dependencies=[Depends(access(Role.PILOT, lease=True, budget=COMMANDS))],
    name="step",
    responses=responses(400, 409, 413, 422, 503),
)
async def step(body: StepBody, engine: EngineDep) -> Ack[Stepped]:
    """Advance N physics steps while paused (409 while running)."""
    return await engine.call("step", body)


@router.put(
    "/time-scale",
    dependencies=[Depends(access(Role.PILOT, lease=True, budget=COMMANDS))],
    name="time_scale",
    responses=responses(400, 413, 422, 503),
)
async def time_scale(body: TimeScaleBody, engine: EngineDep) -> Ack[TimeScale]:
    return await engine.call("time_scale", body)


@router.get("/events", dependencies=[Depends(READ)], responses=responses(422))
async def get_events(engine: EngineDep, since: Annotated[int, Query(ge=0)] = 0) -> Events:
    """Applied and rejected commands after sequence number `since`."""
    ev = engine.events
    return Events(last_seq=ev.last_seq, events=ev.since(since))
