"""Campaign figures (matplotlib, Agg): ECDFs per metric and controller, claim fractions, and
scatters of a metric over a varied parameter. Files go to DIR/figures/."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from sim.campaign.plan import Plan
from sim.campaign.stats import finite
from sim.campaign.summary import metric_names
from sim.uvms.figures import COLORS


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name)


def _save(fig: plt.Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def ecdf_figure(rows: list[dict[str, Any]], title: str, metric: str,
                controllers: list[str], path: Path) -> Path:  # fmt: skip
    fig, ax = plt.subplots(figsize=(6, 3.6))
    for ctl in controllers:
        x = np.sort(finite([r.get(metric) for r in rows if r["controller"] == ctl]))
        if x.size:
            y = np.arange(1, x.size + 1) / x.size
            ax.step(x, y, where="post", color=COLORS.get(ctl), label=f"{ctl} (n = {x.size})")
    ax.set(xlabel=metric, ylabel="fraction of seeds ≤ x", title=title)
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="lower right")
    return _save(fig, path)


def write_figures(rows: list[dict[str, Any]], plan: Plan, summary: dict, out: Path) -> list[Path]:
    """Every figure of the campaign; returns the paths."""
    fig_dir = out / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    ok = [r for r in rows if r.get("status") == "ok"]
    c = plan.campaign
    paths = []
    cells = sorted({(r["scenario"], r["grid"]) for r in ok})
    for scen, gi in cells:
        cell = [r for r in ok if r["scenario"] == scen and r["grid"] == gi]
        tag = f"{scen}-g{gi}" if c.grid else scen
        for m in metric_names(cell, plan):
            title = f"{scen}, grid point {gi}" if c.grid else scen
            paths.append(ecdf_figure(cell, title, m, c.controllers,
                                     fig_dir / f"{_safe(tag)}-{_safe(m)}.png"))  # fmt: skip
        for s in c.scatter:
            fig, ax = plt.subplots(figsize=(6, 3.6))
            for ctl in c.controllers:
                pts = [(r.get(s.x), r.get(s.y)) for r in cell if r["controller"] == ctl]
                pts = [(x, y) for x, y in pts if x is not None and y is not None]
                if pts:
                    xs, ys = zip(*pts, strict=True)
                    ax.scatter(xs, ys, s=10, color=COLORS.get(ctl), label=ctl, alpha=0.7)
            ax.set(xlabel=s.x, ylabel=s.y, title=f"{scen}: {s.y} over {s.x}")
            ax.grid(alpha=0.3)
            if ax.get_legend_handles_labels()[0]:
                ax.legend()
            paths.append(
                _save(fig, fig_dir / f"{_safe(tag)}-scatter-{_safe(s.y)}-{_safe(s.x)}.png")
            )
        claims = [cl for cl in summary["claims"] if cl["scenario"] == scen and cl["grid"] == gi]
        if claims:
            fig, ax = plt.subplots(figsize=(7, 0.5 + 0.45 * len(claims)))
            y = np.arange(len(claims))
            f = np.array([cl["fraction"] for cl in claims])
            lo = np.array([cl["ci95"][0] for cl in claims])
            hi = np.array([cl["ci95"][1] for cl in claims])
            ax.barh(y, f, color="tab:blue", alpha=0.7)
            ax.errorbar(f, y, xerr=[f - lo, hi - f], fmt="none", ecolor="k", capsize=3)
            ax.set_yticks(y, [cl["claim"] for cl in claims], fontsize=8)
            ax.set(xlim=(0, 1), xlabel=f"fraction of seeds the claim holds (n = {claims[0]['n']})",
                   title=f"{scen}: the paper's claims over seeds")  # fmt: skip
            ax.grid(alpha=0.3, axis="x")
            paths.append(_save(fig, fig_dir / f"{_safe(tag)}-claims.png"))
    return paths
