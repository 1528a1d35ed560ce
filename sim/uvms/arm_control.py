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

One float core and one float reference per joint (the `Ops` trick's float side): numpy's
per-call overhead dominates 4-element arrays, and four float loops cost a quarter as much as
one loop over arrays (~10 µs against ~40 µs a servo tick, 250 times a second). B runs in
lockstep (sim/uvms/lockstep.py) run the same `law` once on (4, B) arrays.

Two rates: the model terms (h, g_B, M_jj: Pinocchio calls) are refreshed at the vehicle
control rate, the sliding-mode loop runs at the servo rate (250 Hz by default). A joint of
0.02 kg·m² cannot be held stiffly against the drag of 1.5 m/s surge by a 100 Hz loop; arm
servos run at a few hundred Hz to kHz for that reason.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pinocchio as pin

from sim.control.reference import ShapedReference
from sim.control.smc import AdaptiveSlidingMode
from sim.state import Stateful
from sim.uvms import arm_kernel
from sim.uvms.config import ArmSection


class ArmController(Stateful):
    """Tracks joint targets (rad) within velocity and effort limits; outputs joint torques.
    Its state (`snapshot()`/`restore()`): all but the Pinocchio models and their data."""

    STRUCTURE = frozenset({"model", "data", "bmodel", "bdata", "compiled"})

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
        self._limits = [float(x) for x in self.effort_limit]
        self.k = section.k
        self.dt = dt
        gains = section.smc_gains()
        self.cores = [AdaptiveSlidingMode(gains, tau_max=math.inf) for _ in range(4)]
        self.refs = [
            ShapedReference(float(q), velocity_limit, section.prefilter_omega, dt)
            for q in np.asarray(q0, dtype=float)
        ]
        self._zero_a = np.zeros(model.nv)
        self.bias = np.zeros(4)
        self.inertia = np.ones(4)
        self.torque = np.zeros(4)
        self.S = np.zeros(4)
        self.compiled: tuple | None = None
        """arm_kernel.model_arrays(self) for the compiled model terms, or None (Pinocchio)."""

    @property
    def target(self) -> np.ndarray:
        """The joints' targets (rad)."""
        return np.array([r.target for r in self.refs])

    def set_target(self, joints: np.ndarray) -> None:
        for r, q in zip(self.refs, np.asarray(joints, dtype=float).tolist(), strict=True):
            r.target = q

    def update_model(self, q: np.ndarray, v: np.ndarray) -> None:
        """Refresh h(q, v) − g_B(q) and the joints' inertia (at the vehicle control rate): with
        `compiled` set (the fast path), arm_kernel.py's `model_terms` (the same quantities on
        chain.py, ~1e-15 from Pinocchio's), else Pinocchio's calls."""
        if self.compiled is not None:
            bias, inertia = np.empty(4), np.empty(4)
            arm_kernel.model_terms(*self.compiled, q, v, bias, inertia)
            self.bias, self.inertia = bias, inertia
            return
        h = pin.rnea(self.model, self.data, q, v, self._zero_a)[6:]
        g_b = pin.computeGeneralizedGravity(self.bmodel, self.bdata, q)[6:]
        self.bias = h - g_b
        M = pin.crba(self.model, self.data, q)
        self.inertia = np.diagonal(M)[6:].copy()

    def update(self, q_joints: np.ndarray, v_joints: np.ndarray) -> np.ndarray:
        """Joint torques (N·m) for the measured joint angles (4,) and rates (4,)."""
        torque, S_all = self.torque, self.S
        for j, (q, v, bias, inertia, lim) in enumerate(
            zip(
                q_joints.tolist(), v_joints.tolist(), self.bias.tolist(),
                self.inertia.tolist(), self._limits, strict=True,
            )
        ):  # fmt: skip
            torque[j], S_all[j] = self.law(self.refs[j], self.cores[j], q, v, bias, inertia, lim)
        return self.torque

    def law(
        self, ref: ShapedReference, core: AdaptiveSlidingMode, q: Any, v: Any, bias: Any,
        inertia: Any, lim: Any,
    ) -> tuple[Any, Any]:  # fmt: skip
        """One servo tick of joints with angles q (rad), rates v (rad/s), model terms bias
        (N·m) and inertia (kg·m²), effort limits lim (N·m), on their reference and core:
        (torque N·m, S). Floats for one joint (`update`), or arrays of all joints of B runs in
        lockstep, (4, B) (sim/uvms/lockstep.py), with the reference and core on arrays."""
        k = self.k
        qd, qd1, qd2, _ = ref.outputs()
        e = q - qd
        alpha_dot = qd2 - k * (v - qd1)
        S = v - qd1 + k * e
        a = core.update(S, 0.0, 1.0, alpha_dot, 0.0, self.dt)
        tau = bias + inertia * a
        ref.advance()
        return core.ops.clip(tau, -lim, lim), S
