"""Telemetry: the websocket `/ws/telemetry` (docs/api.md) and the list of its clients."""

from __future__ import annotations

import asyncio
import json
import math
from contextlib import suppress
from typing import Any

from fastapi import APIRouter, Depends, WebSocket, WebSocketDisconnect

from backend import telemetry
from backend.auth import bearer, require
from backend.errors import responses
from backend.events import safe
from backend.fanout import Subscriber
from backend.responses import Client, Clients
from backend.routes.deps import READ, EngineDep, WsEngineDep
from backend.session import CommandError

router = APIRouter(tags=["telemetry"], responses=responses())
ws_router = APIRouter(tags=["telemetry"])  # checks its token itself (`?token=`)


@router.get("/api/clients", dependencies=[Depends(READ)], responses=responses())
async def get_clients(engine: EngineDep) -> Clients:
    """Telemetry subscribers (rate, encoding, frames sent, dropped, queued) and engine health."""
    hz = engine.telemetry_hz
    clients = [
        Client(rate_hz=hz / sub.every, encoding=sub.encoding, sent=sub.sent,
               dropped=sub.dropped, queued=len(sub.queue))
        for sub in list(engine.subscribers)
    ]  # fmt: skip
    return Clients(clients=clients, health=engine.health_dict())


@ws_router.websocket("/ws/telemetry")
async def telemetry_ws(ws: WebSocket, engine: WsEngineDep) -> None:
    hz = engine.telemetry_hz
    await ws.accept()
    qp = ws.query_params
    token = qp.get("token") or bearer(ws.headers.get("authorization"))
    try:
        require(ws.app.state.tokens, token, "viewer")
    except CommandError as exc:
        await ws.send_text(telemetry.dumps({"type": "error", "message": exc.message}))
        await ws.close(code=1008)
        return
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
            state = await engine.call("get_state")
            await ws.send_text(telemetry.state_message(state))
        await ws.send_text(telemetry.dumps(engine.authority_message()))
        if engine.condition()[0] != "ok":
            await ws.send_text(telemetry.dumps(engine.physics_status()))
        rec = getattr(ws.app.state, "recording", None)
        if rec is not None and rec.error is not None:  # not recording though it should
            await ws.send_text(telemetry.dumps(rec.message()))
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


async def _send_frames(ws: WebSocket, sub: Subscriber) -> None:
    with suppress(WebSocketDisconnect, RuntimeError, OSError):
        await _send_loop(ws, sub)


async def _send_loop(ws: WebSocket, sub: Subscriber) -> None:
    while True:
        frame = await sub.next()
        if isinstance(frame, str):  # a status or authority message
            await ws.send_text(frame)
            continue
        if sub.encoding == "binary":
            if sub.pending_state is not None:
                state, sub.pending_state = sub.pending_state, None
                await ws.send_text(telemetry.state_message(state))
            await ws.send_bytes(frame.binary())
        else:
            await ws.send_text(frame.json())
        sub.sent += 1


MAX_CLIENT_MESSAGE = 4096  # characters of a client message read (longer: an error reply)


async def _receive(ws: WebSocket, sub: Subscriber, server_hz: float) -> None:
    """Client messages: `{"type": "subscribe", "rate": R}` changes the decimation. Anything
    else (binary, too long, not JSON, too deep, another shape) gets an `error` reply and the
    connection stays open."""
    expected = f'expected {{"type": "subscribe", "rate": 1..{server_hz:g}}}'
    while True:
        try:
            message = await ws.receive()
        except (WebSocketDisconnect, RuntimeError):
            return
        if message["type"] == "websocket.disconnect":
            return
        text = message.get("text")
        msg: Any = None
        if text is None:
            problem = "binary messages are not accepted"
        elif len(text) > MAX_CLIENT_MESSAGE:
            problem = f"message longer than {MAX_CLIENT_MESSAGE} characters"
        else:
            try:
                msg = json.loads(text)
                problem = None
            except (ValueError, RecursionError):
                problem = "not JSON (or nested too deep)"
        rate = _rate(msg.get("rate"), server_hz) if isinstance(msg, dict) else None
        if problem is None and (
            not isinstance(msg, dict) or msg.get("type") != "subscribe" or rate is None
        ):
            problem = f"got {safe(text[:80])!r}"
        if problem is not None:
            await ws.send_text(
                telemetry.dumps({"type": "error", "message": f"{expected}; {problem}"})
            )
            continue
        sub.every = max(1, round(server_hz / rate))
