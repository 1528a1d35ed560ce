"""The API's routers, one per resource; `backend.app.create_app` includes them all."""

from backend.routes import (
    arm,
    campaigns,
    capabilities,
    control,
    disturbances,
    engine,
    health,
    lease,
    policy,
    recording,
    replayviews,
    scenarios,
    session,
    telemetry,
    viewer,
)

ROUTERS = (
    session.router,
    control.router,
    disturbances.router,
    arm.router,
    scenarios.router,
    policy.router,
    capabilities.router,
    telemetry.router,
    health.router,
    recording.router,
    engine.router,
    lease.router,
    telemetry.ws_router,
    campaigns.router,
    viewer.router,
    replayviews.router,
)
