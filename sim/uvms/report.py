"""Running full-plant scenarios for the CLI: per-controller outputs and the comparison table."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from sim.control.channel import MODES
from sim.timeseries import write_csv
from sim.uvms.config import UVMSScenario
from sim.uvms.figures import compare_figures, run_figures
from sim.uvms.metrics import LIMIT_CYCLE_SATURATION, PAPER_POOL, uvms_metrics
from sim.uvms.params import load_params
from sim.uvms.simulation import RECORD_COLUMNS, simulate

TABLE_ROWS = (
    ("depth_error_mean_m", "mean depth error [m]", "{:+.4f}"),
    ("depth_error_rms_m", "RMS depth error [m]", "{:.4f}"),
    ("depth_error_max_abs_m", "max abs depth error [m]", "{:.4f}"),
    ("depth_error_band95_m", "95 % depth band ± [m]", "{:.4f}"),
    ("heading_error_mean_deg", "mean heading error [deg]", "{:+.3f}"),
    ("heading_error_rms_deg", "RMS heading error [deg]", "{:.3f}"),
    ("heading_error_max_abs_deg", "max abs heading error [deg]", "{:.3f}"),
    ("heading_error_band95_deg", "95 % heading band ± [deg]", "{:.3f}"),
    ("saturation_fraction", "thruster saturation fraction", "{:.3f}"),
    ("channel_saturation_fraction_depth", "depth channel saturation fraction", "{:.3f}"),
    ("channel_saturation_fraction_heading", "heading channel saturation fraction", "{:.3f}"),
    ("thrust_variation_N", "mean abs ΔT per record [N]", "{:.3f}"),
    ("observer_rms_error_depth_N", "observer RMS error, heave [N]", "{:.3f}"),
    ("observer_rms_error_heading_Nm", "observer RMS error, yaw [N·m]", "{:.3f}"),
    ("max_abs_pitch_deg", "max abs pitch [deg]", "{:.2f}"),
)


def effort_limits() -> list[float]:
    return list(load_params().arm.effort_limit)


def run_one(
    sc: UVMSScenario, controller: str, out: Path | None, fast: bool = True
) -> tuple[dict, dict[str, np.ndarray]]:
    """Run with `controller` on both channels; write CSV and figures when `out` is given.
    `fast`: the compiled plant (False: the reference path, `UVMSSimulation`)."""
    if controller not in MODES:
        raise ValueError(f"unknown controller {controller!r}; choose one of {', '.join(MODES)}")
    data = simulate(sc, controller, controller, fast=fast)
    p = load_params()
    metrics = uvms_metrics(data, sc.simulation.settle_time, list(p.arm.effort_limit))
    if out is not None:
        write_csv(out / f"{controller}.csv", data, RECORD_COLUMNS)
        run_figures(
            data, out / controller, list(p.arm.effort_limit),
            (p.thrusters.max_forward, p.thrusters.max_reverse),
        )  # fmt: skip
    return metrics, data


def _fmt(fmt: str, v: object) -> str:
    if isinstance(v, float) and math.isfinite(v):
        return fmt.format(v)
    return "–"


def comparison_table(sc: UVMSScenario, metrics: dict[str, dict]) -> str:
    """Markdown: one row per metric, one column per controller, the paper's figure beside."""
    paper = PAPER_POOL.get(sc.name, {})
    names = list(metrics)
    lines = [
        f"# {sc.name}: PID vs ASMC vs NDO-ASMC",
        "",
        sc.description,
        "",
        f"Statistics after t = {sc.simulation.settle_time:g} s of {sc.simulation.duration:g} s; "
        f"all controllers see the same disturbance and noise realisation (seed {sc.seed}).",
        "",
        "| metric | " + " | ".join(names) + (" | paper (NDO-ASMC / ASMC) |" if paper else " |"),
        "|---" * (len(names) + 1 + bool(paper)) + "|",
    ]
    for key, label, fmt in TABLE_ROWS:
        cells = [_fmt(fmt, metrics[n].get(key)) for n in names]
        row = f"| {label} | " + " | ".join(cells)
        if paper:
            nd = paper.get("ndo-asmc", {}).get(key)
            asmc = paper.get("asmc", {}).get(key)
            ref = " / ".join("–" if v is None else f"{v:g}" for v in (nd, asmc))
            row += f" | {ref if (nd or asmc) else ''}"
        lines.append(row + " |")
    torques = {n: metrics[n]["max_abs_joint_torque_Nm"] for n in names}
    lines.append(
        "| max abs joint torques [N·m] | "
        + " | ".join(", ".join(f"{x:.2f}" for x in torques[n]) for n in names)
        + (" | |" if paper else " |")
    )
    lines += ["", *claims(sc, metrics)]
    return "\n".join(lines) + "\n"


def claims(sc: UVMSScenario, metrics: dict[str, dict]) -> list[str]:
    """Plain statements of whether the paper's claims hold here, with the numbers."""
    out = []
    if {"asmc", "ndo-asmc"} <= set(metrics):
        a, n = metrics["asmc"], metrics["ndo-asmc"]
        for key, what in (
            ("depth_error_rms_m", "RMS depth error"),
            ("heading_error_rms_deg", "RMS heading error"),
        ):
            better = n[key] < a[key]
            out.append(
                f"- NDO-ASMC {'beats' if better else 'does NOT beat'} ASMC on {what}: "
                f"{n[key]:.4g} vs {a[key]:.4g}."
            )
    if "pid" in metrics and "ndo-asmc" in metrics:
        p, n = metrics["pid"], metrics["ndo-asmc"]
        dn, dp = n["depth_error_rms_m"], p["depth_error_rms_m"]
        hn, hp = n["heading_error_rms_deg"], p["heading_error_rms_deg"]
        out.append(
            f"- Against PID (the traditional method): RMS depth error {dn:.4g} vs {dp:.4g} m, "
            f"RMS heading error {hn:.4g} vs {hp:.4g} deg."
        )
    limit_cycles = [
        c for c, m in metrics.items() if m["saturation_fraction"] > LIMIT_CYCLE_SATURATION
    ]
    out.append(
        "- Limit cycle check (saturation > 5 % of the time): "
        + (", ".join(limit_cycles) + " FAIL" if limit_cycles else "none")
        + "."
    )
    return out


def compare(
    sc: UVMSScenario, out: Path, controllers: Sequence[str] = MODES, fast: bool = True
) -> dict[str, dict]:
    """All controllers on the same realisation: CSVs, overlays, comparison.md / .json."""
    out.mkdir(parents=True, exist_ok=True)
    metrics, runs = {}, {}
    for c in controllers:
        metrics[c], runs[c] = run_one(sc, c, out, fast)
    compare_figures(runs, out)
    (out / "comparison.md").write_text(comparison_table(sc, metrics), encoding="utf-8")
    doc = {"scenario": sc.name, "seed": sc.seed, "controllers": metrics}
    if sc.name in PAPER_POOL:
        doc["paper"] = PAPER_POOL[sc.name]
    (out / "comparison.json").write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n", encoding="utf-8")
    return metrics
