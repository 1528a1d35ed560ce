"""Server settings from environment variables (`UVMS_*`), validated like every other input."""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Annotated, TypeVar

from pydantic import BaseModel, ConfigDict, Field, ValidationError

Port = Annotated[int, Field(ge=0, le=65535)]

_ENV = {
    "host": "UVMS_HOST",
    "port": "UVMS_PORT",
    "viewer_host": "UVMS_VIEWER_HOST",
    "viewer_port": "UVMS_VIEWER_PORT",
    "telemetry_hz": "UVMS_TELEMETRY_HZ",
    "scenario": "UVMS_SCENARIO",
    "record": "UVMS_RECORD",
    "recordings_dir": "UVMS_RECORDINGS_DIR",
    "foxglove_port": "UVMS_FOXGLOVE_PORT",
}


class Settings(BaseModel):
    """Where to listen and what to run. `viewer_port = 0` disables the 3D view; `record`
    (default on) records every session into `recordings_dir` (default: see
    `backend.recording.store.recordings_dir`); `foxglove_port` > 0 also serves the Foxglove
    live protocol there (off by default)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)

    host: str = "127.0.0.1"
    port: Port = 8000
    viewer_host: str = "127.0.0.1"
    viewer_port: Port = 8080
    telemetry_hz: Annotated[float, Field(gt=0, le=1000)] = 50.0
    scenario: str = "pool-depth"
    start_paused: bool = False
    record: bool = True
    recordings_dir: str | None = None
    foxglove_port: Port = 0

    @classmethod
    def from_env(cls, env: Mapping[str, str] | None = None, **overrides: object) -> Settings:
        """Settings from `env` (default `os.environ`), then explicit overrides (not None)."""
        return from_env(cls, _ENV, env, overrides)


M = TypeVar("M", bound=BaseModel)


def from_env(
    model: type[M],
    names: Mapping[str, str],
    env: Mapping[str, str] | None = None,
    overrides: Mapping[str, object] | None = None,
) -> M:
    """`model` from the environment variables `names` (field → variable; unset or empty ones
    keep their defaults), then `overrides` (not None); a bad value is one line naming the
    variable."""
    env = os.environ if env is None else env
    data: dict[str, object] = {k: env[v] for k, v in names.items() if env.get(v, "") != ""}
    data.update({k: v for k, v in (overrides or {}).items() if v is not None})
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        bad = "; ".join(
            f"{names.get(str(e['loc'][0]), e['loc'][0])}: {e['msg']}" for e in exc.errors()
        )
        raise ValueError(f"bad settings: {bad}") from None
