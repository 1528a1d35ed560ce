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
        unsafe = scope["type"] == "websocket" or scope.get("method") not in SAFE_METHODS
        n_hosts = sum(1 for k, _ in scope["headers"] if k.lower() == b"host")
        refused = refusal(
            headers.get("host", ""), headers.get("origin"), unsafe, self.hosts, self.origins,
            n_hosts,
        )  # fmt: skip
        if refused is None:
            await self.app(scope, receive, send)
        elif scope["type"] == "websocket":
            await send({"type": "websocket.close", "code": 1008, "reason": refused[2][:120]})
        else:
            await error(*refused)(scope, receive, send)


def refusal(
    host: str,
    origin: str | None,
    unsafe: bool,
    hosts: frozenset[str],
    origins: frozenset[str],
    n_hosts: int = 1,
) -> tuple[int, str, str] | None:
    """(status, error code, one line) if a request with this `Host` and `Origin` is refused
    (`unsafe`: a websocket or a state-changing method; `n_hosts`: how many Host headers it
    carried), else None: the rules above, for every server of the process (the API, the 3D
    view, the Foxglove live server)."""
    if n_hosts > 1:  # which one a proxy and this server each believe is anyone's guess
        return 421, "misdirected", f"host: {n_hosts} Host headers; a request carries one"
    if host_name(host) not in hosts:
        why = f"host: {host[:80]!r} is not one of this server's names (UVMS_ALLOWED_HOSTS)"
        return 421, "misdirected", why
    if origin is not None and unsafe and not origin_allowed(origin, host, origins):
        why = f"origin: {origin[:80]!r} may not use this server (UVMS_ALLOWED_ORIGINS)"
        return 403, "forbidden", why
    return None


def origin_allowed(origin: str, host: str, allowed: frozenset[str]) -> bool:
    """`origin` is the page's own (http(s), the same host and port as `host`) or allowed."""
    origin = origin.lower().rstrip("/")
    if origin in allowed:
        return True
    parts = urlsplit(origin)
    return parts.scheme in ("http", "https") and parts.netloc == host.lower()
