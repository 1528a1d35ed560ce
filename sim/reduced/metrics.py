"""Figures of merit of a reduced run (the numbers behind the paper's Figs 5-8)."""

from __future__ import annotations

import math

import numpy as np

from sim.reduced.simulate import ReducedRun

MAX_PITCH_DEG = 35.0
"""Loss of control of the reduced model: |θ| beyond this, deg (the tuner's constraint; the 2 m/s
descent of docs/choices.md's reduced study needs 30°)."""

PAPER_TRIM_DEG = 5.0
"""The paper's Fig 8 claim: in the disturbance window the trim angle (deg) and the trim rate
(deg/s) stay within ±5."""

OBSERVER_TRACKING = 0.15
"""The paper's Fig 5 claim, "tracks within 2 s": the observer error 2 s after onset at most
this share of the disturbance's peak in the window (docs/choices.md, the reduced study: a step
is tracked to 13.5 % in 2 s at f₃ = 1)."""


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x**2))) if x.size else math.nan


def time_to_hold(
    t: np.ndarray, z: np.ndarray, target: float, band: float, until: float
) -> float | None:
    """First time from which |z − target| < band holds up to `until`, or None."""
    mask = t < until
    inside = np.abs(z[mask] - target) < band
    if not inside.size or not inside[-1]:
        return None
    outside = np.flatnonzero(~inside)
    first = 0 if outside.size == 0 else outside[-1] + 1
    return float(t[mask][first])


def reduced_metrics(run: ReducedRun) -> dict[str, float | None]:
    """Metrics of docs/specification.md: errors are depth minus the shaped reference."""
    sc = run.scenario
    t, z, zr = run["t_s"], run["z_m"], run["z_ref_m"]
    err = z - zr
    t_on, t_off = sc.disturbance.t_on, sc.disturbance.t_off
    window = (t >= t_on) & (t <= t_off)
    last10 = t >= sc.simulation.duration - 10.0
    k, k_hat = run["k_Nm"], run["k_hat_Nm"]
    i_probe = int(np.searchsorted(t, t_on + 2.0 - 1e-9))
    target = sc.reference.target
    return {
        "max_abs_depth_error_window_m": float(np.max(np.abs(err[window]))),
        "rms_depth_error_window_m": _rms(err[window]),
        "rms_depth_error_last10s_m": _rms(err[last10]),
        "max_abs_depth_error_m": float(np.max(np.abs(err))),
        "overshoot_m": float(max(0.0, np.max(z) - target)),
        "overshoot_before_disturbance_m": float(max(0.0, np.max(z[t < t_on]) - target)),
        "time_to_hold_s": time_to_hold(t, z, target, sc.metrics.hold_band, t_on),
        "max_abs_pitch_deg": float(np.degrees(np.max(np.abs(run["theta_rad"])))),
        "max_abs_pitch_window_deg": float(np.degrees(np.max(np.abs(run["theta_rad"][window])))),
        "max_abs_pitch_rate_deg_s": float(np.degrees(np.max(np.abs(run["q_rad_s"])))),
        "max_abs_pitch_rate_window_deg_s": float(
            np.degrees(np.max(np.abs(run["q_rad_s"][window])))
        ),
        "max_abs_tau_Nm": float(np.max(np.abs(run["tau_Nm"]))),
        "observer_error_2s_after_onset_Nm": float(abs(k[i_probe] - k_hat[i_probe])),
        "disturbance_2s_after_onset_Nm": float(k[i_probe]),
        "disturbance_peak_window_Nm": float(np.max(np.abs(k[window]))),
        "observer_rms_error_window_Nm": _rms((k - k_hat)[window]),
    }


def paper_claims(metrics: dict[str, dict[str, float | None]]) -> dict[str, bool]:
    """The paper's section-4 claims on one seed (docs/specification.md), as the paper states them; a
    claim whose metrics are missing (a campaign that keeps only some) is left out."""
    a, n = metrics["asmc"], metrics["ndo-asmc"]
    window = (a, n)
    checks = {
        "ndo_window_error_at_most_third_of_asmc": lambda: (
            n["max_abs_depth_error_window_m"] <= a["max_abs_depth_error_window_m"] / 3.0
        ),
        "observer_tracks_within_2s": lambda: (
            n["observer_error_2s_after_onset_Nm"]
            <= OBSERVER_TRACKING * n["disturbance_peak_window_Nm"]
        ),
        "both_hold_30m_before_disturbance": lambda: all(
            m["time_to_hold_s"] is not None for m in window
        ),
        "asmc_overshoots": lambda: a["overshoot_before_disturbance_m"] > 0.0,
        "trim_angle_within_5_deg_in_window": lambda: all(
            m["max_abs_pitch_window_deg"] <= PAPER_TRIM_DEG for m in window
        ),
        "trim_rate_within_5_deg_s_in_window": lambda: all(
            m["max_abs_pitch_rate_window_deg_s"] <= PAPER_TRIM_DEG for m in window
        ),
    }
    out: dict[str, bool] = {}
    for name, check in checks.items():
        try:
            out[name] = bool(check())
        except (KeyError, TypeError):  # a metric filtered away or None
            continue
    return out
