"""Command authority: who holds control, take it (or take over), renew it, release it
(`backend.auth`)."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Depends, Header, Request
from pydantic import BaseModel, Field, StrictBool

from backend.auth import LEASE_HEADER, Role, require
from backend.commands import Args
from backend.errors import responses
from backend.failsafe import FailsafeAction
from backend.routes.deps import EngineDep, Viewer, access, token_of

router = APIRouter(prefix="/api", tags=["authority"], responses=responses())
LeaseHeader = Annotated[str | None, Header(alias=LEASE_HEADER, max_length=100)]


class TakeBody(Args):
    name: str = Field(min_length=1, max_length=64, description="shown to every client")
    force: StrictBool = Field(False, description="take over from the holder (after confirmation)")
    watchdog: StrictBool = Field(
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
    action: FailsafeAction = Field(description="the failsafe action (backend.failsafe)")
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


# the lease's own routes check the lease themselves (`Authority`): a pilot token, no budget
PilotToken = Annotated[str, Depends(access(Role.PILOT))]


@router.get("/lease", responses=responses(401))
async def get_lease(role: Viewer, engine: EngineDep) -> AuthorityView:
    """Who holds control, the failsafe's action and state, and the asking token's role."""
    return AuthorityView(**engine.authority_message(), role=role)


@router.post(
    "/lease", name="take_lease", responses=responses(400, 401, 403, 409, 413, 422),
)  # fmt: skip
async def take_lease(
    role: PilotToken, body: TakeBody, request: Request, engine: EngineDep
) -> LeaseTaken:
    """Take control (409 naming the holder unless `force`). Renew with the heartbeat; without
    the watchdog, an admin token."""
    if not body.watchdog and role != Role.ADMIN:
        require(request.app.state.tokens, token_of(request), Role.ADMIN)
    lease, old = engine.authority.take(body.name, role, body.force, body.watchdog)
    engine.watch(lease)
    engine.announce("take_lease", engine.authority.last_event or "")
    return LeaseTaken(
        lease=lease.id, heartbeat_s=engine.authority.heartbeat_s,
        displaced=None if old is None else old.name,
    )  # fmt: skip


@router.post(
    "/lease/heartbeat", dependencies=[Depends(access(Role.PILOT))],
    responses=responses(401, 403, 409, 422),
)  # fmt: skip
async def heartbeat(engine: EngineDep, lease: LeaseHeader = None) -> Renewed:
    """Renew the lease (every `heartbeat_s`); 409 once it is lost (taken over, or the failsafe
    acted)."""
    held = engine.authority.heartbeat(lease)
    engine.watch(held)
    return Renewed(holder=Holder(**held.public()))


@router.delete(
    "/lease", dependencies=[Depends(access(Role.PILOT))], name="release_lease",
    responses=responses(401, 403, 409, 422),
)  # fmt: skip
async def release(engine: EngineDep, lease: LeaseHeader = None) -> AuthorityView:
    """Give control back (no failsafe)."""
    held = engine.authority.release(lease)
    engine.unwatch(held)
    engine.announce("release_lease", engine.authority.last_event or "")
    return AuthorityView(**engine.authority_message())
