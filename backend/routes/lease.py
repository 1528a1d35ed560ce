"""Command authority: who holds control, take it (or take over), renew it, release it
(`backend.auth`)."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Depends, Header, Request
from pydantic import BaseModel, Field

from backend.auth import LEASE_HEADER, require
from backend.commands import Args
from backend.errors import responses
from backend.routes.deps import EngineDep, _scheme, token_of

router = APIRouter(prefix="/api", tags=["authority"], responses=responses())
LeaseHeader = Annotated[str | None, Header(alias=LEASE_HEADER, max_length=100)]


class TakeBody(Args):
    name: str = Field(min_length=1, max_length=64, description="shown to every client")
    force: bool = Field(False, description="take over from the holder (after confirmation)")
    watchdog: bool = Field(
        True, description="false (admin only): no heartbeat, no failsafe (scripted runs)"
    )


class Holder(BaseModel):
    name: str
    role: str
    since: float = Field(description="wall time, s since the epoch")
    watchdog: bool


class AuthorityView(BaseModel):
    type: str = "authority"
    holder: Holder | None
    timeout_s: float = Field(description="heartbeat timeout before the failsafe acts")
    action: str = Field(description="the failsafe action: warn, hold or surface")
    last_event: str | None
    failsafe: dict[str, Any] = Field(description="the physics process's failsafe state")
    role: str | None = Field(
        None, description="GET /api/lease: the role of the token that asked (what it may do)"
    )


class LeaseTaken(BaseModel):
    ok: bool = True
    lease: str = Field(description=f"send it as {LEASE_HEADER} with every command")
    heartbeat_s: float = Field(
        description="renew this often (a quarter of the timeout), the first beat at once"
    )
    displaced: str | None = Field(description="the holder taken over from, if any")


class Renewed(BaseModel):
    ok: bool = True
    holder: Holder


def _role(request: Request, need: str) -> str:
    return require(request.app.state.tokens, token_of(request), need)


Bearer = Depends(_scheme)


@router.get("/lease", dependencies=[Bearer], responses=responses(401))
async def get_lease(request: Request, engine: EngineDep) -> AuthorityView:
    """Who holds control, the failsafe's action and state, and the asking token's role."""
    role = _role(request, "viewer")
    return AuthorityView(**engine.authority_message(), role=role)


@router.post(
    "/lease", dependencies=[Bearer], name="take_lease",
    responses=responses(400, 401, 403, 409, 413, 422),
)  # fmt: skip
async def take_lease(body: TakeBody, request: Request, engine: EngineDep) -> LeaseTaken:
    """Take control (409 naming the holder unless `force`). Renew with the heartbeat."""
    role = _role(request, "pilot")
    if not body.watchdog and role != "admin":
        _role(request, "admin")
    lease, old = engine.authority.take(body.name, role, body.force, body.watchdog)
    engine.watch(lease)
    engine.announce("take_lease", engine.authority.last_event or "")
    return LeaseTaken(
        lease=lease.id, heartbeat_s=engine.authority.heartbeat_s,
        displaced=None if old is None else old.name,
    )  # fmt: skip


@router.post("/lease/heartbeat", dependencies=[Bearer], responses=responses(401, 403, 409, 422))
async def heartbeat(request: Request, engine: EngineDep, lease: LeaseHeader = None) -> Renewed:
    """Renew the lease (every `heartbeat_s`); 409 once it is lost (taken over, or the failsafe
    acted)."""
    _role(request, "pilot")
    held = engine.authority.heartbeat(lease)
    engine.watch(held)
    return Renewed(holder=Holder(**held.public()))


@router.delete(
    "/lease", dependencies=[Bearer], name="release_lease", responses=responses(401, 403, 409, 422)
)
async def release(request: Request, engine: EngineDep, lease: LeaseHeader = None) -> AuthorityView:
    """Give control back (no failsafe)."""
    _role(request, "pilot")
    held = engine.authority.release(lease)
    engine.unwatch(held)
    engine.announce("release_lease", engine.authority.last_event or "")
    return AuthorityView(**engine.authority_message())
