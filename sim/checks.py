"""The scalar and vector argument checks of the simulator's classes (one set, one wording).

Input from files and the network is validated by pydantic models at the boundary
(`sim.schema`, `sim.uvms.disturbance_specs`, `backend.commands`); these guard the classes'
invariants when they are built directly (scripts, tests) and name the argument at fault.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def number(name: str, value: Any, minimum: float | None = None, strict: bool = False) -> float:
    """`value` as a finite float; with `minimum`, at least it (above it if `strict`)."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {value!r}")
    if minimum is not None and (x <= minimum if strict else x < minimum):
        raise ValueError(f"{name} must be {'>' if strict else '>='} {minimum:g}, got {value!r}")
    return x


def positive(name: str, value: Any) -> float:
    """A finite float > 0."""
    return number(name, value, 0.0, strict=True)


def nonnegative(name: str, value: Any) -> float:
    """A finite float >= 0."""
    return number(name, value, 0.0)


def vector(name: str, value: Any, size: int) -> np.ndarray:
    """A finite float vector of `size` (a scalar is repeated)."""
    v = np.array(value, dtype=float).reshape(-1)
    if v.size == 1:
        v = np.full(size, v[0])
    if v.shape != (size,) or not np.all(np.isfinite(v)):
        raise ValueError(f"{name} must be a finite scalar or {size}-vector, got {value!r}")
    return v
