"""Reduced vertical-plane model of the UVMS at constant surge speed, paper eq (21)-(23).

States x₁ = z (depth, m, NED), x₂ = θ (pitch, rad, nose-up positive), x₃ = q (pitch rate,
rad/s); input τ = pitch moment (N·m); disturbance k (N·m), K = k/(I_yy − M_q̇):

    ẋ₁ = −u sin x₂,   ẋ₂ = x₃,   ẋ₃ = M₁x₃ + M₂x₃|x₃| + M₃ cos x₂ + M₄ sin x₂ + M₅τ + K
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

from sim.control.ops import FLOAT_OPS, Ops


@dataclass(frozen=True)
class ReducedModel:
    """Physical coefficients of (21); M₁..M₅ of (23) are derived (docs/errata.md 11).

    u: surge speed, m/s. Iyy: pitch inertia, kg·m². M_qdot: pitch added mass, kg·m² (Fossen
    sign: negative). M_uq: speed-dependent pitch damping, N·m·s/(m·rad). M_qq: quadratic pitch
    damping M_q|q|, N·m·s²/rad². x_G, z_G: centre of gravity relative to the centre of buoyancy,
    m (NED: z_G > 0 is below). W: weight, N.

    A field may be a float or a numpy array (one element per scenario of a batch); the derived
    terms are computed once per model, not once per step.
    """

    u: float
    Iyy: float
    M_qdot: float
    M_uq: float
    M_qq: float
    x_G: float
    z_G: float
    W: float

    @cached_property
    def inertia(self) -> float:
        """I_yy − M_q̇, kg·m²: rigid plus added pitch inertia."""
        return self.Iyy - self.M_qdot

    @cached_property
    def M1(self) -> float:
        return self.M_uq * self.u / self.inertia

    @cached_property
    def M2(self) -> float:
        return self.M_qq / self.inertia

    @cached_property
    def M3(self) -> float:
        return -self.x_G * self.W / self.inertia

    @cached_property
    def M4(self) -> float:
        return -self.z_G * self.W / self.inertia

    @cached_property
    def M5(self) -> float:
        """Control effectiveness 1/(I_yy − M_q̇), 1/(kg·m²): τ is a pitch moment."""
        return 1.0 / self.inertia

    def coefficients(self) -> tuple[float, float, float, float, float]:
        return self.M1, self.M2, self.M3, self.M4, self.M5


def pitch_drift(sin_theta: Any, cos_theta: Any, q: Any, c: tuple[Any, ...]) -> Any:
    """F(x) = M₁q + M₂q|q| + M₃cos θ + M₄ sin θ, rad/s², from sin θ and cos θ (the callers
    have them already: on a batch each is a transcendental pass over the array)."""
    m1, m2, m3, m4 = c[0], c[1], c[2], c[3]
    return m1 * q + m2 * q * abs(q) + m3 * cos_theta + m4 * sin_theta


def rk4_step(
    z: Any,
    theta: Any,
    q: Any,
    tau: Any,
    k_of_t: Any,
    t: float,
    dt: float,
    model: ReducedModel,
    ops: Ops = FLOAT_OPS,
) -> tuple[Any, Any, Any]:
    """One classical RK4 step of (22) with τ held and the disturbance moment k(t) in N·m.

    k is sampled at t, t + dt/2 (once: stages 2 and 3 share it) and t + dt; K = M₅k, rad/s²
    (M₅ = 1/(I_yy − M_q̇)).
    """
    c = model.coefficients()
    u, m5 = model.u, c[4]
    sin, cos = ops.sin, ops.cos
    m5_tau = m5 * tau  # M₅τ, rad/s²: held over the step

    def f(th: Any, qq: Any, K: Any) -> tuple[Any, Any, Any]:
        s_th = sin(th)
        return -u * s_th, qq, pitch_drift(s_th, cos(th), qq, c) + m5_tau + K

    h = 0.5 * dt
    K_h = k_of_t(t + h) * m5
    a1, b1, c1 = f(theta, q, k_of_t(t) * m5)
    a2, b2, c2 = f(theta + h * b1, q + h * c1, K_h)
    a3, b3, c3 = f(theta + h * b2, q + h * c2, K_h)
    a4, b4, c4 = f(theta + dt * b3, q + dt * c3, k_of_t(t + dt) * m5)
    s = dt / 6.0
    return (
        z + s * (a1 + 2.0 * a2 + 2.0 * a3 + a4),
        theta + s * (b1 + 2.0 * b2 + 2.0 * b3 + b4),
        q + s * (c1 + 2.0 * c2 + 2.0 * c3 + c4),
    )
