"""Tuning runs (`uvms tune` output, backend/tunings.py): their Pareto fronts and gains files,
for the Campaigns view. Applying a point is the gains command (routes/control.py)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Path, Request
from fastapi.responses import FileResponse

from backend.campaigns import ID_PATTERN
from backend.errors import responses
from backend.routes.campaigns import get_campaigns
from backend.routes.deps import OPEN, READ, app_state
from backend.tunings import GAINS_PATTERN, GainsFile, TuningDetail, Tunings, TuningService

router = APIRouter(prefix="/api", tags=["campaigns"], responses=responses())


def get_tunings(request: Request) -> TuningService:
    """The app's tuning runs, in the campaign settings' `tunings` directory."""
    tunings = get_campaigns(request).settings.tunings
    return app_state(request, "tunings", lambda: TuningService(tunings))


TuningsDep = Annotated[TuningService, Depends(get_tunings)]
TuningIdPath = Annotated[str, Path(pattern=ID_PATTERN, description="a tuning run's directory")]
GainsPath = Annotated[str, Path(pattern=GAINS_PATTERN, description="a gains file's name")]


@router.get("/tunings", dependencies=[Depends(READ)], responses=responses())
def list_tunings(service: TuningsDep) -> Tunings:
    """The `uvms tune` output directories in `UVMS_TUNINGS_DIR`."""
    return service.list()


@router.get("/tunings/{id}", dependencies=[Depends(READ)], responses=responses(404, 422))
def get_tuning(id: TuningIdPath, service: TuningsDep) -> TuningDetail:
    """Each controller's Pareto front (error vs effort), its knee, the gains file per point."""
    return service.detail(id)


@router.get(
    "/tunings/{id}/gains/{name}", dependencies=[Depends(READ)], responses=responses(404, 422)
)
def get_tuning_gains(id: TuningIdPath, name: GainsPath, service: TuningsDep) -> GainsFile:
    """One point's gains file: apply it with `PUT /api/controllers/{channel}/gains`."""
    return service.gains(id, name)


@router.get(
    "/tunings/{id}/figure", dependencies=[Depends(OPEN)],
    response_class=FileResponse,
    responses={200: {"content": {"image/png": {}}, "description": "the PNG"},
               **responses(404, 422)},
)  # fmt: skip
def get_tuning_figure(id: TuningIdPath, service: TuningsDep) -> FileResponse:
    """fronts.png: the controllers' fronts on the same axes (open, as the campaigns' figures:
    an image tag sends no token)."""
    return FileResponse(service.figure(id), media_type="image/png")
