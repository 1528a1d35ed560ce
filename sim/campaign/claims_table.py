"""The paper's claims as the paper states them, each with a verdict, from campaign rows.

`CLAIMS` holds every claim of the paper (docs/specification.md): the paper's words, the quantity
that tests them and how it is judged. `evaluate` reads the rows of one or more campaigns
(runs.parquet) and gives each claim a measured value with its interval and a verdict;
`claims_markdown` writes the table (docs/claims.md, `uvms claims`).
Nothing in the table is typed by hand.

Verdicts:
- **reproduced**: the interval lies on the claim's side (a proportion's Wilson interval above
  `HOLDS`: the paper states each claim of its one run, so it must hold on nearly every
  realisation, not merely on most; a figure's bootstrap interval within a factor 2 of
  the paper's; a ratio's above 1 and reaching the factor-2 band of the paper's ratio);
- **refuted**: the interval lies on the other side (proportion below 1/2: it fails on most;
  ratio below 1; a figure's interval outside the factor-2 band),
  on a setup the project takes as comparable;
- **not reproduced**: the interval straddles the line (undecided), fewer seeds than the table
  requires, no runs, or the claim fails for a difference of setup the claim names (`differs`):
  then the failure says nothing about the paper's vehicle, only that this one does not show it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sim.campaign.execute import read_parts
from sim.campaign.stats import rng_for, wilson_ci
from sim.reduced.metrics import OBSERVER_TRACKING, PAPER_TRIM_DEG
from sim.uvms.metrics import PAPER_POOL

DEPTH, HEADING = PAPER_POOL["pool-depth"], PAPER_POOL["pool-heading"]

MIN_SEEDS = 50
"""Seeds a claim needs before it gets a verdict other than "not reproduced" (issue 24)."""

HOLDS = 0.8
"""A proportion claim is reproduced when its Wilson interval lies above this share of seeds."""

FACTOR = 2.0
"""A figure or ratio agrees with the paper's when within this factor of it."""

N_BOOT = 2000
STATS_SEED = 24

REPRODUCED, REFUTED, NOT_REPRODUCED = "reproduced", "refuted", "not reproduced"

Row = dict[str, Any]
Seed = dict[str, Row]  # controller -> the row of one seed


@dataclass(frozen=True)
class Claim:
    """One of the paper's claims and how it is tested.

    kind "proportion": `holds(seed)` per seed; "figure": `value(seed)` per seed, its mean
    against `paper`; "ratio": `value(seed)` of `controllers[0]` over `controllers[1]` (ratio of
    means) against `paper`; "untested": no campaign tests it, `differs` says why.
    """

    id: str
    source: str  # where the paper states it
    statement: str  # the paper's words (docs/specification.md)
    tested: str  # the quantity tested here
    campaign: str  # the shipped campaign (sim/campaigns/) whose rows test it
    scenario: str
    kind: str
    controllers: tuple[str, ...] = ("asmc", "ndo-asmc")
    holds: Callable[[Seed], bool] | None = None
    value: Callable[[Row], float] | None = None
    paper: float | None = None
    unit: str = ""
    differs: str = ""  # a setup difference that explains a failure (then: not reproduced)
    note: str = ""  # what else the reader must know (affects the claim either way)


_missing: list[str] = []  # metrics a claim read that a row lacks (reset per evaluation)


def _m(row: Row, key: str) -> float:
    v = row.get(key)
    x = math.nan if v is None else float(v)
    if not math.isfinite(x):
        _missing.append(key)
    return x


def _holds(c: Claim, seed: Seed) -> bool | None:
    """c.holds on one seed; None when a metric it needs is missing or not finite there."""
    assert c.holds is not None
    _missing.clear()
    ok = bool(c.holds(seed))
    return None if _missing else ok


def _abs(key: str) -> Callable[[Row], float]:
    return lambda r: abs(_m(r, key))


RATED_NOTE = (
    "tested at 1.0 m/s surge, not the paper's 1.5 m/s: the modelled vehicle cannot run 1.5 m/s "
    "(see the rated-speed claim, sim/scenarios/pool-heading.toml, docs/choices.md)"
)
SHAPED = (
    "the reference is shaped (docs/choices.md, reduced study: a 2 m/s ramp and a third-order "
    "prefilter) to be "
    "feasible; the paper's Fig 6 follows a raw 30 m step, which asks for ≈ −45 rad of pitch "
    "here, so no controller overshoots the shaped reference"
)
ASSUMED_JETS = (
    "the pool's water cannons are modelled as assumed currents (sim/scenarios/pool-*.toml), not "
    "the paper's measured flow, so absolute error figures are not comparable"
)
PITCH = (
    "the modelled vehicle's passive pitch (5 cm metacentric height; the bow arm's drag trims it "
    "nose down) diverges at 1.5 m/s with every controller (docs/choices.md)"
)
LOST_PITCH_DEG = 50.0  # a run at rated speed that pitches beyond this has lost control


CLAIMS: tuple[Claim, ...] = (
    Claim(
        "observer-tracks",
        "§4, Fig 5",
        "the NDO misses the disturbance's first jump at 20 s and tracks it within 2 s",
        f"NDO-ASMC's |k − k̂| 2 s after onset ≤ {OBSERVER_TRACKING:.0%} of the window's peak |k|",
        "paper-claims",
        "paper",
        "proportion",
        holds=lambda s: (
            _m(s["ndo-asmc"], "observer_error_2s_after_onset_Nm")
            <= OBSERVER_TRACKING * _m(s["ndo-asmc"], "disturbance_peak_window_Nm")
        ),
    ),
    Claim(
        "ndo-no-overshoot",
        "§4, Fig 6",
        "NDO-ASMC settles at 30 m without overshoot",
        "NDO-ASMC's overshoot of 30 m before the disturbance = 0 (to 1 mm)",
        "paper-claims",
        "paper",
        "proportion",
        holds=lambda s: _m(s["ndo-asmc"], "overshoot_before_disturbance_m") <= 1e-3,
    ),
    Claim(
        "asmc-overshoots",
        "§4, Fig 6",
        "plain ASMC overshoots",
        "ASMC's overshoot of 30 m before the disturbance > 0",
        "paper-claims",
        "paper",
        "proportion",
        holds=lambda s: _m(s["asmc"], "overshoot_before_disturbance_m") > 0.0,
        differs=SHAPED,
    ),
    Claim(
        "ndo-unmoved",
        "§4, Figs 6-7",
        "NDO-ASMC shows no visible change during the disturbance; ASMC is pushed off depth",
        "NDO-ASMC's largest |depth error| in the 20-40 s window ≤ ⅓ of ASMC's",
        "paper-claims",
        "paper",
        "proportion",
        holds=lambda s: (
            _m(s["ndo-asmc"], "max_abs_depth_error_window_m")
            <= _m(s["asmc"], "max_abs_depth_error_window_m") / 3.0
        ),
    ),
    Claim(
        "trim-5",
        "§4, Figs 7-8",
        "in the disturbance interval the trim angle stays within ±5°",
        f"both controllers: max |θ| ≤ {PAPER_TRIM_DEG:g}° in the 20-40 s window",
        "paper-claims",
        "paper",
        "proportion",
        holds=lambda s: all(
            _m(s[c], "max_abs_pitch_window_deg") <= PAPER_TRIM_DEG for c in ("asmc", "ndo-asmc")
        ),
    ),
    Claim(
        "trim-rate-5",
        "§4, Figs 7-8",
        "in the disturbance interval the trim angular velocity stays within ±5° (per second)",
        f"both controllers: max |q| ≤ {PAPER_TRIM_DEG:g}°/s in the 20-40 s window",
        "paper-claims",
        "paper",
        "proportion",
        holds=lambda s: all(
            _m(s[c], "max_abs_pitch_rate_window_deg_s") <= PAPER_TRIM_DEG
            for c in ("asmc", "ndo-asmc")
        ),
        differs="the pitch added mass and damping are assumed (docs/choices.md, the vehicle: the "
        "paper's come "
        "from an unavailable thesis), and they set how fast the disturbance's 20 s jump turns "
        "the vehicle",
    ),
    Claim(
        "pool-range",
        "§5, Figs 10-11",
        "pool depth hold at 1 m: NDO-ASMC's error remains in the range ±0.05 m",
        "NDO-ASMC's largest |depth error| after the settle time ≤ 0.05 m (the whole range)",
        "paper-pool",
        "pool-depth",
        "proportion",
        holds=lambda s: (
            _m(s["ndo-asmc"], "depth_error_max_abs_m") <= DEPTH["ndo-asmc"]["depth_error_max_abs_m"]
        ),
    ),
    Claim(
        "pool-ndo-mean",
        "§5, Figs 10-11",
        "NDO-ASMC: mean depth 1.007 m, systematic error 0.007 m",
        "NDO-ASMC's |mean depth error| after the settle time, mean over seeds",
        "paper-pool",
        "pool-depth",
        "figure",
        controllers=("ndo-asmc",),
        value=_abs("depth_error_mean_m"),
        paper=DEPTH["ndo-asmc"]["depth_error_mean_m"],
        unit="m",
        differs=ASSUMED_JETS,
    ),
    Claim(
        "pool-asmc-mean",
        "§5, Figs 10-11",
        "ASMC's systematic error reaches 0.033 m",
        "ASMC's |mean depth error| after the settle time, mean over seeds",
        "paper-pool",
        "pool-depth",
        "figure",
        controllers=("asmc",),
        value=_abs("depth_error_mean_m"),
        paper=DEPTH["asmc"]["depth_error_mean_m"],
        unit="m",
        differs=ASSUMED_JETS,
    ),
    Claim(
        "pool-mean-larger",
        "§5, Figs 10-11",
        "ASMC's systematic error (0.033 m) is larger than NDO-ASMC's (0.007 m), 4.7×",
        "ratio of the mean |mean depth error|, ASMC over NDO-ASMC",
        "paper-pool",
        "pool-depth",
        "ratio",
        value=_abs("depth_error_mean_m"),
        paper=DEPTH["asmc"]["depth_error_mean_m"] / DEPTH["ndo-asmc"]["depth_error_mean_m"],
    ),
    Claim(
        "heading-ndo-2",
        "§5, Figs 12-13, 15",
        "heading hold under a lateral disturbance: NDO-ASMC's yaw error within ±2°",
        "NDO-ASMC's largest |heading error| after the settle time ≤ 2° (the whole range)",
        "paper-pool",
        "pool-heading",
        "proportion",
        holds=lambda s: (
            _m(s["ndo-asmc"], "heading_error_max_abs_deg")
            <= HEADING["ndo-asmc"]["heading_error_max_abs_deg"]
        ),
        note=RATED_NOTE,
    ),
    Claim(
        "heading-asmc-5",
        "§5, Fig 15",
        "ASMC's yaw error ±5°",
        "ASMC's largest |heading error| after the settle time, mean over seeds",
        "paper-pool",
        "pool-heading",
        "figure",
        controllers=("asmc",),
        value=_abs("heading_error_max_abs_deg"),
        paper=HEADING["asmc"]["heading_error_max_abs_deg"],
        unit="°",
        differs=ASSUMED_JETS,
        note=RATED_NOTE,
    ),
    Claim(
        "heading-ratio",
        "§5, Fig 15",
        "NDO-ASMC's yaw range (±2°) is smaller than ASMC's (±5°), 2.5×",
        "ratio of the mean largest |heading error|, ASMC over NDO-ASMC",
        "paper-pool",
        "pool-heading",
        "ratio",
        value=_abs("heading_error_max_abs_deg"),
        paper=HEADING["asmc"]["heading_error_max_abs_deg"]
        / HEADING["ndo-asmc"]["heading_error_max_abs_deg"],
        note=RATED_NOTE,
    ),
    Claim(
        "rated-speed",
        "§5",
        "the heading experiments run at the rated sailing speed, 1.5 m/s",
        f"pool-heading at 1.5 m/s: both controllers keep |θ| < {LOST_PITCH_DEG:g}° (no dive)",
        "paper-pool-rated",
        "pool-heading",
        "proportion",
        holds=lambda s: all(
            _m(s[c], "max_abs_pitch_deg") < LOST_PITCH_DEG for c in ("asmc", "ndo-asmc")
        ),
        differs=PITCH,
        note="affects every heading claim: they are tested at 1.0 m/s",
    ),
    Claim(
        "joint-torque",
        "§5, Fig 16",
        "joint 1 produces a large compensating torque when the disturbance arrives, then "
        "settles to a normal amplitude",
        "—",
        "",
        "grasp",
        "untested",
        differs="no campaign applies the paper's manipulator disturbance (its magnitude and "
        "timing are not given); the grasp scenario shows the joint and coupling torques",
    ),
)


@dataclass
class Result:
    """A claim's measurement and verdict."""

    claim: Claim
    n: int = 0
    value: float = math.nan
    ci: tuple[float, float] = (math.nan, math.nan)
    measured: str = "–"
    verdict: str = NOT_REPRODUCED
    reason: str = ""
    note: str = ""
    campaigns: list[str] = field(default_factory=list)


def seeds_of(
    rows: Iterable[Row], campaign: str, scenario: str, controllers: Sequence[str]
) -> list[Seed]:
    """Per seed (and grid point), the ok rows of `controllers` on `scenario` in `campaign`;
    seeds missing one of them are left out (comparisons are paired)."""
    by: dict[tuple[int, int], Seed] = {}
    for r in rows:
        if (r.get("campaign"), r.get("scenario"), r.get("status")) == (campaign, scenario, "ok"):
            by.setdefault((int(r["seed"]), int(r.get("grid", 0))), {})[r["controller"]] = r
    return [s for _, s in sorted(by.items()) if all(c in s for c in controllers)]


def _bootstrap(
    a: np.ndarray, b: np.ndarray | None, label: str
) -> tuple[float, tuple[float, float]]:
    """Mean of a (or ratio of means a/b, paired) and its percentile bootstrap 95 % interval."""
    rng = rng_for(STATS_SEED, label)
    est = float(a.mean() / b.mean()) if b is not None else float(a.mean())
    if a.size < 2:
        return est, (est, est)
    idx = rng.integers(0, a.size, size=(N_BOOT, a.size))
    boot = a[idx].mean(axis=1) / b[idx].mean(axis=1) if b is not None else a[idx].mean(axis=1)
    lo, hi = np.quantile(boot, [0.025, 0.975])
    return est, (float(lo), float(hi))


def _fmt(x: float, unit: str = "") -> str:
    if not math.isfinite(x):
        return "–"
    if unit == "m":
        return f"{x * 1000:.3g} mm"
    return f"{x:.3g}{unit}" if unit in ("°", "") else f"{x:.3g} {unit}"


def _judge(c: Claim, res: Result, side: int, detail: str) -> None:
    """side +1: on the claim's side, −1: against it, 0: undecided."""
    if res.n < MIN_SEEDS:
        on = {1: "it would hold", -1: "it would fail", 0: "undecided"}[side]
        res.verdict, res.reason = (
            NOT_REPRODUCED,
            (f"only {res.n} seeds (the table needs ≥ {MIN_SEEDS}); on these {on}: {detail}"),
        )
    elif side > 0:
        res.verdict, res.reason = REPRODUCED, detail
    elif side < 0 and c.differs:
        res.verdict, res.reason = NOT_REPRODUCED, f"{detail}; {c.differs}"
    elif side < 0:
        res.verdict, res.reason = REFUTED, detail
    else:
        res.verdict, res.reason = NOT_REPRODUCED, f"undecided: {detail}"


def evaluate_claim(c: Claim, rows: Sequence[Row]) -> Result:
    res = Result(c)
    if c.kind == "untested":
        res.reason = f"not tested: {c.differs}"
        return res
    seeds = seeds_of(rows, c.campaign, c.scenario, c.controllers)
    res.n = len(seeds)
    res.campaigns = sorted({str(s[k].get("campaign", "?")) for s in seeds for k in s})
    if not seeds:
        res.reason = f"no runs of {c.scenario} with {', '.join(c.controllers)} in {c.campaign}"
        return res
    if c.kind == "proportion":
        outcomes = [h for h in (_holds(c, s) for s in seeds) if h is not None]
        if outcomes and len(outcomes) < len(seeds):
            res.note = f"{len(seeds) - len(outcomes)} seeds lack a metric the claim needs"
        res.n = len(outcomes)
        if not outcomes:
            res.reason = "no seed has the metrics this claim needs"
            return res
        k = sum(outcomes)
        lo, hi = wilson_ci(k, res.n)
        res.value, res.ci = k / res.n, (lo, hi)
        res.measured = f"holds on {k} of {res.n} seeds ({k / res.n:.2f}, Wilson {lo:.2f}-{hi:.2f})"
        side = 1 if lo > HOLDS else -1 if hi < 0.5 else 0
        _judge(c, res, side, f"holds on {k} of {res.n} seeds")
        return res
    assert c.value is not None and c.paper is not None
    a = np.array([c.value(s[c.controllers[0]]) for s in seeds])
    b = np.array([c.value(s[c.controllers[1]]) for s in seeds]) if c.kind == "ratio" else None
    ok = np.isfinite(a) & (np.isfinite(b) if b is not None else True)
    a, b = a[ok], (b[ok] if b is not None else None)
    res.n = int(a.size)
    if not res.n:
        res.reason = "no finite values"
        return res
    res.value, res.ci = _bootstrap(a, b, f"{c.id}/{c.scenario}")
    lo, hi = res.ci
    band = (c.paper / FACTOR, c.paper * FACTOR)
    res.measured = (
        f"{_fmt(res.value, c.unit)} (bootstrap {_fmt(lo, c.unit)}-{_fmt(hi, c.unit)}); "
        f"paper {_fmt(c.paper, c.unit)}, ours/paper {res.value / c.paper:.2f}"
    )
    if c.kind == "figure":
        side = 1 if band[0] <= lo and hi <= band[1] else -1 if hi < band[0] or lo > band[1] else 0
        detail = (
            f"ours is {res.value / c.paper:.2f}× the paper's figure (agreement: within {FACTOR:g}×)"
        )
    else:
        larger = lo > 1.0
        near = hi >= band[0] and lo <= band[1]
        side = 1 if larger and near else -1 if hi < 1.0 else 0
        detail = (
            f"{c.controllers[0]}/{c.controllers[1]} = {res.value:.2f}× (paper {c.paper:.2f}×): "
            + ("larger" if larger else "not larger" if hi < 1.0 else "not clearly larger")
            + ("" if near or not larger else f", but not within {FACTOR:g}× of the paper's ratio")
        )
    _judge(c, res, side, detail)
    return res


def evaluate(rows: Sequence[Row], claims: Sequence[Claim] = CLAIMS) -> list[Result]:
    return [evaluate_claim(c, rows) for c in claims]


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def claims_markdown(results: Sequence[Result], sources: Sequence[str], command: str) -> str:
    """docs/claims.md: one row per claim."""
    counts = {
        v: sum(r.verdict == v for r in results) for v in (REPRODUCED, REFUTED, NOT_REPRODUCED)
    }
    lines = [
        "# The paper's claims, tested as the paper states them",
        "",
        "Generated by `sim/campaign/claims_table.py` from campaign results; do not edit by hand.",
        f"Regenerate with `{command}`.",
        "",
        "Campaigns read: " + ", ".join(sources) + ".",
        "",
        f"Verdicts: {counts[REPRODUCED]} reproduced, {counts[REFUTED]} refuted, "
        f"{counts[NOT_REPRODUCED]} not reproduced. A proportion's interval is Wilson's, a mean's "
        f"or ratio's a percentile bootstrap over seeds; a claim needs ≥ {MIN_SEEDS} seeds; a "
        f"figure or ratio agrees with the paper's within {FACTOR:g}× (the rules: the module's "
        "docstring).",
        "",
        "| claim | paper (where) | tested quantity | scenario | seeds | measured | verdict "
        "| reason |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        c = r.claim
        reason = r.reason + "".join(f". Note: {x}" for x in (r.note, c.note) if x)
        lines.append(
            "| " + " | ".join(_cell(x) for x in (
                c.id, f"{c.statement} ({c.source})", c.tested, c.scenario, str(r.n),
                r.measured, f"**{r.verdict}**", reason,
            )) + " |"
        )  # fmt: skip
    return "\n".join(lines) + "\n"


def read_campaign_rows(dirs: Sequence[Path]) -> tuple[list[Row], list[str]]:
    """Rows of every campaign directory (runs.parquet, or the finished runs under parts/ of a
    campaign stopped before its end), duplicates of a run (the same campaign name, scenario,
    controller, seed and parameters in two directories) kept once."""
    import pyarrow.parquet as pq

    rows: list[Row] = []
    seen: set[tuple[Any, ...]] = set()
    sources: list[str] = []
    for d in dirs:
        done = Path(d) / "runs.parquet"
        if done.is_file():
            part = pq.read_table(done).to_pylist()
        else:  # a campaign stopped before its end: the runs it finished
            part = list(read_parts(Path(d)).values())
            d = f"{d} (stopped: parts/)"
        ok = sum(r.get("status") == "ok" for r in part)
        name = part[0].get("campaign", Path(d).name) if part else Path(d).name
        cid = part[0].get("campaign_id", "?") if part else "?"
        sources.append(
            f"`{name}` ({cid}, {ok} ok runs of {len(part)}"
            + (", stopped before its end)" if "stopped" in str(d) else ")")
        )
        for r in part:
            key = (
                *(str(r.get(k)) for k in ("campaign", "scenario", "controller", "seed", "grid")),
                *sorted((k, str(v)) for k, v in r.items() if k.startswith(("plant.", "var."))),
            )
            if key not in seen:
                seen.add(key)
                rows.append(r)
    return rows, sources
