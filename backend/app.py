"""The FastAPI app: the routers of `backend.routes` (one per resource, the engine reached through
a dependency), one error body for every error (`backend.errors`), the static dashboard, and
the lifespan that runs the physics process and the 3D view."""

from __future__ import annotations

import asyncio
import logging
from contextlib import asynccontextmanager, suppress
from pathlib import Path
from typing import Any

from fastapi import FastAPI, HTTPException, Request
from fastapi.responses import HTMLResponse
from fastapi.routing import APIRoute
from fastapi.staticfiles import StaticFiles

from backend import errors
from backend.auth import VIEWER_ACTION_BURST, VIEWER_ACTION_RATE_HZ, RateLimiter, Tokens
from backend.engine import Engine
from backend.guard import Guard
from backend.routes import ROUTERS
from backend.routes.deps import document_access
from backend.settings import Settings
from backend.workslots import WorkSlots
from sim.uvms.disturbance_specs import KINDS

log = logging.getLogger("uvms.app")
DIST = Path(__file__).resolve().parents[1] / "frontend" / "dist"
NOT_BUILT = """<!doctype html><html><head><meta charset="utf-8"><title>uvms-console</title></head>
<body><h1>uvms-console</h1><p>The dashboard is not built (no <code>frontend/dist</code>).
The API is running: <a href="/api/docs">/api/docs</a>, telemetry on <code>/ws/telemetry</code>.
</p></body></html>"""


def create_app(settings: Settings | None = None) -> FastAPI:
    """A new app with its own engine (started by the lifespan), session and metrics registry."""
    settings = settings if settings is not None else Settings.from_env()

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        engine: Engine = app.state.engine
        loop = asyncio.get_running_loop()
        engine.attach_loop(loop)
        # the OpenAPI document, built once before serving: FastAPI builds it on the event loop at
        # its first request, which stalled /healthz for seconds on a loaded host (issue 17). It
        # is built in a thread while the physics process starts (its imports and its session
        # are another process's work: the two overlap on two cores), and awaited before serving
        document = loop.run_in_executor(None, app.openapi)
        try:
            _start_recording(app, settings, engine)
            engine.start()
            app.state.viewer = _start_viewer(settings, engine, app.state.tokens)
            app.state.replay_views = _replay_views(settings, app.state.recording, app.state.tokens)
        except BaseException:
            await asyncio.wait([document])  # the thread done before the failure goes on
            raise
        await document
        supervisor = asyncio.create_task(engine.supervise(settings.auto_restart))
        reaper = asyncio.create_task(_reap(app.state.replay_views))
        try:
            yield
        finally:
            for task in (supervisor, reaper):
                task.cancel()
                with suppress(asyncio.CancelledError, Exception):
                    await task
            if app.state.replay_views is not None:
                await asyncio.to_thread(app.state.replay_views.close_all)
            if app.state.viewer is not None:
                with suppress(Exception):
                    app.state.viewer.stop()
            engine.stop()
            engine.attach_loop(None)
            _stop_recording(app)

    app = FastAPI(
        title="uvms-console",
        version="1",
        description="Operator console API for the UVMS simulator (docs/api.md).",
        openapi_url="/api/openapi.json",
        docs_url="/api/docs",
        redoc_url=None,
        lifespan=lifespan,
    )
    app.state.settings = settings
    app.state.engine = Engine(
        settings.scenario, settings.telemetry_hz, settings.start_paused,
        stall_s=settings.stall_s, command_timeout_s=settings.command_timeout_s,
        lease_timeout_s=settings.lease_timeout_s, failsafe_action=settings.failsafe_action,
        fast=not settings.reference_plant,
    )  # fmt: skip
    app.state.tokens = Tokens(
        {"viewer": settings.viewer_token, "pilot": settings.pilot_token,
         "admin": settings.admin_token}
    )  # fmt: skip
    app.state.limiter = RateLimiter(settings.command_rate_hz, settings.command_burst)
    app.state.view_limiter = RateLimiter(VIEWER_ACTION_RATE_HZ, VIEWER_ACTION_BURST,
                                         "replay view actions")  # fmt: skip
    app.state.work = WorkSlots()  # exports and replays at once, per role (backend.workslots)
    app.state.viewer = None
    app.state.replay_views = None  # backend.replayviews.ReplayViews, with the 3D view
    app.state.recording = None  # backend.recording.service.RecordingService, from startup
    app.state.foxglove = None
    errors.install(app, set(KINDS))
    app.add_middleware(Guard, hosts=settings.host_names(), origins=settings.allowed_origins)
    for router in ROUTERS:  # each route declares who may call it (`deps.access`)
        document_access(router)
        app.include_router(router)
    _api_fallback(app)
    if DIST.is_dir() and (DIST / "index.html").is_file():
        app.mount("/", StaticFiles(directory=DIST, html=True), name="dashboard")
    else:

        @app.get("/", include_in_schema=False)
        async def index() -> HTMLResponse:
            return HTMLResponse(NOT_BUILT)

    return app


def _api_fallback(app: FastAPI) -> None:  # after the routers: it matches every /api path
    """Under /api, a path the API does not have is a 404 and a known path with another method
    a 405, also when the dashboard's static files are mounted at / (they would answer 404 for
    both)."""

    @app.api_route(
        "/api/{rest:path}",
        methods=["GET", "HEAD", "POST", "PUT", "PATCH", "DELETE", "OPTIONS"],
        include_in_schema=False,
    )
    async def api_fallback(request: Request) -> None:
        path = request.url.path
        allowed = sorted(
            m
            for router in ROUTERS
            for r in router.routes
            if isinstance(r, APIRoute) and r.path_regex.match(path)
            for m in r.methods
        )
        if allowed:
            raise HTTPException(405, headers={"Allow": ", ".join(allowed)})
        raise HTTPException(404)


def _start_recording(app: FastAPI, settings: Settings, engine: Engine) -> None:
    """The recorder (on unless `settings.record` is off; a session left by a killed server is
    recovered here, marked cut short) and the Foxglove live server (when its port is set),
    both fed from the engine: every control tick's rows and every logged command."""
    from backend.recording.service import RecordingService

    rec = RecordingService(settings.recordings_dir)
    app.state.recording = rec
    engine.sinks.append(rec)
    engine.events.listeners.append(rec.on_command)
    if settings.foxglove_port:
        from backend.recording.live import FoxgloveLive, live_check

        check = live_check(app.state.tokens, settings.host_names(), settings.allowed_origins)
        live = FoxgloveLive(settings.host, settings.foxglove_port, check)
        app.state.foxglove = live
        engine.sinks.append(live)
        engine.events.listeners.append(live.on_command)
        rec.marker_listeners.append(live.on_marker)
    rec.recorder.on_error = lambda why: _recording_stopped(engine, rec, why)
    if settings.record and rec.recorder.unavailable is None:
        rec.start()
    if rec.recorder.unavailable is not None:  # started without recording: say why
        _recording_stopped(engine, rec, rec.recorder.unavailable)
    engine.set_recording(rec.enabled or app.state.foxglove is not None)


def _recording_stopped(engine: Engine, rec: Any, why: str) -> None:
    """Recording stopped by itself (a full disk) or cannot start (the folder cannot be
    written): an event in the log and a `recording` message to every page (an alert). Any
    thread: the writer's calls this."""
    engine.events.record("recording_stopped", False, engine.status.sim_time, message=why)
    engine.broadcast_soon(rec.message())


def _stop_recording(app: FastAPI) -> None:
    if app.state.recording is not None:
        app.state.recording.close()
    if app.state.foxglove is not None:
        with suppress(Exception):
            app.state.foxglove.stop()


def _replay_views(settings: Settings, recording: Any, tokens: Tokens) -> Any:
    """The pool of replay 3D views: with the 3D view (its Host, Origin and token guard is
    installed for every viser server of the process) and a recorder to read sessions from."""
    if settings.viewer_port == 0 or settings.replay_views == 0 or recording is None:
        return None
    from backend import viewer_guard
    from backend.replayviews import ReplayViews

    viewer_guard.install(settings.host_names(), settings.allowed_origins, tokens)
    return ReplayViews(settings.viewer_host, recording.store, settings.replay_views,
                       ports=settings.replay_view_ports)  # fmt: skip


async def _reap(views: Any) -> None:
    """Close idle replay views every few seconds (none to close: nothing happens)."""
    if views is None:
        return
    from backend.replayviews import REAP_EVERY_S

    while True:
        await asyncio.sleep(REAP_EVERY_S)
        if len(views):
            await asyncio.to_thread(views.reap)


def _start_viewer(settings: Settings, engine: Engine, tokens: Tokens) -> Any:
    """The 3D view, or None when it is off or does not start (the console runs without it)."""
    if settings.viewer_port == 0:
        return None
    try:
        from backend import viewer_guard
        from backend.viewer import Viewer

        viewer_guard.install(settings.host_names(), settings.allowed_origins, tokens)

        viewer = Viewer(settings.viewer_host, settings.viewer_port, engine.latest_view)
        viewer.start()
        return viewer
    except Exception as exc:
        log.warning("3D view disabled: it did not start (%s)", exc)
        return None
