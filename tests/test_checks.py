"""The shared argument checks and axis names (sim/checks.py, sim/axes.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.axes import AXES, axis_index
from sim.checks import nonnegative, number, positive, vector
from sim.uvms import disturbance_specs, disturbances, thrusters


def test_numbers_name_the_argument():
    assert number("x", "2.5") == 2.5 and positive("x", 1e-9) == 1e-9 and nonnegative("x", 0) == 0
    for bad, check in ((math.nan, number), (math.inf, number), ("deep", number), (0.0, positive),
                       (-1e-9, nonnegative), (None, number)):  # fmt: skip
        with pytest.raises(ValueError, match=r"^x must be"):
            check("x", bad)
    with pytest.raises(ValueError, match=">= 2"):
        number("x", 1.0, minimum=2.0)


def test_vectors():
    np.testing.assert_array_equal(vector("v", 2.0, 3), [2.0, 2.0, 2.0])
    np.testing.assert_array_equal(vector("v", [1, 2, 3], 3), [1.0, 2.0, 3.0])
    for bad in ([1, 2], [1, math.nan, 3]):
        with pytest.raises(ValueError, match="v must be a finite scalar or 3-vector"):
            vector("v", bad, 3)


def test_one_list_of_axes_everywhere():
    assert AXES == ("X", "Y", "Z", "K", "M", "N") and axis_index("N") == 5
    with pytest.raises(ValueError, match="axis must be one of"):
        axis_index("Q")
    assert disturbances.AXES is AXES and thrusters.AXES is AXES
    assert disturbance_specs.Axis.__args__ == AXES
