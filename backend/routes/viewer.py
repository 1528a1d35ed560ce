"""The 3D view's scene state (read-only diagnostics: where the vehicles are drawn, where each
viewer client's camera is). Left out of the OpenAPI document: the page does not use it; tests
and operators debugging an empty view do."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Depends, HTTPException, Request

from backend.routes.deps import READ

router = APIRouter(prefix="/api", tags=["viewer"])


@router.get("/viewer/scene", dependencies=[Depends(READ)], include_in_schema=False)
async def viewer_scene(request: Request) -> dict[str, Any]:
    """`Viewer.scene_state()`; 404 when the server runs without the 3D view."""
    viewer = getattr(request.app.state, "viewer", None)
    if viewer is None:
        raise HTTPException(404, detail="the 3D view is disabled on this server")
    return viewer.scene_state()
