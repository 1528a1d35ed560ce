"""What the routes depend on, as FastAPI dependencies: the app's engine and settings, and
`access(role, lease=..., budget=...)`, which each route declares for itself
(`dependencies=[Depends(access(Role.PILOT, lease=True, budget=COMMANDS))]`): who may call it
(the least role; `None`: anyone, no token), whether the caller must hold the lease (`X-Lease`:
requests that drive the vehicle) and which rate budget it counts against (`COMMANDS`, per
lease or token: `UVMS_COMMAND_RATE_HZ`; `VIEWS`, per client: a page's own replay view). The
route is the one place that says who may call it; `tests/test_route_access.py` holds every
route of the app against a table and calls it with each kind of token."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from enum import StrEnum
from functools import cache
from typing import Annotated, Any, TypeVar

from fastapi import APIRouter, Depends, Request, WebSocket
from fastapi.routing import APIRoute
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from backend.auth import LEASE_EPOCH, LEASE_HEADER, Role, bearer, require
from backend.engine import Engine
from backend.errors import responses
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


def client_key(request: Request, role: str) -> str:
    """Who a client is, as far as the server can tell: its role (one token per role, shared)
    and its address."""
    host = request.client.host if request.client is not None else "?"
    return f"{role}@{host}"


def token_of(request: Request) -> str | None:
    return bearer(request.headers.get("authorization"))


class Budget(StrEnum):
    """The rate budget a request counts against (`backend.auth.RateLimiter`)."""

    COMMANDS = "commands"  # app.state.limiter, keyed by the lease (or token)
    VIEWS = "views"  # app.state.view_limiter, keyed by role and address


COMMANDS, VIEWS = Budget.COMMANDS, Budget.VIEWS


@dataclass(frozen=True)
class Access:
    """A route's authority: the least `role` (None: open, no token read), whether the lease
    must be held, the rate `budget`. Called as a dependency it returns the caller's role (None
    on an open route) or raises 401/403/409/429 (`backend.auth`)."""

    role: Role | None
    lease: bool = False
    budget: Budget | None = None

    async def __call__(
        self,
        request: Request,
        _: Annotated[HTTPAuthorizationCredentials | None, Depends(_scheme)] = None,
    ) -> str | None:
        token = token_of(request)
        role = require(request.app.state.tokens, token, self.role)
        lease_id = request.headers.get(LEASE_HEADER)
        if self.lease:
            engine: Engine = request.app.state.engine
            LEASE_EPOCH.set(engine.authority.check(lease_id).epoch)
        if self.budget is Budget.VIEWS:
            request.app.state.view_limiter.take(client_key(request, role))
        elif self.budget is Budget.COMMANDS:
            request.app.state.limiter.take(lease_id or token or "")
        return role


class OpenAccess(Access):
    """Anyone, no token read (probes, capabilities, a figure an <img src> loads)."""

    async def __call__(self) -> None:  # type: ignore[override]  # no bearer scheme: no token
        return None


@cache
def access(role: Role | None, *, lease: bool = False, budget: Budget | None = None) -> Access:
    """The one `Access` of these arguments (FastAPI runs a dependency once per request; the
    same object on the route and as a parameter is that one dependency)."""
    if lease and role is None:
        raise ValueError("a route that needs the lease needs a token")
    return OpenAccess(None) if role is None else Access(role, lease, budget)


OPEN = access(None)
READ = access(Role.VIEWER)
"""The dependencies most routes declare: no token; a viewer token (every read)."""
Viewer = Annotated[str, Depends(READ)]


def access_of(route: APIRoute) -> Access | None:
    """The `Access` a route declares (None: it declares none)."""
    found = [d.call for d in route.dependant.dependencies if isinstance(d.call, Access)]
    return found[0] if found else None


def document_access(router: APIRouter) -> None:
    """The OpenAPI responses each route's `Access` can give (added to what the route documents
    itself): 401 where a token is needed, 403 where more than a viewer's, 409 where the lease
    is, 429 where a budget counts."""
    for route in router.routes:
        if not isinstance(route, APIRoute) or (a := access_of(route)) is None or a.role is None:
            continue
        codes = (
            [401]
            + [403] * (a.role is not Role.VIEWER)
            + [409] * a.lease
            + [429] * (a.budget is not None)
        )
        for code, body in responses(*codes).items():
            route.responses.setdefault(code, body)


T = TypeVar("T")


def app_state(request: Request, name: str, make: Callable[[], T]) -> T:
    """`request.app.state.<name>`, made by `make()` on first use (a service or settings read
    from the environment once; a test may set the attribute first)."""
    state: Any = request.app.state
    found = getattr(state, name, None)
    if found is None:
        found = make()
        setattr(state, name, found)
    return found
