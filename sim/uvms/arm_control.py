"""Joint-space back-stepping adaptive sliding mode controller of the arm (paper section 5).

Targets are followed through a rate limiter at the joints' velocity limit and a third-order
prefilter (the same `ShapedReference` as the hover channels, vectorised over the joints), which
gives q_d, q̇_d, q̈_d. Back-stepping in joint space:

    e = q − q_d,  α = q̇_d − k e,  S = q̇ − α,  α̇ = q̈_d − k (q̇ − q̇_d)

The shared ASMC core closes the loop per joint in acceleration space (b = 1, F = 0):
a = α̇ − Ĵ − φ(S) − (η+γ) sat(σ), dĴ/dt = λσ, and the model turns it into torques,

    τ = h(q, v) − g_B(q) + diag(M_jj(q)) a,

with h = RNEA(q, v, 0) (Coriolis/centrifugal coupling with the vehicle's measured rotation,
and gravity), g_B the links' buoyancy and M_jj the joints' own inertia. What the design model
leaves out (off-diagonal inertia, the vehicle's acceleration, link drag and added mass) is what
Ĵ and the switching term absorb. Torques are clipped to the effort limits.

Two rates: the model terms (h, g_B, M_jj: Pinocchio calls) are refreshed at the vehicle
control rate, the sliding-mode loop runs at the servo rate (250 Hz by default). A joint of
0.02 kg·m² cannot be held stiffly against the drag of 1.5 m/s surge by a 100 Hz loop; arm
servos run at a few hundred Hz to kHz for that reason.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from sim.control.ops import ARRAY_OPS
from sim.control.reference import ShapedReference
from sim.control.smc import AdaptiveSlidingMode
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
        gains = section.smc_gains()
        self.core = AdaptiveSlidingMode(
            gains, tau_max=np.inf, ops=ARRAY_OPS, integral0=np.zeros(4), j_hat0=np.zeros(4)
        )
        self.ref = ShapedReference(
            np.array(q0, dtype=float), velocity_limit, section.prefilter_omega, dt, ARRAY_OPS
        )
        self._zero_a = np.zeros(model.nv)
        self.bias = np.zeros(4)
        self.inertia = np.ones(4)
        self.torque = np.zeros(4)
        self.S = np.zeros(4)

    @property
    def target(self) -> np.ndarray:
        return self.ref.target

    def set_target(self, joints: np.ndarray) -> None:
        self.ref.target = np.asarray(joints, dtype=float).copy()

    def update_model(self, q: np.ndarray, v: np.ndarray) -> None:
        """Refresh h(q, v) − g_B(q) and the joints' inertia (at the vehicle control rate)."""
        h = pin.rnea(self.model, self.data, q, v, self._zero_a)[6:]
        g_b = pin.computeGeneralizedGravity(self.bmodel, self.bdata, q)[6:]
        self.bias = h - g_b
        M = pin.crba(self.model, self.data, q)
        self.inertia = np.diagonal(M)[6:].copy()

    def update(self, q_joints: np.ndarray, v_joints: np.ndarray) -> np.ndarray:
        """Joint torques (N·m) for the measured joint angles (4,) and rates (4,)."""
        qd, qd1, qd2, _ = self.ref.outputs()
        e = q_joints - qd
        alpha_dot = qd2 - self.k * (v_joints - qd1)
        S = v_joints - qd1 + self.k * e
        a = self.core.update(S, 0.0, 1.0, alpha_dot, 0.0, self.dt)
        np.clip(
            self.bias + self.inertia * a, -self.effort_limit, self.effort_limit, out=self.torque
        )
        self.S = S
        self.ref.advance()
        return self.torque
