"""The design model: what the hover controllers, the PID tuning, the heave Kalman filter and the
surge feed-forward know of the vehicle, derived once from the assembled UVMS.

Inertia: the plant's own total mass matrix (Pinocchio CRBA of vehicle + arm at the scenario's
initial joint angles, plus the added mass M_A and the arm links' added inertia, all at the
scenario's water density), base 6×6 block with the joints held by their servo. A channel's input
gain is the acceleration one unit of its force produces with the other body DOFs free,
b_i = (M₆⁻¹)_ii, and its effective mass or inertia is 1/b_i (kg for heave, kg m² for yaw):
33.9 kg and 2.95 kg m² in sea water with the arm stowed, against the hull table's m − Z_ẇ =
33.3 kg and I_zz − N_ṙ = 2.7 kg m² (the arm's mass and added inertia, and the body's CG offset).

Damping and hydrostatics: the vehicle's tables (Z_w, Z_w|w|, N_r, N_r|r|, X_u, X_u|u|) and
buoyancy scaled by ρ/ρ_ref exactly as the plant scales them.

What the plant has and this model leaves out (model error the observer and Ĵ must absorb): the
arm links' drag, the frame's lift moments, the Coriolis/centrifugal and added-mass coupling
between DOFs, the free surface, currents, and the change of M with the arm's pose. A deliberate
error on top, for robustness studies, is the scenario's `control.model_error` (`ModelError`):
each design value is the plant's times (1 + error).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim.uvms.plant import UVMSPlant


@dataclass(frozen=True)
class ModelError:
    """Relative errors of the design model against the plant (0: exact), dimensionless."""

    heave_mass: float = 0.0
    yaw_inertia: float = 0.0
    damping: float = 0.0
    buoyancy: float = 0.0


@dataclass(frozen=True)
class DesignModel:
    """Channel models from the assembled UVMS (SI, Fossen's signs: damping coefficients < 0)."""

    m_eff: float  # kg, 1/b of heave
    i_eff: float  # kg m², 1/b of yaw
    Z_w: float  # N s/m
    Z_ww: float  # N s²/m²
    N_r: float  # N m s/rad
    N_rr: float  # N m s²/rad²
    X_u: float  # N s/m
    X_uu: float  # N s²/m²
    weight: float  # N, W of the whole UVMS
    buoyancy: float  # N, B of the whole UVMS at the plant's density
    rho: float  # kg/m³

    @property
    def net_weight(self) -> float:
        """W − B, N (negative: positively buoyant)."""
        return self.weight - self.buoyancy

    @classmethod
    def from_plant(
        cls, plant: UVMSPlant, q: np.ndarray | None = None, error: ModelError | None = None
    ) -> DesignModel:
        """Derive the model from `plant` at configuration q (default: its current state, hull
        submerged), then apply `error`."""
        e = error if error is not None else ModelError()
        q = np.array(plant.q if q is None else q, dtype=float)
        q[2] = max(q[2], plant.hull_height)  # design for the submerged hull
        M6 = plant.mass_matrix(q)[:6, :6]
        b = np.diag(np.linalg.inv(M6))
        p = plant.params
        s = plant.rho_scale * (1.0 + e.damping)
        lin, quad = p.vehicle.linear_damping, p.vehicle.quadratic_damping
        return cls(
            m_eff=float(1.0 / b[2]) * (1.0 + e.heave_mass),
            i_eff=float(1.0 / b[5]) * (1.0 + e.yaw_inertia),
            Z_w=lin.Z_w * s,
            Z_ww=quad.Z_ww * s,
            N_r=lin.N_r * s,
            N_rr=quad.N_rr * s,
            X_u=lin.X_u * s,
            X_uu=quad.X_uu * s,
            weight=p.weight,
            buoyancy=p.vehicle.buoyancy * plant.rho_scale * (1.0 + e.buoyancy),
            rho=plant.rho,
        )
