"""Elementwise math for plain floats or numpy arrays.

The controllers are written once against an `Ops` namespace so the same code runs on plain
Python floats (fastest for one run: numpy's per-call overhead dominates 3-state models) and on
numpy arrays (one array element per scenario, for batches).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np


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


def _clip_array(x: Any, lo: float, hi: float) -> Any:
    # two ufunc calls: np.clip's Python-level wrapper costs more than the work on small arrays
    return np.minimum(np.maximum(x, lo), hi)


def _where_float(cond: bool, a: float, b: float) -> float:
    return a if cond else b


FLOAT_OPS = Ops("float", math.sin, math.cos, _clip_float, _where_float)
ARRAY_OPS = Ops("array", np.sin, np.cos, _clip_array, np.where)
