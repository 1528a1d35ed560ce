"""Host and Origin checks in front of every route and both kinds of request (ASGI middleware).

* Host (DNS rebinding): the `Host` header's name must be in `Settings.allowed_hosts` (loopback
  names by default, plus the host the server listens on when it is a name or an address other
  than the wildcard). Else 421 `misdirected` with the one error body; a websocket is refused.
  So is a request with two `Host` headers (the dict of headers would keep the last).
* Origin (cross-site requests and websockets): a request that carries an `Origin` header (every
  browser sends one on a websocket and on a state-changing request) must come from the page's
  own origin (the same host and port as `Host`) or one of `Settings.allowed_origins`. Else 403
  `forbidden`. Requests without `Origin` are scripts (curl, `backend.lease_client`); they still
  need a token (`backend.auth`). GET/HEAD without a matching Origin are allowed (a page of
  another origin cannot read the answer), websockets and state-changing methods are not.
"""

from __future__ import annotations

from collections.abc import Iterable
from urllib.parse import urlsplit

from starlette.types import ASGIApp, Receive, Scope, Send

from backend.errors import error

LOOPBACK = ("localhost", "127.0.0.1", "::1")
SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})


def host_name(host: str) -> str:
    """The name of a `Host` header value (no port; IPv6 without brackets), lower case."""
    host = host.strip().lower()
    if host.startswith("["):
        return host[1:].split("]", 1)[0]
    return host.rsplit(":", 1)[0] if host.count(":") == 1 else host


class Guard:
    def __init__(self, app: ASGIApp, hosts: Iterable[str], origins: Iterable[str]) -> None:
        self.app = app
        self.hosts = frozenset(h.lower() for h in hosts)
        self.origins = frozenset(o.lower().rstrip("/") for o in origins)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        headers = {k.decode("latin-1"): v.decode("latin-1") for k, v in scope["headers"]}
        host = headers.get("host", "")
        problem = None
        n_hosts = sum(1 for k, _ in scope["headers"] if k.lower() == b"host")
        if n_hosts > 1:  # which one a proxy and this server each believe is anyone's guess
            status, code = 421, "misdirected"
            problem = f"host: {n_hosts} Host headers; a request carries one"
        elif host_name(host) not in self.hosts:
            status, code = 421, "misdirected"
            problem = f"host: {host[:80]!r} is not one of this server's names (UVMS_ALLOWED_HOSTS)"
        else:
            origin = headers.get("origin")
            unsafe = scope["type"] == "websocket" or scope.get("method") not in SAFE_METHODS
            if origin is not None and unsafe and not self._origin_ok(origin, host):
                status, code = 403, "forbidden"
                problem = f"origin: {origin[:80]!r} may not use this server (UVMS_ALLOWED_ORIGINS)"
        if problem is None:
            await self.app(scope, receive, send)
        elif scope["type"] == "websocket":
            await send({"type": "websocket.close", "code": 1008, "reason": problem[:120]})
        else:
            await error(status, code, problem)(scope, receive, send)

    def _origin_ok(self, origin: str, host: str) -> bool:
        return origin_allowed(origin, host, self.origins)


def origin_allowed(origin: str, host: str, allowed: frozenset[str]) -> bool:
    """`origin` is the page's own (http(s), the same host and port as `host`) or allowed."""
    origin = origin.lower().rstrip("/")
    if origin in allowed:
        return True
    parts = urlsplit(origin)
    return parts.scheme in ("http", "https") and parts.netloc == host.lower()
