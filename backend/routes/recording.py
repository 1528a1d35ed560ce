"""Recordings: switch recording, drop markers, list / rename / annotate / delete sessions,
download their exports and replay them (docs/recording.md). The recorder runs in this (the
web) process: `app.state.recording`, a `backend.recording.service.RecordingService`."""

from __future__ import annotations

import asyncio
import json
import shutil
import tempfile
from collections.abc import AsyncIterator
from pathlib import Path
from typing import Annotated, Any, Literal

from fastapi import APIRouter, Depends, Query, Request
from fastapi.responses import FileResponse, StreamingResponse
from pydantic import BaseModel, ConfigDict, Field
from starlette.background import BackgroundTask

from backend.errors import CODES, responses
from backend.recording.export import FORMATS, Selection
from backend.recording.replay import RATE_MAX_HZ, SPEED_MAX, SPEED_MIN, frames, paced
from backend.recording.schema import SIGNALS
from backend.recording.service import RecordingService
from backend.recording.store import RecordingError
from backend.responses import (
    MarkerDropped,
    RecordingStatus,
    SessionDeletion,
    SessionDetail,
    SessionEvents,
    Sessions,
    SessionSummary,
)
from backend.routes.deps import EngineDep
from backend.session import CommandError

router = APIRouter(prefix="/api", tags=["recordings"], responses=responses())
Format = Literal["csv", "parquet", "mcap", "mat"]
assert set(FORMATS) == set(Format.__args__)  # one list of formats
MEDIA = {"csv": "text/csv", "parquet": "application/vnd.apache.parquet",
         "mcap": "application/octet-stream", "mat": "application/x-matlab-data"}  # fmt: skip


def get_recording(request: Request) -> RecordingService:
    svc = getattr(request.app.state, "recording", None)
    if svc is None:
        raise CommandError(503, "unavailable", "recording: the recorder is not running")
    return svc


RecDep = Annotated[RecordingService, Depends(get_recording)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


class RecordingBody(_Strict):
    enabled: bool
    name: str | None = Field(None, min_length=1, max_length=120)


class MarkerBody(_Strict):
    note: str = Field("", max_length=500)


class SessionPatch(_Strict):
    name: str | None = Field(None, min_length=1, max_length=120)
    notes: str | None = Field(None, max_length=10_000)


def _err(exc: RecordingError) -> CommandError:
    return CommandError(exc.status, CODES.get(exc.status, "error"), exc.message)


async def _call(fn: Any, *args: Any, **kwargs: Any) -> Any:
    """Store calls off the event loop (SQLite and file work)."""
    try:
        return await asyncio.to_thread(fn, *args, **kwargs)
    except RecordingError as exc:
        raise _err(exc) from None


@router.get("/recording", responses=responses(503))
async def get_recording_status(rec: RecDep) -> RecordingStatus:
    """Whether the server records, the session and segment being written."""
    return rec.status()


@router.put("/recording", name="recording", responses=responses(400, 413, 422, 503))
async def put_recording(
    body: RecordingBody, rec: RecDep, engine: EngineDep, request: Request
) -> RecordingStatus:
    """Switch recording on (a new session) or off (the session is closed)."""
    before = rec.status()["session"]
    out = await _call(rec.start, body.name) if body.enabled else await _call(rec.stop)
    started = out["session"] is not None and out["session"] != before
    # a new session starts with a segment carrying the session's metadata, even when rows
    # already flow to the Foxglove live server
    engine.set_recording(rec.enabled or request.app.state.foxglove is not None, started)
    return out


@router.post("/recording/markers", name="marker", responses=responses(400, 409, 413, 422, 503))
async def post_marker(body: MarkerBody, rec: RecDep, engine: EngineDep) -> MarkerDropped:
    """Drop a marker with a note at the session's current sim time (409 when not
    recording)."""
    try:
        return rec.marker(body.note, engine.status.sim_time)
    except RecordingError as exc:
        raise _err(exc) from None


@router.get("/sessions", responses=responses(422, 503))
async def list_sessions(
    rec: RecDep,
    since: float | None = None,
    until: float | None = None,
    scenario: str | None = None,
    controller: str | None = None,
) -> Sessions:
    """Recorded sessions, newest first (filters: start time in Unix s, scenario, controller),
    with the disk use of each and of all."""
    rows = await _call(rec.sessions, since=since, until=until, scenario=scenario,
                       controller=controller)  # fmt: skip
    total = await asyncio.to_thread(lambda: rec.store().disk_use())
    return {"sessions": rows, "bytes": total, "dir": str(rec.root)}


@router.get("/sessions/{sid}", responses=responses(404, 409, 422, 503))
async def get_session(sid: str, rec: RecDep) -> SessionDetail:
    """One session (an id, a unique prefix, or `latest`): segments with their metadata,
    markers."""
    return await _call(rec.session, sid)


@router.patch(
    "/sessions/{sid}", name="edit_session", responses=responses(400, 404, 409, 413, 422, 503)
)
async def patch_session(sid: str, body: SessionPatch, rec: RecDep) -> SessionSummary:
    """Rename a session or set its notes."""
    return await _call(rec.update, sid, body.name, body.notes)


@router.get("/sessions/{sid}/events", responses=responses(404, 409, 422, 503))
async def get_session_events(sid: str, rec: RecDep, kind: str | None = None) -> SessionEvents:
    return {"events": await _call(rec.events, sid, kind)}


@router.delete(
    "/sessions/{sid}",
    name="delete_session",
    responses=responses(404, 409, 422, 503),
    response_model_exclude_none=True,
)
async def delete_session(sid: str, rec: RecDep, confirm: str | None = None) -> SessionDeletion:
    """Two steps: without `confirm` the answer carries a one-time token (valid 2 min); call
    again with `?confirm=TOKEN` to delete. 409 while the session is being recorded."""
    return await _call(rec.delete, sid, confirm)


@router.get("/sessions/{sid}/export", responses=responses(404, 409, 422, 503))
async def export_session(
    sid: str,
    rec: RecDep,
    format: Format,
    t_from: Annotated[float | None, Query(alias="from")] = None,
    t_to: Annotated[float | None, Query(alias="to")] = None,
    segment: Annotated[int | None, Query(ge=0)] = None,
) -> FileResponse:
    """Download an export (streamed from a temporary file, removed after sending)."""
    tmp = Path(tempfile.mkdtemp(prefix="uvms-export-"))
    try:
        path = await _call(rec.export_file, sid, format, tmp, t_from, t_to, segment)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return FileResponse(path, media_type=MEDIA[format], filename=path.name,
                        background=BackgroundTask(shutil.rmtree, tmp, True))  # fmt: skip


@router.get("/sessions/{sid}/replay", responses=responses(404, 409, 422, 503))
async def replay_session(
    sid: str,
    rec: RecDep,
    speed: Annotated[float, Query(ge=SPEED_MIN, le=SPEED_MAX)] = 1.0,
    rate: Annotated[float, Query(gt=0, le=RATE_MAX_HZ)] = 50.0,
    t_from: Annotated[float | None, Query(alias="from")] = None,
    t_to: Annotated[float | None, Query(alias="to")] = None,
    segment: Annotated[int | None, Query(ge=0)] = None,
) -> StreamingResponse:
    """The recorded frames in order at `speed` (0.1-10), as newline-delimited JSON: a
    `hello`, then `telemetry` frames (the live frames' shape, plus `segment`) and `event`s where
    they happened, then `end`. The live session keeps running meanwhile."""
    store = rec.store()
    try:
        sel = Selection(store.resolve(sid), segment, t_from, t_to)
    except RecordingError as exc:
        store.close()
        raise _err(exc) from None
    await asyncio.to_thread(rec.sync_if_live, sel.session)  # the live session: up to now
    hello = {"type": "hello", "session": sel.session, "channels": list(SIGNALS),
             "speed": speed, "rate_hz": rate}  # fmt: skip

    async def lines() -> AsyncIterator[bytes]:
        try:
            yield (json.dumps(hello) + "\n").encode()
            async for msg in paced(frames(store, sel, rate), speed):
                yield (json.dumps(msg) + "\n").encode()
            yield b'{"type": "end"}\n'
        finally:
            store.close()

    return StreamingResponse(lines(), media_type="application/x-ndjson")
