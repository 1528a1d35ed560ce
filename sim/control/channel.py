"""Hover channels (docs/model.md §6): depth (heave) and heading (yaw), each a second-order
chain ẋ₁ = x₂, ẋ₂ = F(x) + bτ + K, with PID, ASMC or NDO-ASMC switchable while running.

    S₁ = x₁ − r_d (wrapped for heading),  α₁ = −k₁S₁ + ṙ_d,  S₂ = x₂ − α₁,
    α̇₁ = −k₁(x₂ − ṙ_d) + r̈_d,  then the shared ASMC core on S₂ and the shared NDO.

The channel supplies F and b from the model it was designed on and sees only measured or
estimated states. Switching is bumpless: the incoming controller is initialised from the state
so that its first output equals the last applied τ.

The states are floats, or numpy arrays with one element per run (``ops``, sim/control/ops.py:
B runs of one scenario in lockstep, sim/uvms/lockstep.py); mode and start-up are per
controller, the same for all its elements.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from sim.control.observer import DisturbanceObserver
from sim.control.ops import FLOAT_OPS, Ops
from sim.control.pid import PID, PIDGains
from sim.control.smc import AdaptiveSlidingMode, SlidingModeGains

wrap_angle = FLOAT_OPS.wrap  # re-exported: the hover controller and the simulation import it

MODES = ("pid", "asmc", "ndo-asmc")
POLICY_MODE = "policy"
"""A compare plant flown by a loaded policy (sim/envs/pilot.py, the console's fourth controller):
a plant's mode, not a channel law (`ChannelController` refuses it)."""
PLANT_MODES = (*MODES, POLICY_MODE)
"""Every plant compare mode can fly: the channel laws, then the policy."""
CHANNELS = ("depth", "heading")
"""The hover channels a controller runs on (the telemetry's signals are sim/uvms/signals.py)."""
DEFAULT_MODE = "ndo-asmc"  # the paper's controller: what a scenario runs unless it says
INTEGRATION_BAND = math.pi / 2
"""rad: an angular channel's integrators (σ's ∫φ, Ĵ, PID's ∫e) hold while |wrap(e)| exceeds
this, so they never integrate across the ±π wrap (smc.py, "Angles")."""


@dataclass(frozen=True)
class ChannelModel:
    """What a channel controller knows of its plant: the control effectiveness b (1/kg for
    heave, 1/(kg·m²) for yaw) and whether x₁ is an angle. F(x) is computed by the caller from
    the measured states each step (it may need more than x₁, x₂, e.g. roll and pitch)."""

    name: str
    b: float
    angular: bool = False


@dataclass(frozen=True)
class ChannelGains:
    k1: float
    smc: SlidingModeGains
    f1: float
    f2: float
    pid: PIDGains


@dataclass
class ChannelOutput:
    """One control step's internals, for telemetry."""

    tau: float = 0.0
    error: float = 0.0
    sigma: float = 0.0
    s2: float = 0.0
    j_hat: float = 0.0
    k_hat: float = 0.0
    saturated: bool = False
    extras: dict[str, float] = field(default_factory=dict)


class ChannelController:
    """One hover channel with the three controllers; one ASMC core, one observer, one PID."""

    def __init__(
        self,
        model: ChannelModel,
        gains: ChannelGains,
        tau_max: float,
        mode: str = "ndo-asmc",
        ops: Ops = FLOAT_OPS,
    ) -> None:
        if mode not in MODES:
            raise ValueError(f"unknown controller {mode!r}; choose one of {', '.join(MODES)}")
        self.model = model
        self.gains = gains
        self.tau_max = tau_max
        self.mode = mode
        self.ops = ops
        self.core = AdaptiveSlidingMode(gains.smc, tau_max, ops)
        self.observer = DisturbanceObserver((gains.f1, gains.f2))
        self.pid = PID(gains.pid, tau_max, ops)
        self.tau_prev = 0.0
        self._x1_unwrapped: float | None = None
        self._x1_last = 0.0
        self._xu_last = 0.0  # last x₁ in the observer's (unwrapped) coordinate
        self._x2_last = 0.0
        self._F_last = 0.0
        self._started = False
        self.out = ChannelOutput()

    def _unwrap(self, x1: float) -> float:
        """Continuous x₁ for the observer's p(x) (heading must not jump by 2π)."""
        if not self.model.angular:
            return x1
        if self._x1_unwrapped is None:
            self._x1_unwrapped = x1
        else:
            self._x1_unwrapped = self._x1_unwrapped + self.ops.wrap(x1 - self._x1_last)
        self._x1_last = x1
        return self._x1_unwrapped

    def _errors(self, x1: float, x2: float, rd: float, rd1: float) -> tuple[float, float]:
        e = x1 - rd
        if self.model.angular:
            e = self.ops.wrap(e)
        return e, x2 - rd1

    def set_mode(
        self, mode: str, x1: float, x2: float, ref: tuple[float, float, float], F: float
    ) -> None:
        """Switch controller while running, bumpless from the last applied τ."""
        if mode not in MODES:
            raise ValueError(f"unknown controller {mode!r}; choose one of {', '.join(MODES)}")
        if mode == self.mode:
            return
        self.mode = mode
        if self._started:
            self._initialise(x1, x2, ref, F)

    def _initialise(self, x1: float, x2: float, ref: tuple[float, float, float], F: float) -> None:
        """Make the active controller's first output equal τ_prev (the observer keeps running)."""
        rd, rd1, rd2 = ref
        e, e_dot = self._errors(x1, x2, rd, rd1)
        g, m = self.gains, self.model
        self.pid.reset_bumpless(-e, -e_dot, self.tau_prev)
        # ASMC: σ's integral to zero, Ĵ from the inverse of (44) so that it reproduces the last τ
        k_used = (
            self.observer.estimate((self._unwrap_peek(x1), x2)) if self.mode == "ndo-asmc" else 0.0
        )
        alpha1_dot = -g.k1 * e_dot + rd2
        s2 = x2 - (-g.k1 * e + rd1)
        j_hat = self.core.j_hat_for(self.tau_prev, s2, F, m.b, alpha1_dot, k_used)
        self.core.reset(integral=0.0, j_hat=j_hat)

    def set_gains(self, gains: ChannelGains, tau_max: float) -> None:
        """New gains while running; the integrator states σ-integral, Ĵ and m are kept."""
        self.gains = gains
        self.tau_max = tau_max
        self.core.gains = gains.smc
        self.core.tau_max = tau_max
        self.pid.gains = gains.pid
        self.pid.tau_max = tau_max
        if gains.f1 != self.observer.f[0] or gains.f2 != self.observer.f[1]:
            x = (self._xu_last, self._x2_last)
            k_hat = self.observer.estimate(x)
            self.observer.f = (gains.f1, gains.f2)
            self.observer.reset_to(x, k_hat)

    def _unwrap_peek(self, x1: float) -> float:
        if not self.model.angular or self._x1_unwrapped is None:
            return x1
        return self._x1_unwrapped + self.ops.wrap(x1 - self._x1_last)

    def update(
        self,
        x1: float,
        x2: float,
        ref: tuple[float, float, float],
        F: float,
        dt: float,
        tau_applied: float | None = None,
    ) -> float:
        """τ for this control step (held until the next); advances the active controller.

        x₁, x₂: measured/estimated states; ref = (r_d, ṙ_d, r̈_d); F: the channel model's drift
        at the measured state; `tau_applied`: the force (N) or moment (N·m) the actuators
        actually delivered over the last control period, as far as the controller can know it
        (after allocation, thruster saturation and the thruster lag model); None: the last τ
        this channel returned. The observer integrates over the last period with it, so a
        saturated or lagging actuator is not mistaken for a disturbance. Returns the saturated
        τ (N or N·m)."""
        e, e_dot, k_hat, hold = self._observe(x1, x2, ref, F, dt, tau_applied)
        _, rd1, rd2 = ref
        m = self.model
        g, out = self.gains, self.out
        if self.mode == "pid":
            tau = self.pid.update(-e, -e_dot, dt, hold=hold)
            out.sigma = out.s2 = 0.0
        else:
            alpha1 = -g.k1 * e + rd1
            alpha1_dot = -g.k1 * e_dot + rd2
            s2 = x2 - alpha1
            k_used = k_hat if self.mode == "ndo-asmc" else 0.0
            tau = self.core.update(s2, F, m.b, alpha1_dot, k_used, dt, hold)
            out.sigma, out.s2 = self.core.sigma, s2
        return self._output(tau, e, k_hat)

    def external(
        self,
        x1: float,
        x2: float,
        ref: tuple[float, float, float],
        F: float,
        dt: float,
        tau_applied: float | None,
        tau: float,
    ) -> float:
        """A control step whose τ comes from outside (a learned policy, sim/envs): the observer
        runs as in `update` (its K̂ stays what the channel would estimate), the laws do not;
        τ is clipped to ±τ_max and returned."""
        e, _, k_hat, _ = self._observe(x1, x2, ref, F, dt, tau_applied)
        tau = self.ops.clip(self.ops.value(tau), -self.tau_max, self.tau_max)
        self.out.sigma = self.out.s2 = 0.0
        return self._output(tau, e, k_hat)

    def _observe(
        self,
        x1: float,
        x2: float,
        ref: tuple[float, float, float],
        F: float,
        dt: float,
        tau_applied: float | None,
    ) -> tuple[float, float, float, bool]:
        """The observer's step and the errors: (e, ė, K̂, hold the integrators)."""
        xu = self._unwrap(x1)
        if not self._started:
            self._started = True
            self.observer.reset_to((xu, x2), 0.0)
            self._initialise(x1, x2, ref, F)
        else:
            # the observer's Euler step over the last period, from the state at its start
            applied = self.tau_prev if tau_applied is None else tau_applied
            x_prev = (self._xu_last, self._x2_last)
            self.observer.advance(x_prev, (self._x2_last,), self._F_last, self.model.b, applied, dt)
            # K̂ within the channel's authority K̄ = |b| τ_max (observer.py, "Bound")
            self.observer.project((xu, x2), abs(self.model.b) * self.tau_max, self.ops)
        self._xu_last, self._x2_last, self._F_last = xu, x2, F
        rd, rd1, _ = ref
        e, e_dot = self._errors(x1, x2, rd, rd1)
        # integrators held far off heading, where the error can wrap (smc.py, "Angles")
        hold = abs(e) > INTEGRATION_BAND if self.model.angular else False
        return e, e_dot, self.observer.estimate((xu, x2)), hold

    def _output(self, tau: float, e: float, k_hat: float) -> float:
        out = self.out
        out.tau, out.error, out.j_hat, out.k_hat = tau, e, self.core.j_hat, k_hat
        out.saturated = abs(tau) >= self.tau_max
        self.tau_prev = tau
        return tau
