"""Health and metrics (outside /api: probes and Prometheus scrape them)."""

from __future__ import annotations

from fastapi import APIRouter, Depends
from fastapi.responses import Response
from prometheus_client import CONTENT_TYPE_LATEST, generate_latest

from backend.errors import responses
from backend.responses import Healthz
from backend.routes.deps import OPEN, EngineDep
from backend.session import CommandError

router = APIRouter(tags=["health"], responses=responses())


@router.get("/healthz", dependencies=[Depends(OPEN)], responses=responses(503))
async def healthz(engine: EngineDep) -> Healthz:
    """200 `ok` while the physics process runs and reports; 503 with the reason when it is
    down or stalled (no report for `UVMS_STALL_S`)."""
    cond, reason = engine.condition()
    if cond != "ok":
        raise CommandError(503, "unavailable", f"physics process {cond}: {reason}")
    s = engine.status
    return Healthz(status="ok", sim_time=s.sim_time, running=s.running, restarts=engine.restarts)


@router.get(
    "/metrics", dependencies=[Depends(OPEN)],
    response_class=Response,
    responses={200: {"content": {CONTENT_TYPE_LATEST: {}}, "description": "Prometheus text"},
               **responses()},
)  # fmt: skip
async def metrics(engine: EngineDep) -> Response:
    """Prometheus text: tick durations, overruns, late ticks, clients, dropped frames, ..."""
    engine.metrics.sim_time.set(engine.status.sim_time)
    engine.metrics.up.set(1 if engine.condition()[0] == "ok" else 0)
    return Response(generate_latest(engine.metrics.registry), media_type=CONTENT_TYPE_LATEST)
