"""The policy compare mode flies as its fourth plant (backend/policy.py): load, unload.

What may be loaded is the server's choice (`UVMS_POLICY_*`, `backend.settings.PolicySettings`):
loading runs the policy's code in the physics process, so a request names a callable of an
allowed module or a model file of the policy directory, nothing else; the rest of the checks
(the file, Stable-Baselines3 installed, the shapes, a probe of a callable) are the session's,
each a 4xx with one line saying what was wrong.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

from fastapi import APIRouter, Depends, Request

from backend.auth import Role
from backend.commands import PolicyBody
from backend.errors import responses
from backend.responses import Ack, PolicyState, PolicyUnloaded
from backend.routes.deps import COMMANDS, EngineDep, access, app_state
from backend.session import CommandError
from backend.settings import PolicySettings

router = APIRouter(prefix="/api", tags=["policy"], responses=responses())


def get_policy_settings(request: Request) -> PolicySettings:
    """The app's policy settings, read from `UVMS_POLICY_*` on first use (a test may set
    `app.state.policy_settings` first)."""
    return app_state(request, "policy_settings", PolicySettings.from_env)


PolicySettingsDep = Annotated[PolicySettings, Depends(get_policy_settings)]


def allowed(body: PolicyBody, settings: PolicySettings) -> PolicyBody:
    """`body` with a model file's name resolved in the policy directory; CommandError (422)
    for a source the settings do not allow, 404 for a model file that is not there."""
    source = body.source
    if source.endswith(".zip"):
        if settings.dir is None:
            raise CommandError(
                422, "validation_error",
                "source: model files are off on this server (set UVMS_POLICY_DIR)",
            )  # fmt: skip
        root = Path(settings.dir).resolve()
        path = (root / source).resolve()  # `source` has no "/" (its pattern): a link may
        if not path.is_relative_to(root):
            raise CommandError(
                422, "validation_error",
                f"source: {source!r} links out of UVMS_POLICY_DIR; only its own files load",
            )  # fmt: skip
        if not path.is_file():
            raise CommandError(404, "not_found", f"source: no model file {source!r}")
        return body.model_copy(update={"source": str(path)})
    module, sep, name = source.partition(":")
    if not sep or not module or not name:
        raise CommandError(
            422, "validation_error", "source: give module:callable or a model file name (.zip)"
        )
    if not any(module == m or module.startswith(m + ".") for m in settings.modules):
        raise CommandError(
            422, "validation_error",
            f"source: module {module!r} is not one UVMS_POLICY_MODULES allows "
            f"({', '.join(settings.modules) or 'none'})",
        )  # fmt: skip
    return body


@router.put(
    "/policy",
    dependencies=[Depends(access(Role.PILOT, lease=True, budget=COMMANDS))],
    name="policy",
    responses=responses(400, 404, 409, 413, 422, 503),
)
async def put_policy(
    body: PolicyBody, engine: EngineDep, settings: PolicySettingsDep
) -> Ack[PolicyState]:
    """Load a policy to fly beside PID, ASMC and NDO-ASMC from the next compare on (compare
    off; 409 otherwise). A model file loads in the background: `state` says when it is ready."""
    try:
        args = allowed(body, settings)
    except CommandError as exc:
        engine.reject("policy", exc.status, exc.error, exc.message, body.log_params())
        raise
    return await engine.call("policy", args)


@router.delete(
    "/policy",
    dependencies=[Depends(access(Role.PILOT, lease=True, budget=COMMANDS))],
    name="unload_policy",
    responses=responses(409, 503),
)
async def delete_policy(engine: EngineDep) -> Ack[PolicyUnloaded]:
    """Unload the policy (compare off; 409 otherwise): compare flies the three controllers."""
    return await engine.call("unload_policy")
