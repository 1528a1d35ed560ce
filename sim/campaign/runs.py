"""A task as a pure function: its runs in, one row per run out (metrics or the failure).

Same task, same rows, on any worker or in this process: nothing here reads the clock except
`wall_s`, nothing is random but the scenario's seeded streams. A run that raises or diverges
(non-finite states) is a row with `status = "failed"` and the reason; the task itself never
raises for a run's sake.

Metrics are every key the scenario's report computes (sim/reduced/metrics.py for the reduced
model, sim/uvms/metrics.py for the full plant), list-valued ones split per element (`_1`..),
unless the campaign names the ones to keep.
"""

from __future__ import annotations

import contextlib
import json
import time
import warnings
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

from sim.campaign.plan import RunSpec, Task

STATE_COLUMNS = {"reduced": ("z_m", "theta_rad", "q_rad_s", "tau_Nm")}
UVMS_STATE_COLUMNS = ("depth_m", "heading_deg", "pitch_deg", "roll_deg", "w_mps", "u_mps")


def base_row(r: RunSpec) -> dict[str, Any]:
    return {
        "run_id": r.run_id,
        "scenario": r.scenario_name,
        "controller": r.controller,
        "seed": r.seed,
        "grid": r.grid,
        **{k: float(v) if isinstance(v, int) and not isinstance(v, bool) else v
           for k, v in r.params.items()},
    }  # fmt: skip


def failed_row(r: RunSpec, reason: str, wall: float = 0.0) -> dict[str, Any]:
    return {**base_row(r), "status": "failed", "reason": reason, "wall_s": wall}


def flatten(metrics: dict[str, Any], keep: tuple[str, ...]) -> dict[str, Any]:
    """Scalars as they are (None stays None), lists as key_1..key_n; `keep` filters."""
    out: dict[str, Any] = {}
    for k, v in metrics.items():
        if isinstance(v, list | tuple):
            out.update({f"{k}_{i}": float(x) for i, x in enumerate(v, 1)})
        else:
            out[k] = None if v is None else float(v)
    if keep:
        out = {k: v for k, v in out.items() if k in keep or k.rsplit("_", 1)[0] in keep}
    return out


def _divergence(t: np.ndarray, data: dict[str, np.ndarray], columns: tuple[str, ...]) -> str | None:
    bad = np.zeros(t.shape, dtype=bool)
    for c in columns:
        bad |= ~np.isfinite(data[c])
    if bad.any():
        return f"diverged: non-finite state from t = {float(t[np.argmax(bad)]):.3f} s"
    return None


@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    """No floating-point or numpy warnings: a run's trouble is reported in its row."""
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        yield


Report = Callable[[float], None]
"""Told how many of a task's runs are done, fractions of a batch's runs included."""


def run_task(task: Task, report: Report | None = None) -> list[dict[str, Any]]:
    """Run every run of the task; one row each, in the task's order. ``report(runs)``, when
    given, is told the runs done so far as they go (a full-plant batch's every second of sim
    time), for a progress bar: the rows are the same either way."""
    tell = report if report is not None else _silent
    if task.runs[0].kind == "reduced":
        return _reduced_task(task, tell)
    return _uvms_task(task, tell)


def _silent(runs: float) -> None:
    pass


def _groups(
    task: Task, key: Callable[[RunSpec], str]
) -> tuple[dict[str, dict[str, Any]], list[list[RunSpec]]]:
    """The rows of the task's runs that could not be built (failed), and the others grouped
    by `key` (a group runs as one batch)."""
    rows: dict[str, dict[str, Any]] = {}
    groups: dict[str, list[RunSpec]] = {}
    for r in task.runs:
        if r.error is not None:
            rows[r.run_id] = failed_row(r, r.error)
            continue
        groups.setdefault(key(r), []).append(r)
    return rows, list(groups.values())


def _batch(
    group: list[RunSpec], rows: dict[str, dict[str, Any]], run: Callable[[], list[Any]]
) -> tuple[list[Any], float] | None:
    """`run()`, the group's batch, timed: (its results, wall time per run), or None when it
    raised: a bad batch fails its runs (their rows), not the campaign."""
    t0 = time.perf_counter()
    try:
        out = run()
    except Exception as exc:
        wall = (time.perf_counter() - t0) / len(group)
        for r in group:
            rows[r.run_id] = failed_row(r, f"{type(exc).__name__}: {exc}", wall)
        return None
    return out, (time.perf_counter() - t0) / len(group)


def _reduced_task(task: Task, report: Report) -> list[dict[str, Any]]:
    from sim.reduced.metrics import reduced_metrics
    from sim.reduced.simulate import BATCH_VARIES, run_reduced_batch

    def fixed(r: RunSpec) -> str:
        return json.dumps(
            r.scenario.model_dump(mode="json", exclude={*BATCH_VARIES, "name"}), sort_keys=True
        )

    def batch(group: list[RunSpec]) -> list[Any]:
        plants = [r.plant if r.plant is not None else r.scenario.model for r in group]
        return run_reduced_batch([r.scenario for r in group], group[0].controller, plants)

    rows, groups = _groups(task, fixed)
    for group in groups:
        done = _batch(group, rows, lambda g=group: batch(g))
        report(len(rows))
        if done is None:
            continue
        runs, wall = done
        for r, run in zip(group, runs, strict=True):
            why = _divergence(run["t_s"], run.data, STATE_COLUMNS["reduced"])
            if why is not None:
                rows[r.run_id] = failed_row(r, why, wall)
                continue
            try:
                with _quiet():
                    m = flatten(reduced_metrics(run), task.keep)
            except Exception as exc:  # the report cannot evaluate this run
                rows[r.run_id] = failed_row(r, f"metrics: {type(exc).__name__}: {exc}", wall)
                continue
            rows[r.run_id] = {**base_row(r), "status": "ok", "reason": "", "wall_s": wall, **m}
    return [rows[r.run_id] for r in task.runs]


def simulate_uvms(sc: Any, controller: str, plant_params: Any = None) -> dict[str, np.ndarray]:
    """`sim.uvms.simulation.simulate` with both channels on `controller` and, with
    `plant_params`, a plant built from them (model error)."""
    from sim.uvms.simulation import simulate

    return simulate(sc, controller, controller, plant_params)


def _uvms_task(task: Task, report: Report) -> list[dict[str, Any]]:
    """The task's full-plant runs, batched (sim/uvms/batch.py) where they differ only in the
    seed and the true plant: one `simulate_batch` per such group, the same rows as one
    `_uvms_run` each."""
    from sim.uvms.batch import simulate_batch

    def fixed(r: RunSpec) -> str:
        return json.dumps([r.scenario.model_dump(mode="json", exclude={"seed"}), r.controller],
                          sort_keys=True)  # fmt: skip

    def batch(group: list[RunSpec]) -> list[dict[str, np.ndarray] | None]:
        before = len(rows)  # the runs done when the batch starts
        with _quiet():
            return simulate_batch(
                group[0].scenario, [r.seed for r in group], group[0].controller,
                group[0].controller, [r.plant for r in group],
                on_progress=lambda f: report(before + f * len(group)),
            )  # fmt: skip

    rows, groups = _groups(task, fixed)
    for group in groups:
        if len(group) == 1:
            rows[group[0].run_id] = _uvms_run(group[0], task.keep)
            report(len(rows))
            continue
        done = _batch(group, rows, lambda g=group: batch(g))
        if done is not None:
            runs, wall = done
            for r, data in zip(group, runs, strict=True):
                if data is None:
                    rows[r.run_id] = failed_row(r, "the closed loop raised or diverged", wall)
                else:
                    rows[r.run_id] = _uvms_row(r, data, task.keep, wall)
        report(len(rows))
    return [rows[r.run_id] for r in task.runs]


def uvms_run_metrics(
    r: RunSpec, data: dict[str, np.ndarray], keep: tuple[str, ...]
) -> dict[str, Any]:
    """A full-plant run's metrics from its recording, as its row holds them (flattened,
    `keep` filtered)."""
    from sim.uvms.metrics import uvms_metrics
    from sim.uvms.params import load_params

    limits = list(load_params().arm.effort_limit)
    return flatten(uvms_metrics(data, r.scenario.simulation.settle_time, limits), keep)


def _uvms_row(r: RunSpec, data: dict[str, np.ndarray], keep: tuple[str, ...], wall: float):
    """A full-plant run's row from its recording: metrics, or why it failed."""
    try:
        with _quiet():
            why = _divergence(data["t_s"], data, UVMS_STATE_COLUMNS)
            if why is None:
                m = uvms_run_metrics(r, data, keep)
    except Exception as exc:  # the report cannot evaluate this run
        return failed_row(r, f"metrics: {type(exc).__name__}: {exc}", wall)
    if why is not None:
        return failed_row(r, why, wall)
    return {**base_row(r), "status": "ok", "reason": "", "wall_s": wall, **m}


def _uvms_run(r: RunSpec, keep: tuple[str, ...]) -> dict[str, Any]:
    if r.error is not None:
        return failed_row(r, r.error)
    t0 = time.perf_counter()
    try:
        with _quiet():
            data = simulate_uvms(r.scenario, r.controller, r.plant)
    except Exception as exc:  # the plant or a controller raised: record it, go on
        return failed_row(r, f"{type(exc).__name__}: {exc}", time.perf_counter() - t0)
    return _uvms_row(r, data, keep, time.perf_counter() - t0)
