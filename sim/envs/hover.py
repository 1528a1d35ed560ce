"""`uvms/Hover-v0`: the full-plant hover closed loop (`UVMSSimulation`) behind Gymnasium's `Env`.

The same plant, disturbances, sensors, heave filter, thruster lag and limits, alerts and metrics
as `uvms run` and the console; the policy takes the place of the depth and heading channel laws
(or of the allocator: ``action="thrusters"``). Roll hold, surge feed-forward, the arm servo and
the reference shaping stay the simulation's own.

One env step = one control tick: the policy sees what the channel laws see at that tick
(`HoverController.observe`), its action is held for ``action_every`` physics steps (default 10
of 1 kHz: 100 Hz), then the next tick's observation. Units SI, NED (depth positive down),
angles in rad; see OBS_NAMES and docs/gym.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from sim.angles import wrap_angle
from sim.control.channel import ChannelController
from sim.scenario import load_scenario, with_seed
from sim.uvms.config import UVMSScenario
from sim.uvms.metrics import uvms_metrics
from sim.uvms.simulation import RECORD_COLUMNS, UVMSSimulation

DEG = math.pi / 180.0

OBS_NAMES: tuple[str, ...] = (
    "depth_hat_m",  # x₁ of the depth law: the heave filter's depth, m
    "depth_rate_hat_mps",  # x₂: its depth rate ż, m/s
    "depth_ref_m",  # the shaped reference r_d, m
    "depth_ref_rate_mps",  # ṙ_d, m/s
    "depth_ref_acc_mps2",  # r̈_d, m/s²
    "depth_drift_mps2",  # F of the heave design model at the estimate, m/s²
    "depth_applied_N",  # heave force the thrusters delivered over the last period, N
    "heading_meas_rad",  # x₁ of the heading law: measured yaw, rad in (−π, π]
    "yaw_rate_meas_rps",  # x₂: gyro yaw rate, rad/s
    "heading_ref_rad",  # r_d wrapped, rad
    "heading_ref_rate_rps",  # ṙ_d, rad/s
    "heading_ref_acc_rps2",  # r̈_d, rad/s²
    "heading_drift_rps2",  # F of the yaw design model, rad/s²
    "heading_applied_Nm",  # yaw moment delivered over the last period, N m
    "roll_meas_rad",
    "pitch_meas_rad",
    "t_s",  # sim time, s (0 at reset)
)
"""The observation's entries (float64), in order; with ``observer=True`` followed by
OBSERVER_NAMES."""

OBSERVER_NAMES: tuple[str, ...] = ("k_hat_depth_mps2", "k_hat_heading_rps2")
"""The channels' disturbance observers' K̂ (NDO, observer.py) at the previous control tick
(the observer steps with the channel, after the observation is taken): m/s², rad/s²."""

ACTIONS = ("channels", "thrusters")


@dataclass(frozen=True)
class RewardWeights:
    """r = −(depth e_z² + heading e_ψ² + effort Σ aᵢ²) per env step; on termination also
    −(loss + n_left · r_limit).

    e_z: true depth − shaped reference (m), e_ψ: wrapped true heading − reference (deg), the
    `depth_error_m` / `heading_error_deg` the metrics are computed from; aᵢ the clipped,
    normalised action (the effort, in units of the channel or thruster limits). n_left: the
    env steps the episode had left; r_limit: one step's cost at the scenario's alert limits
    (depth and heading error at their `[alerts]` limits, every action at full scale). So losing
    control never costs less than holding at the limits to the end: without it, a reward that
    is negative at every step pays a policy to end its episode early (PPO learned exactly that,
    examples/train_sb3.py, 2026-12-21)."""

    depth: float = 100.0  # 1/m²: 0.1 m of error costs 1 per step
    heading: float = 0.04  # 1/deg²: 5° costs 1
    effort: float = 0.01  # per (unit action)²
    loss: float = 100.0  # once, when control is lost (an alert raised), beside the steps left


class HoverEnv(gym.Env):
    """Hold depth and heading on a UVMS scenario (`scenario`: a shipped name, a file or a
    `UVMSScenario`).

    action="channels": a ∈ [−1, 1]², τ_z = a₀ τ_max,z (N), τ_n = a₁ τ_max,n (N·m), the
    scenario's channel limits (`[control.depth|heading] tau_max`); "thrusters": a ∈ [−1, 1]⁴,
    Tᵢ = aᵢ T_fwd (aᵢ ≥ 0) or aᵢ T_rev (the thruster limits of sim/data/uvms.toml). Out-of-range
    actions are clipped, non-finite ones refused (ValueError, nothing stepped).

    Terminated when a loss-of-control alert is raised (the scenario's `[alerts]`, alerts.py:
    what the console shows and the tuner's constraint uses) or a state goes non-finite;
    truncated at the scenario's duration. `reset(seed=s)` runs the scenario with seed s (the
    disturbance and sensor-noise streams): the episode of `uvms run --seed s`.
    `record=True` keeps the scenario's record (RECORD_COLUMNS at `record_rate_hz`) so
    `episode_metrics()` gives `uvms run`'s metrics."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": []}

    def __init__(
        self,
        scenario: str | UVMSScenario = "pool-depth",
        action: str = "channels",
        action_every: int | None = None,
        observer: bool = False,
        weights: RewardWeights | None = None,
        terminate_on_loss: bool = True,
        record: bool = False,
    ) -> None:
        sc = load_scenario(scenario) if not isinstance(scenario, UVMSScenario) else scenario
        if not isinstance(sc, UVMSScenario):
            raise ValueError(f"scenario {sc.name!r} is not a full-plant (uvms) scenario")
        if action not in ACTIONS:
            raise ValueError(f"unknown action {action!r}; choose {' or '.join(ACTIONS)}")
        self.scenario = sc
        self.action_kind = action
        control_every = round(sc.simulation.rate_hz / sc.control.rate_hz)
        self.action_every = control_every if action_every is None else int(action_every)
        if self.action_every < 1 or self.action_every % control_every:
            raise ValueError(
                f"action_every must be a positive multiple of the control period "
                f"({control_every} physics steps), got {action_every}"
            )
        self.observer = bool(observer)
        self.weights = weights if weights is not None else RewardWeights()
        self.terminate_on_loss = bool(terminate_on_loss)
        self.record = bool(record)
        self.names = OBS_NAMES + (OBSERVER_NAMES if self.observer else ())
        n_act = 2 if action == "channels" else 4
        self.action_space = gym.spaces.Box(-1.0, 1.0, (n_act,), dtype=np.float64)
        self.observation_space = gym.spaces.Box(
            -np.inf, np.inf, (len(self.names),), dtype=np.float64
        )
        self.sim: UVMSSimulation | None = None
        simu = sc.simulation
        self._n_steps = simu.n_steps  # as simulate() counts
        """Physics steps of an episode (the scenario's duration)."""
        self._record_every = simu.record_every
        self._control_dt = (1.0 / simu.rate_hz) * control_every
        self.rows: list[list[float]] = []
        self._seeded = False
        self.seed_used: int | None = None

    # limits, from the simulation's own objects ------------------------------------------
    @property
    def channel_limits(self) -> tuple[float, float]:
        """(τ_max depth N, τ_max heading N·m): the scenario's channel limits."""
        c = self.scenario.control
        return c.depth.tau_max, c.heading.tau_max

    def channel_controllers(self, mode: str) -> tuple[ChannelController, ChannelController]:
        """Fresh depth and heading controllers in `mode` with this env's design model, gains
        and limits: the simulation's own `ChannelController` (policies.py acts with them)."""
        sim = self._require()
        d, h = sim.hover.depth, sim.hover.heading
        return (
            ChannelController(d.model, d.gains, d.tau_max, mode),
            ChannelController(h.model, h.gains, h.tau_max, mode),
        )

    @property
    def control_dt(self) -> float:
        """The channel laws' step, s (one control period, `UVMSSimulation.control_dt`)."""
        return self._control_dt

    def _require(self) -> UVMSSimulation:
        if self.sim is None:
            raise RuntimeError("call reset() first")
        return self.sim

    # gymnasium API -------------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """A new episode. `seed`: the scenario's seed for it; None: the next seed drawn from
        the env's generator (the scenario file's seed on an env never seeded)."""
        if seed is None and not self._seeded:
            seed = self.scenario.seed
        super().reset(seed=seed)
        self._seeded = True
        if seed is None:
            seed = int(self.np_random.integers(2**31 - 1))
        self.seed_used = int(seed)
        self.sim = sim = UVMSSimulation(with_seed(self.scenario, self.seed_used))
        self.rows = []
        sim.sense()
        return self._observation(), {"seed": self.seed_used}

    def clip(self, action: Any) -> np.ndarray:
        """The action as float64 in [−1, 1]; ValueError for a wrong shape or NaN/inf."""
        return self._clip(action)

    def _clip(self, action: Any) -> np.ndarray:
        a = np.asarray(action, dtype=np.float64)
        if a.shape != self.action_space.shape:
            raise ValueError(f"action must have shape {self.action_space.shape}, got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action must be finite (no NaN or inf), got {a.tolist()}")
        return np.clip(a, -1.0, 1.0)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        sim = self._require()
        if sim.k >= self._n_steps:
            raise RuntimeError("the episode has ended; call reset()")
        a = self._clip(action)
        self.apply(sim, a)
        self._advance(min(self.action_every, self._n_steps - sim.k))
        return self.outcome(sim, a)

    # one member's step, shared with the vector env (vector.py) ----------------------------
    def apply(self, sim: UVMSSimulation, a: np.ndarray) -> None:
        """The clipped action `a` as the second half of `sim`'s control tick."""
        sim.command(*sim.hover.normalised(self.action_kind, a))

    def loss_penalty(self, k: int) -> float:
        """What terminating at physics step k costs (RewardWeights): `loss` plus the env steps
        left, each at the cost of the scenario's alert limits with full-scale actions."""
        w, th = self.weights, self.scenario.alerts
        r_limit = (w.depth * th.depth_error_m**2 + w.heading * th.heading_error_deg**2
                   + w.effort * self.action_space.shape[0])  # fmt: skip
        n_left = max(0, -(-(self._n_steps - k) // self.action_every))
        return w.loss + n_left * r_limit

    def outcome(
        self, sim: UVMSSimulation, a: np.ndarray
    ) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """(observation, reward, terminated, truncated, info) of `sim` after a step with `a`."""
        obs = self.observation_of(sim)
        diverged = not (np.all(np.isfinite(obs)) and np.all(np.isfinite(sim.plant.q)))
        lost = bool(sim.monitor.active)
        terminated = diverged or (self.terminate_on_loss and lost)
        truncated = not terminated and sim.k >= self._n_steps
        w = self.weights
        e_z = float(sim.plant.q[2] - sim.hover.depth_ref.x0)
        e_psi = wrap_angle(float(sim.plant.rpy[2]) - sim.hover.heading_ref.x0) / DEG
        reward = -(w.depth * e_z**2 + w.heading * e_psi**2 + w.effort * float(a @ a))
        if terminated:
            reward -= self.loss_penalty(sim.k)
        if not math.isfinite(reward):
            reward = -self.loss_penalty(sim.k)
        info: dict[str, Any] = {"alerts": sim.monitor.active, "diverged": diverged, "t_s": sim.t}
        return np.nan_to_num(obs), float(reward), terminated, truncated, info

    def _advance(self, n: int) -> None:
        """n physics steps, keeping the record at its rate when asked; then the next tick's
        first half (unless the episode is over)."""
        sim = self.sim
        end = sim.k + n
        while sim.k < end:
            every = self._record_every
            chunk = min(every - sim.k % every, end - sim.k)
            sim.advance(chunk)
            if self.record and sim.k % every == 0:
                self.rows.append(sim.record_row())
        if sim.k < self._n_steps:
            sim.sense()

    def _observation(self) -> np.ndarray:
        return self.observation_of(self._require())

    def observation_of(self, sim: UVMSSimulation) -> np.ndarray:
        """The observation (`names`) of `sim` after its `sense()`."""
        d, h = sim.hover.inputs
        meas = sim.meas
        vals = [
            d.x1, d.x2, *d.ref, d.F, d.applied,
            h.x1, h.x2, *h.ref, h.F, h.applied,
            float(meas.rpy[0]), float(meas.rpy[1]), sim.t,
        ]  # fmt: skip
        if self.observer:
            vals += [sim.hover.depth.out.k_hat, sim.hover.heading.out.k_hat]
        return np.array(vals, dtype=np.float64)

    # the scenario's metrics ----------------------------------------------------------------
    def episode_record(self) -> dict[str, np.ndarray]:
        """The episode's record so far (`record=True`): RECORD_COLUMNS → arrays."""
        if not self.record:
            raise RuntimeError("episode_record needs HoverEnv(record=True)")
        table = np.array(self.rows, dtype=float).reshape(-1, len(RECORD_COLUMNS))
        return {name: table[:, i] for i, name in enumerate(RECORD_COLUMNS)}

    def episode_metrics(self) -> dict[str, Any]:
        """`uvms run`'s metrics (sim/uvms/metrics.py) of the episode so far."""
        sim = self._require()
        limits = list(sim.params.arm.effort_limit)
        return uvms_metrics(self.episode_record(), self.scenario.simulation.settle_time, limits)
