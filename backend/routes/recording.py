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
from fastapi.responses import FileResponse, Response, StreamingResponse
from pydantic import BaseModel, ConfigDict, Field
from starlette.background import BackgroundTask

from backend.auth import Role
from backend.errors import CODES, responses
from backend.recording.export import FORMATS, SEGMENT_MAX, Selection
from backend.recording.jobs import ClientGone, export_job
from backend.recording.replay import RATE_MAX_HZ, SPEED_MAX, SPEED_MIN, ReplayStream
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
from backend.routes.deps import COMMANDS, READ, EngineDep, Viewer, access
from backend.session import CommandError
from backend.workslots import WorkSlots

router = APIRouter(prefix="/api", tags=["recordings"], responses=responses())
Format = Literal["csv", "events", "parquet", "mcap", "mat"]
assert set(FORMATS) == set(Format.__args__)  # one list of formats
MEDIA = {"csv": "text/csv", "events": "text/csv", "parquet": "application/vnd.apache.parquet",
         "mcap": "application/octet-stream", "mat": "application/x-matlab-data"}  # fmt: skip


def get_recording(request: Request) -> RecordingService:
    svc = getattr(request.app.state, "recording", None)
    if svc is None:
        raise CommandError(503, "unavailable", "recording: the recorder is not running")
    return svc


RecDep = Annotated[RecordingService, Depends(get_recording)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


# a session's name is one line of text: no control characters (a terminal acts on ESC, BEL)
NAME_PATTERN = r"^[^\x00-\x1f\x7f-\x9f]+$"


class RecordingBody(_Strict):
    enabled: bool
    name: str | None = Field(None, min_length=1, max_length=120, pattern=NAME_PATTERN)


class MarkerBody(_Strict):
    note: str = Field("", max_length=500)


class SessionPatch(_Strict):
    name: str | None = Field(None, min_length=1, max_length=120, pattern=NAME_PATTERN)
    notes: str | None = Field(None, max_length=10_000)


def _err(exc: RecordingError) -> CommandError:
    return CommandError(exc.status, CODES.get(exc.status, "error"), exc.message)


async def _call(fn: Any, *args: Any, **kwargs: Any) -> Any:
    """Store calls off the event loop (SQLite and file work)."""
    try:
        return await asyncio.to_thread(fn, *args, **kwargs)
    except RecordingError as exc:
        raise _err(exc) from None


@router.get("/recording", dependencies=[Depends(READ)], responses=responses(503))
async def get_recording_status(rec: RecDep) -> RecordingStatus:
    """Whether the server records, the session and segment being written."""
    return rec.status()


@router.put(
    "/recording",
    dependencies=[Depends(access(Role.PILOT, lease=True, budget=COMMANDS))],
    name="recording",
    responses=responses(400, 413, 422, 503),
)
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


@router.post(
    "/recording/markers",
    dependencies=[Depends(access(Role.PILOT, budget=COMMANDS))],
    name="marker",
    responses=responses(400, 409, 413, 422, 503),
)
async def post_marker(body: MarkerBody, rec: RecDep, engine: EngineDep) -> MarkerDropped:
    """Drop a marker with a note at the session's current sim time (409 when not
    recording)."""
    try:
        return rec.marker(body.note, engine.status.sim_time)
    except RecordingError as exc:
        raise _err(exc) from None


@router.get("/sessions", dependencies=[Depends(READ)], responses=responses(422, 503))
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


@router.get(
    "/sessions/{sid}", dependencies=[Depends(READ)], responses=responses(404, 409, 422, 503)
)
async def get_session(sid: str, rec: RecDep) -> SessionDetail:
    """One session (an id, a unique prefix, or `latest`): segments with their metadata,
    markers."""
    return await _call(rec.session, sid)


@router.patch(
    "/sessions/{sid}",
    dependencies=[Depends(access(Role.PILOT, budget=COMMANDS))],
    name="edit_session",
    responses=responses(400, 404, 409, 413, 422, 503),
)
async def patch_session(sid: str, body: SessionPatch, rec: RecDep) -> SessionSummary:
    """Rename a session or set its notes."""
    return await _call(rec.update, sid, body.name, body.notes)


@router.get(
    "/sessions/{sid}/events", dependencies=[Depends(READ)], responses=responses(404, 409, 422, 503)
)
async def get_session_events(sid: str, rec: RecDep, kind: str | None = None) -> SessionEvents:
    return {"events": await _call(rec.events, sid, kind)}


@router.delete(
    "/sessions/{sid}",
    dependencies=[Depends(access(Role.ADMIN, budget=COMMANDS))],
    name="delete_session",
    responses=responses(404, 409, 422, 503),
    response_model_exclude_none=True,
)
async def delete_session(sid: str, rec: RecDep, confirm: str | None = None) -> SessionDeletion:
    """Two steps: without `confirm` the answer carries a one-time token (valid 2 min); call
    again with `?confirm=TOKEN` to delete. 409 while the session is being recorded."""
    return await _call(rec.delete, sid, confirm)


SegmentQuery = Annotated[int | None, Query(ge=0, le=SEGMENT_MAX)]


def _slots(request: Request) -> WorkSlots:
    return request.app.state.work


@router.get("/sessions/{sid}/export", responses=responses(404, 409, 422, 429, 503))
async def export_session(
    role: Viewer,
    sid: str,
    rec: RecDep,
    request: Request,
    format: Format,
    t_from: Annotated[float | None, Query(alias="from")] = None,
    t_to: Annotated[float | None, Query(alias="to")] = None,
    segment: SegmentQuery = None,
) -> FileResponse:
    """Download an export (streamed from a temporary file, removed after sending). Made in a
    process of its own at a lower CPU priority, stopped if the client goes; at most
    `backend.workslots.CAPS["export"]` at once (429 beyond)."""
    try:
        sel = Selection(sid, segment, t_from, t_to)
    except RecordingError as exc:
        raise _err(exc) from None
    with _slots(request).hold("export", role):
        sel = await _call(rec.prepare_read, sel)  # resolved; the live session: up to now
        tmp = Path(tempfile.mkdtemp(prefix="uvms-export-"))
        try:
            path = await export_job(rec.root, format, sel, tmp, request.is_disconnected)
        except RecordingError as exc:
            shutil.rmtree(tmp, ignore_errors=True)
            raise _err(exc) from None
        except ClientGone:
            shutil.rmtree(tmp, ignore_errors=True)
            return Response(status_code=499)  # nobody reads it
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
    return FileResponse(path, media_type=MEDIA[format], filename=path.name,
                        background=BackgroundTask(shutil.rmtree, tmp, True))  # fmt: skip


class _ReplayResponse(StreamingResponse):
    """The replay's lines; whichever way the response ends (the end, the client gone, the
    server stopping) its slot is given back and its stream closed."""

    def __init__(self, stream: ReplayStream, hello: dict[str, Any], release: Any) -> None:
        async def body() -> AsyncIterator[bytes]:
            yield (json.dumps(hello) + "\n").encode()
            async for chunk in stream.lines():
                yield chunk
            yield (json.dumps({"type": "end", "skipped": stream.skipped}) + "\n").encode()

        super().__init__(body(), media_type="application/x-ndjson")
        self._stream, self._release = stream, release

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        try:
            await super().__call__(scope, receive, send)
        finally:
            self._release()
            await self._stream.aclose()


@router.get("/sessions/{sid}/replay", responses=responses(404, 409, 422, 429, 503))
async def replay_session(
    role: Viewer,
    sid: str,
    rec: RecDep,
    request: Request,
    speed: Annotated[float, Query(ge=SPEED_MIN, le=SPEED_MAX)] = 1.0,
    rate: Annotated[float, Query(gt=0, le=RATE_MAX_HZ)] = 50.0,
    t_from: Annotated[float | None, Query(alias="from")] = None,
    t_to: Annotated[float | None, Query(alias="to")] = None,
    segment: SegmentQuery = None,
) -> StreamingResponse:
    """The recorded frames in order at `speed` (0.1-10), as newline-delimited JSON: a
    `hello`, then `telemetry` frames (the live frames' shape, plus `segment`) and `event`s where
    they happened, then `end` (with the number of frames `skipped`). At most
    `replay.MAX_FRAMES_PER_S` frames a second (`rate` is lowered to fit, as `hello` says);
    frames that fall behind by more than `replay.MAX_LAG_S` are skipped. The live session
    keeps running meanwhile; at most `backend.workslots.CAPS["replay"]` streams at once."""
    try:
        sel = Selection(sid, segment, t_from, t_to)
    except RecordingError as exc:
        raise _err(exc) from None
    slots = _slots(request)
    slots.take("replay", role)  # given back by the response, or here if there is none
    try:
        sel = await _call(rec.prepare_read, sel)
        store = await asyncio.to_thread(rec.store)
        stream = ReplayStream(store, sel, rate, speed)
    except BaseException:
        slots.give("replay", role)
        raise
    hello = {"type": "hello", "session": sel.session, "channels": list(SIGNALS),
             "speed": speed, "rate_hz": stream.rate_hz, "rate_asked_hz": rate}  # fmt: skip
    return _ReplayResponse(stream, hello, lambda: slots.give("replay", role))
