"""Server settings from environment variables (`UVMS_*`), validated like every other input."""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Annotated, Literal, TypeVar

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

Port = Annotated[int, Field(ge=0, le=65535)]
Token = Annotated[str, Field(min_length=8, max_length=200, pattern=r"^[A-Za-z0-9_.~-]+$")]

_ENV = {
    "host": "UVMS_HOST",
    "port": "UVMS_PORT",
    "viewer_host": "UVMS_VIEWER_HOST",
    "viewer_port": "UVMS_VIEWER_PORT",
    "replay_views": "UVMS_REPLAY_VIEWS",
    "replay_view_ports": "UVMS_REPLAY_VIEW_PORTS",
    "telemetry_hz": "UVMS_TELEMETRY_HZ",
    "reference_plant": "UVMS_REFERENCE_PLANT",
    "scenario": "UVMS_SCENARIO",
    "record": "UVMS_RECORD",
    "recordings_dir": "UVMS_RECORDINGS_DIR",
    "foxglove_port": "UVMS_FOXGLOVE_PORT",
    "stall_s": "UVMS_STALL_S",
    "auto_restart": "UVMS_AUTO_RESTART",
    "command_timeout_s": "UVMS_COMMAND_TIMEOUT_S",
    "allowed_hosts": "UVMS_ALLOWED_HOSTS",
    "allowed_origins": "UVMS_ALLOWED_ORIGINS",
    "viewer_token": "UVMS_VIEWER_TOKEN",
    "pilot_token": "UVMS_PILOT_TOKEN",
    "admin_token": "UVMS_ADMIN_TOKEN",
    "lease_timeout_s": "UVMS_LEASE_TIMEOUT_S",
    "failsafe_action": "UVMS_FAILSAFE_ACTION",
    "command_rate_hz": "UVMS_COMMAND_RATE_HZ",
    "command_burst": "UVMS_COMMAND_BURST",
    "ws_compression": "UVMS_WS_COMPRESSION",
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
    # replay 3D views open at once (`backend.replayviews`; each on a free port of viewer_host;
    # 0: none, the 3D view stays live during a replay)
    replay_views: Annotated[int, Field(ge=0, le=16)] = 4
    # the ports they listen on, "first-last" (e.g. "8081-8084", for a container's port mapping);
    # None: any free port
    replay_view_ports: tuple[Port, Port] | None = None
    telemetry_hz: Annotated[float, Field(gt=0, le=1000)] = 50.0
    scenario: str = "pool-depth"
    start_paused: bool = False
    # the full plant's reference path (Pinocchio and numpy) instead of the compiled plant
    reference_plant: bool = False
    record: bool = True
    recordings_dir: str | None = None
    foxglove_port: Port = 0
    # supervision (docs/api.md "Supervision"): a physics process silent for `stall_s` is
    # stalled; a dead one is restarted from its newest snapshot when `auto_restart`
    stall_s: Annotated[float, Field(gt=0, le=60)] = 2.0
    auto_restart: bool = True
    command_timeout_s: Annotated[float, Field(gt=0, le=60)] = 2.0
    # `backend.guard`: Host names served (besides loopback and `host`), extra page origins
    allowed_hosts: tuple[str, ...] = ()
    allowed_origins: tuple[str, ...] = ()
    # `backend.auth`: a token per role (None: generated at start, printed once by `uvms serve`)
    viewer_token: Token | None = None
    pilot_token: Token | None = None
    admin_token: Token | None = None
    lease_timeout_s: Annotated[float, Field(gt=0, le=60)] = 3.0
    failsafe_action: Literal["warn", "hold", "surface"] = "hold"
    command_rate_hz: Annotated[float, Field(gt=0, le=1000)] = 20.0
    command_burst: Annotated[float, Field(ge=1, le=10000)] = 40.0
    # permessage-deflate on the websockets: off by default. Each connection has its own
    # compressor, so one frame is compressed once per client: with 50 clients at 50 Hz that
    # was half the web process's CPU (bench_realtime: 29 -> 14 % at 1x, 53 -> 14 % in compare
    # mode). On a slow link, turn it on, or use the binary telemetry (~4x smaller than JSON).
    ws_compression: bool = False

    @field_validator("replay_view_ports", mode="before")
    @classmethod
    def _port_range(cls, v: object) -> object:
        """The environment gives "first-last" (or one port)."""
        if isinstance(v, str):
            first, _, last = v.partition("-")
            try:
                lo, hi = int(first), int(last or first)
            except ValueError:
                raise ValueError(f"a port range 'first-last' expected, got {v[:40]!r}") from None
            v = (lo, hi)
        if isinstance(v, tuple | list) and len(v) == 2 and not (0 < v[0] <= v[1]):
            raise ValueError(f"a port range needs 0 < first <= last, got {v[0]}-{v[1]}")
        return v

    @field_validator("allowed_hosts", "allowed_origins", mode="before")
    @classmethod
    def _comma_separated(cls, v: object) -> object:
        """The environment gives one string: comma-separated names."""
        if isinstance(v, str):
            return tuple(x.strip() for x in v.split(",") if x.strip())
        return v

    def host_names(self) -> tuple[str, ...]:
        """The Host names the server answers to: loopback, `host` (unless a wildcard), and
        `allowed_hosts`."""
        from backend.guard import LOOPBACK

        own = () if self.host in ("0.0.0.0", "::", "") else (self.host,)
        return tuple(dict.fromkeys((*LOOPBACK, *own, *self.allowed_hosts)))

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
