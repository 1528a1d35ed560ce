"""Replay 3D views (`backend.replayviews`): a page replaying a recorded session opens its own
3D view of it, moves it with its replay player and closes it (docs/recording.md "In the 3D
view"). Reads for the authority rules: a viewer token may do all of it (no lease; its own budget,
`deps.VIEWS`, not the command budget)."""

from __future__ import annotations

import asyncio
from typing import Annotated, Any

from fastapi import APIRouter, Depends, Request
from pydantic import BaseModel, ConfigDict, Field

from backend.auth import Role
from backend.errors import responses
from backend.recording.replay import SPEED_MAX, SPEED_MIN
from backend.replayviews import ReplayViews
from backend.responses import ReplayViewClosed, ReplayViewInfo, ReplayViewsSummary
from backend.routes.deps import READ, VIEWS, access, client_key
from backend.session import CommandError

router = APIRouter(prefix="/api/replay", tags=["replay"], responses=responses())


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


Position = Field(0.0, ge=0, description="timeline s; beyond the end clamps to the end")
Speed = Field(1.0, ge=SPEED_MIN, le=SPEED_MAX, description="the page's replay speed")


class ReplayViewOpen(_Strict):
    session: str = Field(min_length=1, max_length=120, description="an id, prefix or `latest`")
    position: float = Position
    speed: float = Speed
    playing: bool = False


class ReplayViewMove(_Strict):
    position: float = Position
    speed: float = Speed
    playing: bool = False


def pool(request: Request) -> ReplayViews:
    views = getattr(request.app.state, "replay_views", None)
    if views is None:
        # as GET /api/viewer/scene: what a server without the 3D view does not have is a 404
        raise CommandError(404, "not_found", "replay views: the 3D view is disabled on this server")
    return views


@router.get("/views", dependencies=[Depends(READ)], name="replay_views", responses=responses(404))
async def get_views(request: Request) -> ReplayViewsSummary:
    """How many replay views are open, of how many."""
    return pool(request).summary()


@router.post(
    "/views", name="open_replay_view", responses=responses(400, 404, 409, 413, 422, 429, 503)
)
async def open_view(
    role: Annotated[str, Depends(access(Role.VIEWER, budget=VIEWS))],
    body: ReplayViewOpen,
    request: Request,
) -> ReplayViewInfo:
    """Open a 3D view of a recorded session at `position` (404 unknown session, 409 no rows yet,
    429 this client holds half the pool already or sends too many actions, 503 all views in
    use)."""
    views = pool(request)
    view = await asyncio.to_thread(
        views.open, body.session, body.position, body.speed, body.playing,
        client_key(request, role),
    )  # fmt: skip
    return view.public(views.idle_s)


@router.get(
    "/views/{id}", dependencies=[Depends(READ)], name="replay_view", responses=responses(404, 422)
)
async def get_view(id: str, request: Request) -> ReplayViewInfo:
    views = pool(request)
    return views.get(id, touch=True).public(views.idle_s)


@router.put(
    "/views/{id}",
    dependencies=[Depends(access(Role.VIEWER, budget=VIEWS))],
    name="move_replay_view",
    responses=responses(400, 404, 413, 422, 429),
)
async def move_view(id: str, body: ReplayViewMove, request: Request) -> ReplayViewInfo:
    """Where the page's replay player is (on every seek, play, pause, speed change; throttled
    while playing; at least every 10 s, or the view closes when idle)."""
    views = pool(request)
    view = await asyncio.to_thread(views.move, id, body.position, body.speed, body.playing)
    return view.public(views.idle_s)


@router.delete(
    "/views/{id}",
    dependencies=[Depends(access(Role.VIEWER, budget=VIEWS))],
    name="close_replay_view",
    responses=responses(404, 422, 429),
)
async def close_view(id: str, request: Request) -> ReplayViewClosed:
    await asyncio.to_thread(pool(request).close, id)
    return {"closed": True, "id": id}


@router.get("/views/{id}/scene", dependencies=[Depends(READ)], include_in_schema=False)
async def view_scene(id: str, request: Request) -> dict[str, Any]:
    """The view's `Viewer.scene_state()` (diagnostics and tests, as GET /api/viewer/scene)."""
    return pool(request).get(id).viewer.scene_state()
