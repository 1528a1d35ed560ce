"""What a trial is scored on: the scenario's tracking error against actuator effort, and the
constraints (no limit cycle, no loss of control), from the metrics campaign runs produce.

Per seed, from one run's row (sim/campaign/runs.py); a trial's objectives are the means over its
seeds, its constraints the worst seed (Optuna's convention: a constraint value <= 0 holds).

- full plant (sim/uvms/metrics.py): error `depth_error_rms_m` or `heading_error_rms_deg` (the
  tuned channel), effort `thrust_variation_N`; limit cycle: `saturation_fraction` above
  `LIMIT_CYCLE_SATURATION`; loss of control: the largest depth or heading error, pitch or roll
  beyond the scenario's own loss-of-control alert limits (`[alerts]`).
- reduced model (sim/reduced/metrics.py): error `rms_depth_error_window_m`, effort
  `max_abs_tau_Nm` (it records no thrusters, so no variation or saturation share: no limit-cycle
  constraint); loss of control: never holding the target before the disturbance, or pitch beyond
  `MAX_PITCH_DEG`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from sim.reduced.metrics import MAX_PITCH_DEG
from sim.uvms.metrics import LIMIT_CYCLE_SATURATION

CONSTRAINTS = ("limit_cycle", "loss_of_control")


@dataclass(frozen=True)
class Objectives:
    error: str
    effort: str


def objectives_of(kind: str, channel: str) -> Objectives:
    if kind == "reduced":
        return Objectives("rms_depth_error_window_m", "max_abs_tau_Nm")
    error = "depth_error_rms_m" if channel == "depth" else "heading_error_rms_deg"
    return Objectives(error, "thrust_variation_N")


def default_channel(scenario: Any) -> str:
    """The channel a scenario exercises: heading if it holds a heading under surge or a
    heading schedule, else depth (the reduced model has only depth)."""
    if scenario.kind == "reduced":
        return "depth"
    moving = scenario.setpoints.surge != 0.0
    turns = any(e.heading_deg is not None for e in scenario.schedule)
    return "heading" if moving or turns else "depth"


def _num(row: dict[str, Any], key: str) -> float:
    v = row.get(key)
    return math.nan if v is None else float(v)


def constraints_of(row: dict[str, Any], scenario: Any) -> dict[str, float]:
    """One run's constraint values (<= 0 holds)."""
    if scenario.kind == "reduced":
        held = row.get("time_to_hold_s") is not None
        loss = max(_num(row, "max_abs_pitch_deg") / MAX_PITCH_DEG - 1.0, 0.0 if held else 1.0)
        return {"limit_cycle": 0.0, "loss_of_control": loss}
    al = scenario.alerts
    ratios = (
        _num(row, "depth_error_max_abs_m") / al.depth_error_m,
        _num(row, "heading_error_max_abs_deg") / al.heading_error_deg,
        _num(row, "max_abs_pitch_deg") / al.pitch_deg,
        _num(row, "max_abs_roll_deg") / al.roll_deg,
    )
    return {
        "limit_cycle": _num(row, "saturation_fraction") - LIMIT_CYCLE_SATURATION,
        "loss_of_control": max(ratios) - 1.0,
    }


def score(rows: list[dict[str, Any]], scenario: Any, obj: Objectives) -> dict[str, Any]:
    """A trial's values from its runs' rows: `failed` (the first failed run's reason, or a
    non-finite objective), else objectives (means) and constraints (worst seed)."""
    for r in rows:
        if r.get("status") != "ok":
            return {"failed": f"seed {r['seed']}: {r.get('reason')}"}
    err = [_num(r, obj.error) for r in rows]
    eff = [_num(r, obj.effort) for r in rows]
    if not all(math.isfinite(x) for x in err + eff):
        return {"failed": f"non-finite {obj.error} or {obj.effort}"}
    cons = [constraints_of(r, scenario) for r in rows]
    worst = {c: max(x[c] for x in cons) for c in CONSTRAINTS}
    if not all(math.isfinite(v) for v in worst.values()):
        return {"failed": "non-finite constraint metrics"}
    return {
        "failed": None,
        "error": sum(err) / len(err),
        "effort": sum(eff) / len(eff),
        "constraints": worst,
    }
