"""C's libm functions elementwise over float64 arrays, for `ARRAY_OPS` (sim/control/ops.py).

Each is compiled by numba, whose `math.sin` (`x ** y`, ...) calls libm as Python's `math` does,
so each element gets the bits the float path gets. numpy's own ufuncs do not promise that: on
a CPU with AVX-512 its float64 `power` and `expm1` (and `exp`, `log`, `tanh`, ...) run SIMD code
that differs from libm in the last bit for a few percent of arguments, and a run's numbers then
depend on the size of the batch it ran in. Their cost on arrays of a batch's size (64) is
numpy's, ~1.5-2 µs a call.
"""

from __future__ import annotations

import math

import numba as nb


@nb.vectorize(["float64(float64)"], cache=True)
def sin(x: float) -> float:
    return math.sin(x)


@nb.vectorize(["float64(float64)"], cache=True)
def cos(x: float) -> float:
    return math.cos(x)


@nb.vectorize(["float64(float64)"], cache=True)
def expm1(x: float) -> float:
    return math.expm1(x)


@nb.vectorize(["float64(float64, float64)"], cache=True)
def pow(x: float, y: float) -> float:
    return x**y
