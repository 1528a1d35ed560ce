"""The paper's claims, checked on one seed's runs (one metrics dict per controller).

Reduced model: `sim.reduced.metrics.paper_claims` (section 4: the window error of NDO-ASMC at
most a third of ASMC's, the observer within 15 % two seconds after onset, ...). Full plant:
the pool figures of `sim.uvms.metrics.PAPER_POOL` (each controller's figure at most the
paper's) and the orderings the comparison report states (NDO-ASMC's RMS errors below ASMC's
and PID's). A claim whose metrics or controllers are missing is not evaluated.
"""

from __future__ import annotations

import math
from typing import Any

from sim.reduced.metrics import paper_claims
from sim.uvms.metrics import PAPER_POOL

RMS_KEYS = ("depth_error_rms_m", "heading_error_rms_deg")


def _num(m: dict[str, Any], key: str) -> float | None:
    v = m.get(key)
    return None if v is None or not math.isfinite(v) else float(v)


def claims_of(kind: str, scenario: str, runs: dict[str, dict[str, Any]]) -> dict[str, bool]:
    """{claim: holds} for one seed; `runs` maps controller -> metrics of its ok run."""
    if kind == "reduced":
        if not {"asmc", "ndo-asmc"} <= set(runs):
            return {}
        try:
            return {k: bool(v) for k, v in paper_claims(runs).items()}
        except (KeyError, TypeError):  # metrics filtered away or missing
            return {}
    out: dict[str, bool] = {}
    for ctl, figures in PAPER_POOL.get(scenario, {}).items():
        if ctl not in runs:
            continue
        for key, paper in figures.items():
            v = _num(runs[ctl], key)
            if v is not None:
                out[f"{ctl}_{key}_within_paper_{paper:g}"] = abs(v) <= paper
    for better, worse in (("ndo-asmc", "asmc"), ("ndo-asmc", "pid")):
        if {better, worse} <= set(runs):
            for key in RMS_KEYS:
                a, b = _num(runs[better], key), _num(runs[worse], key)
                if a is not None and b is not None:
                    out[f"{better}_{key}_below_{worse}"] = a < b
    return out
