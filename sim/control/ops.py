"""Elementwise math for plain floats or numpy arrays.

The controllers are written once against an `Ops` namespace so the same code runs on plain
Python floats (fastest for one run: numpy's per-call overhead dominates 3-state models) and on
numpy arrays (one array element per scenario, for batches: sim/uvms/lockstep.py runs the
hover controllers, the heave filter, the sensors and the arm servo of B runs on (B,) arrays).
On floats every function is the `math` one or a plain comparison, so the single run's numbers
do not depend on this module. On arrays the transcendental functions are libm's too,
elementwise (sim/control/libm.py says why not numpy's), so a run's numbers do not depend on
the size of the batch it runs in (tests/test_reduced.py, tests/test_gym_vector.py hold the two
equal bit for bit).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from sim.angles import wrap_angle, wrap_angle_array


class _Libm:
    """A libm function elementwise over float64 arrays (sim/control/libm.py), loaded at its
    first call: numba's import and its cache's load cost ~1 s, which a process that never
    runs a batch (the web process, a CLI command) should not pay."""

    __slots__ = ("_f", "name")

    def __init__(self, name: str) -> None:
        self.name = name
        self._f: Callable[..., Any] | None = None

    def __call__(self, *args: Any) -> Any:
        f = self._f
        if f is None:
            from sim.control import libm

            f = self._f = getattr(libm, self.name)
        return f(*args)


def _clip_float(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


@dataclass(frozen=True)
class Ops:
    """The few elementwise functions the controllers need."""

    name: str
    sin: Callable[[Any], Any]
    cos: Callable[[Any], Any]
    clip: Callable[[Any, float, float], Any]
    where: Callable[[Any, Any, Any], Any]
    """where(cond, a, b): a where cond holds, else b (elementwise)."""
    value: Callable[[Any], Any]
    """A number read from an array element: float() on floats (Python floats are faster than
    numpy scalars), unchanged on arrays (a row of B values)."""
    wrap: Callable[[Any], Any]
    """An angle wrapped to (−π, π] (sim/angles.py)."""
    maximum: Callable[[Any, Any], Any]
    copysign: Callable[[Any, Any], Any]
    expm1: Callable[[Any], Any]
    not_: Callable[[Any], Any]
    """Logical not (bool or bool array)."""
    pow: Callable[[Any, Any], Any]
    """x**y (C's pow: Python's float ** float; never numpy's `power`, module docstring)."""

    # one instance per kind: a copy, deep copy or pickle (snapshots) is the module's own, so
    # `ops is FLOAT_OPS` holds after a restore
    def __reduce__(self) -> tuple[Any, tuple[str]]:
        return _by_name, (self.name,)

    def __copy__(self) -> Ops:
        return self

    def __deepcopy__(self, memo: dict) -> Ops:
        return self


def _clip_array(x: Any, lo: float, hi: float) -> Any:
    # two ufunc calls: np.clip's Python-level wrapper costs more than the work on small arrays
    return np.minimum(np.maximum(x, lo), hi)


def _where_float(cond: bool, a: float, b: float) -> float:
    return a if cond else b


def _not(x: bool) -> bool:
    return not x


FLOAT_OPS = Ops(
    "float", math.sin, math.cos, _clip_float, _where_float, float, wrap_angle, max,
    math.copysign, math.expm1, _not, math.pow,
)  # fmt: skip
ARRAY_OPS = Ops(
    "array", _Libm("sin"), _Libm("cos"), _clip_array, np.where, np.asarray, wrap_angle_array,
    np.maximum, np.copysign, _Libm("expm1"), np.logical_not, _Libm("pow"),
)  # fmt: skip


def _by_name(name: str) -> Ops:
    return {"float": FLOAT_OPS, "array": ARRAY_OPS}[name]
