"""Health and metrics (outside /api: probes and Prometheus scrape them)."""

from __future__ import annotations

from fastapi import APIRouter
from fastapi.responses import Response
from prometheus_client import CONTENT_TYPE_LATEST, generate_latest

from backend.errors import responses
from backend.responses import Healthz
from backend.routes.deps import EngineDep

router = APIRouter(tags=["health"], responses=responses())


@router.get("/healthz", responses=responses())
async def healthz(engine: EngineDep) -> Healthz:
    """`ok` while the physics process runs, else `down`."""
    s = engine.status
    return Healthz(status="ok" if engine.alive else "down", sim_time=s.sim_time, running=s.running)


@router.get(
    "/metrics",
    response_class=Response,
    responses={200: {"content": {CONTENT_TYPE_LATEST: {}}, "description": "Prometheus text"},
               **responses()},
)  # fmt: skip
async def metrics(engine: EngineDep) -> Response:
    """Prometheus text: tick durations, overruns, late ticks, clients, dropped frames, ..."""
    engine.metrics.sim_time.set(engine.status.sim_time)
    return Response(generate_latest(engine.metrics.registry), media_type=CONTENT_TYPE_LATEST)
