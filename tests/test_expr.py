"""Time expressions: bounded cost, and an interval enclosure that holds wherever it accepts."""

from __future__ import annotations

import ast
import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pydantic import TypeAdapter, ValidationError

from sim.expr import (
    MAX_DEPTH,
    MAX_LENGTH,
    MAX_NODES,
    ExpressionError,
    TimeFunction,
    compile_time_function,
)
from sim.uvms.disturbance_specs import LOAD_LIMIT, DisturbanceSpec

SPEC = TypeAdapter(DisturbanceSpec)


@pytest.mark.parametrize(
    ("text", "window", "reason"),
    [
        # each of these once reached the physics loop and ended it
        ("1e16*sin(pi*t)", (0.0, math.inf), "beyond the limit"),  # zero at every integer t
        ("sqrt(cos(t)+0.9)", (0.0, math.inf), "sqrt of a value that can be negative"),
        ("9**9**9", (0.0, 1.0), "overflows"),
        ("1/(t-5)", (0.0, 10.0), "divides by a value that can be zero"),
        ("tan(t)", (0.0, 2.0), "pole of tan"),
        ("exp(t)", (0.0, math.inf), "grows without bound"),
        ("(t-1)**0.5", (0.0, 4.0), "non-integer power"),
        ("t", (0.0, math.inf), "grows without bound"),  # past 500, and past any bound
        # grows slowly: below 500 N for 58 days, but an open window has no end
        ("1e-4*t", (0.0, math.inf), "grows without bound"),
    ],
)
def test_rejected_with_the_reason(text, window, reason):
    with pytest.raises(ExpressionError, match=reason):
        compile_time_function(text, *window, limit=LOAD_LIMIT)


@pytest.mark.parametrize(
    ("text", "lo", "hi"),
    [("5*sin(0.1*t) + 6*cos(0.3*t)", -11.0, 11.0), ("exp(-t)", 0.0, 1.0), ("1/(t+1)", 0.0, 1.0),
     ("2**(-t)", 0.0, 1.0), ("sin(t)*exp(-0.1*t)", -1.0, 1.0), ("1/sqrt(t+1)", 0.0, 1.0)],
)  # fmt: skip
def test_open_windows_are_enclosed_up_to_infinity(text, lo, hi):
    """An open-ended window is checked as such (no horizon): bounded expressions pass, with an
    enclosure that holds at any t, however late."""
    f = compile_time_function(text, 0.0, math.inf, limit=LOAD_LIMIT)
    b = f.bounds(0.0, math.inf)
    assert lo <= b[0] <= b[1] <= hi
    for t in (0.0, 1.0, 1e3, 1e7, 1e12):
        assert b[0] - 1e-12 <= f(t) <= b[1] + 1e-12


def test_the_papers_moment_is_enclosed_tightly():
    f = compile_time_function("5*sin(0.1*t) + 6*cos(0.3*t)", 20.0, 40.0, limit=LOAD_LIMIT)
    lo, hi = f.bounds(20.0, 40.0)
    samples = [f(20.0 + 0.01 * i) for i in range(2001)]
    assert lo <= min(samples) and max(samples) <= hi
    assert hi - lo <= 11.0 * 2  # no wider than the sum of the two amplitudes
    # the same expression over a window where it is defined only in part is still fine: t only
    # appears inside sin and cos
    compile_time_function("5*sin(0.1*t) + 6*cos(0.3*t)", limit=LOAD_LIMIT)


def test_a_window_makes_a_growing_expression_acceptable():
    assert compile_time_function("t", 0.0, 100.0, limit=LOAD_LIMIT).bounds(0.0, 100.0) == (
        0.0,
        100.0,
    )
    assert compile_time_function("t**0.5", 0.0, 4.0).bounds(0.0, 4.0) == (0.0, 2.0)


def test_cost_is_bounded_before_anything_is_evaluated():
    with pytest.raises(ExpressionError, match="characters"):
        TimeFunction("t+" * MAX_LENGTH + "t")
    with pytest.raises(ExpressionError, match="parts"):
        TimeFunction("+".join(["1"] * MAX_NODES))
    with pytest.raises(ExpressionError, match="nests deeper"):
        TimeFunction("-" * (MAX_DEPTH + 1) + "t")
    with pytest.raises(ExpressionError, match="not allowed"):
        TimeFunction("t if t else 1")
    with pytest.raises(ExpressionError, match="only numbers"):
        TimeFunction("True*t")
    # every literal is a float, so `**` can only overflow, never build a big integer
    tree = TimeFunction("9**9**9")._tree
    assert all(isinstance(n.value, float) for n in ast.walk(tree) if isinstance(n, ast.Constant))


def test_request_bodies_use_the_window_and_the_limit():
    def body(expr: str, **extra) -> dict:
        return {"kind": "time_function", "expression": expr, "axis": "Z", **extra}

    SPEC.validate_python(body("t", t_on=0, t_off=100))  # |t| <= 100 there
    with pytest.raises(ValidationError, match="without bound"):
        SPEC.validate_python(body("t", t_on=0))  # open-ended: grows past the limit
    with pytest.raises(ValidationError, match="sqrt"):
        SPEC.validate_python(body("sqrt(cos(t)+0.9)"))
    with pytest.raises(ValidationError, match="overflows"):
        SPEC.validate_python(body("9**9**9"))


# -- soundness: wherever the checker accepts, every sampled value is finite and enclosed ------

_LEAVES = st.one_of(
    st.just("t"),
    st.just("pi"),
    st.floats(-20, 20, allow_nan=False).map(lambda x: f"{x:.3g}"),
    st.integers(-4, 4).map(str),
)


def _grow(inner: st.SearchStrategy[str]) -> st.SearchStrategy[str]:
    op = st.sampled_from(["+", "-", "*", "/", "**"])
    fn = st.sampled_from(["sin", "cos", "tan", "exp", "sqrt", "tanh", "abs"])
    return st.one_of(
        st.tuples(inner, op, inner).map(lambda p: f"({p[0]}){p[1]}({p[2]})"),
        st.tuples(fn, inner).map(lambda p: f"{p[0]}({p[1]})"),
        inner.map(lambda s: f"-({s})"),
    )


EXPRESSIONS = st.recursive(_LEAVES, _grow, max_leaves=8)


@settings(
    max_examples=400, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)
@given(
    text=EXPRESSIONS,
    t_on=st.floats(0, 100),
    width=st.floats(0, 50),
    fractions=st.lists(st.floats(0, 1), min_size=1, max_size=20),
)
def test_accepted_expressions_are_defined_and_enclosed(text, t_on, width, fractions):
    t_off = t_on + width
    try:
        f = compile_time_function(text, t_on, t_off)
    except ExpressionError:
        return
    lo, hi = f.bounds(t_on, t_off)
    slack = 1e-6 * max(1.0, abs(lo), abs(hi))  # rounding, amplified near sqrt's 0
    for x in [0.0, 1.0, *fractions]:
        t = min(t_on + x * width, t_off)
        v = f(t)  # never raises where the enclosure accepted
        assert math.isfinite(v)
        assert lo - slack <= v <= hi + slack, (text, t, v, lo, hi)
