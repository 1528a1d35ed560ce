"""Sensors: depth, attitude (roll, pitch, heading) and gyro, each at its own rate.

Each sensor samples at t_k = k/rate (k = 0, 1, ...) and holds the sample in between
(zero-order hold), like a real device read by a faster loop. Noise is zero-mean Gaussian
and white between samples, from the sensor's own seeded `numpy.random.Generator`; it can be
switched off. SI units; angles in radians (the uvms.toml attitude noise is in degrees and is
converted in `from_params`). Heading ψ is wrapped to (−π, π] after noise is added.

B runs in lockstep (sim/uvms/lockstep.py) read their sensors with the same code on arrays of
shape (size, B) (`shape`, `ops`), each run's noise from its own generator (`normals`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from sim.checks import nonnegative, positive
from sim.control.ops import FLOAT_OPS


def _rng(seed: int | np.random.SeedSequence | np.random.Generator) -> np.random.Generator:
    if isinstance(seed, np.random.Generator):
        return seed
    return np.random.Generator(np.random.PCG64(seed))


class _SampledSensor:
    """Sample-and-hold at `rate_hz` with seeded Gaussian noise of std `noise_std` per channel."""

    size = 1

    def __init__(
        self,
        rate_hz: float,
        noise_std: float,
        seed: int | np.random.SeedSequence | np.random.Generator = 0,
        noise: bool = True,
    ) -> None:
        self.rate_hz = positive("rate_hz", rate_hz)
        self.noise_std = nonnegative("noise_std", noise_std)
        self.period = 1.0 / self.rate_hz
        self.noise = bool(noise)
        self.rng = _rng(seed)
        self._next_k = 0
        self.value = np.zeros(self.size)
        self.sample_time = -math.inf
        self.ops = FLOAT_OPS
        self.shape: tuple[int, ...] = (self.size,)
        """Shape of a reading: (size,), or (size, B) for B runs in lockstep."""
        self.normals: Any = None
        """None: the noise from `rng`; else a callable giving the (size, B) standard normals
        of B runs, each run's drawn from its own generator in the single run's order."""

    def reset(self) -> None:
        """Forget the held sample; the next `read` samples."""
        self._next_k = 0
        self.sample_time = -math.inf

    def _measure(self, true: np.ndarray) -> np.ndarray:
        if self.noise and self.noise_std > 0.0:
            n = self.rng.standard_normal(self.size) if self.normals is None else self.normals()
            return true + self.noise_std * n
        return np.array(true, dtype=float)

    def read(self, t: float, true: Any) -> bool:
        """Sample `true` if a sample is due at time t (s); return True if a new sample was taken.

        The held measurement is `self.value` (a new array on each sample, never mutated), taken
        at `self.sample_time`. A loop slower than the sensor sees only the latest sample.
        """
        if t < self._next_k * self.period - 1e-9 * self.period:
            return False
        self.value = self._measure(np.asarray(true, dtype=float).reshape(self.shape))
        self.sample_time = t
        self._next_k = math.floor(t / self.period + 1e-9) + 1
        return True


class DepthSensor(_SampledSensor):
    """Pressure depth sensor: z (m, NED, positive down) with noise std `noise_std` (m)."""

    size = 1

    @classmethod
    def from_params(cls, section: Mapping[str, Any], seed: Any = 0, noise: bool = True):
        """From the `[sensors]` section: depth_rate_hz, depth_noise_std."""
        return cls(section["depth_rate_hz"], section["depth_noise_std"], seed, noise)


class AttitudeSensor(_SampledSensor):
    """Attitude (AHRS): [φ, θ, ψ] (rad), same noise std (rad) on each; ψ wrapped to (−π, π]."""

    size = 3

    def _measure(self, true: np.ndarray) -> np.ndarray:
        m = super()._measure(true)
        m[2] = self.ops.wrap(self.ops.value(m[2]))
        return m

    @classmethod
    def from_params(cls, section: Mapping[str, Any], seed: Any = 0, noise: bool = True):
        """From `[sensors]`: imu_rate_hz, attitude_noise_std_deg (converted to rad)."""
        std = math.radians(float(section["attitude_noise_std_deg"]))
        return cls(section["imu_rate_hz"], std, seed, noise)


class Gyro(_SampledSensor):
    """Rate gyro: body angular velocity [p, q, r] (rad/s) with noise std `noise_std` (rad/s)."""

    size = 3

    @classmethod
    def from_params(cls, section: Mapping[str, Any], seed: Any = 0, noise: bool = True):
        """From `[sensors]`: imu_rate_hz, gyro_noise_std."""
        return cls(section["imu_rate_hz"], section["gyro_noise_std"], seed, noise)


@dataclass(frozen=True, slots=True)
class Measurements:
    """Latest held measurements and which sensors produced a new sample this call."""

    t: float
    depth: float  # m
    rpy: np.ndarray  # (3,) rad, heading in (−π, π]
    omega: np.ndarray  # (3,) rad/s, body frame
    new_depth: bool
    new_attitude: bool
    new_gyro: bool


class SensorSuite:
    """Depth, attitude and gyro sensors with independent seeded noise streams.

    The three generators are spawned from `SeedSequence(seed)` in a fixed order (depth,
    attitude, gyro), so the same seed gives the same noise and each stream is independent.
    """

    def __init__(
        self,
        depth: DepthSensor,
        attitude: AttitudeSensor,
        gyro: Gyro,
    ) -> None:
        self.depth = depth
        self.attitude = attitude
        self.gyro = gyro

    @classmethod
    def from_params(
        cls, section: Mapping[str, Any], seed: int = 0, noise: bool = True
    ) -> SensorSuite:
        """All three from the `[sensors]` section of uvms.toml."""
        s_depth, s_att, s_gyro = np.random.SeedSequence(seed).spawn(3)
        return cls(
            DepthSensor.from_params(section, s_depth, noise),
            AttitudeSensor.from_params(section, s_att, noise),
            Gyro.from_params(section, s_gyro, noise),
        )

    @property
    def noise(self) -> bool:
        return self.depth.noise

    @noise.setter
    def noise(self, on: bool) -> None:
        """Switch the noise of all three sensors on or off."""
        for s in (self.depth, self.attitude, self.gyro):
            s.noise = bool(on)

    def reset(self) -> None:
        for s in (self.depth, self.attitude, self.gyro):
            s.reset()

    def measure(self, t: float, depth: float, rpy: Any, omega: Any) -> Measurements:
        """Sample the true depth z (m), attitude [φ, θ, ψ] (rad), body rates (rad/s) at t (s)."""
        new_depth = self.depth.read(t, depth)
        new_att = self.attitude.read(t, rpy)
        new_gyro = self.gyro.read(t, omega)
        return Measurements(
            t=t,
            depth=self.depth.ops.value(self.depth.value[0]),
            rpy=self.attitude.value,
            omega=self.gyro.value,
            new_depth=new_depth,
            new_attitude=new_att,
            new_gyro=new_gyro,
        )
