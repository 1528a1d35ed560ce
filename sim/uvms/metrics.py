"""Figures of merit of a full-plant run, computed from its recorded time series."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

# The paper's experimental figures (section 5) the pool scenarios are compared against: the
# systematic (mean) depth errors, and the error ranges ("remains in the range ± 0.05 m", "yaw
# angle error ±5° / ±2°"), which are the whole range of the error, its largest |value|.
PAPER_POOL = {
    "pool-depth": {
        "ndo-asmc": {"depth_error_mean_m": 0.007, "depth_error_max_abs_m": 0.05},
        "asmc": {"depth_error_mean_m": 0.033},
    },
    "pool-heading": {
        "ndo-asmc": {"heading_error_max_abs_deg": 2.0},
        "asmc": {"heading_error_max_abs_deg": 5.0},
    },
}

LIMIT_CYCLE_SATURATION = 0.05
"""A run with a thruster at its limit more than this share of the time is taken as limit
cycling (the report's limit-cycle check and the tuner's constraint)."""


def _stats(prefix: str, unit: str, err: np.ndarray) -> dict[str, float]:
    if not err.size:
        nan = math.nan
        return {f"{prefix}_{k}_{unit}": nan for k in ("mean", "rms", "max_abs", "band95")}
    return {
        f"{prefix}_mean_{unit}": float(np.mean(err)),
        f"{prefix}_rms_{unit}": float(np.sqrt(np.mean(err**2))),
        f"{prefix}_max_abs_{unit}": float(np.max(np.abs(err))),
        f"{prefix}_band95_{unit}": float(np.quantile(np.abs(err), 0.95)),
    }


def uvms_metrics(
    data: Mapping[str, np.ndarray], settle_time: float, effort_limits: list[float]
) -> dict[str, float | list[float]]:
    """Error statistics after `settle_time`, saturation, thrust variation, joint torques.

    band95: the half-width of the band around zero that holds 95 % of the samples.
    saturation_fraction: time share with a thruster at its limit (the allocator's);
    channel_saturation_fraction_depth/heading: time share with that channel's τ at its own
    τ_max (the channel clips before the allocator sees the demand).
    thrust_variation_N: mean |ΔT_cmd| between consecutive records, over thrusters; a limit
    cycle shows as a large value together with a high saturation fraction.
    """
    t = data["t_s"]
    after = t >= settle_time
    out: dict[str, float | list[float]] = {}
    out.update(_stats("depth_error", "m", data["depth_error_m"][after]))
    out.update(_stats("heading_error", "deg", data["heading_error_deg"][after]))
    sat = np.column_stack([data[f"sat_{i}"] for i in range(1, 5)])[after]
    out["saturation_fraction"] = float(np.mean(np.any(sat > 0.5, axis=1))) if sat.size else 0.0
    # the channels' own saturation (|τ| at the channel's limit, before allocation)
    for ch in ("depth", "heading"):
        out[f"channel_saturation_fraction_{ch}"] = (
            float(np.mean(data[f"chan_sat_{ch}"][after] > 0.5)) if after.any() else 0.0
        )
    cmd = np.column_stack([data[f"thrust_cmd_{i}_N"] for i in range(1, 5)])[after]
    out["thrust_variation_N"] = (
        float(np.mean(np.abs(np.diff(cmd, axis=0)))) if len(cmd) > 1 else 0.0
    )
    out["max_abs_pitch_deg"] = float(np.max(np.abs(data["pitch_deg"])))
    out["max_abs_roll_deg"] = float(np.max(np.abs(data["roll_deg"])))
    torques = [float(np.max(np.abs(data[f"joint_torque_{i}_Nm"]))) for i in range(1, 5)]
    out["max_abs_joint_torque_Nm"] = torques
    out["joint_torque_limit_fraction"] = [
        tq / lim for tq, lim in zip(torques, effort_limits, strict=True)
    ]
    for ch, unit in (("depth", "N"), ("heading", "Nm")):
        e = (data[f"k_hat_{ch}_{unit}"] - data[f"k_true_{ch}_{unit}"])[after]
        out[f"observer_rms_error_{ch}_{unit}"] = (
            float(np.sqrt(np.mean(e**2))) if e.size else math.nan
        )
        out[f"disturbance_rms_{ch}_{unit}"] = float(
            np.sqrt(np.mean(data[f"k_true_{ch}_{unit}"][after] ** 2))
        )
    return out
