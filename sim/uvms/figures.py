"""PNG figures of full-plant runs: one run's panels and the three controllers overlaid."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

Run = Mapping[str, np.ndarray]
COLORS = {"pid": "tab:green", "asmc": "tab:orange", "ndo-asmc": "tab:blue"}
LABELS = {"pid": "PID", "asmc": "ASMC", "ndo-asmc": "NDO-ASMC"}


def _save(fig: plt.Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _grid(*axes: plt.Axes) -> None:
    for ax in axes:
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="upper right", fontsize=8)


def run_figures(
    d: Run, out: Path, effort_limits: list[float], thrust_limits: tuple[float, float]
) -> list[Path]:
    """Depth, heading, observer, thrusters and arm panels of one run."""
    out.mkdir(parents=True, exist_ok=True)
    t = d["t_s"]
    paths = []

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    a1.plot(t, d["depth_m"], label="depth")
    a1.plot(t, d["depth_ref_m"], "k:", label="shaped reference")
    a1.plot(t, d["depth_meas_m"], ".", ms=1, alpha=0.3, color="0.5", label="sensor")
    a1.invert_yaxis()
    a1.set(ylabel="depth [m] (down)", title="Depth hold")
    a2.plot(t, d["depth_error_m"] * 100, label="depth − reference")
    a2.set(xlabel="time [s]", ylabel="error [cm]")
    _grid(a1, a2)
    paths.append(_save(fig, out / "depth.png"))

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    a1.plot(t, d["heading_deg"], label="heading")
    a1.plot(t, d["heading_ref_deg"], "k:", label="shaped reference")
    a1.plot(t, d["pitch_deg"], label="pitch", alpha=0.7)
    a1.plot(t, d["roll_deg"], label="roll", alpha=0.7)
    a1.set(ylabel="[deg]", title="Heading, pitch and roll")
    a2.plot(t, d["heading_error_deg"], label="heading − reference")
    a2.set(xlabel="time [s]", ylabel="error [deg]")
    _grid(a1, a2)
    paths.append(_save(fig, out / "heading.png"))

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    a1.plot(t, d["k_true_depth_N"], color="k", lw=0.8, label="true lumped disturbance")
    a1.plot(t, d["k_hat_depth_N"], color="tab:blue", label="observer estimate")
    a1.set(ylabel="heave [N]", title="Disturbance observer (channel terms)")
    a2.plot(t, d["k_true_heading_Nm"], color="k", lw=0.8, label="true lumped disturbance")
    a2.plot(t, d["k_hat_heading_Nm"], color="tab:blue", label="observer estimate")
    a2.set(xlabel="time [s]", ylabel="yaw [N·m]")
    _grid(a1, a2)
    paths.append(_save(fig, out / "observer.png"))

    fig, axes = plt.subplots(4, 1, figsize=(9, 8), sharex=True)
    fwd, rev = thrust_limits
    for i, ax in enumerate(axes, start=1):
        ax.plot(t, d[f"thrust_cmd_{i}_N"], lw=0.8, label="command")
        ax.plot(t, d[f"thrust_{i}_N"], lw=0.8, label="actual")
        sat = d[f"sat_{i}"] > 0.5
        if sat.any():
            ax.plot(t[sat], d[f"thrust_cmd_{i}_N"][sat], "r.", ms=2, label="saturated")
        ax.axhline(fwd, color="r", lw=0.5, ls="--")
        ax.axhline(-rev, color="r", lw=0.5, ls="--")
        ax.set(ylabel=f"T{i} [N]")
    axes[0].set_title("Thrusters (limits dashed)")
    axes[-1].set_xlabel("time [s]")
    _grid(*axes)
    paths.append(_save(fig, out / "thrusters.png"))

    fig, (a1, a2, a3) = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    peak = max(float(np.max(np.abs(d[f"joint_torque_{i}_Nm"]))) for i in range(1, 5))
    for i in range(1, 5):
        (line,) = a1.plot(t, d[f"joint_{i}_deg"], label=f"joint {i}")
        a1.plot(t, d[f"joint_target_{i}_deg"], ":", color=line.get_color())
        (line,) = a2.plot(t, d[f"joint_torque_{i}_Nm"], label=f"joint {i}")
        if effort_limits[i - 1] < 3.0 * peak:  # draw the limits only where they are in scale
            a2.axhline(effort_limits[i - 1], color=line.get_color(), lw=0.5, ls="--")
            a2.axhline(-effort_limits[i - 1], color=line.get_color(), lw=0.5, ls="--")
    for name in ("K", "M", "N"):
        a3.plot(t, d[f"coupling_{name}_Nm"], label=f"{name} (arm on vehicle)")
    a1.set(ylabel="angle [deg]", title="Manipulator: joint angles (targets dotted)")
    limits = ", ".join(f"{x:g}" for x in effort_limits)
    a2.set(
        ylabel="torque [N·m]",
        title=f"Joint torques (effort limits ±{limits} N·m, dashed when in scale)",
    )
    a3.set(xlabel="time [s]", ylabel="moment [N·m]", title="Coupling moment on the vehicle")
    _grid(a1, a2, a3)
    paths.append(_save(fig, out / "arm.png"))
    return paths


def compare_figures(runs: Mapping[str, Run], out: Path) -> list[Path]:
    """Overlays of depth, heading and observer traces, one colour per controller."""
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for key, unit, title, name in (
        ("depth_error_m", 100.0, "depth error [cm]", "compare_depth.png"),
        ("heading_error_deg", 1.0, "heading error [deg]", "compare_heading.png"),
    ):
        fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
        base = key.split("_error")[0]
        first = next(iter(runs.values()))
        ref = f"{base}_ref_m" if base == "depth" else f"{base}_ref_deg"
        a1.plot(first["t_s"], first[ref], "k:", label="reference")
        for ctrl, d in runs.items():
            col = f"{base}_m" if base == "depth" else f"{base}_deg"
            a1.plot(d["t_s"], d[col], color=COLORS.get(ctrl), label=LABELS.get(ctrl, ctrl))
            a2.plot(
                d["t_s"],
                d[key] * unit,
                color=COLORS.get(ctrl),
                label=LABELS.get(ctrl, ctrl),
                lw=0.8,
            )
        if base == "depth":
            a1.invert_yaxis()
        a1.set(ylabel=base, title=f"{base.capitalize()}: controllers on the same disturbance")
        a2.set(xlabel="time [s]", ylabel=title)
        _grid(a1, a2)
        paths.append(_save(fig, out / name))
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for ctrl, d in runs.items():
        c = COLORS.get(ctrl)
        a1.plot(d["t_s"], d["k_hat_depth_N"], color=c, label=f"k̂ {LABELS.get(ctrl, ctrl)}")
        a2.plot(d["t_s"], d["k_hat_heading_Nm"], color=c, label=f"k̂ {LABELS.get(ctrl, ctrl)}")
    first = runs.get("ndo-asmc", next(iter(runs.values())))
    a1.plot(first["t_s"], first["k_true_depth_N"], "k", lw=0.6, alpha=0.6, label="true")
    a2.plot(first["t_s"], first["k_true_heading_Nm"], "k", lw=0.6, alpha=0.6, label="true")
    a1.set(ylabel="heave [N]", title="Observer estimates against the true lumped disturbance")
    a2.set(xlabel="time [s]", ylabel="yaw [N·m]")
    _grid(a1, a2)
    paths.append(_save(fig, out / "compare_observer.png"))
    return paths
