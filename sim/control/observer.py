"""The one nonlinear disturbance observer (NDO), paper eq (28)-(31), docs/model.md §2.

For a chain whose last state obeys ẋₙ = F(x) + b τ + K, with the other derivatives ẋ₁..ẋₙ₋₁
known from kinematics:

    K̂ = m + Σ fᵢ xᵢ,        ṁ = −[Σ_{i<n} fᵢ ẋᵢ + fₙ (F + b τ + K̂)]

so that dK̂/dt = fₙ (K − K̂): the estimate converges with time constant 1/fₙ (erratum 7).

Bound (this project; the paper's (28)-(31) have none): `project` keeps K̂ in [−K̄, K̄] by moving
m, the projection of dK̂/dt for a scalar. A hover channel takes K̄ = |b| τ_max, the largest
acceleration it can command (as J̄ for Ĵ, smc.py): an estimate beyond it buys no more thrust, the
channel is saturated by it either way, but once the push ends it must first decay back through
the excess, ln(K̂/K̄)/fₙ seconds at full thrust against nothing (1.4 s for a 30 N·m yaw kick on a
5 N·m channel), and the adaptive gain Ĵ learns that error and keeps it for 1/λ-long seconds.
Within the bound the estimate is the paper's exactly.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from sim.control.ops import FLOAT_OPS, Ops


class DisturbanceObserver:
    """NDO for the last state of a strict-feedback chain; floats or numpy arrays."""

    def __init__(self, f: Sequence[float], m0: Any = 0.0) -> None:
        if len(f) < 1 or any(fi <= 0 for fi in f):
            raise ValueError(f"observer gains must be positive, got {list(f)}")
        self.f = tuple(float(fi) for fi in f)
        self.m: Any = m0

    def _p(self, x: Sequence[Any]) -> Any:
        total: Any = 0.0
        for fi, xi in zip(self.f, x, strict=True):
            total = total + fi * xi
        return total

    def estimate(self, x: Sequence[Any]) -> Any:
        """K̂ = m + p(x), in the channel's acceleration unit (e.g. rad/s² or m/s²)."""
        return self.m + self._p(x)

    def reset_to(self, x: Sequence[Any], k_hat: Any = 0.0) -> None:
        """Choose m so that the estimate equals k_hat at state x (K̂(0) = 0 by default)."""
        self.m = k_hat - self._p(x)

    def advance(
        self,
        x: Sequence[Any],
        xdot_known: Sequence[Any],
        F: Any,
        b: float,
        tau: Any,
        dt: float,
        k_hat: Any = None,
    ) -> None:
        """Advance m by one step (explicit Euler) with the applied control τ; `k_hat` is
        `estimate(x)` if the caller has it already (saves recomputing it)."""
        if k_hat is None:
            k_hat = self.m + self._p(x)
        mdot: Any = self.f[-1] * (F + b * tau + k_hat)
        for fi, xdi in zip(self.f[:-1], xdot_known, strict=True):
            mdot = mdot + fi * xdi
        self.m = self.m - dt * mdot

    def project(self, x: Sequence[Any], bound: float, ops: Ops = FLOAT_OPS) -> None:
        """Move m so that the estimate at state x lies in [−bound, bound] (unchanged inside)."""
        k_hat = self.estimate(x)
        self.m = self.m + (ops.clip(k_hat, -bound, bound) - k_hat)
