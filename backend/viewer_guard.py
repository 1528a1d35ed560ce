"""Host and Origin checks for the 3D view (viser), which has no hook of its own for them.

viser (1.1) serves its page and its websocket with `websockets.asyncio.server.serve`, passing
its own `process_request` (the static files) and no `origins`. `install(hosts, origins)` puts
a check in front: viser's module sees a `websockets` whose `serve` wraps `process_request`
with `backend.guard`'s rules (the Host name allow-listed; a websocket upgrade with an Origin
other than the page's own or an allowed one refused with 403) and then calls viser's. The
real `websockets` module is untouched for everyone else.

A websocket also needs a token of the API (`backend.auth`, any role: the view is a read), as
`?token=` on its path (a browser cannot set headers on one) or `Authorization: Bearer`: viser's
page takes the websocket's URL as `?websocket=ws://host:port/?token=...`, which the console's
page builds (`frontend/src/panels/viewer.ts`). Without one it is refused with 401 before viser
sees it. The page itself (static files) needs none: it holds nothing. `websockets`' own log
lines have the token redacted (`backend.redact`).
"""

from __future__ import annotations

import http
from collections.abc import Iterable
from typing import Any

from backend import redact
from backend.auth import Tokens, require
from backend.guard import refusal
from backend.recording.foxglove_ws import token_of
from backend.session import CommandError

_policy: dict[str, Any] = {"hosts": frozenset(), "origins": frozenset(), "tokens": None}
WEBSOCKETS_LOGGERS = ("websockets.server", "websockets")


def check(headers: Any, path: str = "/") -> tuple[int, str, str] | None:
    """(status, code, why) if a request with these headers to `path` is refused, or None: the
    Host/Origin rules, then, for a websocket, the token (when `install` was given tokens)."""
    upgrade = headers.get("Upgrade", "").lower() == "websocket"
    hosts = headers.get_all("Host") if hasattr(headers, "get_all") else [headers.get("Host", "")]
    refused = refusal(hosts[0] if hosts else "", headers.get("Origin"), upgrade,
                      _policy["hosts"], _policy["origins"], len(hosts))  # fmt: skip
    tokens = _policy["tokens"]
    if refused is None and upgrade and tokens is not None:
        try:
            require(tokens, token_of(headers, path), "viewer")
        except CommandError as exc:
            why = exc.message.replace("Authorization: Bearer", "?websocket=ws://…/?token=")
            return exc.status, exc.error, why
    return refused


def _guarded(process_request: Any) -> Any:
    def guarded(connection: Any, request: Any) -> Any:
        refused = check(request.headers, request.path)
        if refused is not None:
            return connection.respond(http.HTTPStatus(refused[0]), refused[2] + "\n")
        return process_request(connection, request) if process_request is not None else None

    return guarded


class _Proxy:
    """A module stand-in: every attribute is the real one's, except the ones overridden."""

    def __init__(self, real: Any, **overrides: Any) -> None:
        self._real, self._overrides = real, overrides

    def __getattr__(self, name: str) -> Any:
        if name in self._overrides:
            return self._overrides[name]
        return getattr(self._real, name)


def install(hosts: Iterable[str], origins: Iterable[str], tokens: Tokens | None = None) -> None:
    """Guard every viser server started from now on in this process (`tokens`: the API's; a
    websocket without one of them is refused; None: no token asked, as a bare `Viewer`)."""
    import websockets
    import websockets.asyncio.server as ws_server
    from viser.infra import _infra

    _policy["hosts"] = frozenset(h.lower() for h in hosts)
    _policy["origins"] = frozenset(o.lower().rstrip("/") for o in origins)
    _policy["tokens"] = tokens
    redact.install(WEBSOCKETS_LOGGERS)
    if isinstance(_infra.websockets, _Proxy):
        return

    def serve(*args: Any, process_request: Any = None, **kwargs: Any) -> Any:
        return ws_server.serve(*args, process_request=_guarded(process_request), **kwargs)

    server = _Proxy(ws_server, serve=serve)
    _infra.websockets = _Proxy(websockets, asyncio=_Proxy(websockets.asyncio, server=server))
