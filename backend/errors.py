"""The one error body of the API and the handlers that make every error use it.

Every 4xx/5xx the server sends is `ErrorBody`: `{"ok": false, "error": code, "message": one
line naming the field, "detail": [...] | null}` — request validation (422), malformed JSON
(400), a body over `MAX_BODY_BYTES` (413), the session's refusals (404, 409, 422), the engine
being down (503), and what FastAPI/Starlette would otherwise answer with their default
`{"detail": ...}` (an unknown path 404, a wrong method 405, an unexpected exception 500).
`responses(...)` declares them in the OpenAPI document.
"""

from __future__ import annotations

import json
import logging
from typing import Any

from fastapi import FastAPI, HTTPException, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import BaseModel, Field
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from backend.events import MAX_DEPTH, MAX_ITEMS, safe
from backend.session import CommandError

log = logging.getLogger("uvms.app")
MAX_BODY_BYTES = 64 * 1024

CODES = {
    400: "malformed_json",
    401: "unauthorized",
    403: "forbidden",
    404: "not_found",
    405: "method_not_allowed",
    409: "conflict",
    413: "too_large",
    421: "misdirected",
    422: "validation_error",
    429: "rate_limited",
    500: "internal",
    503: "unavailable",
    504: "timeout",
}
DESCRIPTIONS = {
    400: "Malformed JSON body",
    401: "No valid token (Authorization: Bearer <token>)",
    403: "The token's role may not do this, or the request's Origin is not allowed",
    404: "Not found (an unknown id or path)",
    409: "Conflict with the session's state (e.g. stepping while running)",
    413: f"Request body larger than {MAX_BODY_BYTES} bytes",
    421: "The Host header is not one of this server's names",
    422: "Validation error: the message names the field",
    429: "Too many commands from this client: retry after the Retry-After seconds",
    500: "Internal error",
    503: "The physics process is not running",
    504: "The physics process did not answer before the command's deadline (not applied)",
}


class ErrorDetail(BaseModel):
    loc: list[str | int]
    msg: str
    type: str


class ErrorBody(BaseModel):
    """Every error the API returns."""

    ok: bool = Field(False, description="always false")
    error: str = Field(description="a code: " + ", ".join(sorted(set(CODES.values()))))
    message: str = Field(description="one line saying what was wrong, naming the field")
    detail: list[ErrorDetail] | None = Field(
        None, description="validation errors one by one (400 and 422 only)"
    )


def responses(*codes: int) -> dict[int | str, dict[str, Any]]:
    """OpenAPI `responses` for these error codes (and 500, which any route can give)."""
    return {c: {"model": ErrorBody, "description": DESCRIPTIONS[c]} for c in (*codes, 500)}


def error(status: int, code: str, message: str, detail: list | None = None) -> JSONResponse:
    """The error response; its text made safe to serialise (`events.safe`: a message or a
    field name may quote what the client sent, lone surrogates included)."""
    message = " ".join(safe(message).splitlines())  # one line, whatever the client named
    if detail is not None:
        detail = [
            {"loc": [p if isinstance(p, int) else safe(str(p)) for p in d["loc"]][:MAX_DEPTH],
             "msg": safe(d["msg"]), "type": safe(d["type"])}
            for d in detail[:MAX_ITEMS]
        ]  # fmt: skip
    body = ErrorBody(error=code, message=message, detail=detail)
    return JSONResponse(body.model_dump(), status_code=status)


# validation messages -------------------------------------------------------------------------
def _field(loc: tuple | list, kind_tags: set[str]) -> str:
    parts = [str(p) for p in loc if p not in ("body", "path", "query")]
    if parts and parts[0] in kind_tags:
        parts = parts[1:]  # the union tag pydantic puts in front of a disturbance's fields
    return ".".join(parts)


def _got(value: Any) -> str:
    if isinstance(value, bool | int | float | str) or value is None:
        return f" (got {repr(value)[:60]})"
    return ""


def describe(errors: list[dict], kind_tags: set[str] = frozenset()) -> tuple[str, list[dict]]:
    """(one line naming each bad field, the errors as `ErrorDetail`s) of pydantic errors."""
    lines, detail = [], []
    for err in errors:
        typ = err.get("type", "")
        name = _field(err.get("loc", ()), kind_tags)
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


async def _raw_params(request: Request) -> Any:
    """The request body for the event log (as text if it is not JSON)."""
    raw = (await request.body())[:2000].decode("utf-8", "replace")
    try:
        data = json.loads(raw)
        json.dumps(data, allow_nan=False)
        return data
    except (ValueError, TypeError):
        return raw


def _command_name(request: Request) -> str:
    route = request.scope.get("route")
    return getattr(route, "name", None) or request.url.path


# the handlers ----------------------------------------------------------------------------------
def install(app: FastAPI, kind_tags: set[str]) -> None:
    """Make every error of `app` an `ErrorBody`; rejected commands go to the event log."""

    @app.exception_handler(RequestValidationError)
    async def _validation(request: Request, exc: RequestValidationError) -> JSONResponse:
        errors = list(exc.errors())
        name = _command_name(request)
        bad_json = next((e for e in errors if e.get("type") == "json_invalid"), None)
        if bad_json is not None:
            ctx = bad_json.get("ctx", {}).get("error", "invalid JSON")
            status, message = 400, f"body: malformed JSON ({ctx})"
            detail = [{"loc": ["body"], "msg": str(ctx), "type": "json_invalid"}]
        else:
            status = 422
            message, detail = describe(errors, kind_tags if name == "add_disturbance" else set())
        if request.method != "GET":
            request.app.state.engine.reject(
                name, status, CODES[status], message, await _raw_params(request)
            )
        return error(status, CODES[status], message, detail)

    @app.exception_handler(CommandError)
    async def _command(request: Request, exc: CommandError) -> JSONResponse:
        return error(exc.status, exc.error, exc.message)

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        code = CODES.get(exc.status_code, "error")
        if exc.status_code == 404:
            message = f"{request.url.path}: no such path (see /api/docs)"
        elif exc.status_code == 405:
            message = f"{request.url.path}: method {request.method} not allowed"
        else:
            message = str(exc.detail)
        response = error(exc.status_code, code, message)
        for k, v in (exc.headers or {}).items():
            response.headers[k] = v
        return response

    @app.exception_handler(Exception)
    async def _internal(request: Request, exc: Exception) -> JSONResponse:
        log.exception("%s %s failed", request.method, request.url.path)
        return error(500, "internal", f"{request.url.path}: internal error ({type(exc).__name__})")

    app.add_middleware(BodyLimit, max_bytes=MAX_BODY_BYTES)


class BodyLimit:
    """413 with the error body for a request body over `max_bytes` (declared or streamed)."""

    def __init__(self, app: ASGIApp, max_bytes: int) -> None:
        self.app, self.max_bytes = app, max_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        too_large = f"body: larger than {self.max_bytes} bytes"
        length = dict(scope.get("headers") or []).get(b"content-length")
        if length is not None and length.isdigit() and int(length) > self.max_bytes:
            await error(413, "too_large", too_large)(scope, receive, send)
            return
        seen = 0

        async def limited() -> Message:
            nonlocal seen
            message = await receive()
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > self.max_bytes:  # a chunked body: the route's handler answers 413
                    raise HTTPException(413, too_large)
            return message

        await self.app(scope, limited, send)
