"""A tuning study: Optuna's multi-objective TPE over a controller's declared search space, each
trial one campaign (the scenario on K seeds with the trial's gains in `[set]`) run on the
campaign engine (`build_plan`, `run_task`, `dask_client`: Dask, a LocalCluster by default or
a scheduler by address; serially in this process with `workers=0`).

Layout of the output directory, one study per controller:

    <controller>.journal   Optuna's JournalFileStorage: every trial, its gains, values,
                           constraints and per-seed metrics (user attributes)
    <controller>.json      what the study is (scenario, channel, seeds, seed, overrides, space):
                           a directory holding another study under that name is refused

Seeded: the sampler is built afresh for every trial with seed (S, trial number), so trial n's
gains depend only on S and the trials before it, never on when the process started; resuming
gives the trials an uninterrupted run would. Resumable: finished trials (complete or failed)
stay in the journal; trials left running by an interruption are evaluated again with the gains
they were given (their numbers and gains unchanged); then the study goes on to `trials`.

Trials are evaluated `batch` at a time (asked, run together on Dask, told in trial order): the
batch is a fixed number (default `BATCH`), not the worker count, so the trials do not depend on
the machine. A trial whose run raises, diverges (non-finite state) or cannot be scored is told
as FAIL with the reason in its `failed` attribute; the study goes on.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import sys
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from sim.campaign.plan import build_plan
from sim.campaign.runs import run_task
from sim.campaign.spec import Campaign, CampaignError
from sim.control.channel import CHANNELS
from sim.scenario import load_scenario, resolve_scenario_path
from sim.tune.objectives import CONSTRAINTS, Objectives, default_channel, objectives_of, score
from sim.tune.space import Param, TuneError, check_space, key_of, space_of

BATCH = 4  # trials asked and run together
N_STARTUP = 8  # random trials before TPE models the front


@dataclass
class StudySpec:
    """Everything that defines a study (its identity: resuming with another is refused)."""

    scenario: str
    controller: str
    trials: int
    seeds: int = 3
    seed: int = 0
    channel: str | None = None
    overrides: dict[str, Any] = field(default_factory=dict)
    space: tuple[Param, ...] | None = None  # default: the declared one (space.py)
    batch: int = BATCH

    def tuning_seeds(self) -> list[int]:
        return list(range(self.seeds))


@dataclass
class Resolved:
    spec: StudySpec
    scenario: Any
    source: Path
    channel: str
    space: tuple[Param, ...]
    objectives: Objectives

    def keys(self, values: dict[str, float]) -> dict[str, float]:
        return {key_of(self.scenario.kind, self.channel, k): v for k, v in values.items()}


@dataclass
class StudyOutcome:
    controller: str
    done: int = 0
    failed: int = 0
    resumed: int = 0
    evaluated: int = 0
    interrupted: bool = False
    wall_s: float = 0.0


def resolve(spec: StudySpec) -> Resolved:
    """Load the scenario, choose the channel, check the space against every scenario."""
    source = resolve_scenario_path(spec.scenario)
    sc = load_scenario(source)
    channel = spec.channel or default_channel(sc)
    if channel not in CHANNELS or (sc.kind == "reduced" and channel != "depth"):
        raise TuneError(f"--channel: {sc.name} has no {channel!r} channel to tune")
    space = spec.space if spec.space is not None else space_of(sc.kind, spec.controller)
    check_space(space, sc, channel, spec.overrides)
    return Resolved(spec, sc, source, channel, space, objectives_of(sc.kind, channel))


def identity(r: Resolved) -> dict[str, Any]:
    s = r.spec
    return {
        "scenario": r.scenario.name,
        "source": str(r.source),
        "scenario_sha": hashlib.sha256(r.scenario.model_dump_json().encode()).hexdigest()[:12],
        "kind": r.scenario.kind,
        "controller": s.controller,
        "channel": r.channel,
        "seeds": s.tuning_seeds(),
        "seed": s.seed,
        "batch": s.batch,
        "overrides": s.overrides,
        "objectives": [r.objectives.error, r.objectives.effort],
        "space": [[p.name, p.low, p.high, p.log] for p in r.space],
    }


def trial_campaign(r: Resolved, gains: dict[str, float], seeds: list[int], name: str) -> Campaign:
    """One trial as a campaign: the scenario on `seeds` with the overrides and gains set."""
    return Campaign(
        name=name,
        scenarios=[str(r.source)],
        controllers=[r.spec.controller],
        seeds=seeds,
        set={**r.spec.overrides, **r.keys(gains)},
    )


def evaluate_many(
    r: Resolved, points: list[dict[str, float]], seeds: list[int], client: Any
) -> list[list[dict[str, Any]]]:
    """Each point's run rows (one per seed, in seed order), on Dask or serially."""
    plans = []
    for i, gains in enumerate(points):
        c = trial_campaign(r, gains, seeds, f"tune-{r.spec.controller}-{i}")
        try:
            plans.append(build_plan(c, r.source))
        except CampaignError as exc:  # cannot happen within checked bounds; fail the trial
            plans.append(exc)
    tasks = [(i, t) for i, p in enumerate(plans) if not isinstance(p, Exception) for t in p.tasks()]
    if client is None:
        results = [run_task(t) for _, t in tasks]
    else:
        futures = client.map(run_task, [t for _, t in tasks], pure=False, retries=1)
        results = client.gather(futures)
    out: list[list[dict[str, Any]]] = [[] for _ in points]
    for (i, _), rows in zip(tasks, results, strict=True):
        out[i].extend(rows)
    for i, p in enumerate(plans):
        if isinstance(p, Exception):
            out[i] = [{"seed": s, "status": "failed", "reason": str(p)} for s in seeds]
        else:
            out[i].sort(key=lambda row: row["seed"])
    return out


def _quiet_optuna() -> None:
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)


def sampler_for(seed: int, number: int) -> Any:
    """Multi-objective TPE with constraints, seeded by (study seed, trial number)."""
    import numpy as np
    import optuna

    s = int(np.random.SeedSequence([seed, number]).generate_state(1)[0])
    return optuna.samplers.TPESampler(
        seed=s, n_startup_trials=N_STARTUP, multivariate=True, constant_liar=True
    )  # fmt: skip


def distributions(space: tuple[Param, ...]) -> dict[str, Any]:
    import optuna

    return {p.name: optuna.distributions.FloatDistribution(p.low, p.high, log=p.log)
            for p in space}  # fmt: skip


def open_study(r: Resolved, out: Path) -> Any:
    """The controller's study in `out`, created or loaded (refused if it is another one)."""
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    _quiet_optuna()
    out.mkdir(parents=True, exist_ok=True)
    ctl = r.spec.controller
    meta, mine = out / f"{ctl}.json", identity(r)
    if meta.exists():
        theirs = json.loads(meta.read_text(encoding="utf-8"))
        if theirs != mine:
            diff = sorted(k for k in mine if theirs.get(k) != mine[k])
            raise TuneError(
                f"{out} holds another {ctl} study (differs in {', '.join(diff)}); use another --out"
            )
    storage = JournalStorage(JournalFileBackend(str(out / f"{ctl}.journal")))
    study = optuna.create_study(
        study_name=f"{r.scenario.name}-{ctl}", storage=storage, load_if_exists=True,
        directions=["minimize", "minimize"],
    )  # fmt: skip
    if not meta.exists():
        meta.write_text(json.dumps(mine, indent=2) + "\n", encoding="utf-8")
    return study


def _tell(study: Any, trial: Any, rows: list[dict[str, Any]], r: Resolved) -> bool:
    """Record one trial's result; True if it failed."""
    from optuna.trial import TrialState

    per_seed = [
        {k: v for k, v in row.items() if k in ("seed", "status", "reason")
         or not isinstance(v, str)} for row in rows
    ]  # fmt: skip
    trial.set_user_attr("per_seed", json.loads(json.dumps(per_seed, default=str)))
    s = score(rows, r.scenario, r.objectives)
    if s["failed"]:
        trial.set_user_attr("failed", s["failed"])
        study.tell(trial, state=TrialState.FAIL)
        return True
    trial.set_user_attr("constraints", s["constraints"])
    for name in CONSTRAINTS:  # Optuna's constraints: the sampler and best_trials honour them
        trial.set_constraint(name, s["constraints"][name])
    study.tell(trial, [s["error"], s["effort"]])
    return False


def run_study(
    spec: StudySpec,
    out: Path,
    *,
    client: Any = None,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: TextIO | None = sys.stderr,
) -> StudyOutcome:
    """Run (or go on with) the study until it holds `spec.trials` finished trials."""
    from optuna.trial import Trial, TrialState

    from sim.campaign.execute import dask_client  # scipy, matplotlib: not at `uvms` start

    t0 = time.perf_counter()
    r = resolve(spec)
    out = Path(out)
    study = open_study(r, out)
    dist = distributions(r.space)
    outcome = StudyOutcome(spec.controller)
    finished = (TrialState.COMPLETE, TrialState.FAIL)
    outcome.resumed = sum(t.state in finished for t in study.get_trials(deepcopy=False))
    serial = workers == 0 and client is None and scheduler is None
    with contextlib.ExitStack() as stack:
        cl = client
        if cl is None and not serial:
            cl = stack.enter_context(dask_client(scheduler, workers))
        try:
            while True:
                trials = study.get_trials(deepcopy=False)
                pending = [Trial(study, t._trial_id) for t in trials
                           if t.state == TrialState.RUNNING]  # fmt: skip
                n_fin = sum(t.state in finished for t in trials)
                if not pending:
                    room = min(spec.batch, spec.trials - n_fin)
                    if room <= 0:
                        break
                    for _ in range(room):
                        study.sampler = sampler_for(
                            spec.seed, len(study.get_trials(deepcopy=False))
                        )
                        pending.append(study.ask(dist))
                pending.sort(key=lambda t: t.number)
                points = [{p.name: t.params[p.name] for p in r.space} for t in pending]
                results = evaluate_many(r, points, spec.tuning_seeds(), cl)
                for trial, rows in zip(pending, results, strict=True):
                    study.sampler = sampler_for(spec.seed, trial.number)
                    outcome.failed += _tell(study, trial, rows, r)
                    outcome.evaluated += 1
                if progress is not None:
                    best = len(study.best_trials)
                    progress.write(
                        f"{spec.controller}: {n_fin + len(pending)}/{spec.trials} trials, "
                        f"{best} on the front\n"
                    )
                    progress.flush()
        except KeyboardInterrupt:
            outcome.interrupted = True
    trials = study.get_trials(deepcopy=False)
    outcome.done = sum(t.state in finished for t in trials)
    outcome.wall_s = time.perf_counter() - t0
    return outcome
