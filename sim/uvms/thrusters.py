"""Thruster geometry, thrust allocation with saturation, and first-order thruster lag.

Frames and order: NED body frame (x forward, y starboard, z down), wrench τ = [X, Y, Z, K, M, N]
in N and N·m about the body origin (centre of buoyancy), thrusts T in N along each thruster's
positive direction.

- `ThrusterLayout`: the thrust configuration matrix B (6×n), column i = [dᵢ; rᵢ × dᵢ]
  (docs/errata.md 1: the paper's matrix (4) makes K and N copies of Z and X).
- `Allocator`: right pseudo-inverse on the controlled rows only (erratum 2), then per-thruster
  limits −T_rev ≤ Tᵢ ≤ T_fwd with wrench priorities (see the class docstring).
- `ThrusterBank`: the thrusters' first-order lag, discretised exactly, and the actual wrench B T.

Per-step cost: `Allocator.allocate` works on plain Python floats (for four thrusters that beats
a chain of tiny numpy calls) and has a fast path when nothing saturates; `ThrusterBank.step` is
four in-place numpy operations on preallocated buffers.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from operator import mul
from typing import Any

import numpy as np

from sim.axes import AXES, AXIS_INDEX
from sim.checks import positive


def wrench_of(B: np.ndarray, thrust: np.ndarray, out: np.ndarray) -> np.ndarray:
    """out = B · thrust (6,) for one run's thrusts (n,), or (6, R) column by column for R
    runs in lockstep (sim/uvms/lockstep.py): each column gets the single run's numbers. One
    matrix-matrix product would sum in another order (BLAS gemm against gemv) and differ
    in the last bit, so a batched run would drift from its single run."""
    if thrust.ndim == 1:
        return np.dot(B, thrust, out=out)
    for i in range(thrust.shape[1]):
        out[:, i] = np.dot(B, np.ascontiguousarray(thrust[:, i]))
    return out


class ThrusterLayout:
    """Positions rᵢ (m) and unit directions dᵢ of n thrusters in the NED body frame."""

    def __init__(self, positions: Any, directions: Any) -> None:
        r = np.asarray(positions, dtype=float)
        d = np.asarray(directions, dtype=float)
        if r.ndim != 2 or r.shape[1] != 3 or d.shape != r.shape or r.shape[0] < 1:
            raise ValueError(
                f"positions and directions must both be (n, 3), got {r.shape} and {d.shape}"
            )
        if not (np.all(np.isfinite(r)) and np.all(np.isfinite(d))):
            raise ValueError("thruster positions and directions must be finite")
        norms = np.linalg.norm(d, axis=1)
        if np.any(np.abs(norms - 1.0) > 1e-6):
            raise ValueError(f"thruster directions must be unit vectors, norms {norms.tolist()}")
        self.positions = r
        self.directions = d
        self.n = r.shape[0]
        # B = [d; r × d] column by column (Fossen 2011, §11.2.1 thrust configuration matrix).
        self.matrix = np.vstack([d.T, np.cross(r, d).T])
        self.matrix.setflags(write=False)

    @classmethod
    def from_params(cls, section: Mapping[str, Any]) -> ThrusterLayout:
        """Build the reference four-thruster layout from the `[thrusters]` section of uvms.toml.

        1, 2: stern horizontal thrusters at ±α to x; 3, 4: vertical thrusters at ±β to −z
        (positive thrust pushes the vehicle up), lever arms L1..L6 as in the file's comment.
        """
        L1, L2, L3, L4, L5, L6 = (float(section[f"L{i}"]) for i in range(1, 7))
        a = math.radians(float(section["alpha_deg"]))
        b = math.radians(float(section["beta_deg"]))
        ca, sa, cb, sb = math.cos(a), math.sin(a), math.cos(b), math.sin(b)
        positions = [[-L1, -L2, L3], [-L1, L2, L3], [-L4, -L5, -L6], [-L4, L5, -L6]]
        directions = [[ca, -sa, 0.0], [ca, sa, 0.0], [0.0, -sb, -cb], [0.0, sb, -cb]]
        return cls(positions, directions)


@dataclass(frozen=True, slots=True)
class Allocation:
    """One allocation, for telemetry and tests (the hot path keeps these on the Allocator)."""

    thrust: np.ndarray  # (n,) N, commanded thrusts within limits
    saturated: tuple[bool, ...]  # thruster i sits at its forward or reverse limit
    achieved: np.ndarray  # (6,) B T, the wrench the commanded thrusts produce
    scales: tuple[float, ...]  # fraction of each priority level's demand that was kept


class Allocator:
    """Map a demanded wrench to thrusts: T = B_c⁺ τ_c, with per-thruster limits and priorities.

    B_c holds the rows of B for the controlled DOFs (default X, Z, K, N) and
    B_c⁺ = B_cᵀ(B_c B_cᵀ)⁻¹ (right pseudo-inverse, minimum-norm thrusts). Demands on the
    uncontrolled DOFs (Y, M) are ignored; they come along as coupling.

    Saturation, by priority levels (default (Z, N) before (X, K)): the thrust vector is the sum
    of one linear part per level, tᵏ = B_c⁺ τ_c restricted to that level's DOFs. Level by level,
    the largest sₖ ∈ [0, 1] is kept such that Σ_{j≤k} sⱼ tʲ stays within [−T_rev, T_fwd] for
    every thruster. Within a level this is uniform scaling, so the direction of that level's
    wrench is kept exactly (no clipping distortion, no cross-coupling into other DOFs), and a
    large surge or roll demand can never take thrust away from depth and heading, which hover
    mode needs most. Everything feasible is reproduced exactly (all sₖ = 1). A single level
    with all DOFs gives plain uniform scaling; (("Z",), ("N",), ("X", "K")) would put depth
    strictly before heading (by default a heave saturation scales N with Z). The limits hold;
    `saturated` flags the thrusters that ended within 1e-9 N of a limit when some sₖ < 1.
    """

    def __init__(
        self,
        B: Any,
        controlled: Sequence[str] = ("X", "Z", "K", "N"),
        *,
        max_forward: float,
        max_reverse: float,
        priorities: Sequence[Sequence[str]] | None = (("Z", "N"), ("X", "K")),
    ) -> None:
        B = np.asarray(B, dtype=float)
        if B.ndim != 2 or B.shape[0] != 6 or not np.all(np.isfinite(B)):
            raise ValueError(f"B must be a finite 6×n matrix, got shape {B.shape}")
        controlled = tuple(controlled)
        unknown = [a for a in controlled if a not in AXIS_INDEX]
        if unknown or len(set(controlled)) != len(controlled) or not controlled:
            raise ValueError(f"controlled must be distinct names from {AXES}, got {controlled}")
        self.max_forward = positive("max_forward", max_forward)
        self.max_reverse = positive("max_reverse", max_reverse)
        rows = [AXIS_INDEX[a] for a in controlled]
        Bc = B[rows, :]
        if np.linalg.matrix_rank(Bc) < len(rows):
            raise ValueError(f"rows {controlled} of B are not independent: no right inverse")
        self.B = B
        self.n = B.shape[1]
        self.controlled = controlled
        self.pinv = Bc.T @ np.linalg.inv(Bc @ Bc.T)  # (n, len(controlled))
        if priorities is None:
            priorities = (controlled,)
        levels = [tuple(level) for level in priorities]
        flat = [a for level in levels for a in level]
        if sorted(flat) != sorted(controlled) or len(set(flat)) != len(flat):
            raise ValueError(f"priorities {levels} must partition the controlled DOFs {controlled}")
        self.priorities = tuple(levels)
        # Per level: the wrench indices and the matching columns of B_c⁺, row by row.
        self._levels = []
        for level in levels:
            cols = [controlled.index(a) for a in level]
            level_rows = [tuple(float(x) for x in row) for row in self.pinv[:, cols]]
            self._levels.append(([AXIS_INDEX[a] for a in level], level_rows))
        self._hi = self.max_forward
        self._lo = -self.max_reverse
        self._rows = rows
        self._pinv_rows = [tuple(float(x) for x in row) for row in self.pinv]
        self.thrust = np.zeros(self.n)
        self.scales = [1.0] * len(levels)
        self.saturated = [False] * self.n

    @classmethod
    def from_params(cls, section: Mapping[str, Any], **kwargs: Any) -> Allocator:
        """Layout and limits from the `[thrusters]` section of uvms.toml."""
        layout = ThrusterLayout.from_params(section)
        return cls(
            layout.matrix,
            max_forward=section["max_forward"],
            max_reverse=section["max_reverse"],
            **kwargs,
        )

    def allocate(self, tau: Sequence[float]) -> np.ndarray:
        """Thrust commands (N) for the demanded 6-vector wrench τ; hot path.

        Returns `self.thrust`, an (n,) array reused and overwritten on each call (copy it to keep
        it); `self.scales` and `self.saturated` describe the saturation of this call.
        """
        if isinstance(tau, np.ndarray):
            tau = tau.tolist()
        hi, lo = self._hi, self._lo
        # Fast path: the unconstrained minimum-norm solution is within the limits.
        tc = [tau[i] for i in self._rows]
        full = [sum(map(mul, row, tc)) for row in self._pinv_rows]
        if min(full) >= lo and max(full) <= hi:
            self.thrust[:] = full
            self.scales = [1.0] * len(self._levels)
            self.saturated = [False] * self.n
            return self.thrust
        if not math.isfinite(sum(tc)):  # NaN never passes the test above: checked only here
            raise ValueError(f"demanded wrench must be finite, got {tau!r}")
        base = [0.0] * self.n
        scales = []
        for idxs, level_rows in self._levels:
            demand = [tau[i] for i in idxs]
            part = [sum(map(mul, row, demand)) for row in level_rows]
            # Largest s in [0, 1] with lo <= base + s part <= hi (base already within limits).
            # The 1e-9 N slack keeps round-off parts (≈1e-17 N on an idle thruster already at
            # a limit) from zeroing the whole level; the final clip absorbs the slack.
            s = 1.0
            for b, p in zip(base, part, strict=True):
                if p * s > hi - b + 1e-9:
                    s = (hi - b) / p
                elif p * s < lo - b - 1e-9:
                    s = (lo - b) / p
            s = max(s, 0.0)
            scales.append(s)
            base = [b + s * p for b, p in zip(base, part, strict=True)]
        clipped = min(scales) < 1.0
        thrust = [min(max(b, lo), hi) for b in base]  # the min/max guards round-off only
        self.thrust[:] = thrust
        self.scales = scales
        self.saturated = [clipped and (t >= hi - 1e-9 or t <= lo + 1e-9) for t in thrust]
        return self.thrust

    def achieved(self, thrust: Sequence[float] | None = None) -> np.ndarray:
        """B T (6,), the wrench of the given (default: last allocated) thrusts."""
        t = self.thrust if thrust is None else np.asarray(thrust, dtype=float)
        return self.B @ t

    def solve(self, tau: Sequence[float]) -> Allocation:
        """`allocate` plus a self-contained report (for telemetry and tests, not the hot path)."""
        thrust = self.allocate(tau).copy()
        return Allocation(
            thrust=thrust,
            saturated=tuple(self.saturated),
            achieved=self.B @ thrust,
            scales=tuple(self.scales),
        )


class ThrusterBank:
    """First-order thrust lag τ_T Ṫ = T_cmd − T per thruster, and the actual wrench B T.

    Exact discretisation for a command held over the step (zero-order hold):
    T ← T + (1 − e^(−dt/τ_T)) (T_cmd − T); exact for any dt, so the lag does not depend on
    the step size. The gain is cached for the last dt. `wrench` ((6,) array, N and N·m, body
    frame) is the true wrench of the actual thrusts `thrust`, the one the plant should apply.
    Both buffers are reused: four in-place numpy operations per step, no allocation.
    """

    def __init__(self, B: Any, time_constant: float) -> None:
        B = np.asarray(B, dtype=float)
        if B.ndim != 2 or B.shape[0] != 6 or not np.all(np.isfinite(B)):
            raise ValueError(f"B must be a finite 6×n matrix, got shape {B.shape}")
        self.time_constant = positive("time_constant", time_constant)
        self.B = np.ascontiguousarray(B)
        self.n = B.shape[1]
        self.thrust = np.zeros(self.n)
        self.wrench = np.zeros(6)
        self._tmp = np.zeros(self.n)
        self._dt = -1.0
        self._gain = 0.0

    @classmethod
    def from_params(cls, section: Mapping[str, Any]) -> ThrusterBank:
        """Layout and lag from the `[thrusters]` section of uvms.toml."""
        return cls(ThrusterLayout.from_params(section).matrix, section["time_constant"])

    def reset(self, thrust: Sequence[float] | None = None) -> None:
        """Set the actual thrusts (default zero) and recompute the wrench."""
        values = np.zeros(self.n) if thrust is None else np.asarray(thrust, dtype=float)
        if values.shape != (self.n,) or not np.all(np.isfinite(values)):
            raise ValueError(f"expected {self.n} finite thrusts, got {values!r}")
        self.thrust[:] = values
        np.dot(self.B, self.thrust, out=self.wrench)

    def step(self, command: Any, dt: float) -> np.ndarray:
        """Advance the thrusts by dt (s) towards `command` (N, (n,)); return `self.wrench`."""
        if dt != self._dt:
            if not dt > 0.0:
                raise ValueError(f"dt must be > 0, got {dt!r}")
            self._dt = dt
            self._gain = -math.expm1(-dt / self.time_constant)
        tmp, thrust = self._tmp, self.thrust
        np.subtract(command, thrust, out=tmp)
        np.multiply(tmp, self._gain, out=tmp)
        np.add(thrust, tmp, out=thrust)
        wrench_of(self.B, thrust, self.wrench)
        return self.wrench
