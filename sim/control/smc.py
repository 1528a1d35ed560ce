"""The one adaptive sliding mode controller (ASMC / NDO-ASMC core), NOTES.md sections 3-4.

It acts on the last channel of a strict-feedback chain, ẋₙ = F(x) + b τ + K, through the last
error surface S = xₙ − αₙ₋₁ supplied by the caller (S₃ in the reduced depth model, S₂ in the
hover depth and heading channels):

    σ  = S + ∫ (m₁|S|^a + m₂|S|^b) sat(S, Δ) dt                                   (41)
    τ  = −(1/b) [F + Ĵ + K̂ − α̇ + (m₁|S|^a + m₂|S|^b) sat(S, Δ) + (η+γ) sat(σ, Δσ)]  (44)
    dĴ/dt = λ σ                                                                    (42)

K̂ is the observer's estimate (zero with the observer off: plain ASMC, erratum 4). The switching
gain the paper calls δ is η here (erratum 5); sgn is replaced by sat (erratum 6).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from sim.control.ops import FLOAT_OPS, Ops


@dataclass(frozen=True)
class SlidingModeGains:
    """Gains of (41)-(44). Units follow the channel: S in the channel's rate unit."""

    m1: float = 2.1
    m2: float = 2.1
    a: float = 0.6
    b: float = 1.2
    lam: float = 0.1
    eta_plus_gamma: float = 0.3
    Delta: float = 0.05
    Delta_sigma: float = 0.05


def sat(s: Any, width: float, ops: Ops = FLOAT_OPS) -> Any:
    """Boundary-layer saturation (40): s/Δ inside |s| ≤ Δ, sign(s) outside."""
    return ops.clip(s / width, -1.0, 1.0)


def signed_power(s: Any, gains: SlidingModeGains, ops: Ops = FLOAT_OPS) -> Any:
    """Reaching term φ(S) = (m₁|S|^a + m₂|S|^b) sat(S, Δ); zero at S = 0, continuous."""
    mag = abs(s)
    return (gains.m1 * mag**gains.a + gains.m2 * mag**gains.b) * sat(s, gains.Delta, ops)


class AdaptiveSlidingMode:
    """ASMC core: integral sliding variable σ, adaptive gain Ĵ, control law (44).

    `update` computes τ at the current step from the integrator states, then advances those
    states by one control period (explicit Euler, once per control step). States are plain
    floats or numpy arrays (one element per scenario) depending on `ops`.
    """

    def __init__(
        self,
        gains: SlidingModeGains,
        tau_max: float,
        ops: Ops = FLOAT_OPS,
        integral0: Any = 0.0,
        j_hat0: Any = 0.0,
    ) -> None:
        self.gains = gains
        self.tau_max = tau_max
        self.ops = ops
        self.integral: Any = integral0
        self.j_hat: Any = j_hat0
        self.sigma: Any = 0.0
        self.tau_unsat: Any = 0.0

    def reset(self, integral: Any = 0.0, j_hat: Any = 0.0) -> None:
        """Set the integral term of σ and the adaptive gain Ĵ (bumpless starts use this)."""
        self.integral = integral
        self.j_hat = j_hat

    def update(self, S: Any, F: Any, b: float, alpha_dot: Any, k_hat: Any, dt: float) -> Any:
        """Return the saturated control τ (44) and advance σ's integral and Ĵ by dt."""
        g = self.gains
        phi = signed_power(S, g, self.ops)
        sigma = S + self.integral
        switching = g.eta_plus_gamma * sat(sigma, g.Delta_sigma, self.ops)
        tau = -(F + self.j_hat + k_hat - alpha_dot + phi + switching) / b
        self.sigma = sigma
        self.tau_unsat = tau
        self.integral = self.integral + dt * phi
        self.j_hat = self.j_hat + dt * g.lam * sigma
        return self.ops.clip(tau, -self.tau_max, self.tau_max)

    def lyapunov(self, J: Any, k_tilde: Any) -> Any:
        """V₃ = σ²/2 + K̃²/2 + (J − Ĵ)²/(2λ), eq (45); J is the residual Ĵ should learn."""
        j_tilde = J - self.j_hat
        return 0.5 * self.sigma**2 + 0.5 * k_tilde**2 + j_tilde**2 / (2.0 * self.gains.lam)
