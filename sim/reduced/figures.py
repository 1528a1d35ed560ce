"""PNG figures equivalent to the paper's Figs 5-8 (matplotlib, Agg backend)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from sim.reduced.simulate import ReducedRun

STYLE = {"asmc": ("ASMC", "tab:orange", "--"), "ndo-asmc": ("NDO-ASMC", "tab:blue", "-")}


def _shade(ax: plt.Axes, run: ReducedRun) -> None:
    d = run.scenario.disturbance
    ax.axvspan(d.t_on, d.t_off, color="0.9", zorder=0, label="disturbance on")


def _save(fig: plt.Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def write_figures(runs: dict[str, ReducedRun], out: Path) -> list[Path]:
    """Write fig5..fig8 for the runs present ('asmc', 'ndo-asmc'); returns the paths."""
    out.mkdir(parents=True, exist_ok=True)
    any_run = next(iter(runs.values()))
    paths = []

    fig, ax = plt.subplots(figsize=(8, 4))
    _shade(ax, any_run)
    ax.plot(any_run["t_s"], any_run["k_Nm"], "k", lw=2, label="disturbance k")
    for name, run in runs.items():
        if run["k_hat_Nm"].any():
            label, color, ls = STYLE.get(name, (name, None, "-"))
            ax.plot(run["t_s"], run["k_hat_Nm"], color=color, ls=ls, label=f"estimate k̂ ({label})")
    ax.set(
        xlabel="time [s]", ylabel="pitch moment [N·m]", title="Fig 5: disturbance and NDO estimate"
    )
    ax.legend(loc="upper right")
    ax.grid(alpha=0.3)
    paths.append(_save(fig, out / "fig5_disturbance.png"))

    fig, ax = plt.subplots(figsize=(8, 4))
    _shade(ax, any_run)
    ax.plot(any_run["t_s"], any_run["z_ref_m"], "k:", lw=1.5, label="shaped reference z_d")
    for name, run in runs.items():
        label, color, ls = STYLE.get(name, (name, None, "-"))
        ax.plot(run["t_s"], run["z_m"], color=color, ls=ls, label=label)
    ax.invert_yaxis()
    ax.set(xlabel="time [s]", ylabel="depth z [m] (down)", title="Fig 6: depth")
    ax.legend(loc="lower right")
    ax.grid(alpha=0.3)
    paths.append(_save(fig, out / "fig6_depth.png"))

    fig, ax = plt.subplots(figsize=(8, 4))
    _shade(ax, any_run)
    for name, run in runs.items():
        label, color, ls = STYLE.get(name, (name, None, "-"))
        ax.plot(run["t_s"], run["z_m"] - run["z_ref_m"], color=color, ls=ls, label=label)
    ax.set(xlabel="time [s]", ylabel="z − z_d [m]", title="Fig 7: depth error")
    ax.legend(loc="upper right")
    ax.grid(alpha=0.3)
    paths.append(_save(fig, out / "fig7_depth_error.png"))

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for ax in (a1, a2):
        _shade(ax, any_run)
    for name, run in runs.items():
        label, color, ls = STYLE.get(name, (name, None, "-"))
        a1.plot(run["t_s"], np.degrees(run["theta_rad"]), color=color, ls=ls, label=label)
        a2.plot(run["t_s"], np.degrees(run["q_rad_s"]), color=color, ls=ls, label=label)
    a1.set(ylabel="pitch θ [deg]", title="Fig 8: trim angle and trim rate")
    a2.set(xlabel="time [s]", ylabel="pitch rate q [deg/s]")
    for ax in (a1, a2):
        ax.legend(loc="upper right")
        ax.grid(alpha=0.3)
    paths.append(_save(fig, out / "fig8_pitch.png"))
    return paths
