"""Joint-space back-stepping adaptive sliding mode controller of the arm (paper section 5).

Targets are followed through a rate limiter at the joints' velocity limit and a third-order
prefilter (the same `ShapedReference` as the hover channels, vectorised over the joints), which
gives q_d, q̇_d, q̈_d. Back-stepping in joint space:

    e = q − q_d,  α = q̇_d − k e,  S = q̇ − α,  α̇ = q̈_d − k (q̇ − q̇_d)

The shared ASMC core closes the loop in acceleration space (b = 1, F = 0):
a_cmd = α̇ − Ĵ − φ(S) − (η+γ) sat(σ), dĴ/dt = λσ, and the model turns it into torques:
τ = RNEA(q, v, [0, a_cmd]) − g_B(q), i.e. M(q) a_cmd plus the Coriolis/centrifugal coupling with
the vehicle's measured rotation, gravity, and minus the links' buoyancy. What the design model
leaves out (the vehicle's acceleration, link drag and added mass, thruster reactions) is what
Ĵ and the switching term absorb. Torques are clipped to the joints' effort limits.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from sim.control.ops import ARRAY_OPS
from sim.control.reference import ShapedReference
from sim.control.smc import AdaptiveSlidingMode, SlidingModeGains
from sim.uvms.config import ArmSection


class ArmController:
    """Tracks joint targets (rad) within velocity and effort limits; outputs joint torques."""

    def __init__(
        self,
        model: pin.Model,
        buoyancy_model: pin.Model,
        effort_limit: np.ndarray,
        velocity_limit: float,
        section: ArmSection,
        dt: float,
        q0: np.ndarray,
    ) -> None:
        self.model = model
        self.data = model.createData()
        self.bmodel = buoyancy_model
        self.bdata = buoyancy_model.createData()
        self.effort_limit = np.asarray(effort_limit, dtype=float)
        self.k = section.k
        self.dt = dt
        gains = SlidingModeGains(
            section.m1,
            section.m2,
            section.a,
            section.b,
            section.lam,
            section.eta_plus_gamma,
            section.Delta,
            section.Delta_sigma,
        )
        self.core = AdaptiveSlidingMode(
            gains, tau_max=np.inf, ops=ARRAY_OPS, integral0=np.zeros(4), j_hat0=np.zeros(4)
        )
        self.ref = ShapedReference(
            np.array(q0, dtype=float), velocity_limit, section.prefilter_omega, dt, ARRAY_OPS
        )
        self._a = np.zeros(model.nv)
        self.torque = np.zeros(4)
        self.S = np.zeros(4)

    @property
    def target(self) -> np.ndarray:
        return self.ref.target

    def set_target(self, joints: np.ndarray) -> None:
        self.ref.target = np.asarray(joints, dtype=float).copy()

    def update(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Joint torques (N·m) for the measured configuration q (11,) and velocity v (10,)."""
        qd, qd1, qd2, _ = self.ref.outputs()
        qj, vj = q[7:], v[6:]
        e = qj - qd
        alpha = qd1 - self.k * e
        alpha_dot = qd2 - self.k * (vj - qd1)
        S = vj - alpha
        a_cmd = self.core.update(S, 0.0, 1.0, alpha_dot, 0.0, self.dt)
        a = self._a
        a[6:] = a_cmd
        tau = pin.rnea(self.model, self.data, q, v, a)[6:]
        tau = tau - pin.computeGeneralizedGravity(self.bmodel, self.bdata, q)[6:]
        np.clip(tau, -self.effort_limit, self.effort_limit, out=self.torque)
        self.S = S
        self.ref.advance()
        return self.torque
