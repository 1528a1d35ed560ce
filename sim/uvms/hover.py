"""Hover-mode vehicle control (NOTES.md section 4): depth and heading channels with PID, ASMC
or NDO-ASMC, roll held by the vertical pair, surge by a model feed-forward, and allocation.

The controller sees only measurements (depth, attitude, gyro) and the heave Kalman filter's
velocity estimate, never the plant's true state. It runs at its own rate (100 Hz by default);
the wrench it returns is held until its next update.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim.control.channel import ChannelController, ChannelGains, ChannelModel, wrap_angle
from sim.control.reference import ShapedReference
from sim.uvms.estimator import HeaveKalmanFilter
from sim.uvms.params import UVMSParams
from sim.uvms.sensors import Measurements
from sim.uvms.thrusters import Allocator


@dataclass(frozen=True)
class HeaveModel:
    """Heave channel of NOTES.md section 4, what the depth controller is designed on.

    F = (Z_w w + Z_w|w| w|w| + (W − B) cos θ cos φ)/(m − Z_ẇ) in m/s², b = 1/(m − Z_ẇ) in 1/kg.
    """

    m_eff: float  # m − Z_ẇ, kg
    Z_w: float  # N s/m
    Z_ww: float  # N s²/m²
    net_weight: float  # W − B, N (negative: positively buoyant)

    @classmethod
    def from_params(cls, p: UVMSParams, rho: float | None = None) -> HeaveModel:
        """Buoyancy scaled to the water density `rho` (kg/m³) the vehicle is trimmed for."""
        v = p.vehicle
        scale = 1.0 if rho is None else rho / p.environment.rho_water
        return cls(
            v.mass - v.added_mass.Z_wdot,
            v.linear_damping.Z_w,
            v.quadratic_damping.Z_ww,
            p.weight - v.buoyancy * scale,
        )

    @property
    def b(self) -> float:
        return 1.0 / self.m_eff

    def drift(self, w: float, roll: float, pitch: float) -> float:
        c = math.cos(pitch) * math.cos(roll)
        return (self.Z_w * w + self.Z_ww * w * abs(w) + self.net_weight * c) / self.m_eff


@dataclass(frozen=True)
class YawModel:
    """Yaw channel: F = (N_r r + N_r|r| r|r|)/(I_zz − N_ṙ) in rad/s², b = 1/(I_zz − N_ṙ)."""

    i_eff: float  # I_zz − N_ṙ, kg m²
    N_r: float  # N m s/rad
    N_rr: float  # N m s²/rad²

    @classmethod
    def from_params(cls, p: UVMSParams) -> YawModel:
        v = p.vehicle
        return cls(
            v.inertia[2] - v.added_mass.N_rdot, v.linear_damping.N_r, v.quadratic_damping.N_rr
        )

    @property
    def b(self) -> float:
        return 1.0 / self.i_eff

    def drift(self, r: float) -> float:
        return (self.N_r * r + self.N_rr * r * abs(r)) / self.i_eff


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


def surge_thrust(p: UVMSParams, u: float) -> float:
    """X thrust (N) holding surge speed u in still water: −(X_u u + X_u|u| u|u|).

    No velocity sensor is modelled, so surge is held open loop on the model's steady state."""
    v = p.vehicle
    return -(v.linear_damping.X_u * u + v.quadratic_damping.X_uu * u * abs(u))


class HoverController:
    """Depth, heading, roll and surge → demanded wrench → thruster commands."""

    def __init__(
        self,
        params: UVMSParams,
        setup: HoverSetup,
        allocator: Allocator,
        estimator: HeaveKalmanFilter,
        dt: float,
        depth_mode: str = "ndo-asmc",
        heading_mode: str = "ndo-asmc",
        depth0: float = 0.0,
        heading0: float = 0.0,
        rho: float | None = None,
    ) -> None:
        self.params = params
        self.setup = setup
        self.dt = dt
        self.heave = HeaveModel.from_params(params, rho)
        self.yaw = YawModel.from_params(params)
        self.depth = ChannelController(
            ChannelModel("depth", self.heave.b), setup.depth.gains, setup.depth.tau_max, depth_mode
        )
        self.heading = ChannelController(
            ChannelModel("heading", self.yaw.b, angular=True),
            setup.heading.gains,
            setup.heading.tau_max,
            heading_mode,
        )
        self.depth_ref = ShapedReference(
            depth0, setup.depth.ramp_rate, setup.depth.prefilter_omega, dt
        )
        self.heading_ref = ShapedReference(
            heading0, setup.heading.ramp_rate, setup.heading.prefilter_omega, dt
        )
        self.allocator = allocator
        self.estimator = estimator
        self.surge_setpoint = 0.0
        self.wrench = np.zeros(6)
        self.thrust_command = np.zeros(allocator.n)
        self.w_hat = 0.0
        self._tau_z = 0.0

    # setpoints ---------------------------------------------------------------------------
    def set_depth(self, depth: float) -> None:
        self.depth_ref.target = float(depth)

    def set_heading(self, heading: float) -> None:
        """Heading setpoint in rad; the reference takes the short way round."""
        current = self.heading_ref.target
        self.heading_ref.target = current + wrap_angle(float(heading) - current)

    @property
    def heading_setpoint(self) -> float:
        return wrap_angle(self.heading_ref.target)

    def set_mode(self, channel: str, mode: str, meas: Measurements) -> None:
        """Switch one channel's controller while running, without a thrust step."""
        roll, pitch, yaw = meas.rpy
        if channel == "depth":
            F = self.heave.drift(self.w_hat, roll, pitch)
            self.depth.set_mode(mode, meas.depth, self.w_hat, self.depth_ref.outputs()[:3], F)
        elif channel == "heading":
            r = meas.omega[2]
            F = self.yaw.drift(r)
            self.heading.set_mode(mode, yaw, r, self.heading_ref.outputs()[:3], F)
        else:
            raise ValueError(f"unknown channel {channel!r}; choose depth or heading")

    # control step ------------------------------------------------------------------------
    def update(self, meas: Measurements) -> np.ndarray:
        """One control step from the latest measurements; returns thruster commands (N)."""
        dt = self.dt
        roll, pitch, yaw = (float(a) for a in meas.rpy)
        p_rate, _, r = (float(w) for w in meas.omega)
        est = self.estimator
        est.predict(dt, self._tau_z, roll, pitch)
        if meas.new_depth:
            est.update(meas.depth)
        z_hat, w_hat = est.state[0], est.state[1]
        self.w_hat = w_hat

        zr = self.depth_ref.outputs()
        tau_z = self.depth.update(z_hat, w_hat, zr[:3], self.heave.drift(w_hat, roll, pitch), dt)
        hr = self.heading_ref.outputs()
        tau_n = self.heading.update(
            yaw, r, (wrap_angle(hr[0]), hr[1], hr[2]), self.yaw.drift(r), dt
        )
        tau_k = -self.setup.roll_kp * roll - self.setup.roll_kd * p_rate
        tau_x = (
            surge_thrust(self.params, self.surge_setpoint) if self.setup.surge_feedforward else 0.0
        )
        self.depth_ref.advance()
        self.heading_ref.advance()

        w = self.wrench
        w[0], w[2], w[3], w[5] = tau_x, tau_z, tau_k, tau_n
        self.thrust_command[:] = self.allocator.allocate(w)
        self._tau_z = tau_z
        return self.thrust_command
