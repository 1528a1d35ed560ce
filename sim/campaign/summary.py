"""summary.json and summary.md from a campaign's rows.

Per scenario, grid point and controller: every metric's description (stats.describe). Per
scenario and grid point: paired comparisons of every pair of controllers on every metric, and
the fraction of seeds on which each of the paper's claims holds (claims.py), with its Wilson
score interval (stats.wilson_ci; the metrics' means keep the bootstrap).
"""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path
from typing import Any

from sim.campaign.claims import claims_of
from sim.campaign.plan import Plan
from sim.campaign.stats import describe, fraction, paired, rng_for

BASE_COLUMNS = (
    "campaign", "campaign_id", "run_id", "scenario", "controller", "seed", "grid", "status",
    "reason", "wall_s", "version",
)  # fmt: skip


def metric_names(rows: list[dict[str, Any]], plan: Plan) -> list[str]:
    skip = set(BASE_COLUMNS) | set(plan.campaign.varied_keys())
    names: dict[str, None] = {}
    for r in rows:
        if r.get("status") == "ok":
            names.update((k, None) for k in r if k not in skip)
    return list(names)


def grid_point(plan: Plan, gi: int) -> dict[str, Any]:
    grid = plan.campaign.grid
    points = list(itertools.product(*grid.values()))
    return dict(zip(grid, points[gi], strict=True)) if grid else {}


def run_design(plan: Plan) -> dict[str, Any]:
    """What this run planned, from its own runs (not the campaign file's prose): seeds (count,
    lowest, highest), scenarios, controllers, grid points, runs; ``text`` says it in one line
    ("8 seeds (0-7) × 2 scenarios × 3 controllers = 48 runs")."""
    seeds = sorted({r.seed for r in plan.runs})
    scenarios = sorted({r.scenario_name for r in plan.runs})
    controllers = list(dict.fromkeys(r.controller for r in plan.runs))
    grid = len({r.grid for r in plan.runs})

    def n(k: int, what: str) -> str:
        return f"{k} {what}{'' if k == 1 else 's'}"

    span = (
        f" ({seeds[0]}-{seeds[-1]})"
        if seeds and seeds == list(range(seeds[0], seeds[-1] + 1))
        else ""
    )
    parts = [n(len(seeds), "seed") + span, n(len(scenarios), "scenario")]
    if grid > 1:
        parts.append(n(grid, "grid point"))
    parts.append(n(len(controllers), "controller"))
    text = " × ".join(parts) + f" = {n(len(plan.runs), 'run')}"
    return {"seeds": len(seeds), "seed_min": seeds[0] if seeds else None,
            "seed_max": seeds[-1] if seeds else None, "scenarios": scenarios,
            "controllers": controllers, "grid_points": grid, "runs": len(plan.runs),
            "text": text}  # fmt: skip


def build_summary(rows: list[dict[str, Any]], plan: Plan, expected: int) -> dict[str, Any]:
    c = plan.campaign
    metrics = metric_names(rows, plan)
    ok = [r for r in rows if r.get("status") == "ok"]
    failed = [r for r in rows if r.get("status") != "ok"]
    design = run_design(plan)
    doc: dict[str, Any] = {
        "campaign": c.name,
        "campaign_id": plan.campaign_id,
        "description": f"{c.description} — {design['text']}",
        "design": design,
        "runs": {"planned": expected, "done": len(rows), "ok": len(ok), "failed": len(failed)},
        "failures": [{"run_id": r["run_id"], "reason": r["reason"]} for r in failed[:50]],
        "metrics_requested_not_computed": [
            m for m in c.metrics if not any(k == m or k.rsplit("_", 1)[0] == m for k in metrics)
        ],
        "groups": [],
        "comparisons": [],
        "claims": [],
    }
    cells: dict[tuple[str, int], dict[str, dict[int, dict[str, Any]]]] = {}
    for r in ok:
        cells.setdefault((r["scenario"], r["grid"]), {}).setdefault(r["controller"], {})[
            r["seed"]
        ] = r
    for (scen, gi), by_ctl in sorted(cells.items()):
        point = grid_point(plan, gi)
        label = f"{scen}/g{gi}"
        for ctl in c.controllers:
            runs = by_ctl.get(ctl, {})
            doc["groups"].append({
                "scenario": scen, "grid": gi, "point": point, "controller": ctl, "n": len(runs),
                "metrics": {m: describe([r.get(m) for r in runs.values()],
                                        rng_for(c.stats_seed, f"{label}/{ctl}/{m}"), c.bootstrap)
                            for m in metrics},
            })  # fmt: skip
        for a, b in itertools.combinations([k for k in c.controllers if k in by_ctl], 2):
            seeds = sorted(set(by_ctl[a]) & set(by_ctl[b]))
            for m in metrics:
                res = paired(
                    [by_ctl[a][s].get(m) for s in seeds],
                    [by_ctl[b][s].get(m) for s in seeds],
                    rng_for(c.stats_seed, f"{label}/{a}-{b}/{m}"),
                    c.bootstrap,
                )
                doc["comparisons"].append(
                    {"scenario": scen, "grid": gi, "a": a, "b": b, "metric": m, **res}
                )
        holds: dict[str, list[bool]] = {}
        seeds = sorted(set().union(*[set(v) for v in by_ctl.values()]))
        kind = plan.scenarios[scen].kind
        for s in seeds:
            per = {ctl: runs[s] for ctl, runs in by_ctl.items() if s in runs}
            for claim, ok_ in claims_of(kind, scen, per).items():
                holds.setdefault(claim, []).append(ok_)
        for claim, hs in holds.items():
            doc["claims"].append(
                {"scenario": scen, "grid": gi, "point": point, "claim": claim, **fraction(hs)}
            )
    return doc


def _f(v: Any, fmt: str = "{:.4g}") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    return fmt.format(v)


def summary_markdown(doc: dict[str, Any]) -> str:
    runs = doc["runs"]
    lines = [
        f"# Campaign {doc['campaign']} ({doc['campaign_id']})",
        "",
        doc["description"],
        "",
        f"Runs: {runs['done']} of {runs['planned']} done, {runs['ok']} ok, "
        f"{runs['failed']} failed.",
        "",
    ]
    if doc["claims"]:
        lines += ["## The paper's claims: fraction of seeds on which each holds", "",
                  "| scenario | grid | claim | seeds | holds | fraction | 95 % CI (Wilson) |",
                  "|---|---|---|---|---|---|---|"]  # fmt: skip
        for cl in doc["claims"]:
            lo, hi = cl["ci95"]
            lines.append(
                f"| {cl['scenario']} | {cl['grid']} | {cl['claim']} | {cl['n']} | {cl['holds']} "
                f"| {_f(cl['fraction'], '{:.3f}')} | {_f(lo, '{:.3f}')}–{_f(hi, '{:.3f}')} |"
            )
        lines.append("")
    lines += ["## Metrics per controller", "",
              "| scenario | grid | controller | metric | n | mean | 95 % CI of mean | median "
              "| 5–95 % |", "|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for g in doc["groups"]:
        for m, d in g["metrics"].items():
            lo, hi = d["ci95"]
            lines.append(
                f"| {g['scenario']} | {g['grid']} | {g['controller']} | {m} | {d['n']} "
                f"| {_f(d['mean'])} | {_f(lo)}–{_f(hi)} | {_f(d['median'])} "
                f"| {_f(d['p5'])}–{_f(d['p95'])} |"
            )
    lines += ["", "## Paired comparisons (same seeds; Wilcoxon signed-rank)", "",
              "| scenario | grid | a vs b | metric | pairs | median a−b | a lower on | p |",
              "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for cmp in doc["comparisons"]:
        lines.append(
            f"| {cmp['scenario']} | {cmp['grid']} | {cmp['a']} vs {cmp['b']} | {cmp['metric']} "
            f"| {cmp['n']} | {_f(cmp['median_diff'])} | {_f(cmp['fraction_a_lower'], '{:.2f}')} "
            f"| {_f(cmp['p_value'], '{:.2g}')} |"
        )
    if doc["failures"]:
        lines += ["", "## Failed runs (first 50)", ""]
        lines += [f"- {f['run_id']}: {f['reason']}" for f in doc["failures"]]
    if doc["metrics_requested_not_computed"]:
        lines += ["", "Requested metrics no run computed: "
                  + ", ".join(doc["metrics_requested_not_computed"])]  # fmt: skip
    return "\n".join(lines) + "\n"


def write_summary(doc: dict[str, Any], out: Path) -> None:
    (out / "summary.json").write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    (out / "summary.md").write_text(summary_markdown(doc), encoding="utf-8")
