"""What the routes depend on, as FastAPI dependencies: the app's engine and settings, and
`authorize`, which `create_app` puts on every router but health, capabilities and the lease's
own (so a new router is covered without a line of its own): reads need a viewer token,
state-changing requests a pilot token, the lease (`X-Lease`; not for `auth.NO_LEASE_ROUTES`,
which do not drive the vehicle) and the client's rate budget, the routes in `auth.ADMIN_ROUTES`
an admin token; `auth.VIEWER_ACTION_ROUTES` (a page's own replay view) a viewer token."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request, WebSocket
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from backend.auth import (
    ADMIN_ROUTES,
    LEASE_EPOCH,
    LEASE_HEADER,
    NO_LEASE_ROUTES,
    OPEN_READ_ROUTES,
    VIEWER_ACTION_ROUTES,
    bearer,
    require,
)
from backend.engine import Engine
from backend.settings import Settings


def get_engine(request: Request) -> Engine:
    return request.app.state.engine


def get_ws_engine(websocket: WebSocket) -> Engine:
    return websocket.app.state.engine


def get_settings(request: Request) -> Settings:
    return request.app.state.settings


EngineDep = Annotated[Engine, Depends(get_engine)]
WsEngineDep = Annotated[Engine, Depends(get_ws_engine)]
SettingsDep = Annotated[Settings, Depends(get_settings)]


_scheme = HTTPBearer(auto_error=False, description="a viewer, pilot or admin token")
SAFE = frozenset({"GET", "HEAD", "OPTIONS"})


def client_key(request: Request, role: str) -> str:
    """Who a client is, as far as the server can tell: its role (one token per role, shared)
    and its address."""
    host = request.client.host if request.client is not None else "?"
    return f"{role}@{host}"


def token_of(request: Request) -> str | None:
    return bearer(request.headers.get("authorization"))


async def authorize(
    request: Request,
    _: Annotated[HTTPAuthorizationCredentials | None, Depends(_scheme)] = None,
) -> str:
    """The caller's role, or 401/403/409/429 (`backend.auth`)."""
    tokens = request.app.state.tokens
    token = token_of(request)
    route = request.scope.get("route")
    name = getattr(route, "name", "")
    if request.method in SAFE:
        if name in OPEN_READ_ROUTES:
            return "viewer"
        return require(tokens, token, "viewer")
    if name in VIEWER_ACTION_ROUTES:
        role = require(tokens, token, "viewer")
        request.app.state.view_limiter.take(client_key(request, role))
        return role
    role = require(tokens, token, "admin" if name in ADMIN_ROUTES else "pilot")
    engine: Engine = request.app.state.engine
    lease_id = request.headers.get(LEASE_HEADER)
    if name not in ADMIN_ROUTES and name not in NO_LEASE_ROUTES:
        LEASE_EPOCH.set(engine.authority.check(lease_id).epoch)
    request.app.state.limiter.take(lease_id or token or "")
    return role


Authorized = Annotated[str, Depends(authorize)]
