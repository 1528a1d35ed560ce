"""PID for one hover channel: the paper's "traditional method" baseline.

τ = k_p e + k_i ∫e dt + k_d ė with e = r_d − x₁, ė = ṙ_d − x₂ (derivative on the measured rate,
not a differentiated error, so a setpoint step gives no derivative kick), plus anti-windup by
conditional integration while the output is saturated.

Tuning rule (`pole_placement_gains`): on the channel's linear model ẍ = −d ẋ + b τ the PID gives
the characteristic polynomial s³ + (d + b k_d)s² + b k_p s + b k_i, placed at
(s + ω)(s² + 2ζωs + ω²): one real pole at −ω and a pair of damping ζ and natural frequency ω.
ζ = 1 (the default) puts all three at −ω; the scenario keys `pid_omega` and `pid_zeta` set
them (the tuner searches both, sim/tune/space.py).

What "equal bandwidth" means here (issue 24.7; tests/test_pid_bandwidth.py holds each
statement): ω = k₁ by default, so PID's triple pole sits at the sliding-mode loops' outer pole
(on S₂ = 0 the error obeys ė = −k₁e) and, with the paper's gains, at their switching loop's rate
c = (η+γ)/Δσ = 1.5 rad/s (inside the boundary layer σ̇ = −cσ − J̃). It is not their slowest
mode. Linearised at the equilibrium on the channel's linear model (the code's own 100 Hz step,
differentiated), the sliding-mode loop has the poles −k₁, the roots of s² + cs + λ (the σ–Ĵ
pair: dĴ/dt = λσ), −1.43 and −0.070 /s, and 0 (σ's ∫φ: φ(S) = o(S), φ'(0) = 0). Its slowest
non-zero mode is the adaptive gain's, ≈ λ/c = λΔσ/(η+γ), twenty times below ω. Near the
boundary layer's edge the reaching term adds φ(Δ)/Δ ≈ 5.5 rad/s, so there the sliding-mode
loops respond faster than PID. So "equal bandwidth" is a design match of the fast poles, not
equal convergence. Measured on the linear depth channel (a 1 cm start error, fixed reference):
PID's error decays at a rate approaching ω (1.0, 1.25, 1.4 /s over 2-5, 4-8, 6-10 s: a triple
pole's (A + Bt + Ct²)e^(−ωt)). ASMC and NDO-ASMC decay at about 0.8 /s over 2-5 s and then hold
1-2 mm, for the following reason. The bumpless start (τ = 0 with S₂ = k₁e₀) sets
Ĵ = −φ(S₂) − cS₂, an error of the adaptive gain (the true residual is 0 there). σ then sits
near −Ĵ/c, and S₂ = σ − ∫φ. The error follows e ≈ S₂/k₁ = (σ − ∫φ)/k₁, so it stays at the
difference of two integrator states. Ĵ unwinds at the slow pole (0.070 /s measured and from
the gains) and ∫φ more slowly still, so the hold fades at ~0.04 /s: a 1.4 mm hold at 20 s,
0.3 mm at 60 s. Any disturbance Ĵ must learn leaves the same tail. The scenario keys
`pid_omega` and `pid_zeta` move PID's poles (the tuning study compares the choices).

No buoyancy feed-forward, deliberately: the "traditional method" has no plant model, and PID's
law never sees the channel's F (the sliding-mode law subtracts F/b, net weight included). The
only constant term of F, the net weight (W − B) cos θ cos φ (−6.6 N in sea water, −1.9 N in
the pool's fresh water), is held by the integral (k_i∫e supplies it: a test). It changes with
attitude only as cos θ cos φ (0.1 N at 10° of pitch), which the integral follows. Measured with
the feed-forward −(W − B) cos θ cos φ added to PID's output (and to its bumpless start) on
pool-depth, seeds 7, 1, 2, 3: settle time to ±1 cm 5.09, 5.10, 5.05, 5.02 s with and without;
RMS depth error after 20 s 25.96-32.36 mm against 25.98-32.39 mm; mean error equal to 0.001 mm.
On sea (seed 1, −6.6 N) the RMS was 50.25 mm with and 50.24 mm without. The feed-forward buys
nothing measurable: every controller starts bumpless at τ = 0, the feed-forward is then
cancelled by the integral's start value, and what is left is the 0.1 N attitude part.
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
