"""Heave-channel Kalman filter: depth z and heave velocity w from depth samples (docs/model.md §11).

Only depth is measured; w is not. The filter knows the heave force τ_Z the thrusters delivered
(as the controller knows it: allocated, saturated, through its thruster lag model) and the heave
model of docs/model.md §6 (Fossen's notation, NED, z down):

    ż = −u sin θ + v cos θ sin φ + w cos θ cos φ                               (a)
    ẇ = (Z_w w + Z_w|w| w|w| + (W − B) cos θ cos φ + τ_Z)/(m − Z_ẇ) + d           (b)

State x = [z, w, d]: d (m/s²) is an optional random-walk disturbance state that absorbs what
(b) leaves out (thruster lag, coupling, currents, model error); without it x = [z, w].

Approximations, stated:
- (a) is the third row of ṗ = R(Θ) ν. No velocity sensor is modelled: the surge and sway
  speeds u, v are known inputs, the speeds the surge feed-forward holds (the setpoint; v = 0).
  The pitch-surge term matters: at 1 m/s and the 17° trim of pool-heading, −u sin θ ≈ 0.3 m/s,
  far more than the heave velocity itself.
- φ, θ are taken from the attitude sensor as known inputs (not estimated).
- The nonlinear damping is handled as an EKF: the prediction uses (b) itself (explicit Euler
  for w at the control rate, z advanced exactly for the acceleration held over the step; the
  heave time constant (m − Z_ẇ)/|Z_w| ≈ 6 s is far slower than dt = 0.01 s), and the
  covariance uses its Jacobian ∂ẇ/∂w = (Z_w + 2 Z_w|w| |w|)/(m − Z_ẇ).
- Process noise: white acceleration of spectral density q_w ((m/s²)²/Hz) on ẇ and q_d on ḋ,
  discretised to first order (Q ≈ G diag(q) Gᵀ dt), adequate at dt ≪ the filter time constants.

The update is scalar (H = [1, 0, 0], R = σ_z²); everything is plain floats (cheaper than numpy
at 3×3), a few microseconds per step; or, with ``ops`` = ARRAY_OPS (sim/control/ops.py), numpy
arrays with one element per run, the same code for B runs in lockstep (sim/uvms/lockstep.py).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from sim.checks import number as _finite
from sim.control.ops import FLOAT_OPS, Ops


def _depth_rate(w: Any, roll: Any, pitch: Any, u: Any, v: Any, ops: Ops = FLOAT_OPS) -> Any:
    cp = ops.cos(pitch)
    return -u * ops.sin(pitch) + v * cp * ops.sin(roll) + w * cp * ops.cos(roll)


class HeaveKalmanFilter:
    """EKF on [z, w(, d)] with the commanded heave force as input and depth as measurement.

    Parameters (SI): `mass` m (kg, whole UVMS), `Z_wdot` Z_ẇ (kg, negative), `Z_w` (N s/m),
    `Z_ww` Z_w|w| (N s²/m²), `weight` W and `buoyancy` B (N), `depth_noise_std` σ_z (m),
    `accel_noise` q_w and `bias_noise` q_d (spectral densities), `estimate_bias` to add d.
    Initial state z0, w0 (and d = 0) with std `z0_std`, `w0_std`, `d0_std`.

    The default q_w = 0.01, q_d = 0.001 trade noise for lag: on the tests' trajectory (2 mm
    depth noise at 50 Hz, filter at 100 Hz) ŵ has about 13 mm/s RMS error with an exact model
    and stays below 20 mm/s with an unmodelled 0.1 s thruster lag; a smaller q_w smooths more
    but follows unmodelled forces more slowly. Tune them with the closed loop.
    """

    def __init__(
        self,
        mass: float,
        Z_wdot: float,
        Z_w: float,
        Z_ww: float,
        weight: float,
        buoyancy: float,
        depth_noise_std: float,
        accel_noise: float = 0.01,
        bias_noise: float = 0.001,
        estimate_bias: bool = True,
        z0: float = 0.0,
        w0: float = 0.0,
        z0_std: float = 0.05,
        w0_std: float = 0.5,
        d0_std: float = 0.5,
        ops: Ops = FLOAT_OPS,
    ) -> None:
        self.ops = ops
        m_eff = _finite("mass", mass, 0.0, strict=True) - _finite("Z_wdot", Z_wdot)
        if m_eff <= 0.0:
            raise ValueError(f"m − Z_ẇ must be > 0, got {m_eff}")
        self.m_eff = m_eff
        self.Z_w = _finite("Z_w", Z_w)
        self.Z_ww = _finite("Z_ww", Z_ww)
        self.net_weight = _finite("weight", weight) - _finite("buoyancy", buoyancy)
        self.R = _finite("depth_noise_std", depth_noise_std, 0.0, strict=True) ** 2
        self.q_w = _finite("accel_noise", accel_noise, 0.0)
        self.q_d = _finite("bias_noise", bias_noise, 0.0)
        self.estimate_bias = bool(estimate_bias)
        self.n = 3 if self.estimate_bias else 2
        self._z0 = (float(z0), float(w0))
        self._std0 = (
            _finite("z0_std", z0_std, 0.0, strict=True),
            _finite("w0_std", w0_std, 0.0, strict=True),
            _finite("d0_std", d0_std, 0.0, strict=True),
        )
        self.reset()

    @classmethod
    def from_params(cls, config: Mapping[str, Any], **kwargs: Any) -> HeaveKalmanFilter:
        """From a whole uvms.toml dict: [vehicle], its damping/added-mass tables, [environment],
        [sensors]. W = m g (the file's note: 183.4 N), B = vehicle.buoyancy."""
        v = config["vehicle"]
        g = float(config["environment"]["g"])
        return cls(
            mass=v["mass"],
            Z_wdot=v["added_mass"]["Z_wdot"],
            Z_w=v["linear_damping"]["Z_w"],
            Z_ww=v["quadratic_damping"]["Z_ww"],
            weight=float(v["mass"]) * g,
            buoyancy=v["buoyancy"],
            depth_noise_std=config["sensors"]["depth_noise_std"],
            **kwargs,
        )

    def reset(self, z0: float | None = None, w0: float | None = None) -> None:
        """Back to the initial state and covariance (optionally a new initial z, w)."""
        z = self._z0[0] if z0 is None else float(z0)
        w = self._z0[1] if w0 is None else float(w0)
        self.z, self.w, self.d = z, w, 0.0
        sz, sw, sd = self._std0
        # Covariance as plain floats (symmetric, upper triangle): cheaper than numpy at 3×3.
        self.Pzz, self.Pzw, self.Pww = sz * sz, 0.0, sw * sw
        self.Pzd, self.Pwd = 0.0, 0.0
        self.Pdd = sd * sd if self.estimate_bias else 0.0

    @property
    def state(self) -> tuple[float, ...]:
        return (self.z, self.w, self.d) if self.estimate_bias else (self.z, self.w)

    @property
    def covariance(self) -> list[list[float]]:
        P = [
            [self.Pzz, self.Pzw, self.Pzd],
            [self.Pzw, self.Pww, self.Pwd],
            [self.Pzd, self.Pwd, self.Pdd],
        ]
        return [row[: self.n] for row in P[: self.n]]

    def heave_acceleration(self, w: float, tau_z: float, c: float) -> float:
        """Model (b) without d: ẇ (m/s²) for velocity w, heave force τ_Z, c = cos θ cos φ."""
        return (self.Z_w * w + self.Z_ww * w * abs(w) + self.net_weight * c + tau_z) / self.m_eff

    def depth_rate(
        self, roll: float = 0.0, pitch: float = 0.0, u: float = 0.0, v: float = 0.0
    ) -> float:
        """ż (m/s) of kinematics (a) at the current ŵ, for body speeds u, v (m/s)."""
        return _depth_rate(self.w, roll, pitch, u, v, self.ops)

    def predict(
        self,
        dt: float,
        tau_z: float,
        roll: float = 0.0,
        pitch: float = 0.0,
        u: float = 0.0,
        v: float = 0.0,
    ) -> None:
        """Propagate over dt (s) with the heave force τ_Z (N) applied over it, measured φ, θ
        (rad) and the known body speeds u, v (m/s) of kinematics (a)."""
        if not dt > 0.0:
            raise ValueError(f"dt must be > 0, got {dt!r}")
        ops = self.ops
        c = ops.cos(pitch) * ops.cos(roll)
        z, w, d = self.z, self.w, self.d
        acc = self.heave_acceleration(w, tau_z, c) + d
        # w: explicit Euler; z: exact for an acceleration held over the step
        self.z = z + dt * (_depth_rate(w, roll, pitch, u, v, ops) + 0.5 * dt * c * acc)
        self.w = w + dt * acc
        # F = ∂(z⁺, w⁺, d⁺)/∂(z, w, d), a = ∂ẇ/∂w, ∂ẇ/∂d = 1 with the bias state
        a = (self.Z_w + 2.0 * self.Z_ww * abs(w)) / self.m_eff
        f11 = 1.0 + dt * a
        f01 = dt * c * (1.0 + 0.5 * dt * a)
        f12 = dt if self.estimate_bias else 0.0
        f02 = 0.5 * dt * dt * c if self.estimate_bias else 0.0
        Pzz, Pzw, Pww, Pzd, Pwd, Pdd = self.Pzz, self.Pzw, self.Pww, self.Pzd, self.Pwd, self.Pdd
        # rows 0 and 1 of F P (row 2 of F is [0, 0, 1])
        r0 = (
            Pzz + f01 * Pzw + f02 * Pzd,
            Pzw + f01 * Pww + f02 * Pwd,
            Pzd + f01 * Pwd + f02 * Pdd,
        )
        r1 = (f11 * Pzw + f12 * Pzd, f11 * Pww + f12 * Pwd, f11 * Pwd + f12 * Pdd)
        # P ← F P Fᵀ + Q, upper triangle
        self.Pzz = r0[0] + f01 * r0[1] + f02 * r0[2]
        self.Pzw = f11 * r0[1] + f12 * r0[2]
        self.Pww = f11 * r1[1] + f12 * r1[2] + self.q_w * dt
        self.Pzd = r0[2]
        self.Pwd = r1[2]
        self.Pdd = Pdd + self.q_d * dt if self.estimate_bias else 0.0

    def update(self, depth: float) -> float:
        """Correct with a depth sample z (m); return the innovation (m)."""
        innovation = self.ops.value(depth) - self.z
        s = self.Pzz + self.R
        kz, kw, kd = self.Pzz / s, self.Pzw / s, self.Pzd / s
        self.z = self.z + kz * innovation
        self.w = self.w + kw * innovation
        if self.estimate_bias:
            self.d = self.d + kd * innovation
        # P ← (I − K H) P, H = [1, 0, 0]: P_ij −= K_i P_0j
        Pzz, Pzw, Pzd = self.Pzz, self.Pzw, self.Pzd
        self.Pzz = Pzz - kz * Pzz
        self.Pzw = Pzw - kz * Pzw
        self.Pzd = Pzd - kz * Pzd
        self.Pww = self.Pww - kw * Pzw
        self.Pwd = self.Pwd - kw * Pzd
        if self.estimate_bias:
            self.Pdd = self.Pdd - kd * Pzd
        return innovation

    def step(
        self,
        dt: float,
        tau_z: float,
        depth: float | None = None,
        roll: float = 0.0,
        pitch: float = 0.0,
    ) -> tuple[float, float]:
        """One control step ending at time t: predict from t − dt to t with the heave force τ_Z
        (N) applied over that interval, then correct with the depth sampled at t, if any.

        Returns (ẑ, ŵ) at t, for the controller to choose the next τ_Z. (Predicting with the
        command about to be applied and then correcting with an older sample would misalign the
        measurement by one step.)
        """
        self.predict(dt, tau_z, roll, pitch)
        if depth is not None:
            self.update(depth)
        return self.z, self.w
