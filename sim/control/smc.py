"""The one adaptive sliding mode controller (ASMC / NDO-ASMC core), docs/model.md §4.

It acts on the last channel of a strict-feedback chain, ẋₙ = F(x) + b τ + K, through the last
error surface S = xₙ − αₙ₋₁ supplied by the caller (S₃ in the reduced depth model, S₂ in the
hover depth and heading channels):

    σ  = S + ∫ χ_I φ(S) dt,   φ(S) = (m₁|S|^a + m₂|S|^b) sat(S, Δ)                (41')
    τ  = −(1/b) [F + Ĵ + K̂ − α̇ + φ(S) + (η+γ) sat(σ, Δσ)]                         (44)
    dĴ/dt = Proj_[−J̄, J̄](λ χ_J σ)                                                 (42')

K̂ is the observer's estimate (zero with the observer off: plain ASMC, erratum 4). The switching
gain the paper calls δ is η here (erratum 5); sgn is replaced by sat (erratum 6).

Anti-windup, conditional integration (this project; the paper's (41) and (42) have χ = 1). The
actuator delivers τ_s = sat(τ, τ_max). While |τ| > τ_max, (44) no longer holds as an equality,
the closed loop is open at the actuator and σ̇ = Ṡ + φ(S) is not driven to zero: integrating
(41) and (42) then only stores a debt (a huge ∫φ and Ĵ) that (44) must repay after the
saturation ends, by overshooting the other way; with Ĵ and ∫φ two integrators in series this is
the ~20 s, ±1-2 m oscillation a 120 N heave kick used to cause. So each integrator stops while
its own increment would push τ further beyond the limit it is already over:

    χ_I = 0  if |τ| > τ_max and τ · (−φ/b) > 0,    else 1
    χ_J = 0  if |τ| > τ_max and τ · (−λσ/b) > 0,    else 1

(∂τ/∂∫φ and ∂τ/∂Ĵ are both −1/b). Increments that pull τ back inside always pass, so the
integrators unwind as soon as they can, and whenever τ is not saturated (41)-(44) are the
paper's exactly, so every result that never saturates is unchanged. Conditional integration
rather than back-calculation: it adds no tracking gain to choose and never changes an
unsaturated step.

Angles: a heading channel's S₂ = ė + k₁ wrap(e) jumps by ∓2πk₁ each time the error passes
±180°. In a spin the actuator cannot stop (a 30 N·m yaw kick against 5 N·m) each wrap flips the
sign of φ(S₂) and σ, (44) briefly leaves saturation or seems to "pull τ back", and ∫φ and Ĵ
take increments of one sign turn after turn that no unwinding repays; the loop then swings for
tens of seconds after the spin. So the heading channel holds both integrators (`hold`) while
|wrap(e)| > π/2: the integrators then only ever integrate a continuous S₂ (no wrap inside the
band), which is where they have something to learn (a residual near the setpoint), and no
increment is judged on an error that jumped. Inside the band (every run that is not pushed
more than 90° off heading) (41)-(44) are unchanged.

Projection: Ĵ stays in [−J̄, J̄] (the clip after each Euler step is the projection of (42') for
a scalar). J̄ defaults to |b| τ_max, the largest acceleration the channel can command at all:
an adaptive term beyond it asks for more than saturation can give and only winds up. A finite
bound keeps V₃ (45) bounded whenever the true residual |J| ≤ J̄ (the standard projection
argument: projection never increases |J − Ĵ|).

Bumpless starts use `j_hat_for`, the inverse of (44) for Ĵ, beside (44) here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from sim.control.ops import FLOAT_OPS, Ops


@dataclass(frozen=True)
class SlidingModeGains:
    """Gains of (41)-(44). Units follow the channel: S in the channel's rate unit. No
    defaults: the numbers are the scenario's (the paper's in sim/scenarios/*.toml; the hover
    channels' defaults in sim/uvms/config.py's SlidingModeSection)."""

    m1: float
    m2: float
    a: float
    b: float
    lam: float
    eta_plus_gamma: float
    Delta: float
    Delta_sigma: float


def sat(s: Any, width: float, ops: Ops = FLOAT_OPS) -> Any:
    """Boundary-layer saturation (40): s/Δ inside |s| ≤ Δ, sign(s) outside."""
    return ops.clip(s / width, -1.0, 1.0)


def signed_power(s: Any, gains: SlidingModeGains, ops: Ops = FLOAT_OPS) -> Any:
    """Reaching term φ(S) = (m₁|S|^a + m₂|S|^b) sat(S, Δ); zero at S = 0, continuous."""
    mag = abs(s)
    return (gains.m1 * ops.pow(mag, gains.a) + gains.m2 * ops.pow(mag, gains.b)) * sat(
        s, gains.Delta, ops
    )


class AdaptiveSlidingMode:
    """ASMC core: integral sliding variable σ, adaptive gain Ĵ, control law (44).

    `update` computes τ at the current step from the integrator states, then advances those
    states by one control period (explicit Euler, once per control step) with the
    conditional-integration anti-windup and the projection of Ĵ described in the module
    docstring. States are plain floats or numpy arrays (one element per scenario) depending on
    `ops`. `j_max` is J̄ (channel acceleration unit); None: |b| τ_max at each update.
    """

    def __init__(
        self,
        gains: SlidingModeGains,
        tau_max: float,
        ops: Ops = FLOAT_OPS,
        integral0: Any = 0.0,
        j_hat0: Any = 0.0,
        j_max: float | None = None,
    ) -> None:
        self.gains = gains
        self.tau_max = tau_max
        self.ops = ops
        self.j_max = j_max
        self.integral: Any = integral0
        self.j_hat: Any = j_hat0
        self.sigma: Any = 0.0
        self.tau_unsat: Any = 0.0
        self.saturated: Any = False

    def j_bound(self, b: float) -> float:
        """J̄, the half-width of Ĵ's interval (channel acceleration unit)."""
        return self.j_max if self.j_max is not None else abs(b) * self.tau_max

    def reset(self, integral: Any = 0.0, j_hat: Any = 0.0) -> None:
        """Set the integral term of σ and the adaptive gain Ĵ (bumpless starts use this)."""
        self.integral = integral
        self.j_hat = j_hat

    def j_hat_for(
        self, tau: Any, S: Any, F: Any, b: float, alpha_dot: Any, k_hat: Any, integral: Any = 0.0
    ) -> Any:
        """Inverse of (44) for Ĵ: the Ĵ with which (44) gives `tau` at this S, F, α̇, K̂ and σ's
        integral; projected onto [−J̄, J̄] (outside it the start cannot be exactly bumpless)."""
        g = self.gains
        phi = signed_power(S, g, self.ops)
        switching = g.eta_plus_gamma * sat(S + integral, g.Delta_sigma, self.ops)
        j = -b * tau - F - k_hat + alpha_dot - phi - switching
        jb = self.j_bound(b)
        return self.ops.clip(j, -jb, jb)

    def update(
        self, S: Any, F: Any, b: float, alpha_dot: Any, k_hat: Any, dt: float, hold: Any = False
    ) -> Any:
        """Return the saturated control τ (44) and advance σ's integral and Ĵ by dt; `hold`
        (bool or array): keep both integrators where they are this step (module docstring,
        "Angles")."""
        g, ops = self.gains, self.ops
        phi = signed_power(S, g, ops)
        sigma = S + self.integral
        switching = g.eta_plus_gamma * sat(sigma, g.Delta_sigma, ops)
        tau = -(F + self.j_hat + k_hat - alpha_dot + phi + switching) / b
        self.sigma = sigma
        self.tau_unsat = tau
        saturated = abs(tau) > self.tau_max
        self.saturated = saturated
        # conditional integration: no increment that pushes τ further past its limit
        d_int = dt * phi
        d_j = dt * g.lam * sigma
        self.integral = self.integral + ops.where(
            (saturated & (tau * d_int * b < 0)) | hold, 0.0, d_int
        )
        jb = self.j_bound(b)
        j_next = self.j_hat + ops.where((saturated & (tau * d_j * b < 0)) | hold, 0.0, d_j)
        self.j_hat = ops.clip(j_next, -jb, jb)
        return ops.clip(tau, -self.tau_max, self.tau_max)

    def lyapunov(self, J: Any, k_tilde: Any) -> Any:
        """V₃ = σ²/2 + K̃²/2 + (J − Ĵ)²/(2λ), eq (45); J is the residual Ĵ should learn."""
        j_tilde = J - self.j_hat
        return 0.5 * self.sigma**2 + 0.5 * k_tilde**2 + j_tilde**2 / (2.0 * self.gains.lam)
