"""Campaigns: the campaigns of the output directory, their summaries and figures; start a
shipped campaign, stop a running one (backend/campaigns.py runs them in a process of their own).

The handlers are plain functions: FastAPI runs them in its threadpool, so reading directories
and building a campaign's plan never hold up the event loop.
"""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Depends, Path, Request
from fastapi.responses import FileResponse

from backend.auth import Role
from backend.campaigns import (
    FIGURE_PATTERN,
    ID_PATTERN,
    CampaignDetail,
    CampaignInfo,
    Campaigns,
    CampaignService,
    CampaignSettings,
    ShippedCampaigns,
    StartCampaignBody,
    shipped,
)
from backend.errors import ErrorBody, responses
from backend.routes.deps import COMMANDS, OPEN, READ, access, app_state

router = APIRouter(prefix="/api", tags=["campaigns"], responses=responses())


def get_campaigns(request: Request) -> CampaignService:
    """The app's campaign service, made on first use from `UVMS_CAMPAIGN*` (a test may set
    `app.state.campaigns` first)."""
    return app_state(request, "campaigns", lambda: CampaignService(CampaignSettings.from_env()))


CampaignsDep = Annotated[CampaignService, Depends(get_campaigns)]
CampaignIdPath = Annotated[str, Path(pattern=ID_PATTERN, description="a campaign directory")]
FigurePath = Annotated[str, Path(pattern=FIGURE_PATTERN, description="a figure's file name")]


def _conflict(what: str) -> dict[int | str, dict[str, Any]]:
    return {409: {"model": ErrorBody, "description": what}}


@router.get("/campaigns", dependencies=[Depends(READ)], responses=responses())
def list_campaigns(service: CampaignsDep) -> Campaigns:
    """The campaigns in the output directory (`UVMS_CAMPAIGNS_DIR`), with status and progress."""
    return service.list()


@router.get("/campaigns/shipped", dependencies=[Depends(READ)], responses=responses())
def shipped_campaigns(service: CampaignsDep) -> ShippedCampaigns:
    """The campaigns shipped with the package (sim/campaigns), which the console can start."""
    return ShippedCampaigns(campaigns=shipped(), workers=service.settings.workers)


@router.get("/campaigns/{id}", dependencies=[Depends(READ)], responses=responses(404, 422))
def get_campaign(id: CampaignIdPath, service: CampaignsDep) -> CampaignDetail:
    """One campaign: status, progress, its summary.json (once finished) and its figures."""
    return service.detail(id)


@router.get(
    "/campaigns/{id}/figures/{name}", dependencies=[Depends(OPEN)],
    response_class=FileResponse,
    responses={200: {"content": {"image/png": {}}, "description": "the PNG"},
               **responses(404, 422)},
)  # fmt: skip
def get_campaign_figure(
    id: CampaignIdPath, name: FigurePath, service: CampaignsDep
) -> FileResponse:
    """One of the campaign's figures (a name from GET /api/campaigns/{id})."""
    return FileResponse(service.figure(id, name), media_type="image/png")


@router.post(
    "/campaigns",
    name="start_campaign",
    responses={**responses(400, 403, 413, 422), **_conflict(
        "That id is running, another campaign is (at most one at a time), or the id holds "
        "another campaign")},
)  # fmt: skip
def start_campaign(
    role: Annotated[str, Depends(access(Role.PILOT, budget=COMMANDS))],
    body: StartCampaignBody,
    service: CampaignsDep,
) -> CampaignInfo:
    """Start a shipped campaign in a process of its own (Dask workers: `UVMS_CAMPAIGN_WORKERS`,
    default 1), which plans its runs (at most `backend.campaigns.MAX_RUNS` per role: 20,000
    for a pilot, 200,000 for an admin; 403 beyond: a valid body the role may not start); an
    id that holds it already resumes it."""
    return service.start(body, role)


@router.post(
    "/campaigns/{id}/stop",
    dependencies=[Depends(access(Role.PILOT, budget=COMMANDS))],
    name="stop_campaign",
    responses={**responses(404, 422), **_conflict("The campaign is not running")},
)
def stop_campaign(id: CampaignIdPath, service: CampaignsDep) -> CampaignInfo:
    """Ask a running campaign to stop: what finished is kept, starting it again resumes."""
    return service.stop(id)
