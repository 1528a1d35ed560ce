"""A campaign expanded into runs and tasks.

A run is (scenario, controller, seed, grid point): its id names all four, e.g.
`paper/ndo-asmc/g0/s17`. Its parameters are fixed here, before anything runs: `[set]`, the grid
point's values and the seed's draws. Each draw comes from its own generator seeded by (seed,
CRC-32 of the key), so a seed's draws are the same for every controller and grid point (paired
comparisons) and do not change when other keys are added. For full-plant scenarios the run's
seed also replaces the scenario's `seed` (disturbance and sensor-noise streams).

Tasks are what Dask schedules: a batch of up to `chunk` seeds (same scenario, grid point and
controller): the reduced model's vectorised; the full plant's stepped in lockstep
(sim/uvms/batch.py), by default for a group of `UVMS_BATCH_FROM` seeds or more (below, one
run per task spreads them over the workers; `default_uvms_chunk`). A batch cannot change a
number: each run's rows are its single run's, bit for bit. A reduced batch's cost
per step is mostly a fixed number of numpy calls, so seeds per second grow with the batch up
to ~1000 seeds (benchmarks/bench_campaign.py); without `chunk`, a batch takes as many seeds as
keep its recording within `TASK_MEMORY_BYTES` (one task per worker at a time), at most
`MAX_CHUNK`.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import zlib
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ValidationError

from sim.campaign.overrides import OverrideError, get_path, set_paths, substitute
from sim.campaign.spec import Campaign, CampaignError, Draw
from sim.scenario import (
    ReducedModelSection,
    ReducedScenario,
    ScenarioError,
    load_scenario,
)

PLANT = "plant."
VAR = "var."
UVMS_CHUNK = 64  # most seeds per full-plant task by default (a lockstep batch)
UVMS_BATCH_FROM = 32  # a full-plant group of this many seeds or more is batched by default:
# a batch of B seeds costs, against B single runs, 1.3x at B = 4, 1.0x at 8, 0.6-0.7x at 16-32
# and 0.53x at 64 (benchmarks/bench_chunk.py, docs/choices.md "Campaigns batch the full
# plant"); a run in a batch of 50 costs ~0.8x one in a batch of 25. A smaller group gains more
# from its runs spread over the workers
MAX_CHUNK = 1024  # seeds per reduced task by default: beyond ~1000 the batch gains nothing
TASK_MEMORY_BYTES = 1_500_000_000  # a default reduced task's recording (60 s at 1 kHz: 260)


@dataclass(frozen=True)
class RunSpec:
    """Everything one run needs; `error` says why it cannot start (recorded as failed)."""

    run_id: str
    scenario_name: str
    kind: str
    controller: str
    seed: int
    grid: int
    params: dict[str, Any]
    scenario: Any = None
    plant: Any = None
    error: str | None = None


@dataclass(frozen=True)
class Task:
    task_id: str
    runs: tuple[RunSpec, ...]
    keep: tuple[str, ...] = ()


@dataclass
class Plan:
    campaign: Campaign
    source: Path
    campaign_id: str
    scenarios: dict[str, Any]
    runs: list[RunSpec] = field(default_factory=list)

    def tasks(self, runs: list[RunSpec] | None = None) -> list[Task]:
        return make_tasks(self.runs if runs is None else runs, self.campaign)


def _controllers_of(kind: str) -> tuple[str, ...]:
    if kind == "reduced":
        from sim.reduced.simulate import CONTROLLERS

        return CONTROLLERS
    from sim.control.channel import MODES

    return tuple(MODES)


@cache
def _nominal_params() -> Any:
    from sim.uvms.params import load_params

    return load_params()


def _plant_doc(sc: Any) -> dict[str, Any]:
    """The document `plant.` keys address: the reduced model's [model], or uvms.toml."""
    if isinstance(sc, ReducedScenario):
        return sc.model.model_dump()
    return _nominal_params().model_dump()


def _validate(cls: type[BaseModel], doc: dict[str, Any], source: str) -> Any:
    """`cls.model_validate(doc)`; errors name the key, without echoing whole documents."""
    try:
        return cls.model_validate(doc)
    except ValidationError as exc:
        lines = []
        for err in exc.errors():
            loc = ".".join(str(p) for p in err["loc"]) or "(top level)"
            got = err.get("input")
            shown = (
                ""
                if isinstance(got, dict | list) or err["type"] == "missing"
                else f" (got {got!r})"
            )
            lines.append(f"{source}: key '{loc}': {err['msg']}{shown}")
        raise ScenarioError("\n".join(lines)) from None


def _validate_plant(sc: Any, doc: dict[str, Any], source: str) -> Any:
    if isinstance(sc, ReducedScenario):
        return _validate(ReducedModelSection, doc, source)
    from sim.uvms.params import UVMSParams

    return _validate(UVMSParams, doc, source)


def _draw(d: Draw, key: str, seed: int, nominal: float) -> float:
    rng = np.random.default_rng([seed, zlib.crc32(key.encode())])
    lo, hi = getattr(d, d.kind)
    if d.kind == "uniform":
        return float(rng.uniform(lo, hi))
    if d.kind == "normal":
        return float(rng.normal(lo, hi))
    return float(nominal * rng.uniform(lo, hi))


def _resolve(values: dict[str, Any], sc: Any, seed: int | None, source: str) -> tuple[Any, Any]:
    """(scenario, plant model or None) with `values` applied, both validated again."""
    variables = {k[len(VAR) :]: v for k, v in values.items() if k.startswith(VAR)}
    scen = {
        k: substitute(v, variables, k) for k, v in values.items() if not k.startswith((VAR, PLANT))
    }
    if seed is not None and "seed" in type(sc).model_fields:
        scen["seed"] = seed
    doc = sc.model_dump(by_alias=True)
    new = _validate(type(sc), set_paths(doc, scen), source) if scen else sc
    plant_values = {
        k[len(PLANT) :]: substitute(v, variables, k)
        for k, v in values.items()
        if k.startswith(PLANT)
    }
    plant = None
    if plant_values:
        plant = _validate_plant(new, set_paths(_plant_doc(new), plant_values), source + " (plant)")
    return new, plant


def _nominal(key: str, sc: Any) -> float:
    if key.startswith(VAR):
        return 1.0
    if key.startswith(PLANT):
        return get_path(_plant_doc(sc), key[len(PLANT) :])
    return get_path(sc.model_dump(by_alias=True), key)


def _scenario_source(name: str, campaign_path: Path) -> str | Path:
    p = Path(name)
    if p.suffix == ".toml" and not p.is_absolute():
        return campaign_path.parent / p
    return name


def plan_size(campaign: Campaign, seeds: int | None = None) -> int:
    """How many runs `build_plan` makes, without making them: scenarios x grid points x
    seeds x controllers."""
    points = 1
    for values in campaign.grid.values():
        points *= len(values)
    n_seeds = seeds if seeds is not None else len(campaign.seed_list(None))
    return len(campaign.scenarios) * points * n_seeds * len(campaign.controllers)


def check_campaign(campaign: Campaign, source: Path) -> tuple[str, dict[str, Any]]:
    """Check every key against every scenario (one probe per grid value, not per run): the
    campaign's id and its scenarios by name; `CampaignError` naming the key otherwise."""
    c = campaign
    scenarios: dict[str, Any] = {}
    for i, name in enumerate(c.scenarios):
        try:
            sc = load_scenario(_scenario_source(name, source))
        except ScenarioError as exc:
            raise CampaignError(f"{source}: key 'scenarios[{i}]': {exc}") from None
        if sc.name in scenarios:
            raise CampaignError(f"{source}: key 'scenarios': {sc.name!r} appears twice")
        scenarios[sc.name] = sc
        have = _controllers_of(sc.kind)
        for j, ctl in enumerate(c.controllers):
            if ctl not in have:
                raise CampaignError(
                    f"{source}: key 'controllers[{j}]': scenario {sc.name!r} ({sc.kind}) runs "
                    f"{', '.join(have)}, not {ctl!r}"
                )
    # every key must exist in every scenario; [set] with each grid value must validate
    for section in ("set", "grid", "draws"):
        if "seed" in getattr(c, section):
            raise CampaignError(
                f"{source}: key '{section}.seed': the seed is set per run by `seeds` "
                "(and --seeds); it cannot be overridden"
            )
    variables = {k: 1.0 for k in c.draws if k.startswith(VAR)}
    for sc in scenarios.values():
        base: dict[str, Any] = {}
        for section in ("set", "grid", "draws"):
            for key, value in getattr(c, section).items():
                try:
                    nominal = _nominal(key, sc)
                except OverrideError as exc:
                    raise CampaignError(
                        f"{source}: key '{section}.{key}': {exc} (scenario {sc.name})"
                    ) from None
                if section == "draws" and (
                    not isinstance(nominal, int | float) or isinstance(nominal, bool)
                ):
                    raise CampaignError(
                        f"{source}: key 'draws.{key}': not a number in scenario {sc.name}, "
                        "cannot be drawn"
                    )
                base[key] = value[0] if section == "grid" else value
                if section == "draws":
                    base[key] = nominal
        probes = [base] + [{**base, k: v} for k, vals in c.grid.items() for v in vals[1:]]
        for probe in probes:
            try:
                _resolve({**variables, **probe}, sc, None, f"{source}: scenario {sc.name}")
            except OverrideError as exc:
                raise CampaignError(f"{source}: {exc} (scenario {sc.name})") from None
            except ScenarioError as exc:
                raise CampaignError(
                    f"{exc}\n(after the campaign's [set], [grid] and nominal [draws] values)"
                ) from None
    ident = {
        # not the seeds (--seeds may add some) nor the chunking (it cannot change a number)
        "campaign": c.model_dump(mode="json", exclude={"seeds", "chunk"}),
        "scenarios": {n: sc.model_dump(mode="json") for n, sc in scenarios.items()},
    }
    return hashlib.sha256(json.dumps(ident, sort_keys=True).encode()).hexdigest()[:12], scenarios


def build_plan(campaign: Campaign, source: Path, seeds: int | None = None) -> Plan:
    """Check every key against every scenario, then expand into runs."""
    c = campaign
    campaign_id, scenarios = check_campaign(c, source)
    plan = Plan(c, source, campaign_id, scenarios)
    points = [dict(zip(c.grid, vals, strict=True)) for vals in itertools.product(*c.grid.values())]
    for name, sc in scenarios.items():
        for gi, point in enumerate(points):
            for seed in c.seed_list(seeds):
                drawn = {k: _draw(d, k, seed, _nominal(k, sc)) for k, d in c.draws.items()}
                params = {**point, **drawn}
                src = f"{source} run {name}/g{gi}/s{seed}"
                try:
                    resolved, plant, error = (*_resolve({**c.set, **params}, sc, seed, src), None)
                except (ScenarioError, OverrideError) as exc:
                    resolved, plant, error = None, None, f"invalid parameters: {exc}"
                for ctl in c.controllers:
                    plan.runs.append(
                        RunSpec(
                            f"{name}/{ctl}/g{gi}/s{seed}", name, sc.kind, ctl, seed, gi,
                            params, resolved, plant, error,
                        )
                    )  # fmt: skip
    return plan


def make_tasks(runs: list[RunSpec], campaign: Campaign) -> list[Task]:
    keep = tuple(campaign.metrics)
    tasks: list[Task] = []
    batches: dict[tuple[str, int, str], list[RunSpec]] = {}
    for r in runs:
        batches.setdefault((r.scenario_name, r.grid, r.controller), []).append(r)
    for group in batches.values():
        if group[0].kind == "reduced":
            chunk = campaign.chunk or default_chunk(group)
        else:
            chunk = campaign.chunk or default_uvms_chunk(group, alone=len(batches) == 1)
        for i in range(0, len(group), chunk):
            part = tuple(group[i : i + chunk])
            single = len(part) == 1 and part[0].kind != "reduced"  # a full-plant run's own id
            tid = part[0].run_id if single else f"{part[0].run_id}+{len(part) - 1}"
            tasks.append(Task(tid, part, keep))
    return tasks


def default_uvms_chunk(group: list[RunSpec], alone: bool = False) -> int:
    """Seeds per full-plant task without `chunk`: one run a task for a group of fewer than
    `UVMS_BATCH_FROM` seeds, or whose runs draw their own plant parameters (a lockstep steps
    one plant; a batch of differing plants would run its members one by one, on one worker);
    else even lockstep batches of at most `UVMS_CHUNK`, at least two when the group is the
    plan's only one (``alone``: so that it keeps two workers busy; with other groups beside it,
    the larger batch is the cheaper run)."""
    if len(group) < UVMS_BATCH_FROM or any(r.plant is not None for r in group):
        return 1
    tasks = max(2 if alone else 1, math.ceil(len(group) / UVMS_CHUNK))
    return math.ceil(len(group) / tasks)


def default_chunk(group: list[RunSpec]) -> int:
    """Seeds per reduced task without `chunk`: MAX_CHUNK, or fewer to fit TASK_MEMORY_BYTES."""
    from sim.reduced.simulate import batch_bytes_per_copy

    per_copy = max((batch_bytes_per_copy(r.scenario) for r in group if r.scenario is not None),
                   default=1)  # fmt: skip
    return max(1, min(MAX_CHUNK, TASK_MEMORY_BYTES // per_copy))
