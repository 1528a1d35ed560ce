"""Typed parameters of the reference UVMS, loaded from ``sim/data/uvms.toml``.

Every section of the TOML file has a pydantic v2 model with ``extra="forbid"``, so a misspelt
key is an error, and :func:`load_params` reports errors naming the file and the offending key.

Conventions: SI units, NED earth frame, body frame x forward, y starboard, z down, origin at the
centre of buoyancy (CB) of the vehicle body. Hydrodynamic coefficients use Fossen's (SNAME)
names and signs: added-mass derivatives X_udot.. N_rdot and damping derivatives X_u.. N_rr are
negative numbers; the added-mass matrix is M_A = -diag(X_udot, ..., N_rdot).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from sim.schema import read_toml

DEFAULT_PARAMS_PATH = Path(__file__).resolve().parent.parent / "data" / "uvms.toml"
"""The shipped reference parameters (``sim/data/uvms.toml``)."""

Vec3 = tuple[float, float, float]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Environment(_Strict):
    """Ambient constants."""

    g: float = Field(gt=0, description="gravitational acceleration, m/s^2")
    rho_water: float = Field(gt=0, description="water density, kg/m^3 (sea 1025, pool 1000)")


class AddedMass(_Strict):
    """Added-mass derivatives (Fossen), kg for X_udot, Y_vdot, Z_wdot; kg m^2 for K_pdot,
    M_qdot, N_rdot. Negative by convention; M_A = -diag(...)."""

    X_udot: float = Field(le=0)
    Y_vdot: float = Field(le=0)
    Z_wdot: float = Field(le=0)
    K_pdot: float = Field(le=0)
    M_qdot: float = Field(le=0)
    N_rdot: float = Field(le=0)

    def as_array(self) -> np.ndarray:
        """[X_udot, Y_vdot, Z_wdot, K_pdot, M_qdot, N_rdot] (negative numbers)."""
        return np.array(
            [self.X_udot, self.Y_vdot, self.Z_wdot, self.K_pdot, self.M_qdot, self.N_rdot]
        )

    def matrix(self) -> np.ndarray:
        """M_A = -diag(X_udot, Y_vdot, Z_wdot, K_pdot, M_qdot, N_rdot), 6x6, positive definite."""
        return np.diag(-self.as_array())


class LinearDamping(_Strict):
    """Linear damping derivatives (Fossen), N s/m for X_u, Y_v, Z_w; N m s/rad for K_p, M_q,
    N_r. Negative by convention; the damping force is diag(...) nu_r."""

    X_u: float = Field(le=0)
    Y_v: float = Field(le=0)
    Z_w: float = Field(le=0)
    K_p: float = Field(le=0)
    M_q: float = Field(le=0)
    N_r: float = Field(le=0)

    def as_array(self) -> np.ndarray:
        """[X_u, Y_v, Z_w, K_p, M_q, N_r] (negative numbers)."""
        return np.array([self.X_u, self.Y_v, self.Z_w, self.K_p, self.M_q, self.N_r])


class QuadraticDamping(_Strict):
    """Quadratic damping derivatives (Fossen), N s^2/m^2 for X_uu, Y_vv, Z_ww; N m s^2/rad^2
    for K_pp, M_qq, N_rr. Negative; the damping force is diag(...) |nu_r| nu_r."""

    X_uu: float = Field(le=0)
    Y_vv: float = Field(le=0)
    Z_ww: float = Field(le=0)
    K_pp: float = Field(le=0)
    M_qq: float = Field(le=0)
    N_rr: float = Field(le=0)

    def as_array(self) -> np.ndarray:
        """[X_uu, Y_vv, Z_ww, K_pp, M_qq, N_rr] (negative numbers)."""
        return np.array([self.X_uu, self.Y_vv, self.Z_ww, self.K_pp, self.M_qq, self.N_rr])


class Lift(_Strict):
    """Viscous cross-flow lift moments of the open frame, N m s²/m²: M = M_uw u w, N = N_uv u v
    (paper eq (20) carries the M_uw u w term). Zero unless the file gives them."""

    M_uw: float = 0.0
    N_uv: float = 0.0


class Vehicle(_Strict):
    """The vehicle; ``mass`` and ``buoyancy`` are of the whole UVMS, arm included."""

    mass: float = Field(gt=0, description="total UVMS mass m, kg (arm included)")
    arm_mass: float = Field(ge=0, description="arm mass, kg")
    buoyancy: float = Field(gt=0, description="total buoyancy B of the UVMS, N")
    arm_buoyancy: float = Field(ge=0, description="buoyancy of the arm, N")
    r_G: Vec3 = Field(description="centre of gravity of the vehicle body, body frame, m")
    r_B: Vec3 = Field(description="centre of buoyancy, body frame, m")
    inertia: Vec3 = Field(
        description="principal inertia [Ixx, Iyy, Izz] of the body about CG, kg m^2"
    )
    added_mass: AddedMass
    linear_damping: LinearDamping
    quadratic_damping: QuadraticDamping
    lift: Lift = Lift()

    @field_validator("inertia")
    @classmethod
    def _positive_inertia(cls, v: Vec3) -> Vec3:
        if min(v) <= 0:
            raise ValueError("principal inertias must be positive")
        return v

    @property
    def body_mass(self) -> float:
        """Mass of the vehicle body without the arm, kg."""
        return self.mass - self.arm_mass

    @property
    def body_buoyancy(self) -> float:
        """Buoyancy of the vehicle body alone (acting at r_B), N."""
        return self.buoyancy - self.arm_buoyancy


class Thrusters(_Strict):
    """Four-thruster layout of paper Table 1 (lever arms L1..L6 in m, angles in degrees)."""

    time_constant: float = Field(gt=0, description="first-order thrust lag, s")
    max_forward: float = Field(gt=0, description="maximum forward thrust, N")
    max_reverse: float = Field(gt=0, description="maximum reverse thrust (magnitude), N")
    L1: float
    L2: float
    L3: float
    L4: float
    L5: float
    L6: float
    alpha_deg: float = Field(description="horizontal thrusters' angle to body x, deg")
    beta_deg: float = Field(description="vertical thrusters' angle to body z, deg")

    @property
    def layout(self):
        """The thruster layout the allocator uses (`sim.uvms.thrusters.ThrusterLayout`, built
        from this section by its `from_params`: the one place the lever arms L1..L6 and the
        angles become positions and directions)."""
        from sim.uvms.thrusters import ThrusterLayout

        return ThrusterLayout.from_params(self.model_dump())

    @property
    def positions(self) -> np.ndarray:
        """(4, 3) thruster positions r_i in the body frame, m (order: stern port horizontal,
        stern starboard horizontal, stern port vertical, stern starboard vertical)."""
        return self.layout.positions.copy()

    @property
    def directions(self) -> np.ndarray:
        """(4, 3) unit thrust directions d_i in the body frame (positive thrust along d_i)."""
        return self.layout.directions.copy()

    @property
    def allocation_matrix(self) -> np.ndarray:
        """(6, 4) thrust configuration matrix: column i is [d_i; r_i x d_i] (docs/errata.md 1);
        maps thrusts (N) to the body wrench [X, Y, Z, K, M, N] (N, N m) at the body origin."""
        return np.array(self.layout.matrix)


class Arm(_Strict):
    """The 4-joint electric arm mounted under the bow."""

    mount_position: Vec3 = Field(description="arm mount point in the body frame, m")
    joints: list[str] = Field(min_length=4, max_length=4)
    joint_axes: list[str] = Field(min_length=4, max_length=4)
    link_lengths: list[float] = Field(
        min_length=4, max_length=4, description="[turret, upper arm, forearm, wrist+jaw], m"
    )
    link_masses: list[float] = Field(
        min_length=5, max_length=5, description="[fixed base, link 1..4], kg"
    )
    link_diameter: float = Field(gt=0, description="diameter of every link cylinder, m")
    drag_coefficient: float = Field(ge=0, description="cross-flow drag coefficient C_d")
    effort_limit: list[float] = Field(min_length=4, max_length=4, description="N m per joint")
    velocity_limit: float = Field(gt=0, description="joint speed limit, rad/s")
    jaw_stroke: float = Field(ge=0, description="jaw opening stroke, m")
    trim_joint_angles_deg: list[float] = Field(
        default_factory=lambda: [0.0, 0.0, 135.0, 0.0],
        min_length=4,
        max_length=4,
        description="arm pose the vehicle is trimmed in (stowed), deg",
    )

    @field_validator("joint_axes")
    @classmethod
    def _axes(cls, v: list[str]) -> list[str]:
        for a in v:
            if a not in ("x", "y", "z"):
                raise ValueError(f"joint axis must be one of x, y, z, got {a!r}")
        return v

    @field_validator("link_lengths", "link_masses", "effort_limit")
    @classmethod
    def _positive(cls, v: list[float]) -> list[float]:
        if min(v) <= 0:
            raise ValueError("values must be positive")
        return v


class Sensors(_Strict):
    """Sensor noise and rates."""

    depth_noise_std: float = Field(ge=0, description="m")
    depth_rate_hz: float = Field(gt=0, description="Hz")
    attitude_noise_std_deg: float = Field(ge=0, description="deg, roll, pitch and heading")
    gyro_noise_std: float = Field(ge=0, description="rad/s")
    imu_rate_hz: float = Field(gt=0, description="Hz")


class UVMSParams(_Strict):
    """All of uvms.toml. ``reduced`` (the paper's reduced model) is kept as a plain dict; its
    owner module validates it."""

    environment: Environment
    vehicle: Vehicle
    thrusters: Thrusters
    arm: Arm
    sensors: Sensors
    reduced: dict[str, Any] = Field(default_factory=dict)

    @property
    def weight(self) -> float:
        """Total weight W = m g of the UVMS, N."""
        return self.vehicle.mass * self.environment.g


class ParamsError(ValueError):
    """A parameter file could not be read or does not validate; the message names file and key."""


def _format_errors(path: Path, err: ValidationError) -> str:
    lines = [f"{path}: invalid UVMS parameters"]
    for e in err.errors():
        key = ".".join(str(p) for p in e["loc"])
        lines.append(f"  {key}: {e['msg']}")
    return "\n".join(lines)


def params_from_dict(data: dict[str, Any], source: str | Path = "<dict>") -> UVMSParams:
    """Validate a dict shaped like uvms.toml; raises :class:`ParamsError` naming the key."""
    try:
        return UVMSParams.model_validate(data)
    except ValidationError as err:
        raise ParamsError(_format_errors(Path(source), err)) from None


def load_params(path: str | Path | None = None) -> UVMSParams:
    """Load and validate a UVMS parameter file (default: the shipped ``sim/data/uvms.toml``).

    Raises :class:`ParamsError` (a ValueError) whose message names the file and the dotted key
    of each problem, e.g. ``vehicle.added_mass.Z_wdot: Input should be a valid number``.
    """
    p = Path(path) if path is not None else DEFAULT_PARAMS_PATH
    return params_from_dict(read_toml(p, ParamsError), p)
