"""PID for one hover channel: the paper's "traditional method" baseline.

τ = k_p e + k_i ∫e dt + k_d ė with e = r_d − x₁, ė = ṙ_d − x₂ (derivative on the measured rate,
not a differentiated error, so a setpoint step gives no derivative kick), plus anti-windup by
conditional integration while the output is saturated.

Tuning rule (`pole_placement_gains`): on the channel's linear model ẍ = −d ẋ + b τ the PID gives
the characteristic polynomial s³ + (d + b k_d)s² + b k_p s + b k_i, placed at
(s + ω)(s² + 2ζωs + ω²): one real pole at −ω and a pair of damping ζ and natural frequency ω.
ζ = 1 (the default) puts all three at −ω; the scenario keys `pid_omega` and `pid_zeta` set
them (the tuner searches both, sim/tune/space.py).

What "equal bandwidth" means here (issue 24.7): ω = k₁ by default, the sliding-mode loops'
outer pole (on S₂ = 0 the error obeys ė = −k₁e). The sliding-mode loop has a second, inner loop
on S₂ whose gain depends on |S₂|: linearised, (η+γ)/Δσ = 1.5 rad/s at S₂ → 0 (φ(S)/S → 0 there)
up to φ(Δ)/Δ + (η+γ)/Δσ ≈ 5.5 + 1.5 rad/s at the boundary layer's edge (Δ = Δσ = 0.2, the
paper's m₁ = m₂ = 2.1, a = 0.6, b = 1.2). So PID's poles match the sliding-mode loops'
slowest linearised pole. That is a design match, not a measured one: on the linear depth channel
(a 1 cm start error, fixed reference) PID's error decays at a rate approaching ω (1.0, 1.25,
1.4 /s over 2-5, 4-8, 6-10 s), while ASMC and NDO-ASMC decay at about 0.8 /s over 2-5 s and then
hold 1-2 mm without an exponential tail (the adaptive terms inside the boundary layer), so their
small-error rate is not that pole's (issue 24.7, open). For errors near the boundary layer the
sliding-mode loops respond faster than PID. The scenario keys `pid_omega` and `pid_zeta` move
PID's poles (the tuning study compares the choices).

No buoyancy feed-forward, deliberately: the "traditional method" has no plant model. The only
constant term of the channel's F, the net weight (W − B) cos θ cos φ (−6.6 N in sea water), is
held by the integral, which builds it over the start transient (every controller starts
bumpless at τ = 0: the sliding-mode loops too, with Ĵ set to cancel F there, so they also learn
the buoyancy through Ĵ and σ; the scenarios' `settle_time` leaves that out of the metrics); it
changes with attitude only as cos θ cos φ (0.1 N at 10° of pitch), which the integral follows.
What PID does lack is the damping part of F, which its k_d replaces.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from sim.control.ops import FLOAT_OPS, Ops


@dataclass(frozen=True)
class PIDGains:
    kp: float
    ki: float
    kd: float


def pole_placement_gains(b: float, d: float, omega: float, zeta: float = 1.0) -> PIDGains:
    """Gains putting the closed-loop poles of ẍ = −dẋ + bτ at −ω and at the roots of
    s² + 2ζωs + ω² (ω rad/s, ζ dimensionless; ζ = 1: all three at −ω):
    s³ + (1 + 2ζ)ω s² + (1 + 2ζ)ω² s + ω³."""
    if b <= 0 or omega <= 0 or zeta <= 0:
        raise ValueError("b, omega and zeta must be positive")
    c = 1.0 + 2.0 * zeta
    return PIDGains(kp=c * omega**2 / b, ki=omega**3 / b, kd=(c * omega - d) / b)


class PID:
    """Saturated PID with conditional-integration anti-windup and bumpless start; floats or
    numpy arrays (one element per run) by `ops`."""

    def __init__(self, gains: PIDGains, tau_max: float, ops: Ops = FLOAT_OPS) -> None:
        self.gains = gains
        self.tau_max = tau_max
        self.ops = ops
        self.integral: Any = 0.0

    def reset_bumpless(self, e: Any, e_dot: Any, tau_prev: Any, feedforward: Any = 0.0) -> None:
        """Choose the integral so the first output equals `tau_prev` (controller switches)."""
        g = self.gains
        if g.ki > 0:
            self.integral = (tau_prev - feedforward - g.kp * e - g.kd * e_dot) / g.ki

    def update(
        self, e: Any, e_dot: Any, dt: float, feedforward: Any = 0.0, hold: Any = False
    ) -> Any:
        """Saturated τ; `hold` (bool or array): no integration this step (an angular channel
        far off its setpoint, smc.py "Angles")."""
        g, ops = self.gains, self.ops
        tau = feedforward + g.kp * e + g.ki * self.integral + g.kd * e_dot
        sat = ops.clip(tau, -self.tau_max, self.tau_max)
        integrate = ops.not_(hold) & ((sat == tau) | ((tau > self.tau_max) != (e > 0)))
        if ops is FLOAT_OPS:  # the single run: no addition of zero
            if integrate:
                self.integral += e * dt
        else:
            self.integral = self.integral + ops.where(integrate, e * dt, 0.0)
        return sat
