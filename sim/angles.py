"""Angle helpers shared by the controllers, the sensors and the simulation (rad)."""

from __future__ import annotations

import math

import numpy as np

TWO_PI = 2.0 * math.pi


def wrap_angle(a: float) -> float:
    """Wrap to (−π, π]."""
    w = math.fmod(a + math.pi, TWO_PI)
    if w <= 0.0:
        w += TWO_PI
    return w - math.pi


def wrap_angle_array(a: np.ndarray) -> np.ndarray:
    """`wrap_angle` elementwise (np.fmod is C's fmod, as math.fmod: the same numbers)."""
    w = np.fmod(np.asarray(a, dtype=float) + math.pi, TWO_PI)
    w = np.where(w <= 0.0, w + TWO_PI, w)
    return w - math.pi
