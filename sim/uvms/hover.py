"""Hover-mode vehicle control (docs/model.md §6): depth and heading channels with PID, ASMC
or NDO-ASMC, roll held by the vertical pair, surge by a model feed-forward, and allocation.

The controller sees only measurements (depth, attitude, gyro) and the heave Kalman filter's
estimates, never the plant's true state. The depth chain is x₁ = ẑ, x₂ = ż (the filter's depth
rate with the pitch-surge kinematics, estimator.py), F from the heave model at ŵ. It keeps its
own copy of the thruster lag model: the wrench the thrusters delivered over the last period
(allocated, saturated, lagged) drives the observers and the heave filter, so saturation and lag
are not mistaken for disturbances. It runs at its own rate (100 Hz by default);
the wrench it returns is held until its next update.

``ops`` (sim/control/ops.py): floats for one run, or numpy arrays with one element per run
(vectors of shape (6, B), thrusts (n, B)) for B runs in lockstep (sim/uvms/lockstep.py); its
``allocator`` then allocates each run's wrench (`Allocator.allocate_columns`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from sim.control.channel import (
    DEFAULT_MODE,
    ChannelController,
    ChannelGains,
    ChannelModel,
)
from sim.control.ops import FLOAT_OPS, Ops
from sim.control.reference import ShapedReference
from sim.uvms.design import DesignModel
from sim.uvms.estimator import HeaveKalmanFilter
from sim.uvms.sensors import Measurements
from sim.uvms.thrusters import Allocator, ThrusterBank, wrench_of


def depth_rates(
    R: np.ndarray, nu: np.ndarray, nu_dot: np.ndarray, ops: Ops = FLOAT_OPS
) -> tuple[Any, Any]:
    """(ż m/s, z̈ m/s²), NED down, of the body origin: the third rows of R v and of
    d/dt (R v) = R (v̇ + ω × v), for the body-to-NED rotation R, body velocity ν = [v, ω] and
    its time derivative ν̇ (the plant's generalised velocity and acceleration, first six;
    with array ops R (3, 3, B), ν and ν̇ (≥6, B))."""
    val = ops.value
    u, v, w, p, q, r = (val(x) for x in nu[:6])
    a = (
        val(nu_dot[0]) + q * w - r * v,
        val(nu_dot[1]) + r * u - p * w,
        val(nu_dot[2]) + p * v - q * u,
    )
    z_dot = val(R[2, 0] * u + R[2, 1] * v + R[2, 2] * w)
    return z_dot, val(R[2, 0] * a[0] + R[2, 1] * a[1] + R[2, 2] * a[2])


@dataclass(frozen=True)
class HeaveModel:
    """Heave channel of docs/model.md §6, what the depth controller is designed on.

    F = (Z_w w + Z_w|w| w|w| + (W − B) cos θ cos φ)/m_eff in m/s², b = 1/m_eff in 1/kg, with
    m_eff and the coefficients from the design model (design.py).
    """

    m_eff: float  # kg
    Z_w: float  # N s/m
    Z_ww: float  # N s²/m²
    net_weight: float  # W − B, N (negative: positively buoyant)

    @classmethod
    def from_design(cls, d: DesignModel) -> HeaveModel:
        return cls(d.m_eff, d.Z_w, d.Z_ww, d.net_weight)

    @property
    def b(self) -> float:
        return 1.0 / self.m_eff

    def drift(self, w: Any, roll: Any, pitch: Any, ops: Ops = FLOAT_OPS) -> Any:
        c = ops.cos(pitch) * ops.cos(roll)
        return (self.Z_w * w + self.Z_ww * w * abs(w) + self.net_weight * c) / self.m_eff

    @staticmethod
    def heave_velocity(z_dot: Any, roll: Any, pitch: Any, u: Any, ops: Ops = FLOAT_OPS) -> Any:
        """w (m/s) the depth chain assigns to a depth rate ż (m/s): the heave filter's
        kinematics ż = −u sin θ + w cos θ cos φ (estimator.py, v = 0) solved for w, with u the
        surge the channel assumes (its setpoint). |cos θ cos φ| is held ≥ 0.05 (beyond 87°)."""
        c = ops.cos(pitch) * ops.cos(roll)
        c = ops.copysign(ops.maximum(abs(c), 0.05), c)
        return (z_dot + u * ops.sin(pitch)) / c

    def disturbance(
        self, z_dot: Any, z_ddot: Any, roll: Any, pitch: Any, u: Any, tau_z: Any,
        ops: Ops = FLOAT_OPS,
    ) -> Any:  # fmt: skip
        """K = z̈ − F(w(ż), φ, θ) − b τ_Z (m/s²): the lumped disturbance on the depth chain's
        own model (x₂ = ż, F at the w its kinematics give for ż with surge u), for the depth
        rate ż (m/s) and acceleration z̈ (m/s²), attitude (rad), the surge the channel assumes
        u (m/s) and the applied heave force τ_Z (N). With the plant's true ż, z̈, φ, θ and τ_Z
        it is what the channel's observer estimates: the observer-error metric's truth."""
        w = self.heave_velocity(z_dot, roll, pitch, u, ops)
        return z_ddot - self.drift(w, roll, pitch, ops) - self.b * tau_z


@dataclass(frozen=True)
class YawModel:
    """Yaw channel: F = (N_r r + N_r|r| r|r|)/i_eff in rad/s², b = 1/i_eff (design model)."""

    i_eff: float  # kg m²
    N_r: float  # N m s/rad
    N_rr: float  # N m s²/rad²

    @classmethod
    def from_design(cls, d: DesignModel) -> YawModel:
        return cls(d.i_eff, d.N_r, d.N_rr)

    @property
    def b(self) -> float:
        return 1.0 / self.i_eff

    def drift(self, r: float) -> float:
        return (self.N_r * r + self.N_rr * r * abs(r)) / self.i_eff

    def disturbance(self, r_dot: float, r: float, tau_n: float) -> float:
        """K = ṙ − F(r) − b τ_N (rad/s²) of the yaw chain (x₂ = r), for the yaw acceleration
        ṙ (rad/s²), rate r (rad/s) and applied yaw moment τ_N (N·m)."""
        return r_dot - self.drift(r) - self.b * tau_n


@dataclass(frozen=True, slots=True)
class ChannelInputs:
    """What one channel law sees at a control step (`ChannelController.update`'s arguments):
    x₁, x₂ (m, m/s or rad, rad/s), the shaped reference (r_d, ṙ_d, r̈_d), the model drift F
    (m/s² or rad/s²) and the force (N) or moment (N·m) delivered over the last period."""

    x1: float
    x2: float
    ref: tuple[float, float, float]
    F: float
    applied: float


@dataclass(frozen=True)
class ChannelSetup:
    """Gains, actuator share and reference shaping of one hover channel."""

    gains: ChannelGains
    tau_max: float  # N (heave) or N m (yaw)
    ramp_rate: float  # m/s or rad/s
    prefilter_omega: float  # rad/s


@dataclass(frozen=True)
class HoverSetup:
    depth: ChannelSetup
    heading: ChannelSetup
    roll_kp: float  # N m/rad
    roll_kd: float  # N m s/rad
    surge_feedforward: bool = True


def surge_thrust(d: DesignModel, u: float) -> float:
    """X thrust (N) holding surge speed u in still water: −(X_u u + X_u|u| u|u|).

    No velocity sensor is modelled, so surge is held open loop on the model's steady state."""
    return -(d.X_u * u + d.X_uu * u * abs(u))


class HoverController:
    """Depth, heading, roll and surge → demanded wrench → thruster commands."""

    def __init__(
        self,
        design: DesignModel,
        setup: HoverSetup,
        allocator: Allocator,
        estimator: HeaveKalmanFilter,
        dt: float,
        depth_mode: str = DEFAULT_MODE,
        heading_mode: str = DEFAULT_MODE,
        depth0: float = 0.0,
        heading0: float = 0.0,
        thruster_model: ThrusterBank | None = None,
        ops: Ops = FLOAT_OPS,
    ) -> None:
        self.ops = ops
        self.design = design
        self.setup = setup
        self.dt = dt
        self.heave = HeaveModel.from_design(design)
        self.yaw = YawModel.from_design(design)
        self.depth = ChannelController(
            ChannelModel("depth", self.heave.b),
            setup.depth.gains,
            setup.depth.tau_max,
            depth_mode,
            ops,
        )
        self.heading = ChannelController(
            ChannelModel("heading", self.yaw.b, angular=True),
            setup.heading.gains,
            setup.heading.tau_max,
            heading_mode,
            ops,
        )
        self.depth_ref = ShapedReference(
            depth0, setup.depth.ramp_rate, setup.depth.prefilter_omega, dt, ops
        )
        self.heading_ref = ShapedReference(
            heading0, setup.heading.ramp_rate, setup.heading.prefilter_omega, dt, ops
        )
        self.allocator = allocator
        self.estimator = estimator
        self.thruster_model = thruster_model
        """The controller's own copy of the thruster lag model (None: no lag known)."""
        self.surge_setpoint = 0.0
        self.wrench = np.zeros(6)
        self.thrust_command = np.zeros(allocator.n)
        self.applied = np.zeros(6)
        """Wrench the thrusters delivered over the last control period, as the controller
        knows it: B × (the lag model's mean thrust for the held, allocated command), N, N·m."""
        self.w_hat = 0.0
        self.z_dot_hat = 0.0
        self.inputs: tuple[ChannelInputs, ChannelInputs] | None = None

    def reset_thrust(self, thrust: np.ndarray) -> None:
        """Start the lag model (and the applied-wrench estimate) at these thrusts (N)."""
        self.thrust_command[:] = thrust
        if self.thruster_model is not None:
            self.thruster_model.reset(thrust)
            self.applied[:] = self.thruster_model.wrench
        else:
            self.applied[:] = self.allocator.achieved(thrust)

    def _applied_last_period(self) -> np.ndarray:
        """Mean wrench over the period that just ended, with the command held over it: per
        thruster T̄ = T_cmd − (T_cmd − T₀) (τ_T/dt)(1 − e^(−dt/τ_T)) for the first-order lag."""
        lag = self.thruster_model
        if lag is None:
            wrench_of(self.allocator.B, self.thrust_command, self.applied)
            return self.applied
        t0 = lag.thrust.copy()
        lag.step(self.thrust_command, self.dt)
        k = lag.time_constant / self.dt * -math.expm1(-self.dt / lag.time_constant)
        mean = self.thrust_command - (self.thrust_command - t0) * k
        wrench_of(lag.B, mean, self.applied)
        return self.applied

    # setpoints ---------------------------------------------------------------------------
    def set_depth(self, depth: float) -> None:
        self.depth_ref.target = float(depth)

    def set_heading(self, heading: float) -> None:
        """Heading setpoint in rad; the reference takes the short way round."""
        current = self.heading_ref.target
        self.heading_ref.target = current + self.ops.wrap(float(heading) - current)

    @property
    def heading_setpoint(self) -> Any:
        return self.ops.wrap(self.heading_ref.target)

    def set_mode(self, channel: str, mode: str, meas: Measurements) -> None:
        """Switch one channel's controller while running, without a thrust step."""
        roll, pitch, yaw = meas.rpy
        if channel == "depth":
            F = self.heave.drift(self.w_hat, roll, pitch)
            z_hat = self.estimator.state[0]
            self.depth.set_mode(mode, z_hat, self.z_dot_hat, self.depth_ref.outputs()[:3], F)
        elif channel == "heading":
            r = meas.omega[2]
            F = self.yaw.drift(r)
            self.heading.set_mode(mode, yaw, r, self.heading_ref.outputs()[:3], F)
        else:
            raise ValueError(f"unknown channel {channel!r}; choose depth or heading")

    # control step ------------------------------------------------------------------------
    def observe(self, meas: Measurements) -> tuple[ChannelInputs, ChannelInputs]:
        """The first half of a control step: the thrust delivered over the last period, the
        heave filter, the references; returns what the depth and heading laws see (also kept
        as `inputs`). `act` completes the step."""
        dt, ops = self.dt, self.ops
        val = ops.value
        roll, pitch, yaw = (val(a) for a in meas.rpy)
        r = val(meas.omega[2])
        applied = self._applied_last_period()
        est = self.estimator
        # the filter predicts over the period that ended with the heave force actually applied
        est.predict(dt, val(applied[2]), roll, pitch, u=self.surge_setpoint)
        if meas.new_depth:
            est.update(meas.depth)
        z_hat, w_hat = est.state[0], est.state[1]
        self.w_hat = w_hat
        # the depth chain's x₂ is the depth rate ż (pitch-surge kinematics, estimator.py)
        self.z_dot_hat = z_dot = est.depth_rate(roll, pitch, u=self.surge_setpoint)
        zr = self.depth_ref.outputs()
        hr = self.heading_ref.outputs()
        self.inputs = (
            ChannelInputs(
                z_hat, z_dot, (zr[0], zr[1], zr[2]), self.heave.drift(w_hat, roll, pitch, ops),
                val(applied[2]),
            ),
            ChannelInputs(
                yaw, r, (ops.wrap(hr[0]), hr[1], hr[2]), self.yaw.drift(r), val(applied[5])
            ),
        )  # fmt: skip
        return self.inputs

    def act(self, meas: Measurements, tau_z: float, tau_n: float) -> np.ndarray:
        """The second half of a control step: the depth force τ_z (N) and heading moment τ_n
        (N·m) with the roll hold and the surge feed-forward, allocated; the references
        advance. Returns the thruster commands (N)."""
        roll = self.ops.value(meas.rpy[0])
        p_rate = self.ops.value(meas.omega[0])
        tau_k = -self.setup.roll_kp * roll - self.setup.roll_kd * p_rate
        tau_x = (
            surge_thrust(self.design, self.surge_setpoint) if self.setup.surge_feedforward else 0.0
        )
        self.depth_ref.advance()
        self.heading_ref.advance()

        w = self.wrench
        w[0], w[2], w[3], w[5] = tau_x, tau_z, tau_k, tau_n
        if self.ops is FLOAT_OPS:
            self.thrust_command[:] = self.allocator.allocate(w)
        else:  # each run's wrench, one column each
            self.allocator.allocate_columns(w, out=self.thrust_command)
        return self.thrust_command

    def laws(self) -> tuple[float, float]:
        """(τ_z, τ_n) of the channels' own controllers on the last `observe`'s inputs."""
        d, h = self.inputs
        tau_z = self.depth.update(d.x1, d.x2, d.ref, d.F, self.dt, d.applied)
        tau_n = self.heading.update(h.x1, h.x2, h.ref, h.F, self.dt, h.applied)
        return tau_z, tau_n

    def update(self, meas: Measurements) -> np.ndarray:
        """One control step from the latest measurements; returns thruster commands (N)."""
        self.observe(meas)
        return self.act(meas, *self.laws())

    def normalised(
        self, kind: str, action: np.ndarray
    ) -> tuple[float | None, float | None, np.ndarray | None]:
        """An action normalised to the limits, as (τ_z N, τ_n N·m, thrust N) for
        `UVMSSimulation.command`. ``kind`` "channels": (depth, heading) in [−1, 1] times each
        channel's τ_max; "thrusters": one value per thruster in [−1, 1] times its forward
        (positive) or reverse (negative) limit. Values beyond ±1 are clipped."""
        a = np.clip(np.asarray(action, dtype=float), -1.0, 1.0)
        if kind == "channels":
            val = self.ops.value
            return val(a[0]) * self.depth.tau_max, val(a[1]) * self.heading.tau_max, None
        if kind == "thrusters":
            al = self.allocator
            return None, None, np.where(a >= 0.0, a * al.max_forward, a * al.max_reverse)
        raise ValueError(f"unknown action kind {kind!r}; choose channels or thrusters")
