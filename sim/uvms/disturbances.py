"""Environmental disturbances: deterministic loads, waves (eq 12), currents (eq 13-14), jets.

Every disturbance reports the true quantity it applies, through one interface:

- `advance(t, dt)`: move stochastic states from t to t + dt (no-op for deterministic ones);
- `wrench_body(t, rot_body_to_ned) -> (6,)`: force and moment [X, Y, Z, K, M, N] in N, N·m
  in the body frame about the body origin. Loads given in NED are rotated into the body frame
  with Rᵀ (R maps body vectors to NED, Fossen's R_b^n(Θ));
- `current_ned(t) -> (3,)`: water velocity in m/s in NED. A current produces no wrench here:
  the plant turns it into forces through the relative velocity ν_r = ν − ν_c in its added-mass
  and damping terms, which is what (13)'s τ_current = C_A v_c + D v_c stands for.

Each class states the frame of its parameters. All are active on a window t_on ≤ t ≤ t_off
(default: always). Randomness: every stochastic item owns a `numpy.random.Generator`. Given
`seed=` it uses that; added to a `DisturbanceSet` without one, it gets a generator derived from
the set's seed and the item's id (`SeedSequence([seed, crc32(id)])`), so equal seeds give equal
numbers and adding or removing one disturbance never changes the others' streams.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg

from sim.axes import AXES, FRAMES, axis_index
from sim.checks import nonnegative, number, positive, vector
from sim.expr import compile_time_function

_ZERO6 = np.zeros(6)
_ZERO3 = np.zeros(3)
_ZERO6.setflags(write=False)
_ZERO3.setflags(write=False)


def _frame(frame: str) -> str:
    if frame not in FRAMES:
        raise ValueError(f"frame must be one of {FRAMES}, got {frame!r}")
    return frame


def generator(seed: int | np.random.SeedSequence | np.random.Generator) -> np.random.Generator:
    """A PCG64 generator from an int seed, a SeedSequence, or an existing generator."""
    if isinstance(seed, np.random.Generator):
        return seed
    if isinstance(seed, np.random.SeedSequence):
        return np.random.Generator(np.random.PCG64(seed))
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ValueError(f"seed must be a non-negative int, got {seed!r}")
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(int(seed))))


def rotate_to_body(wrench: np.ndarray, rot_body_to_ned: np.ndarray, out: np.ndarray) -> None:
    """out = [Rᵀ f; Rᵀ m] for a wrench [f; m] given in NED (applied at the body origin)."""
    Rt = np.asarray(rot_body_to_ned).T
    out[:3] = Rt @ wrench[:3]
    out[3:] = Rt @ wrench[3:]


class Disturbance:
    """Base class: id, activity window, and the interface (all zero by default)."""

    kind = "disturbance"
    stochastic = False
    applies_wrench = False  # the set skips items whose wrench / current is always zero
    applies_current = False
    ambient_flow = False
    """True for a large-scale, pressure-driven current: its acceleration pushes the body
    (added mass M_A v̇_c and Froude-Krylov ρV v̇_c, plant.py). A water jet is a free jet at
    ambient pressure hitting the vehicle locally: no pressure gradient accelerates the water
    around the hull, so only its relative-velocity drag acts (the uniform-flow acceleration
    terms would carry the vehicle along with the jet and hide it)."""

    def __init__(
        self, t_on: float = 0.0, t_off: float | None = math.inf, id: str | None = None
    ) -> None:
        self.t_on = number("t_on", t_on)
        t_off = math.inf if t_off is None else float(t_off)
        if math.isnan(t_off) or t_off < self.t_on:
            raise ValueError(f"t_off must be >= t_on = {self.t_on}, got {t_off!r}")
        self.t_off = t_off
        if id is not None and (not isinstance(id, str) or not id):
            raise ValueError(f"id must be a non-empty string, got {id!r}")
        self.id = id

    def is_active(self, t: float) -> bool:
        """True on the window t_on ≤ t ≤ t_off."""
        return self.t_on <= t <= self.t_off

    def remaining(self, t: float) -> float:
        """Seconds until the window closes (inf if open-ended, 0 once over)."""
        return max(self.t_off - t, 0.0)

    def advance(self, t: float, dt: float) -> None:
        """Move stochastic states from t to t + dt."""

    def wrench_body(self, t: float, rot_body_to_ned: np.ndarray) -> np.ndarray:
        """True wrench (6,) in the body frame, N and N·m."""
        return _ZERO6

    def current_ned(self, t: float) -> np.ndarray:
        """True water velocity (3,) in NED, m/s."""
        return _ZERO3


class _StochasticMixin:
    """Owns a Generator; `bind_rng` lets a DisturbanceSet provide one when none was given."""

    stochastic = True
    rng: np.random.Generator | None

    def _init_rng(self, seed: int | np.random.SeedSequence | np.random.Generator | None) -> None:
        self.rng = None if seed is None else generator(seed)

    def bind_rng(self, rng: np.random.Generator) -> None:
        self.rng = rng

    def _require_rng(self) -> np.random.Generator:
        if self.rng is None:
            raise RuntimeError(
                f"{type(self).__name__} {getattr(self, 'id', None)!r} has no random generator:"
                " pass seed= or add it to a DisturbanceSet"
            )
        return self.rng


class _AxisLoad(Disturbance):
    """A scalar load profile on one named axis, in the body frame or in NED."""

    applies_wrench = True

    def __init__(self, axis: str, frame: str, t_on: float, t_off: float, id: str | None) -> None:
        super().__init__(t_on, t_off, id)
        self.axis = axis
        self._index = axis_index(axis)
        self.frame = _frame(frame)
        self._w = np.zeros(6)
        self._out = np.zeros(6)

    def value(self, t: float) -> float:
        raise NotImplementedError

    def wrench_body(self, t: float, rot_body_to_ned: np.ndarray) -> np.ndarray:
        if not self.is_active(t):
            return _ZERO6
        v = self.value(t)
        w = self._w
        w[self._index] = v
        if self.frame == "body":
            return w
        rotate_to_body(w, rot_body_to_ned, self._out)
        return self._out


class TimeFunctionLoad(_AxisLoad):
    """The paper's k(t) as an expression of t: a force (X, Y, Z; N) or moment (K, M, N; N·m).

    `expression` is compiled by `sim.expr.compile_time_function` (safe subset of Python), e.g.
    the paper's "5*sin(0.1*t) + 6*cos(0.3*t)" on M, on for 20 s ≤ t ≤ 40 s. The expression
    sees absolute simulation time t. Frame: `frame` ("body" by default).
    """

    kind = "time_function"

    def __init__(
        self,
        expression: str,
        axis: str = "M",
        t_on: float = 0.0,
        t_off: float = math.inf,
        frame: str = "body",
        id: str | None = None,
    ) -> None:
        super().__init__(axis, frame, t_on, t_off, id)
        self.expression = expression
        # defined and bounded over the window, or ExpressionError (sim.expr.TimeFunction.bounds)
        self._f = compile_time_function(expression, t_on, t_off)

    def value(self, t: float) -> float:
        return self._f(t)


class Step(_AxisLoad):
    """A constant force (N) or moment (N·m) on one axis during the window; frame `frame`."""

    kind = "step"

    def __init__(
        self,
        axis: str,
        magnitude: float,
        t_on: float = 0.0,
        t_off: float = math.inf,
        frame: str = "body",
        id: str | None = None,
    ) -> None:
        super().__init__(axis, frame, t_on, t_off, id)
        self.magnitude = number("magnitude", magnitude)

    def value(self, t: float) -> float:
        return self.magnitude


def _burst_shape(tau: float, duration: float, rise: float) -> float:
    """Raised-cosine edges: 0 → 1 over `rise`, hold, 1 → 0 over the last `rise` of `duration`."""
    if tau < 0.0 or tau > duration:
        return 0.0
    if rise <= 0.0:
        return 1.0
    edge = min(tau, duration - tau)
    if edge >= rise:
        return 1.0
    return 0.5 - 0.5 * math.cos(math.pi * edge / rise)


MAX_BURSTS = 2**62  # the burst index saturates here (a period near the smallest float)
RISE_TIME_S = 0.2  # a burst's raised-cosine rise and fall unless given, s


def check_burst(duration: float, rise_time: float, period: float | None) -> None:
    """ValueError unless the rise and fall fit in the burst and a period is no shorter than
    the burst (the rule of the schedule and of the API's spec, `disturbance_specs`)."""
    if 2.0 * rise_time > duration:
        raise ValueError(f"rise_time ({rise_time}) must be at most half the duration ({duration})")
    if period is not None and period < duration:
        raise ValueError(f"period ({period}) must be >= duration ({duration})")


class _BurstSchedule:
    """Bursts of `duration` s starting at t_on, t_on + period, ... (one burst if period is None)."""

    def __init__(self, duration: float, rise_time: float, period: float | None) -> None:
        self.duration = positive("duration", duration)
        self.rise_time = nonnegative("rise_time", rise_time)
        if period is not None:
            period = positive("period", period)
        self.period = period
        check_burst(self.duration, self.rise_time, period)

    def end(self, t_on: float, t_off: float) -> float:
        """The window's end: `t_off`, or the end of the single burst when neither `t_off` nor
        a period is given."""
        if self.period is None and math.isinf(t_off):
            return t_on + self.duration
        return t_off

    def locate(self, t: float, t_on: float) -> tuple[int, float]:
        """(burst index, time since that burst started); index −1 before the first.

        Robust for any positive period however small: the index saturates at `MAX_BURSTS`
        instead of overflowing, and the time into the burst is `fmod` (exact, never negative)."""
        s = t - t_on
        if s < 0.0:
            return -1, s
        if self.period is None:
            return 0, s
        q = s / self.period
        k = int(q) if q < MAX_BURSTS else MAX_BURSTS
        return k, math.fmod(s, self.period)

    def shape(self, t: float, t_on: float) -> tuple[int, float]:
        k, tau = self.locate(t, t_on)
        if k < 0:
            return k, 0.0
        return k, _burst_shape(tau, self.duration, self.rise_time)


class Pulse(_AxisLoad):
    """A water-cannon burst as a force (N) or moment (N·m) on one axis; frame `frame`.

    Magnitude `magnitude` for `duration` s from t_on, with raised-cosine rise and fall of
    `rise_time` s each (smooth, so the thrusters are not asked for an impossible step);
    repeats every `period` s if given, until t_off.
    """

    kind = "pulse"

    def __init__(
        self,
        axis: str,
        magnitude: float,
        duration: float,
        t_on: float = 0.0,
        rise_time: float = RISE_TIME_S,
        period: float | None = None,
        t_off: float = math.inf,
        frame: str = "body",
        id: str | None = None,
    ) -> None:
        super().__init__(axis, frame, t_on, t_off, id)
        self.magnitude = number("magnitude", magnitude)
        self.schedule = _BurstSchedule(duration, rise_time, period)
        self.t_off = self.schedule.end(self.t_on, self.t_off)

    def value(self, t: float) -> float:
        return self.magnitude * self.schedule.shape(t, self.t_on)[1]


class WaveForce(_StochasticMixin, Disturbance):
    """Wave load, eq (12): y = K_w s/(s² + 2λω_e s + ω_e²) w + d_w, per axis.

    w is unit-intensity Gaussian white noise (E[w(t)w(t')] = δ(t − t')), so the first-order
    wave load has variance K_w²/(4λω_e) and its power spectrum
    K_w² ω² / ((ω_e² − ω²)² + 4λ²ω_e²ω²) peaks at ω_e (Fossen 2011, §8.2.3: K_w = 2λω_e σ_w
    makes the peak value σ_w²). The filter state is discretised exactly (Van Loan: transition
    matrix and the integrated noise covariance, both cached per dt), so the statistics do not
    depend on the step size. The paper's drift ḋ_w = w_d is a random walk, unbounded; here it
    is a slow first-order Gauss–Markov drift with stationary std `drift_std` and time constant
    `drift_time_constant` (the random walk in the limit of a long time constant).

    Parameters are per axis in `axes` (scalars apply to all); `frame` ("ned" by default: waves
    act in the earth frame) says where the loads act. Units N (forces) or N·m (moments). The
    filter runs only inside the window and starts from rest at t_on (a smooth onset).
    """

    kind = "wave"
    applies_wrench = True

    def __init__(
        self,
        axes: Sequence[str] = ("X", "Y", "Z"),
        gain: Any = 10.0,
        damping: Any = 0.1,
        omega_e: Any = 0.8,
        drift_std: Any = 0.0,
        drift_time_constant: Any = 60.0,
        t_on: float = 0.0,
        t_off: float = math.inf,
        frame: str = "ned",
        seed: int | np.random.SeedSequence | np.random.Generator | None = None,
        id: str | None = None,
    ) -> None:
        super().__init__(t_on, t_off, id)
        axes = tuple(axes)
        if not axes or len(set(axes)) != len(axes):
            raise ValueError(f"axes must be distinct names from {AXES}, got {axes}")
        self.axes = axes
        self._idx = np.array([axis_index(a) for a in axes])
        m = len(axes)
        self.gain = vector("gain", gain, m)
        self.damping = vector("damping", damping, m)
        self.omega_e = vector("omega_e", omega_e, m)
        self.drift_std = vector("drift_std", drift_std, m)
        self.drift_time_constant = vector("drift_time_constant", drift_time_constant, m)
        if np.any(self.gain < 0) or np.any(self.drift_std < 0):
            raise ValueError("gain and drift_std must be >= 0")
        if np.any(self.damping <= 0) or np.any(self.omega_e <= 0):
            raise ValueError("damping λ and omega_e must be > 0")
        if np.any(self.drift_time_constant <= 0):
            raise ValueError("drift_time_constant must be > 0")
        self.frame = _frame(frame)
        self._init_rng(seed)
        self.x = np.zeros(2 * m)  # per axis [ξ, ξ̇], y = K_w ξ̇
        self.drift = np.zeros(m)
        self._dt = -1.0
        self._w = np.zeros(6)
        self._out = np.zeros(6)

    @property
    def stationary_std(self) -> np.ndarray:
        """Theoretical std of the first-order wave load per axis, K_w/√(4λω_e)."""
        return self.gain / np.sqrt(4.0 * self.damping * self.omega_e)

    def _discretise(self, dt: float) -> None:
        m = len(self.axes)
        phi = np.zeros((2 * m, 2 * m))  # block diagonal over the axes, state [ξ₁, ξ̇₁, ξ₂, ...]
        root = np.zeros((2 * m, 2 * m))
        for i in range(m):
            w0, lam = self.omega_e[i], self.damping[i]
            A = np.array([[0.0, 1.0], [-(w0**2), -2.0 * lam * w0]])
            vl = np.zeros((4, 4))  # Van Loan (1978): expm([[-A, G Gᵀ], [0, Aᵀ]] dt), G = [0; 1]
            vl[:2, :2] = -A
            vl[1, 3] = 1.0
            vl[2:, 2:] = A.T
            E = scipy.linalg.expm(vl * dt)
            p = E[2:, 2:].T
            Q = p @ E[:2, 2:]
            Q = 0.5 * (Q + Q.T)
            evals, evecs = np.linalg.eigh(Q)  # square root robust to a near-singular Q
            sl = slice(2 * i, 2 * i + 2)
            phi[sl, sl] = p
            root[sl, sl] = evecs * np.sqrt(np.clip(evals, 0.0, None))
        self._phi = phi
        self._root = root
        self._drift_a = np.exp(-dt / self.drift_time_constant)
        self._drift_b = self.drift_std * np.sqrt(-np.expm1(-2.0 * dt / self.drift_time_constant))
        self._dt = dt

    def advance(self, t: float, dt: float) -> None:
        if not self.is_active(t):
            return
        if dt != self._dt:
            if not dt > 0.0:
                raise ValueError(f"dt must be > 0, got {dt!r}")
            self._discretise(dt)
        rng = self._require_rng()
        m = len(self.axes)
        n = rng.standard_normal(3 * m)
        self.x = self._phi @ self.x + self._root @ n[: 2 * m]
        self.drift = self._drift_a * self.drift + self._drift_b * n[2 * m :]

    def load(self) -> np.ndarray:
        """Current loads per axis (first-order wave + drift), in `frame`."""
        return self.gain * self.x[1::2] + self.drift

    def wrench_body(self, t: float, rot_body_to_ned: np.ndarray) -> np.ndarray:
        if not self.is_active(t):
            return _ZERO6
        w = self._w
        w[self._idx] = self.load()
        if self.frame == "body":
            return w
        rotate_to_body(w, rot_body_to_ned, self._out)
        return self._out


class GaussMarkovCurrent(_StochasticMixin, Disturbance):
    """Ocean current, eq (13)-(14): v_c = v̄ + x, ẋ = −μ x + σ_w w per NED axis, |v_c| ≤ v_max.

    First-order Gauss–Markov process with unit-intensity white noise w, discretised exactly:
    x ← e^(−μdt) x + σ_w √((1 − e^(−2μdt))/(2μ)) n, n ~ N(0, 1); the stationary std is
    σ_w/√(2μ) for any dt. `mean` v̄ (m/s), `mu` μ (1/s), `sigma` σ_w (m/s/√s) are NED, per
    axis (scalars apply to all three). The total speed is clamped to `max_speed` by scaling
    the velocity (the state itself is clamped, so it does not wind up). Starts at v̄ unless
    `start_stationary`, which draws x(0) from the stationary distribution. The process evolves
    at all times; the current is reported only inside the window.
    """

    kind = "current"
    applies_current = True
    ambient_flow = True

    def __init__(
        self,
        mean: Any = 0.0,
        mu: Any = 0.05,
        sigma: Any = 0.02,
        max_speed: float = 1.5,
        start_stationary: bool = False,
        t_on: float = 0.0,
        t_off: float = math.inf,
        seed: int | np.random.SeedSequence | np.random.Generator | None = None,
        id: str | None = None,
    ) -> None:
        super().__init__(t_on, t_off, id)
        self.mean = vector("mean", mean, 3)
        self.mu = vector("mu", mu, 3)
        self.sigma = vector("sigma", sigma, 3)
        if np.any(self.mu <= 0):
            raise ValueError(f"mu must be > 0 on every axis, got {self.mu.tolist()}")
        if np.any(self.sigma < 0):
            raise ValueError(f"sigma must be >= 0 on every axis, got {self.sigma.tolist()}")
        self.max_speed = positive("max_speed", max_speed)
        if np.linalg.norm(self.mean) > self.max_speed:
            raise ValueError(f"|mean| {np.linalg.norm(self.mean):.3g} exceeds max_speed")
        self.start_stationary = bool(start_stationary)
        self._init_rng(seed)
        self.x: np.ndarray | None = None if self.start_stationary else np.zeros(3)
        self.velocity = self.mean.copy()
        self._dt = -1.0

    @property
    def stationary_std(self) -> np.ndarray:
        """σ_w/√(2μ) per axis (without the speed clamp)."""
        return self.sigma / np.sqrt(2.0 * self.mu)

    def _state(self) -> np.ndarray:
        if self.x is None:
            self.x = self.stationary_std * self._require_rng().standard_normal(3)
            self._clamp()
        return self.x

    def _clamp(self) -> None:
        assert self.x is not None
        v = self.mean + self.x
        speed = math.sqrt(float(v @ v))
        if speed > self.max_speed:
            v *= self.max_speed / speed
            self.x = v - self.mean
        self.velocity = v

    def advance(self, t: float, dt: float) -> None:
        x = self._state()
        if dt != self._dt:
            if not dt > 0.0:
                raise ValueError(f"dt must be > 0, got {dt!r}")
            a = np.exp(-self.mu * dt)
            self._a = a
            self._b = self.sigma * np.sqrt(-np.expm1(-2.0 * self.mu * dt) / (2.0 * self.mu))
            self._dt = dt
        self.x = self._a * x + self._b * self._require_rng().standard_normal(3)
        self._clamp()

    def current_ned(self, t: float) -> np.ndarray:
        if not self.is_active(t):
            return _ZERO3
        self._state()
        return self.velocity


class WaterJet(_StochasticMixin, Disturbance):
    """A water cannon as a local current: bursts of speed `speed` (m/s) along NED `direction`.

    Burst schedule as `Pulse` (t_on, duration, raised-cosine rise/fall, optional period).
    `jitter` > 0 multiplies each burst's speed by (1 + jitter·n), n ~ N(0, 1) drawn once per
    burst in burst order (clipped at 0), so the numbers do not depend on the step size; it
    needs a generator (seed= or a DisturbanceSet). The jet's push on the vehicle comes from
    the plant's relative-velocity damping, as for any current.
    """

    kind = "water_jet"
    applies_current = True

    def __init__(
        self,
        direction: Any,
        speed: float,
        duration: float,
        t_on: float = 0.0,
        rise_time: float = RISE_TIME_S,
        period: float | None = None,
        jitter: float = 0.0,
        t_off: float = math.inf,
        seed: int | np.random.SeedSequence | np.random.Generator | None = None,
        id: str | None = None,
    ) -> None:
        super().__init__(t_on, t_off, id)
        d = vector("direction", direction, 3)
        norm = float(np.linalg.norm(d))
        if norm == 0.0:
            raise ValueError("direction must be a non-zero 3-vector")
        self.direction = d / norm
        self.speed = nonnegative("speed", speed)
        self.schedule = _BurstSchedule(duration, rise_time, period)
        self.t_off = self.schedule.end(self.t_on, self.t_off)
        self.jitter = nonnegative("jitter", jitter)
        self.stochastic = self.jitter > 0.0
        self._init_rng(seed)
        self._factors: dict[int, float] = {}
        self._key: int | None = None
        self._out = np.zeros(3)

    def _factor(self, k: int) -> float:
        """Burst k's speed factor, a function of (the jet's seed, k) only: the same whatever
        the order and density of queries, and only the bursts asked about are drawn, so time
        and memory stay bounded for any period (the last few are cached)."""
        if self.jitter == 0.0:
            return 1.0
        f = self._factors.get(k)
        if f is None:
            if self._key is None:
                self._key = int(self._require_rng().integers(2**63))
            z = float(np.random.default_rng([self._key, k]).standard_normal())
            f = self._factors[k] = max(0.0, 1.0 + self.jitter * z)
            if len(self._factors) > 8:
                del self._factors[min(self._factors)]
        return f

    def speed_at(self, t: float) -> float:
        """Jet speed (m/s) at time t."""
        if not self.is_active(t):
            return 0.0
        k, shape = self.schedule.shape(t, self.t_on)
        if shape == 0.0:
            return 0.0
        return self.speed * self._factor(k) * shape

    def current_ned(self, t: float) -> np.ndarray:
        s = self.speed_at(t)
        if s == 0.0:
            return _ZERO3
        np.multiply(self.direction, s, out=self._out)
        return self._out


@dataclass(frozen=True, slots=True)
class ActiveItem:
    """One entry of `DisturbanceSet.active`: id, kind and seconds left (inf if open-ended)."""

    id: str
    kind: str
    remaining: float


class DisturbanceSet:
    """A composable collection: sums wrenches and currents, keeps each item's true contribution.

    `wrench_body` and `current_ned` return sums (arrays reused between calls) and record each
    item's part in `last_wrench[id]` / `last_current[id]` (copies) for telemetry.
    """

    def __init__(self, seed: int = 0, items: Iterable[Disturbance] = ()) -> None:
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
            raise ValueError(f"seed must be a non-negative int, got {seed!r}")
        self.seed = int(seed)
        self._items: dict[str, Disturbance] = {}
        self._counter = 0
        self._wrench = np.zeros(6)
        self._current = np.zeros(3)
        self.last_wrench: dict[str, np.ndarray] = {}
        self.last_current: dict[str, np.ndarray] = {}
        self._refresh()
        for item in items:
            self.add(item)

    def rng_for(self, id: str) -> np.random.Generator:
        """The generator the set gives to item `id`: a function of (seed, id) only."""
        key = zlib.crc32(id.encode("utf-8"))
        return generator(np.random.SeedSequence([self.seed, key]))

    def add(self, item: Disturbance) -> str:
        """Add an item (an id is made up from its kind if it has none); return its id."""
        if not isinstance(item, Disturbance):
            raise ValueError(f"not a Disturbance: {item!r}")
        if item.id is None:
            self._counter += 1
            item.id = f"{item.kind}-{self._counter}"
            while item.id in self._items:
                self._counter += 1
                item.id = f"{item.kind}-{self._counter}"
        if item.id in self._items:
            raise ValueError(f"a disturbance with id {item.id!r} already exists")
        if isinstance(item, _StochasticMixin) and item.rng is None:
            item.bind_rng(self.rng_for(item.id))
        self._items[item.id] = item
        self.last_wrench[item.id] = np.zeros(6)
        self.last_current[item.id] = np.zeros(3)
        self._refresh()
        return item.id

    def remove(self, id: str) -> Disturbance:
        """Remove and return the item `id` (KeyError with the known ids if absent)."""
        if id not in self._items:
            raise KeyError(f"no disturbance {id!r}; have {sorted(self._items)}")
        self.last_wrench.pop(id, None)
        self.last_current.pop(id, None)
        item = self._items.pop(id)
        self._refresh()
        return item

    def __getitem__(self, id: str) -> Disturbance:
        return self._items[id]

    def __contains__(self, id: object) -> bool:
        return id in self._items

    def __len__(self) -> int:
        return len(self._items)

    def clear(self) -> list[str]:
        """Remove every item at once (one refresh, not one per item); return their ids."""
        ids = list(self._items)
        self._items.clear()
        self.last_wrench.clear()
        self.last_current.clear()
        self._refresh()
        return ids

    def __iter__(self):
        return iter(self._items.values())

    def _refresh(self) -> None:
        items = self._items.items()
        self._stochastic = [item for item in self._items.values() if item.stochastic]
        self._wrenching = [
            (item, self.last_wrench[id]) for id, item in items if item.applies_wrench
        ]
        self._flowing = [
            (item, self.last_current[id]) for id, item in items if item.applies_current
        ]

    def advance(self, t: float, dt: float) -> None:
        """Advance every stochastic item from t to t + dt."""
        for item in self._stochastic:
            item.advance(t, dt)

    def wrench_body(self, t: float, rot_body_to_ned: np.ndarray) -> np.ndarray:
        """Sum of the items' wrenches (6,), body frame; each part kept in `last_wrench`."""
        total = self._wrench
        total[:] = 0.0
        for item, part in self._wrenching:
            w = item.wrench_body(t, rot_body_to_ned)
            part[:] = w
            total += w
        return total

    def current_ned(self, t: float) -> np.ndarray:
        """Sum of the items' currents (3,), NED, m/s; each part kept in `last_current`."""
        total = self._current
        total[:] = 0.0
        for item, part in self._flowing:
            c = item.current_ned(t)
            part[:] = c
            total += c
        return total

    def ambient_current_ned(self) -> np.ndarray:
        """The part of the last `current_ned` sum from ambient (pressure-driven) flows, NED m/s:
        the current whose acceleration reaches the plant. A new array."""
        total = np.zeros(3)
        for item, part in self._flowing:
            if item.ambient_flow:
                total += part
        return total

    def active(self, t: float) -> list[ActiveItem]:
        """Items active at t, with the seconds left in their windows."""
        return [
            ActiveItem(id, item.kind, item.remaining(t))
            for id, item in self._items.items()
            if item.is_active(t)
        ]

    @classmethod
    def from_params(cls, section: Mapping[str, Any]) -> DisturbanceSet:
        """Build from a plain dict: {"seed": int, "items": [{"kind": ..., **kwargs}, ...]}.

        kinds: time_function, step, pulse, wave, current, water_jet (constructor keywords).
        """
        kinds: dict[str, type[Disturbance]] = {
            c.kind: c for c in (TimeFunctionLoad, Step, Pulse, WaveForce, GaussMarkovCurrent)
        }
        kinds[WaterJet.kind] = WaterJet
        out = cls(seed=section.get("seed", 0))
        for spec in section.get("items", ()):
            spec = dict(spec)
            kind = spec.pop("kind", None)
            if kind not in kinds:
                raise ValueError(f"unknown disturbance kind {kind!r}; known {sorted(kinds)}")
            try:
                out.add(kinds[kind](**spec))
            except TypeError as exc:
                raise ValueError(f"bad arguments for {kind}: {exc}") from None
        return out
