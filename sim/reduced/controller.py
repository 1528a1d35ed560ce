"""Backstepping depth controller of the reduced model, eq (33)-(37), closing with the shared
ASMC core (41)-(44) and, for NDO-ASMC, the shared observer (28)-(31).

    S₁ = z − z_d,   α₁ = k₁S₁ − ż_d/u,   S₂ = θ − α₁,   α₂ = −k₂S₂ + α̇₁ + uS₁,   S₃ = q − α₂

α̇₁, α̈₁ and α̇₂ are analytic in the states and ż_d … z⃛_d (docs/model.md §3).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from sim.control.observer import DisturbanceObserver
from sim.control.ops import FLOAT_OPS, Ops
from sim.control.smc import AdaptiveSlidingMode, SlidingModeGains
from sim.reduced.model import ReducedModel, pitch_drift


@dataclass(frozen=True)
class BacksteppingGains:
    """k₁ (1/s, depth surface) and k₂ (1/s, pitch surface) of (34) and (36)."""

    k1: float = 1.5
    k2: float = 2.0


class ReducedDepthController:
    """ASMC (observer off) or NDO-ASMC (observer on) on the reduced model; one code path."""

    def __init__(
        self,
        model: ReducedModel,
        backstepping: BacksteppingGains,
        smc: SlidingModeGains,
        observer_gains: tuple[float, float, float] | None,
        tau_max: float,
        ops: Ops = FLOAT_OPS,
    ) -> None:
        self.model = model
        self.bs = backstepping
        self.ops = ops
        self.core = AdaptiveSlidingMode(smc, tau_max, ops)
        self.observer = DisturbanceObserver(observer_gains) if observer_gains else None
        self._c = model.coefficients()
        self.k_hat: Any = 0.0
        self.S: tuple[Any, Any, Any] = (0.0, 0.0, 0.0)

    @property
    def uses_observer(self) -> bool:
        return self.observer is not None

    def start(self, z: Any, theta: Any, q: Any) -> None:
        """Initialise the observer so that K̂(0) = 0 at the initial state."""
        if self.observer is not None:
            self.observer.reset_to((z, theta, q), 0.0)

    def update(self, z: Any, theta: Any, q: Any, ref: tuple[Any, Any, Any, Any], dt: float) -> Any:
        """Return the saturated pitch moment τ (N·m) and advance the controller states by dt."""
        u, k1, k2 = self.model.u, self.bs.k1, self.bs.k2
        zd, zd1, zd2, zd3 = ref
        sin_t, cos_t = self.ops.sin(theta), self.ops.cos(theta)
        zdot = -u * sin_t

        s1 = z - zd
        s1_dot = zdot - zd1  # Ṡ₁
        alpha1 = k1 * s1 - zd1 / u
        alpha1_dot = k1 * s1_dot - zd2 / u
        alpha1_ddot = k1 * (-u * cos_t * q - zd2) - zd3 / u
        s2 = theta - alpha1
        alpha2 = -k2 * s2 + alpha1_dot + u * s1
        alpha2_dot = -k2 * (q - alpha1_dot) + alpha1_ddot + u * s1_dot
        s3 = q - alpha2
        self.S = (s1, s2, s3)

        F = pitch_drift(sin_t, cos_t, q, self._c)
        b = self._c[4]  # M₅
        x = (z, theta, q)
        k_hat = self.observer.estimate(x) if self.observer is not None else 0.0
        tau = self.core.update(s3, F, b, alpha2_dot, k_hat, dt)
        if self.observer is not None:
            self.observer.advance(x, (zdot, q), F, b, tau, dt, k_hat)
        self.k_hat = k_hat
        return tau
