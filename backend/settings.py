"""Server settings from environment variables (`UVMS_*`), validated like every other input.

`Settings` is the one list of the server's settings: each field is a variable `UVMS_<NAME>`
(pydantic-settings, `env_prefix="UVMS_"`) with its default and description. `uvms serve
--help` lists them from here (`table()`); docs/api.md's settings table and docker-compose.yml
are held against it by `tests/test_settings.py`."""

from __future__ import annotations

import os
from collections.abc import Mapping
from contextvars import ContextVar
from pathlib import Path
from typing import Annotated, Any, TypeVar

from pydantic import Field, ValidationError, field_validator
from pydantic.fields import FieldInfo
from pydantic_settings import (
    BaseSettings,
    EnvSettingsSource,
    NoDecode,
    PydanticBaseSettingsSource,
    SettingsConfigDict,
)

from backend.failsafe import DEFAULT_FAILSAFE_ACTION, FailsafeAction

Port = Annotated[int, Field(ge=0, le=65535)]
Token = Annotated[str, Field(min_length=8, max_length=200, pattern=r"^[A-Za-z0-9_.~-]+$")]

# the environment `EnvSettings.from_env` reads (None: os.environ)
_ENVIRON: ContextVar[Mapping[str, str] | None] = ContextVar("uvms_environ", default=None)


class _Environ(EnvSettingsSource):
    """pydantic-settings' environment source, on the mapping `from_env` was given."""

    def _load_env_vars(self) -> Mapping[str, str | None]:
        given = _ENVIRON.get()
        env = os.environ if given is None else given
        return {k.lower(): v for k, v in env.items() if v != ""}


class EnvSettings(BaseSettings):
    """Settings from `<env_prefix><NAME>` variables (unset or empty: the default), then
    explicit arguments; no .env file, no secrets directory."""

    model_config = SettingsConfigDict(
        extra="forbid", allow_inf_nan=False, frozen=True, env_ignore_empty=True
    )

    @classmethod
    def settings_customise_sources(
        cls,
        settings_cls: type[BaseSettings],
        init_settings: PydanticBaseSettingsSource,
        env_settings: PydanticBaseSettingsSource,
        dotenv_settings: PydanticBaseSettingsSource,
        file_secret_settings: PydanticBaseSettingsSource,
    ) -> tuple[PydanticBaseSettingsSource, ...]:
        return (init_settings, _Environ(settings_cls))

    @classmethod
    def env_name(cls, field: str) -> str:
        """The variable of a field."""
        alias = cls.model_fields[field].validation_alias
        return (
            alias if isinstance(alias, str) else f"{cls.model_config['env_prefix']}{field}".upper()
        )

    @classmethod
    def from_env(cls: type[S], env: Mapping[str, str] | None = None, **overrides: object) -> S:
        """Settings from `env` (default `os.environ`), then explicit overrides (not None); a bad
        value is one line naming the variable."""
        reset = _ENVIRON.set(env)
        try:
            return cls(**{k: v for k, v in overrides.items() if v is not None})
        except ValidationError as exc:
            names = {str(e["loc"][0]) for e in exc.errors() if e["loc"]}
            var = {n: cls.env_name(n) if n in cls.model_fields else n for n in names}
            bad = "; ".join(f"{var[str(e['loc'][0])]}: {e['msg']}" for e in exc.errors())
            raise ValueError(f"bad settings: {bad}") from None
        finally:
            _ENVIRON.reset(reset)

    @classmethod
    def table(cls) -> list[tuple[str, str, str]]:
        """(variable, default, description) of every setting, in declaration order."""
        return [(cls.env_name(name), _default_text(f), f.description or "")
                for name, f in cls.model_fields.items()]  # fmt: skip


S = TypeVar("S", bound=EnvSettings)


def markdown_table(*models: type[EnvSettings]) -> str:
    """The settings of `models` as docs/api.md's table (`tests/test_settings.py` holds the page
    to it)."""
    lines = ["| variable | default | what |", "| --- | --- | --- |"]
    for model in models:
        lines += [f"| `{var}` | `{d}` | {what} |" for var, d, what in model.table()]
    return "\n".join(lines) + "\n"


def _default_text(field: FieldInfo) -> str:
    """A default as it is written in the environment: 1/0 for booleans, first-last for a range,
    comma-separated for a list, `-` for none."""
    v: Any = field.default
    if v is None or v == ():
        return "-"
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, tuple) and all(isinstance(x, str) for x in v):
        return ",".join(v)
    return str(v)


class Settings(EnvSettings):
    """Where to listen and what to run (docs/api.md "Settings")."""

    model_config = SettingsConfigDict(env_prefix="UVMS_")

    host: str = Field("127.0.0.1", description="API host")
    port: Port = Field(8000, description="API port")
    viewer_host: str = Field("127.0.0.1", description="3D view host")
    viewer_port: Port = Field(8080, description="3D view port; 0 disables the 3D view")
    replay_views: Annotated[int, Field(ge=0, le=16)] = Field(
        4, description="replay 3D views open at once, each on a free port of the viewer host "
        "(backend.replayviews); 0: none, the 3D view stays live during a replay",
    )  # fmt: skip
    replay_view_ports: Annotated[tuple[Port, Port] | None, NoDecode] = Field(
        None, description="the ports the replay views listen on, `first-last` (at most one "
        "view each; docker-compose.yml maps 8081-8084); unset: any free port",
    )  # fmt: skip
    telemetry_hz: Annotated[float, Field(gt=0, le=1000)] = Field(
        50.0, description="telemetry frames a second (and the recording's rate)"
    )
    scenario: str = Field("pool-depth", description="the scenario loaded at start (sim/scenarios)")
    start_paused: bool = Field(False, description="start paused (`uvms serve --paused`)")
    reference_plant: bool = Field(
        False, description="1: the full plant's reference path (Pinocchio and numpy) instead of "
        "the compiled plant (sim/uvms/fastplant.py), for checking",
    )  # fmt: skip
    record: bool = Field(True, description="record every session (docs/recording.md)")
    recordings_dir: str | None = Field(
        None, description="where recordings go; unset: ~/.local/share/uvms-console/recordings"
    )
    foxglove_port: Port = Field(
        0, description="also serve the Foxglove live protocol on this port (viewer token "
        "needed; docs/recording.md); 0: off",
    )  # fmt: skip
    stall_s: Annotated[float, Field(gt=0, le=60)] = Field(
        2.0, description="a physics process silent this long is stalled (docs/api.md "
        '"Supervision")',
    )  # fmt: skip
    auto_restart: bool = Field(
        True, description="restart a dead physics process from its newest snapshot"
    )
    command_timeout_s: Annotated[float, Field(gt=0, le=60)] = Field(
        2.0, description="a command not started by the physics process by then is a 504 (and "
        "never applied later)",
    )  # fmt: skip
    allowed_hosts: Annotated[tuple[str, ...], NoDecode] = Field(
        (), description="Host names served besides loopback and the host (comma-separated; "
        "backend.guard)",
    )  # fmt: skip
    allowed_origins: Annotated[tuple[str, ...], NoDecode] = Field(
        (), description="page origins allowed besides the page's own (comma-separated)"
    )
    viewer_token: Token | None = Field(
        None, description="the viewer role's token (8..200 of `A-Za-z0-9_.~-`); unset: "
        "generated at start, printed once by `uvms serve`",
    )  # fmt: skip
    pilot_token: Token | None = Field(None, description="the pilot role's token (as the viewer's)")
    admin_token: Token | None = Field(None, description="the admin role's token (as the viewer's)")
    lease_timeout_s: Annotated[float, Field(gt=0, le=60)] = Field(
        3.0, description="a pilot's lease whose heartbeat stops this long is dropped and the "
        "failsafe acts",
    )  # fmt: skip
    failsafe_action: FailsafeAction = Field(
        DEFAULT_FAILSAFE_ACTION, description="what the failsafe does: warn, hold or surface"
    )
    command_rate_hz: Annotated[float, Field(gt=0, le=1000)] = Field(
        20.0, description="commands a second per client (rate limit)"
    )
    command_burst: Annotated[float, Field(ge=1, le=10000)] = Field(
        40.0, description="commands in a burst per client"
    )
    # Each websocket has its own compressor, so one frame is compressed once per client: with
    # 50 clients at 50 Hz that was half the web process's CPU (bench_realtime: 29 -> 14 % at
    # 1x, 53 -> 14 % in compare mode).
    ws_compression: bool = Field(
        False, description="permessage-deflate on the websockets (on a slow link; the binary "
        "telemetry is ~4x smaller than JSON)",
    )  # fmt: skip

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


class CampaignSettings(EnvSettings):
    """Where the console's campaigns live and how they run (from `UVMS_CAMPAIGN*`)."""

    model_config = SettingsConfigDict(env_prefix="UVMS_CAMPAIGN_", populate_by_name=True)

    dir: Path = Field(
        Path("out/campaigns"), validation_alias="UVMS_CAMPAIGNS_DIR",
        description="the console's campaigns' output directory",
    )  # fmt: skip
    workers: Annotated[int, Field(ge=1, le=256)] = Field(
        1, description="Dask workers of a campaign started from the console"
    )
    nice: Annotated[int, Field(ge=0, le=19)] = Field(
        10, description="how much a campaign's process lowers its CPU priority"
    )
    tunings: Path = Field(
        Path("out"), validation_alias="UVMS_TUNINGS_DIR",
        description="where the Campaigns view finds `uvms tune` output directories",
    )  # fmt: skip


class PolicySettings(EnvSettings):
    """Which policies the console may load (`PUT /api/policy`, backend/policy.py), from
    `UVMS_POLICY*`: loading one runs its code (a module's, or a model file's pickles) in the
    physics process, so only the modules named here and the model files of one directory."""

    model_config = SettingsConfigDict(env_prefix="UVMS_POLICY_", populate_by_name=True)

    dir: Path | None = Field(
        None, description="the directory whose Stable-Baselines3 model files (.zip) may be "
        "loaded by name; unset: none",
    )  # fmt: skip
    modules: Annotated[tuple[str, ...], NoDecode] = Field(
        ("sim.envs.policies",), description="the modules (and their submodules) whose "
        "callables may be loaded as module:callable (comma-separated)",
    )  # fmt: skip

    @field_validator("modules", mode="before")
    @classmethod
    def _comma_separated(cls, v: object) -> object:
        if isinstance(v, str):
            return tuple(x.strip() for x in v.split(",") if x.strip())
        return v


DEFAULTS = Settings.model_construct()
"""Every setting at its default (no environment read), for the classes that take one as an
argument (`Engine`, `Core`, `Session`): `Settings` is its one source."""
