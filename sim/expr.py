"""Safe time expressions for scenario files, e.g. the paper's "5*sin(0.1*t) + 6*cos(0.3*t)".

Only numbers, the variable `t`, + - * / ** and a few math functions are accepted; anything else
is rejected with a message naming the offending part. The validated tree is compiled once into a
plain Python function of t.
"""

from __future__ import annotations

import ast
import math
from collections.abc import Callable

import numpy as np

FUNCTIONS: dict[str, Callable[[float], float]] = {
    "sin": math.sin,
    "cos": math.cos,
    "tan": math.tan,
    "exp": math.exp,
    "sqrt": math.sqrt,
    "tanh": math.tanh,
    "abs": abs,
}
CONSTANTS = {"pi": math.pi, "e": math.e}
_ALLOWED = (
    ast.Expression,
    ast.BinOp,
    ast.UnaryOp,
    ast.Add,
    ast.Sub,
    ast.Mult,
    ast.Div,
    ast.Pow,
    ast.USub,
    ast.UAdd,
    ast.Call,
    ast.Name,
    ast.Load,
    ast.Constant,
)


class ExpressionError(ValueError):
    """The expression is not a valid function of t."""


def _validated(text: str) -> ast.Expression:
    """Parse `text` and check every node against the allowed set."""
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise ExpressionError(f"not a valid expression: {text!r} ({exc.msg})") from None
    for node in ast.walk(tree):
        if not isinstance(node, _ALLOWED):
            raise ExpressionError(f"{type(node).__name__} is not allowed in {text!r}")
        if isinstance(node, ast.Constant) and not isinstance(node.value, int | float):
            raise ExpressionError(f"only numbers are allowed as constants in {text!r}")
        if isinstance(node, ast.Name) and node.id not in FUNCTIONS | CONSTANTS | {"t": None}:
            raise ExpressionError(f"unknown name {node.id!r} in {text!r} (use t, pi, e)")
        if isinstance(node, ast.Call) and (
            not isinstance(node.func, ast.Name)
            or node.func.id not in FUNCTIONS
            or len(node.args) != 1
            or node.keywords
        ):
            raise ExpressionError(f"only one-argument calls of {sorted(FUNCTIONS)} in {text!r}")
    return tree


def compile_time_function(text: str) -> Callable[[float], float]:
    """Validate `text` and return f(t) -> float."""
    code = compile(_validated(text), "<expression>", "eval")
    env = {"__builtins__": {}, **FUNCTIONS, **CONSTANTS}

    def f(t: float) -> float:
        return float(eval(code, env, {"t": t}))

    try:
        value = f(0.0)
    except (ArithmeticError, ValueError) as exc:
        raise ExpressionError(f"{text!r} cannot be evaluated at t = 0: {exc}") from None
    if not math.isfinite(value):
        raise ExpressionError(f"{text!r} is not finite at t = 0")
    return f


ARRAY_FUNCTIONS: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "sin": np.sin,
    "cos": np.cos,
    "tan": np.tan,
    "exp": np.exp,
    "sqrt": np.sqrt,
    "tanh": np.tanh,
    "abs": np.abs,
}


def compile_array_function(text: str) -> Callable[[np.ndarray], np.ndarray]:
    """Validate `text` (as `compile_time_function` does) and return f(t) over a numpy array
    of times: one vectorised evaluation instead of one Python call per sample (batched runs
    tabulate k(t) once). Values agree with the scalar function to rounding."""
    compile_time_function(text)  # the same checks, including finiteness at t = 0
    code = compile(_validated(text), "<expression>", "eval")
    env = {"__builtins__": {}, **ARRAY_FUNCTIONS, **CONSTANTS}

    def f(t: np.ndarray) -> np.ndarray:
        with np.errstate(all="ignore"):
            return np.asarray(eval(code, env, {"t": t}), dtype=float) + 0.0 * t

    return f
