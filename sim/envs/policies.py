"""The paper's three controllers as policies of `HoverEnv`: `Pid(env)`, `Asmc(env)`,
`NdoAsmc(env)`, callables observation → action.

Each holds the project's one `ChannelController` (sim/control/channel.py) per channel, built
with the env's design model, gains and limits (`HoverEnv.channel_controllers`), and feeds it
the observation's entries, which are exactly that controller's arguments inside the
simulation (`HoverController.observe`). The τ it returns is normalised by the channel limit;
the env multiplies back, (τ/τ_max)·τ_max, which is τ to within one rounding (≤ 1 ulp), so an
episode's metrics equal `uvms run`'s to ~1e-9 (tests/test_gym_env.py), not bit for bit.

A policy restarts its controllers when it sees t = 0 (a new episode) or on `reset()`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sim.envs.hover import OBS_NAMES, HoverEnv

_I = {name: i for i, name in enumerate(OBS_NAMES)}
_DEPTH = [_I[n] for n in ("depth_hat_m", "depth_rate_hat_mps")]
_DREF = [_I[n] for n in ("depth_ref_m", "depth_ref_rate_mps", "depth_ref_acc_mps2")]
_HEAD = [_I[n] for n in ("heading_meas_rad", "yaw_rate_meas_rps")]
_HREF = [_I[n] for n in ("heading_ref_rad", "heading_ref_rate_rps", "heading_ref_acc_rps2")]


class ChannelPolicy:
    """Depth and heading laws of one `mode` (sim.control.channel.MODES) acting on `env`'s
    observation; `env` a `HoverEnv` (or a wrapper of one) with ``action="channels"``."""

    mode = "ndo-asmc"

    def __init__(self, env: Any) -> None:
        base = env.unwrapped
        if not isinstance(base, HoverEnv) or base.action_kind != "channels":
            raise ValueError("a channel policy needs a HoverEnv with action='channels'")
        self.env = base
        self._ctrl: tuple[Any, Any] | None = None

    def reset(self) -> None:
        self._ctrl = None

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float64)
        if self._ctrl is None or obs[_I["t_s"]] == 0.0:
            self._ctrl = self.env.channel_controllers(self.mode)
        depth, heading = self._ctrl
        dt = self.env.control_dt
        tz, tn = self.env.channel_limits
        z, zd = (float(obs[i]) for i in _DEPTH)
        psi, r = (float(obs[i]) for i in _HEAD)
        tau_z = depth.update(
            z, zd, tuple(float(obs[i]) for i in _DREF), float(obs[_I["depth_drift_mps2"]]),
            dt, float(obs[_I["depth_applied_N"]]),
        )  # fmt: skip
        tau_n = heading.update(
            psi, r, tuple(float(obs[i]) for i in _HREF), float(obs[_I["heading_drift_rps2"]]),
            dt, float(obs[_I["heading_applied_Nm"]]),
        )  # fmt: skip
        return np.array([tau_z / tz, tau_n / tn], dtype=np.float64)


class Pid(ChannelPolicy):
    """PID by pole placement on both channels."""

    mode = "pid"


class Asmc(ChannelPolicy):
    """Adaptive sliding mode control without the observer."""

    mode = "asmc"


class NdoAsmc(ChannelPolicy):
    """ASMC with the nonlinear disturbance observer (the paper's controller)."""

    mode = "ndo-asmc"


BASELINES: dict[str, type[ChannelPolicy]] = {"pid": Pid, "asmc": Asmc, "ndo-asmc": NdoAsmc}
