"""Reference shaping (docs/model.md §5, docs/errata.md 10): a rate-limited ramp into a
third-order critically damped prefilter ω³/(s+ω)³, which yields a feasible reference and its
first three derivatives analytically (no numerical differentiation) for the backstepping terms
α̇₁, α̈₁.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.linalg import expm

from sim.control.ops import FLOAT_OPS, Ops


def _zoh_prefilter(omega: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation of the prefilter (x = [r_d, ṙ_d, r̈_d])."""
    a = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-(omega**3), -3.0 * omega**2, -3.0 * omega]])
    b = np.array([0.0, 0.0, omega**3])
    aug = np.zeros((4, 4))
    aug[:3, :3] = a * dt
    aug[:3, 3] = b * dt
    e = expm(aug)
    return e[:3, :3], e[:3, 3]


class ShapedReference:
    """Rate limiter (|ṙ| ≤ rate) followed by a third-order critically damped prefilter.

    `target` may change at any time (operator setpoints); the output stays smooth. Works on
    floats or numpy arrays (one element per scenario).
    """

    def __init__(
        self, initial: Any, rate: float, omega: float, dt: float, ops: Ops = FLOAT_OPS
    ) -> None:
        if rate <= 0 or omega <= 0 or dt <= 0:
            raise ValueError("rate, omega and dt must be positive")
        self.rate = rate
        self.omega = omega
        self.dt = dt
        self.ops = ops
        ad, bd = _zoh_prefilter(omega, dt)
        self._ad = [[float(v) for v in row] for row in ad]
        self._bd = [float(v) for v in bd]
        self.reset(initial)

    def reset(self, value: Any) -> None:
        """Rest at `value`: ramp and prefilter states equal it, derivatives zero."""
        self.ramp = value
        self.target = value
        self.x0: Any = value
        self.x1: Any = 0.0 * value
        self.x2: Any = 0.0 * value

    @property
    def jerk(self) -> Any:
        """Third derivative r⃛_d of the prefilter output."""
        w = self.omega
        return w**3 * (self.ramp - self.x0) - 3.0 * w**2 * self.x1 - 3.0 * w * self.x2

    def outputs(self) -> tuple[Any, Any, Any, Any]:
        """(r_d, ṙ_d, r̈_d, r⃛_d) at the current step."""
        return self.x0, self.x1, self.x2, self.jerk

    def advance(self) -> None:
        """Move the ramp toward the target and the prefilter by one step."""
        step = self.rate * self.dt
        self.ramp = self.ramp + self.ops.clip(self.target - self.ramp, -step, step)
        (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = self._ad
        b0, b1, b2 = self._bd
        x0, x1, x2, r = self.x0, self.x1, self.x2, self.ramp
        self.x0 = a00 * x0 + a01 * x1 + a02 * x2 + b0 * r
        self.x1 = a10 * x0 + a11 * x1 + a12 * x2 + b1 * r
        self.x2 = a20 * x0 + a21 * x1 + a22 * x2 + b2 * r
