"""What a tuning directory holds once its studies ran: trials.parquet, each controller's Pareto
front and knee point, gains files, the fronts' figure and summary.md with the tuned-vs-tuned
comparison on fresh seeds (never used in tuning).

Knee point: on the feasible front with both objectives scaled to [0, 1] over the front, the
point nearest the ideal corner (0, 0): the best balance of error and effort without a weight
chosen after the fact. A one-point front is its own knee.

Fresh seeds: `FRESH_BASE + i`, far from the tuning seeds 0..K-1; every controller's knee gains
run on the same fresh seeds (paired), compared with sim/campaign/stats.py (Wilcoxon signed-rank
on the per-seed differences, bootstrap intervals of each mean). Fresh runs are cached in
fresh/<controller>-<gains hash>.parquet, so writing the report again does not rerun them.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import time
from itertools import combinations
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from sim.campaign.execute import dask_client
from sim.campaign.stats import describe, paired, rng_for
from sim.tune.objectives import CONSTRAINTS
from sim.tune.space import CONTROLLERS
from sim.tune.study import Resolved, StudySpec, evaluate_many, identity, open_study, resolve

FRESH_BASE = 100_000
N_BOOT = 2000


def load_spec(out: Path, controller: str) -> StudySpec:
    """The spec of a study in `out`, from its <controller>.json."""
    meta = json.loads((out / f"{controller}.json").read_text(encoding="utf-8"))
    from sim.tune.space import Param

    return StudySpec(
        scenario=meta["source"], controller=controller, trials=0, seeds=len(meta["seeds"]),
        seed=meta["seed"], channel=meta["channel"], overrides=meta["overrides"],
        space=tuple(Param(n, lo, hi, log, "") for n, lo, hi, log in meta["space"]),
        batch=meta["batch"],
    )  # fmt: skip


def trial_rows(study: Any, r: Resolved) -> list[dict[str, Any]]:
    """One row per trial: number, state, gains (dotted keys), objectives, constraints,
    feasibility, failure reason and per-seed metrics (JSON)."""
    rows = []
    for t in study.get_trials(deepcopy=False):
        cons = t.user_attrs.get("constraints") or {}
        row: dict[str, Any] = {
            "controller": r.spec.controller,
            "scenario": r.scenario.name,
            "channel": r.channel,
            "trial": t.number,
            "state": t.state.name,
            **{f"gain.{p.name}": t.params.get(p.name) for p in r.space},
            r.objectives.error: t.values[0] if t.values else None,
            r.objectives.effort: t.values[1] if t.values else None,
            **{f"constraint.{c}": cons.get(c) for c in CONSTRAINTS},
            "feasible": bool(cons) and all(cons[c] <= 0 for c in CONSTRAINTS),
            "failed": t.user_attrs.get("failed"),
            "per_seed": json.dumps(t.user_attrs.get("per_seed", [])),
        }
        rows.append(row)
    return rows


def pareto(points: list[tuple[float, float]]) -> list[int]:
    """Indices of the non-dominated points (both minimised), sorted by the first objective."""
    keep = [
        i for i, (a, b) in enumerate(points)
        if not any((c <= a and d <= b) and (c < a or d < b) for c, d in points)
    ]  # fmt: skip
    return sorted(keep, key=lambda i: points[i])


def knee(points: list[tuple[float, float]]) -> int:
    """Index of the front point nearest the ideal corner, objectives scaled over the front."""
    if len(points) == 1:
        return 0
    scaled = []
    for k in range(2):
        v = [p[k] for p in points]
        lo, hi = min(v), max(v)
        scaled.append([(x - lo) / (hi - lo) if hi > lo else 0.0 for x in v])
    dist = [math.hypot(scaled[0][i], scaled[1][i]) for i in range(len(points))]
    return min(range(len(points)), key=lambda i: (dist[i], i))


def gains_doc(r: Resolved, row: dict[str, Any], role: str) -> dict[str, Any]:
    """A gains file: what the console's gains route takes (`gains`, the channel's table keys),
    and where the point came from."""
    return {
        "scenario": r.scenario.name,
        "kind": r.scenario.kind,
        "controller": r.spec.controller,
        "channel": r.channel,
        "trial": row["trial"],
        "role": role,
        "objectives": {
            r.objectives.error: row[r.objectives.error],
            r.objectives.effort: row[r.objectives.effort],
        },
        "gains": {p.name: row[f"gain.{p.name}"] for p in r.space},
    }


def study_wall_s(study: Any, batch: int) -> float:
    """Wall time the study's trials took, s: trials are evaluated `batch` at a time (asked
    together, told together), so the sum over batches of first start to last completion
    (Optuna's own trial timestamps, which survive a resumption)."""
    spans: dict[int, list[Any]] = {}
    for t in study.get_trials(deepcopy=False):
        if t.datetime_start is None or t.datetime_complete is None:
            continue
        span = spans.setdefault(t.number // batch, [t.datetime_start, t.datetime_complete])
        span[0], span[1] = min(span[0], t.datetime_start), max(span[1], t.datetime_complete)
    return sum((b - a).total_seconds() for a, b in spans.values())


def _fresh(
    out: Path, r: Resolved, gains: dict[str, float], n: int, client: Any
) -> tuple[list[dict], float]:
    """The knee gains on n fresh seeds: (rows, wall time of their evaluation, s)."""
    digest = hashlib.sha256(json.dumps([gains, n], sort_keys=True).encode()).hexdigest()[:12]
    path = out / "fresh" / f"{r.spec.controller}-{digest}.parquet"
    timing = path.with_suffix(".json")
    if path.exists():
        wall = json.loads(timing.read_text("utf-8"))["wall_s"] if timing.exists() else math.nan
        return pq.read_table(path).to_pylist(), wall
    seeds = [FRESH_BASE + i for i in range(n)]
    t0 = time.perf_counter()
    rows = evaluate_many(r, [gains], seeds, client)[0]
    wall = time.perf_counter() - t0
    path.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(pa.Table.from_pylist(rows), path)
    timing.write_text(json.dumps({"wall_s": wall}) + "\n", "utf-8")
    return rows, wall


def write_report(
    out: Path,
    fresh: int = 10,
    client: Any = None,
    workers: int | None = None,
    scheduler: str | None = None,
) -> dict[str, Any]:
    """Write trials.parquet, fronts, gains files, the figure and summary.md for every study in
    `out`; returns the summary document. Fresh-seed runs go to `client`, else to a Dask client
    of `scheduler` or a LocalCluster (serially in this process with `workers=0`)."""
    with contextlib.ExitStack() as stack:
        if client is None and fresh > 0 and workers != 0:
            client = stack.enter_context(dask_client(scheduler, workers))
        return _write_report(Path(out), fresh, client)


def _write_report(out: Path, fresh: int, client: Any) -> dict[str, Any]:
    studies, walls = {}, {}
    for ctl in CONTROLLERS:
        if (out / f"{ctl}.json").exists():
            r = resolve(load_spec(out, ctl))
            study = open_study(r, out)
            studies[ctl] = (r, trial_rows(study, r))
            walls[ctl] = study_wall_s(study, r.spec.batch)
    if not studies:
        raise FileNotFoundError(f"{out} holds no tuning study")
    all_rows = [row for _, rows in studies.values() for row in rows]
    pq.write_table(pa.Table.from_pylist(all_rows), out / "trials.parquet")
    doc: dict[str, Any] = {"controllers": {}, "fresh_seeds": fresh}
    (out / "gains").mkdir(exist_ok=True)
    fresh_rows: dict[str, list[dict]] = {}
    for ctl, (r, rows) in studies.items():
        e, f = r.objectives.error, r.objectives.effort
        ok = [row for row in rows if row["state"] == "COMPLETE" and row["feasible"]]
        front = [ok[i] for i in pareto([(row[e], row[f]) for row in ok])]
        pq.write_table(
            pa.Table.from_pylist(front or [{"trial": None}]), out / f"front-{ctl}.parquet"
        )
        entry: dict[str, Any] = {
            "scenario": r.scenario.name, "channel": r.channel, "objectives": [e, f],
            "trials": len(rows), "complete": sum(x["state"] == "COMPLETE" for x in rows),
            "failed": sum(x["state"] == "FAIL" for x in rows),
            "feasible": len(ok), "seeds": r.spec.tuning_seeds(), "seed": r.spec.seed,
            "overrides": r.spec.overrides, "scenario_sha": identity(r)["scenario_sha"],
            "front": [{"trial": x["trial"], e: x[e], f: x[f]} for x in front],
            "tuning_wall_s": walls[ctl],
        }  # fmt: skip
        for x in front:
            path = out / "gains" / f"{ctl}-t{x['trial']}.json"
            path.write_text(json.dumps(gains_doc(r, x, "pareto"), indent=2) + "\n", "utf-8")
        if front:
            k = front[knee([(x[e], x[f]) for x in front])]
            kdoc = gains_doc(r, k, "knee")
            (out / "gains" / f"{ctl}-knee.json").write_text(json.dumps(kdoc, indent=2) + "\n",
                                                           "utf-8")  # fmt: skip
            entry["knee"] = {"trial": k["trial"], e: k[e], f: k[f], "gains": kdoc["gains"]}
            if fresh > 0:
                fresh_rows[ctl], entry["fresh_wall_s"] = _fresh(out, r, kdoc["gains"], fresh,
                                                                client)  # fmt: skip
        doc["controllers"][ctl] = entry
    doc["comparison"] = _compare(studies, fresh_rows)
    doc["figure"] = _figure(out, studies, doc) if len(studies) > 1 else None
    (out / "summary.json").write_text(json.dumps(doc, indent=2, default=str) + "\n", "utf-8")
    (out / "summary.md").write_text(_markdown(doc), encoding="utf-8")
    return doc


def _compare(studies: dict, fresh_rows: dict[str, list[dict]]) -> dict[str, Any]:
    """Per controller: each objective on the fresh seeds; per pair: paired Wilcoxon."""
    out: dict[str, Any] = {"per_controller": {}, "pairs": []}
    if not fresh_rows:
        return out
    any_r = next(iter(studies.values()))[0]
    metrics = [any_r.objectives.error, any_r.objectives.effort]
    by_seed = {c: {row["seed"]: row for row in rows} for c, rows in fresh_rows.items()}
    seeds = sorted(set.intersection(*(set(s) for s in by_seed.values())))

    def values(ctl: str, m: str) -> list[Any]:
        return [by_seed[ctl][s].get(m) if by_seed[ctl][s].get("status") == "ok" else None
                for s in seeds]  # fmt: skip

    for ctl in fresh_rows:
        out["per_controller"][ctl] = {
            "failed": sum(by_seed[ctl][s].get("status") != "ok" for s in seeds),
            **{m: describe(values(ctl, m), rng_for(0, f"tune/{ctl}/{m}"), N_BOOT) for m in metrics},
        }
    for a, b in combinations(list(fresh_rows), 2):
        for m in metrics:
            out["pairs"].append({"a": a, "b": b, "metric": m, **paired(values(a, m), values(b, m))})
    return out


def _figure(out: Path, studies: dict, doc: dict) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for ctl, (r, rows) in studies.items():
        e, f = r.objectives.error, r.objectives.effort
        ok = [x for x in rows if x["state"] == "COMPLETE"]
        ax.scatter([x[e] for x in ok], [x[f] for x in ok], s=8, alpha=0.25)
        front = doc["controllers"][ctl]["front"]
        line = ax.plot([p[e] for p in front], [p[f] for p in front], "o-", label=ctl)[0]
        if "knee" in doc["controllers"][ctl]:
            kn = doc["controllers"][ctl]["knee"]
            ax.plot([kn[e]], [kn[f]], "*", ms=14, color=line.get_color())
    ax.set_xlabel(e)
    ax.set_ylabel(f)
    ax.set_title(f"Pareto fronts, {r.scenario.name} (star: knee; faint: every complete trial)")
    ax.legend()
    fig.tight_layout()
    path = out / "fronts.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path.name


def _fmt(x: Any) -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.4g}"


def _markdown(doc: dict[str, Any]) -> str:
    ctls = doc["controllers"]
    first = next(iter(ctls.values()))
    e, f = first["objectives"]
    budgets = {(c["trials"], len(c["seeds"])) for c in ctls.values()}
    same = {json.dumps([c["seeds"], c["overrides"], c["scenario_sha"]], sort_keys=True)
            for c in ctls.values()}  # fmt: skip
    lines = [f"# Tuning: {first['scenario']} ({first['channel']} channel)", ""]
    if len(same) > 1:
        lines.append("NOT COMPARABLE: the studies differ in their seeds, --set overrides or "
                     "scenario file (summary.json has each one's).")  # fmt: skip
    elif len(budgets) == 1:
        n, k = next(iter(budgets))
        lines.append(f"Equal budgets: every controller {n} trials on the same {k} seeds "
                     f"({first['seeds']}).")  # fmt: skip
    else:
        lines.append("UNEQUAL budgets (trials, seeds): " + ", ".join(
            f"{c} {v['trials']}x{len(v['seeds'])}" for c, v in ctls.items()))  # fmt: skip
    lines += ["", f"Objectives: {e} against {f} (means over the seeds); constraints: no limit "
              "cycle, no loss of control (worst seed).", "",
              "| controller | trials | failed | feasible | front | knee trial | "
              f"{e} | {f} |", "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for c, v in ctls.items():
        kn = v.get("knee", {})
        lines.append(f"| {c} | {v['trials']} | {v['failed']} | {v['feasible']} | "
                     f"{len(v['front'])} | {kn.get('trial', '-')} | {_fmt(kn.get(e))} | "
                     f"{_fmt(kn.get(f))} |")  # fmt: skip
    walls = []
    for c, v in ctls.items():
        fw = v.get("fresh_wall_s")
        extra = f" + {fw / 60:.1f} min on the fresh seeds" if fw is not None else ""
        walls.append(f"{c} {v['tuning_wall_s'] / 60:.1f} min tuning{extra}")
    lines += ["", "Wall time (trials' own timestamps; the fresh runs timed when first run): "
              + "; ".join(walls) + "."]  # fmt: skip
    for c, v in ctls.items():
        if "knee" in v:
            g = ", ".join(f"{k} = {x:.4g}" for k, x in v["knee"]["gains"].items())
            lines += ["", f"Knee gains, {c}: {g} (gains/{c}-knee.json)"]
    comp = doc["comparison"]
    if comp["per_controller"]:
        lines += ["", f"## Tuned against tuned on {doc['fresh_seeds']} fresh seeds "
                  f"({FRESH_BASE}..{FRESH_BASE + doc['fresh_seeds'] - 1}, none used in tuning)",
                  "", "| controller | failed | metric | mean | 95 % CI | median |",
                  "|---|---|---|---|---|---|"]  # fmt: skip
        for c, v in comp["per_controller"].items():
            for m in (e, f):
                d = v[m]
                lines.append(
                    f"| {c} | {v['failed']} | {m} | {_fmt(d['mean'])} | "
                    f"{_fmt(d['ci95'][0])}-{_fmt(d['ci95'][1])} | {_fmt(d['median'])} |"
                )
    if comp["pairs"]:
        lines += [
            "",
            "Paired (same fresh seeds), Wilcoxon signed-rank:",
            "",
            "| a | b | metric | n | median a-b | a lower on | p |",
            "|---|---|---|---|---|---|---|",
        ]
        for p in comp["pairs"]:
            lines.append(f"| {p['a']} | {p['b']} | {p['metric']} | {p['n']} | "
                         f"{_fmt(p['median_diff'])} | {_fmt(p['fraction_a_lower'])} | "
                         f"{_fmt(p['p_value'])} |")  # fmt: skip
    if doc.get("figure"):
        lines += ["", f"![fronts]({doc['figure']})"]
    return "\n".join(lines) + "\n"
