"""The campaign file: which scenarios, controllers, seeds and parameter variations to run.

A campaign is TOML validated like a scenario: unknown keys, wrong types and keys that do not
exist in a named scenario raise `CampaignError` naming the file and the key. Keys of the
variations are dotted paths (overrides.py):

- `gains.k1`, `control.depth.k1`, `disturbances.jet-horizontal.speed`: the scenario itself
  (list items by `id` or index); the controller and the plant both see the change;
- `plant.M_qdot` (reduced model: a key of `[model]`), `plant.vehicle.added_mass.Z_wdot` (full
  plant: a key of sim/data/uvms.toml): the plant's true parameters only, the controller keeps
  the nominal model (a robustness study);
- `var.NAME`: a free variable, substituted for `{NAME}` in string values of `[set]`/`[grid]`
  (e.g. a disturbance expression with a drawn phase).

`[set]` fixes values for every run, `[grid]` lists values (the runs cover the cartesian
product), `[draws]` draws a value per seed (the same for every controller: comparisons are
paired on the seed): `{ uniform = [lo, hi] }`, `{ normal = [mean, std] }` or
`{ scale = [lo, hi] }` (a uniform factor on the nominal value).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Annotated, Any

from pydantic import Field, ValidationError, field_validator, model_validator

from sim.scenario import _format_errors, resolve_shipped
from sim.schema import Strict, read_toml

CAMPAIGN_DIR = Path(str(resources.files("sim") / "campaigns"))

Scalar = float | int | str | bool
Pair = tuple[float, float]


class CampaignError(ValueError):
    """A campaign file could not be read or validated; the message names file and key."""


class Draw(Strict):
    """One random draw per seed; exactly one of the distributions."""

    uniform: Pair | None = None
    normal: Pair | None = None
    scale: Pair | None = None

    @model_validator(mode="after")
    def _one(self) -> Draw:
        given = [k for k in ("uniform", "normal", "scale") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError("give exactly one of uniform, normal, scale")
        lo, hi = getattr(self, given[0])
        if given[0] == "normal" and hi < 0:
            raise ValueError("normal = [mean, std] needs std >= 0")
        if given[0] != "normal" and hi < lo:
            raise ValueError(f"[lo, hi] must have lo <= hi (got [{lo}, {hi}])")
        return self

    @property
    def kind(self) -> str:
        return next(k for k in ("uniform", "normal", "scale") if getattr(self, k) is not None)


class Scatter(Strict):
    """A scatter figure of metric `y` over the varied parameter `x`."""

    x: str
    y: str


class Campaign(Strict):
    """A campaign file (see the module docstring)."""

    name: str = Field(min_length=1, pattern=r"^[A-Za-z0-9_.-]+$")
    description: str = ""
    scenarios: list[str] = Field(min_length=1)
    controllers: list[str] = Field(min_length=1)
    seeds: Annotated[int, Field(ge=1, le=100_000)] | list[Annotated[int, Field(ge=0)]] = 10
    chunk: Annotated[int, Field(ge=1, le=4096)] | None = Field(
        None,
        description="seeds per task: the reduced model's vectorised batch (default: as many "
        "as fit the task memory budget, at most 1024), the full plant's lockstep batch "
        "(default: one run per task for fewer than 32 seeds, else even batches of at most 32; "
        "plan.py)",
    )
    metrics: list[str] = Field(
        default_factory=list, description="metrics to keep (default: every one)"
    )
    bootstrap: Annotated[int, Field(ge=100, le=100_000)] = 2000
    stats_seed: Annotated[int, Field(ge=0)] = 0
    set: dict[str, Scalar] = Field(default_factory=dict)
    grid: dict[str, Annotated[list[Scalar], Field(min_length=1)]] = Field(default_factory=dict)
    draws: dict[str, Draw] = Field(default_factory=dict)
    scatter: list[Scatter] = Field(default_factory=list)

    @field_validator("seeds")
    @classmethod
    def _unique(cls, v: int | list[int]) -> int | list[int]:
        if isinstance(v, list) and (not v or len(set(v)) != len(v)):
            raise ValueError("a seed list must be non-empty without repeats")
        return v

    @field_validator("controllers")
    @classmethod
    def _no_repeats(cls, v: list[str]) -> list[str]:
        if len(set(v)) != len(v):
            raise ValueError("controllers must not repeat")
        return v

    @model_validator(mode="after")
    def _keys(self) -> Campaign:
        seen: dict[str, str] = {}
        for section in ("set", "grid", "draws"):
            for key in getattr(self, section):
                if key in seen:
                    raise ValueError(f"{key!r} is in both [{seen[key]}] and [{section}]")
                seen[key] = section
        varied = set(self.grid) | set(self.draws)
        for s in self.scatter:
            if s.x not in varied:
                raise ValueError(f"scatter x {s.x!r} is not a [grid] or [draws] key")
        return self

    def seed_list(self, override: int | None = None) -> list[int]:
        """The seeds to run: `--seeds N` means 0..N-1."""
        if override is not None:
            return list(range(override))
        return list(range(self.seeds)) if isinstance(self.seeds, int) else list(self.seeds)

    def varied_keys(self) -> list[str]:
        return [*self.grid, *self.draws]


def parse_campaign(data: dict[str, Any], source: str = "<campaign>") -> Campaign:
    try:
        return Campaign.model_validate(data)
    except ValidationError as exc:
        raise CampaignError(_format_errors(source, exc)) from None


def resolve_campaign_path(name_or_path: str | Path) -> Path:
    """A path to a file, or the name of a campaign shipped with the package."""
    return resolve_shipped(name_or_path, CAMPAIGN_DIR, "campaign", CampaignError)


def load_campaign(name_or_path: str | Path) -> tuple[Campaign, Path]:
    """Read and validate a campaign file (or a shipped one by name); returns it and its path."""
    path = resolve_campaign_path(name_or_path)
    return parse_campaign(read_toml(path, CampaignError), str(path)), path
