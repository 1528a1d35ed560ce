"""PID for one hover channel: the paper's "traditional method" baseline.

τ = k_p e + k_i ∫e dt + k_d ė with e = r_d − x₁, ė = ṙ_d − x₂ (derivative on the measured rate,
not a differentiated error, so a setpoint step gives no derivative kick), plus anti-windup by
conditional integration while the output is saturated.

Tuning rule (`pole_placement_gains`): on the channel's linear model ẍ = −d ẋ + b τ the PID gives
the characteristic polynomial s³ + (d + b k_d)s² + b k_p s + b k_i; placing all three poles at
s = −ω, with ω the sliding-mode loops' bandwidth k₁, gives the same closed-loop bandwidth.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PIDGains:
    kp: float
    ki: float
    kd: float


def pole_placement_gains(b: float, d: float, omega: float) -> PIDGains:
    """Gains putting the three closed-loop poles of ẍ = −dẋ + bτ at −ω (rad/s)."""
    if b <= 0 or omega <= 0:
        raise ValueError("b and omega must be positive")
    return PIDGains(kp=3.0 * omega**2 / b, ki=omega**3 / b, kd=(3.0 * omega - d) / b)


class PID:
    """Saturated PID with conditional-integration anti-windup and bumpless start."""

    def __init__(self, gains: PIDGains, tau_max: float) -> None:
        self.gains = gains
        self.tau_max = tau_max
        self.integral = 0.0

    def reset_bumpless(
        self, e: float, e_dot: float, tau_prev: float, feedforward: float = 0.0
    ) -> None:
        """Choose the integral so the first output equals `tau_prev` (controller switches)."""
        g = self.gains
        if g.ki > 0:
            self.integral = (tau_prev - feedforward - g.kp * e - g.kd * e_dot) / g.ki

    def update(
        self, e: float, e_dot: float, dt: float, feedforward: float = 0.0, hold: bool = False
    ) -> float:
        """Saturated τ; `hold`: no integration this step (an angular channel far off its
        setpoint, smc.py "Angles")."""
        g = self.gains
        tau = feedforward + g.kp * e + g.ki * self.integral + g.kd * e_dot
        sat = max(-self.tau_max, min(self.tau_max, tau))
        if not hold and (sat == tau or (tau > self.tau_max) != (e > 0)):
            self.integral += e * dt
        return sat
