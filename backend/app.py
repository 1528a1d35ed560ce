"""FastAPI app: REST under /api (docs/api.md), the telemetry websocket, health, metrics, the
static dashboard, and the lifespan that runs the physics process and the 3D view."""

from __future__ import annotations

import asyncio
import json
import logging
import math
from contextlib import asynccontextmanager, suppress
from pathlib import Path
from typing import Annotated, Any

from fastapi import Body, FastAPI, Query, Request, WebSocket, WebSocketDisconnect
from fastapi.exceptions import RequestValidationError
from fastapi.responses import HTMLResponse, JSONResponse, Response
from fastapi.staticfiles import StaticFiles
from prometheus_client import CONTENT_TYPE_LATEST, generate_latest

from backend import telemetry
from backend.commands import (
    AlertsBody,
    ArmPresetBody,
    ArmTargetBody,
    Channel,
    CompareBody,
    DisturbanceSpec,
    GainsBody,
    ModeBody,
    ScenarioLoadBody,
    SetpointsBody,
    StepBody,
    TimeScaleBody,
)
from backend.engine import Engine
from backend.session import SETPOINT_RANGES, CommandError, uvms_scenarios
from backend.settings import Settings

log = logging.getLogger("uvms.app")
DIST = Path(__file__).resolve().parents[1] / "frontend" / "dist"
DISTURBANCE_KINDS = {"time_function", "step", "pulse", "wave", "current", "water_jet"}
NOT_BUILT = """<!doctype html><html><head><meta charset="utf-8"><title>uvms-console</title></head>
<body><h1>uvms-console</h1><p>The dashboard is not built (no <code>frontend/dist</code>).
The API is running: <a href="/api/docs">/api/docs</a>, telemetry on <code>/ws/telemetry</code>.
</p></body></html>"""


# error formatting ----------------------------------------------------------------------------
def _field(loc: tuple | list, kind_tagged: bool) -> str:
    parts = [str(p) for p in loc if p not in ("body", "path", "query")]
    if kind_tagged and parts and parts[0] in DISTURBANCE_KINDS:
        parts = parts[1:]  # the union tag pydantic puts in front of a disturbance's fields
    return ".".join(parts)


def _got(value: Any) -> str:
    if isinstance(value, bool | int | float | str) or value is None:
        text = repr(value)
        return f" (got {text[:60]})"
    return ""


def _describe(errors: list[dict], kind_tagged: bool) -> tuple[str, list[dict]]:
    lines, detail = [], []
    for err in errors:
        typ = err.get("type", "")
        name = _field(err.get("loc", ()), kind_tagged)
        msg = err.get("msg", "invalid")
        if typ in ("union_tag_invalid", "union_tag_not_found"):
            name = name + ".kind" if name else "kind"
            expected = err.get("ctx", {}).get("expected_tags")
            got = err.get("ctx", {}).get("tag")
            msg = f"unknown disturbance kind {got!r}" if got else "field required"
            if expected:
                msg += f"; choose one of {expected}"
        elif typ == "missing":
            msg = "field required"
        elif typ == "extra_forbidden":
            msg = "unknown field"
        else:
            msg = msg.removeprefix("Value error, ") + _got(err.get("input"))
        lines.append(f"{name or 'body'}: {msg}")
        loc = [p if isinstance(p, int | str) else str(p) for p in err.get("loc", ())]
        detail.append({"loc": loc, "msg": err.get("msg", ""), "type": typ})
    return "; ".join(lines), detail


def _command_name(request: Request) -> str:
    route = request.scope.get("route")
    return getattr(route, "name", None) or request.url.path


def _error(status: int, error: str, message: str, detail: list | None = None) -> JSONResponse:
    body: dict[str, Any] = {"ok": False, "error": error, "message": message}
    if detail is not None:
        body["detail"] = detail
    return JSONResponse(body, status_code=status)


async def _raw_params(request: Request) -> Any:
    """The request body for the event log (as text if it is not JSON)."""
    raw = (await request.body())[:2000].decode("utf-8", "replace")
    try:
        data = json.loads(raw)
        json.dumps(data, allow_nan=False)
        return data
    except (ValueError, TypeError):
        return raw


# the 3D view ---------------------------------------------------------------------------------
def _start_viewer(settings: Settings, engine: Engine) -> Any:
    if settings.viewer_port == 0:
        return None
    try:
        from backend.viewer import Viewer  # written separately; optional
    except Exception as exc:
        log.warning("3D view disabled: backend.viewer does not import (%s)", exc)
        return None
    try:
        viewer = Viewer(settings.viewer_host, settings.viewer_port, engine.latest_view)
        viewer.start()
        return viewer
    except Exception as exc:
        log.warning("3D view disabled: it did not start (%s)", exc)
        return None


# the app -------------------------------------------------------------------------------------
def create_app(settings: Settings | None = None, start_engine: bool = True) -> FastAPI:
    """A new app with its own engine, session and metrics registry."""
    settings = settings if settings is not None else Settings.from_env()
    engine = Engine(settings.scenario, settings.telemetry_hz, settings.start_paused)
    hz = settings.telemetry_hz

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        engine.attach_loop(asyncio.get_running_loop())
        if start_engine:
            engine.start()
        app.state.viewer = _start_viewer(settings, engine)
        try:
            yield
        finally:
            if app.state.viewer is not None:
                with suppress(Exception):
                    app.state.viewer.stop()
            engine.stop()
            engine.attach_loop(None)

    app = FastAPI(
        title="uvms-console",
        version="1",
        description="Operator console API for the UVMS simulator (docs/api.md).",
        openapi_url="/api/openapi.json",
        docs_url="/api/docs",
        redoc_url=None,
        lifespan=lifespan,
    )
    app.state.engine = engine
    app.state.settings = settings

    @app.exception_handler(RequestValidationError)
    async def _validation(request: Request, exc: RequestValidationError) -> JSONResponse:
        errors = list(exc.errors())
        name = _command_name(request)
        if any(e.get("type") == "json_invalid" for e in errors):
            err = next(e for e in errors if e.get("type") == "json_invalid")
            ctx = err.get("ctx", {}).get("error", "invalid JSON")
            status, code = 400, "malformed_json"
            message = f"body: malformed JSON ({ctx})"
            detail = [{"loc": ["body"], "msg": str(ctx), "type": "json_invalid"}]
        else:
            status, code = 422, "validation_error"
            message, detail = _describe(errors, name == "add_disturbance")
        engine.reject(name, status, code, message, await _raw_params(request))
        return _error(status, code, message, detail)

    @app.exception_handler(CommandError)
    async def _command(request: Request, exc: CommandError) -> JSONResponse:
        return _error(exc.status, exc.error, exc.message)

    # session -------------------------------------------------------------------------------
    @app.get("/api/state", tags=["session"])
    async def get_state() -> dict:
        state = await engine.query("state", hz)
        viewer = getattr(app.state, "viewer", None)
        state["viewer_url"] = viewer.url if viewer is not None else None
        return state

    @app.post("/api/start", tags=["session"], name="start")
    async def start() -> dict:
        return await engine.call("start", "set_running", True)

    @app.post("/api/pause", tags=["session"], name="pause")
    async def pause() -> dict:
        return await engine.call("pause", "set_running", False)

    @app.post("/api/reset", tags=["session"], name="reset")
    async def reset() -> dict:
        return await engine.call("reset", "reset")

    @app.post("/api/step", tags=["session"], name="step")
    async def step(body: StepBody) -> dict:
        return await engine.call("step", "step_n", body.steps, params=body.model_dump())

    @app.put("/api/time-scale", tags=["session"], name="time_scale")
    async def time_scale(body: TimeScaleBody) -> dict:
        return await engine.call(
            "time_scale", "set_time_scale", body.scale, params=body.model_dump()
        )

    # setpoints and controllers -------------------------------------------------------------
    @app.get("/api/setpoints", tags=["control"])
    async def get_setpoints() -> dict:
        sp = await engine.query("setpoints")
        return {**sp, "ranges": SETPOINT_RANGES}

    @app.put("/api/setpoints", tags=["control"], name="setpoints")
    async def put_setpoints(body: SetpointsBody) -> dict:
        params = body.model_dump(exclude_none=True)
        return await engine.call("setpoints", "set_setpoints", params=params, **params)

    @app.get("/api/controllers", tags=["control"])
    async def get_controllers() -> dict:
        return await engine.query("controllers")

    @app.put("/api/controllers/{channel}", tags=["control"], name="controller")
    async def put_controller(channel: Channel, body: ModeBody) -> dict:
        params = {"channel": channel, "mode": body.mode}
        return await engine.call("controller", "set_mode", channel, body.mode, params=params)

    @app.put("/api/controllers/{channel}/gains", tags=["control"], name="gains")
    async def put_gains(channel: Channel, body: GainsBody) -> dict:
        params = {"channel": channel, **body.model_dump(exclude_unset=True, by_alias=True)}
        return await engine.call("gains", "set_gains", channel, body, params=params)

    # loss-of-control alerts ----------------------------------------------------------------
    @app.get("/api/alerts", tags=["control"])
    async def get_alerts() -> dict:
        return await engine.query("alerts")

    @app.put("/api/alerts", tags=["control"], name="alerts")
    async def put_alerts(body: AlertsBody) -> dict:
        params = body.model_dump(exclude_none=True)
        return await engine.call("alerts", "set_alerts", body, params=params)

    # disturbances --------------------------------------------------------------------------
    @app.get("/api/disturbances", tags=["disturbances"])
    async def get_disturbances() -> dict:
        return {"disturbances": await engine.query("disturbances")}

    @app.post("/api/disturbances", tags=["disturbances"], name="add_disturbance")
    async def add_disturbance(spec: Annotated[DisturbanceSpec, Body()]) -> dict:
        params = spec.model_dump(exclude_none=True)
        return await engine.call("add_disturbance", "add_disturbance", spec, params=params)

    @app.delete("/api/disturbances/{id}", tags=["disturbances"], name="remove_disturbance")
    async def remove_disturbance(id: str) -> dict:
        return await engine.call("remove_disturbance", "remove_disturbance", id, params={"id": id})

    @app.delete("/api/disturbances", tags=["disturbances"], name="clear_disturbances")
    async def clear_disturbances() -> dict:
        return await engine.call("clear_disturbances", "clear_disturbances")

    # arm -----------------------------------------------------------------------------------
    @app.get("/api/arm", tags=["arm"])
    async def get_arm() -> dict:
        return await engine.query("arm")

    @app.put("/api/arm", tags=["arm"], name="arm")
    async def put_arm(body: ArmTargetBody) -> dict:
        joints = list(body.joints_deg)
        return await engine.call("arm", "set_arm", joints, params={"joints_deg": joints})

    @app.post("/api/arm/preset", tags=["arm"], name="arm_preset")
    async def arm_preset(body: ArmPresetBody) -> dict:
        return await engine.call("arm_preset", "set_arm", body.name, params=body.model_dump())

    # scenarios and compare -----------------------------------------------------------------
    @app.get("/api/scenarios", tags=["scenarios"])
    async def get_scenarios() -> dict:
        current = await engine.query("scenario_name")
        return {
            "current": current,
            "scenarios": [{"name": n, "description": d} for n, d in uvms_scenarios().items()],
        }

    @app.post("/api/scenarios/load", tags=["scenarios"], name="load_scenario")
    async def load_scenario(body: ScenarioLoadBody) -> dict:
        return await engine.call("load_scenario", "load", body.name, params=body.model_dump())

    @app.put("/api/compare", tags=["scenarios"], name="compare")
    async def put_compare(body: CompareBody) -> dict:
        return await engine.call("compare", "set_compare", body.enabled, params=body.model_dump())

    # events, clients, health, metrics ------------------------------------------------------
    @app.get("/api/events", tags=["session"])
    async def get_events(since: Annotated[int, Query(ge=0)] = 0) -> dict:
        ev = engine.events
        return {"last_seq": ev.last_seq, "events": ev.since(since)}

    @app.get("/api/clients", tags=["session"])
    async def get_clients() -> dict:
        clients = [
            {"rate_hz": hz / sub.every, "encoding": sub.encoding, "sent": sub.sent,
             "dropped": sub.dropped, "queued": len(sub.queue)}
            for sub in list(engine.subscribers)
        ]  # fmt: skip
        return {"clients": clients, "health": engine.health_dict()}

    @app.get("/healthz", tags=["health"])
    async def healthz() -> dict:
        s = engine.status
        status = "ok" if engine.alive or not start_engine else "down"
        return {"status": status, "sim_time": s.sim_time, "running": s.running}

    @app.get("/metrics", tags=["health"])
    async def metrics() -> Response:
        engine.metrics.sim_time.set(engine.status.sim_time)
        return Response(generate_latest(engine.metrics.registry), media_type=CONTENT_TYPE_LATEST)

    # telemetry -----------------------------------------------------------------------------
    @app.websocket("/ws/telemetry")
    async def telemetry_ws(ws: WebSocket) -> None:
        await ws.accept()
        qp = ws.query_params
        encoding = qp.get("encoding", "json")
        rate = _rate(qp.get("rate"), hz)
        if encoding not in ("json", "binary") or rate is None:
            bad = (
                "encoding: choose json or binary"
                if rate is not None
                else (f"rate: must be a number from 1 to {hz:g} Hz (got {qp.get('rate')!r})")
            )
            await ws.send_text(telemetry.dumps({"type": "error", "message": bad}))
            await ws.close(code=1008)
            return
        sub = engine.subscribe(rate, encoding)
        try:
            await ws.send_text(telemetry.hello(hz / sub.every, encoding))
            if encoding == "binary":
                state = await engine.query("state", hz)
                await ws.send_text(telemetry.state_message(state))
            sender = asyncio.create_task(_send_frames(ws, sub))
            receiver = asyncio.create_task(_receive(ws, sub, hz))
            _, pending = await asyncio.wait({sender, receiver}, return_when=asyncio.FIRST_COMPLETED)
            for task in pending:
                task.cancel()
            for task in pending:
                with suppress(asyncio.CancelledError, Exception):
                    await task
        except (WebSocketDisconnect, RuntimeError):
            pass
        finally:
            engine.unsubscribe(sub)

    if DIST.is_dir() and (DIST / "index.html").is_file():
        app.mount("/", StaticFiles(directory=DIST, html=True), name="dashboard")
    else:

        @app.get("/", include_in_schema=False)
        async def index() -> HTMLResponse:
            return HTMLResponse(NOT_BUILT)

    return app


def _rate(value: Any, server_hz: float) -> float | None:
    """A requested rate in 1..server_hz, or None if invalid; missing means the server rate."""
    if value is None:
        return server_hz
    try:
        rate = float(value)
    except (TypeError, ValueError):
        return None
    if isinstance(value, bool) or not math.isfinite(rate) or not 1.0 <= rate <= server_hz:
        return None
    return rate


async def _send_frames(ws: WebSocket, sub: Any) -> None:
    with suppress(WebSocketDisconnect, RuntimeError, OSError):
        await _send_loop(ws, sub)


async def _send_loop(ws: WebSocket, sub: Any) -> None:
    while True:
        frame = await sub.next()
        if sub.encoding == "binary":
            if sub.pending_state is not None:
                state, sub.pending_state = sub.pending_state, None
                await ws.send_text(telemetry.state_message(state))
            await ws.send_bytes(frame.binary())
        else:
            await ws.send_text(frame.json())
        sub.sent += 1


async def _receive(ws: WebSocket, sub: Any, server_hz: float) -> None:
    """Client messages: `{"type": "subscribe", "rate": R}` changes the decimation."""
    while True:
        try:
            text = await ws.receive_text()
        except (WebSocketDisconnect, RuntimeError):
            return
        try:
            msg = json.loads(text)
        except ValueError:
            msg = None
        rate = _rate(msg.get("rate"), server_hz) if isinstance(msg, dict) else None
        if not isinstance(msg, dict) or msg.get("type") != "subscribe" or rate is None:
            await ws.send_text(
                telemetry.dumps(
                    {"type": "error", "message": f"expected {{\"type\": \"subscribe\", "
                     f"\"rate\": 1..{server_hz:g}}}, got {text[:80]!r}"}
                )
            )  # fmt: skip
            continue
        sub.every = max(1, round(server_hz / rate))
