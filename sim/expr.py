"""Safe time expressions for scenario files and requests, e.g. "5*sin(0.1*t) + 6*cos(0.3*t)".

Only numbers, the variable `t` (s of sim time), + - * / ** and a few one-argument math functions
are accepted; anything else is rejected with a message naming the offending part.

Bounded cost. The text is at most `MAX_LENGTH` characters, its tree at most `MAX_NODES` nodes
and `MAX_DEPTH` levels deep, and every number is a float (integer literals are converted), so
one evaluation is a fixed handful of float operations: `9**9**9` overflows in floats at once
instead of building a huge integer.

Bounded value. `TimeFunction.bounds(t_lo, t_hi)` encloses the expression's value over a window
of t by interval arithmetic (each operation maps an interval [lo, hi] to one that contains every
value it can take): rigorous up to floating-point rounding, conservative (sin(t) − sin(t) gives
[−2, 2]), and O(nodes). It raises `ExpressionError` where the expression is undefined or unbounded
anywhere in the window: a division by an interval containing 0, sqrt of a possibly negative
value, a negative base under a fractional power, tan across a pole, exp or a power that
overflows. Sampling at a few times would miss `1e16*sin(pi*t)` (zero at integer t) or
`sqrt(cos(t)+0.9)` (undefined for a tenth of each period); the enclosure does not.
An open-ended window is checked as such, up to t = ∞ (`5*sin(0.1*t)`, `exp(-t)` and `1/t`
pass; `1e-4*t` is refused however slowly it grows): a disturbance accepted is bounded for as
long as it acts, not only over some horizon.
"""

from __future__ import annotations

import ast
import math
from collections.abc import Callable

import numpy as np

MAX_LENGTH = 200
MAX_NODES = 100
MAX_DEPTH = 24

FUNCTIONS: dict[str, Callable[[float], float]] = {
    "sin": math.sin,
    "cos": math.cos,
    "tan": math.tan,
    "exp": math.exp,
    "sqrt": math.sqrt,
    "tanh": math.tanh,
    "abs": abs,
}
ARRAY_FUNCTIONS: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "sin": np.sin,
    "cos": np.cos,
    "tan": np.tan,
    "exp": np.exp,
    "sqrt": np.sqrt,
    "tanh": np.tanh,
    "abs": np.abs,
}  # the same names as FUNCTIONS, over arrays of t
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
    """The expression is not a valid, bounded function of t."""


Interval = tuple[float, float]


def _finite(iv: Interval, what: str) -> Interval:
    lo, hi = iv
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise ExpressionError(f"{what} grows without bound over the window")
    return iv


def _sound(iv: Interval) -> Interval:
    """An intermediate interval with a NaN end (∞ − ∞, 0·∞ at an open end) as the whole line:
    still an enclosure. Intermediate values may be unbounded over an open-ended window (0.1*t
    for t ≥ 0); only the expression's value must be bounded (`bounds`)."""
    lo, hi = iv
    if math.isnan(lo) or math.isnan(hi):
        return -math.inf, math.inf
    return iv


def _mul(a: Interval, b: Interval) -> Interval:
    p = (a[0] * b[0], a[0] * b[1], a[1] * b[0], a[1] * b[1])
    return min(p), max(p)


def _div(a: Interval, b: Interval, what: str) -> Interval:
    if b[0] <= 0.0 <= b[1]:
        raise ExpressionError(f"{what} divides by a value that can be zero")
    return _mul(a, (1.0 / b[1], 1.0 / b[0]))


def _monotone(f: Callable[[float], float], iv: Interval, what: str) -> Interval:
    try:
        return f(iv[0]), f(iv[1])
    except OverflowError:
        raise ExpressionError(f"{what} overflows over the window") from None


def _periodic(f: Callable[[float], float], iv: Interval, phase: float) -> Interval:
    """The range of f = sin or cos over iv; f(x) = cos(x − phase), so its extrema sit where
    x − phase is a multiple of π. The ends are f's own values, as the runtime computes them."""
    if not (math.isfinite(iv[0]) and math.isfinite(iv[1])) or iv[1] - iv[0] >= 2.0 * math.pi:
        return -1.0, 1.0
    vals = [f(iv[0]), f(iv[1])]
    k = math.ceil((iv[0] - phase) / math.pi)
    while k * math.pi + phase <= iv[1]:  # at most 2 extrema in less than a period
        vals.append(1.0 if k % 2 == 0 else -1.0)
        k += 1
    return min(vals), max(vals)


def _pow(a: Interval, b: Interval, what: str) -> Interval:
    if b[0] == b[1] and float(b[0]).is_integer() and abs(b[0]) <= 64:
        n = int(b[0])
        if n < 0:
            return _div((1.0, 1.0), _pow(a, (float(-n), float(-n)), what), what)
        try:
            ends = (a[0] ** n, a[1] ** n)
        except OverflowError:
            raise ExpressionError(f"{what} overflows over the window") from None
        if n % 2 == 0 and a[0] < 0.0 < a[1]:
            return 0.0, max(ends)
        return min(ends), max(ends)
    if a[0] >= 0.0 and b[0] > 0.0:
        # x**y rises with x (x >= 0, y > 0) and is monotone in y: the extremes sit at corners
        try:
            return min(a[0] ** b[0], a[0] ** b[1]), max(a[1] ** b[0], a[1] ** b[1])
        except OverflowError:
            raise ExpressionError(f"{what} overflows over the window") from None
    if a[0] <= 0.0:
        raise ExpressionError(
            f"{what} raises a value that can be negative (or zero, to a power that can be"
            " negative) to a non-integer power"
        )
    # x**y = exp(y log x) for x > 0
    log_a = (math.log(a[0]), math.log(a[1]))
    return _monotone(math.exp, _sound(_mul(b, log_a)), what)


def _function(name: str, iv: Interval, what: str) -> Interval:
    if name in ("sin", "cos"):
        return _periodic(FUNCTIONS[name], iv, math.pi / 2.0 if name == "sin" else 0.0)
    if name == "tan":
        if not (math.isfinite(iv[0]) and math.isfinite(iv[1])):
            raise ExpressionError(f"{what} crosses a pole of tan over the window")
        k = math.floor((iv[0] + math.pi / 2.0) / math.pi)  # the branch holding iv[0]
        if iv[1] >= (k + 0.5) * math.pi or iv[0] <= (k - 0.5) * math.pi:
            raise ExpressionError(f"{what} crosses a pole of tan over the window")
        return math.tan(iv[0]), math.tan(iv[1])
    if name == "sqrt":
        if iv[0] < 0.0:
            raise ExpressionError(f"{what} takes sqrt of a value that can be negative")
        return math.sqrt(iv[0]), math.sqrt(iv[1])
    if name == "abs":
        lo, hi = iv
        if lo <= 0.0 <= hi:
            return 0.0, max(-lo, hi)
        return min(abs(lo), abs(hi)), max(abs(lo), abs(hi))
    return _monotone(FUNCTIONS[name], iv, what)  # exp, tanh: increasing


class _Floats(ast.NodeTransformer):
    """Integer literals become floats, so `**` never builds a big integer."""

    def visit_Constant(self, node: ast.Constant) -> ast.Constant:
        return ast.copy_location(ast.Constant(float(node.value)), node)


def _depth(node: ast.AST) -> int:
    children = list(ast.iter_child_nodes(node))
    return 1 + max((_depth(c) for c in children), default=0)


class TimeFunction:
    """A validated expression of t: call it for f(t) (float), `bounds` for its enclosure."""

    def __init__(self, text: str) -> None:
        self.text = text
        self._tree = _parse(text)
        self._code = compile(self._tree, "<expression>", "eval")
        self._env = {"__builtins__": {}, **FUNCTIONS, **CONSTANTS}

    def __getstate__(self) -> str:
        """Pickled as its text (a code object does not pickle): compiled again on load."""
        return self.text

    def __setstate__(self, text: str) -> None:
        self.__init__(text)

    def __call__(self, t: float) -> float:
        try:
            return float(eval(self._code, self._env, {"t": float(t)}))
        except (ArithmeticError, ValueError, TypeError) as exc:
            raise ExpressionError(f"{self.text!r} cannot be evaluated at t = {t}: {exc}") from None

    def on_array(self, t: np.ndarray) -> np.ndarray:
        """f over an array of times in one vectorised evaluation (batched runs tabulate k(t)
        once); values agree with the scalar call to rounding. Inside a window that `bounds`
        accepted every value is finite."""
        with np.errstate(all="ignore"):
            env = {"__builtins__": {}, **ARRAY_FUNCTIONS, **CONSTANTS}
            return np.asarray(eval(self._code, env, {"t": t}), dtype=float) + 0.0 * t

    def bounds(self, t_lo: float, t_hi: float) -> Interval:
        """An interval containing f(t) for every t in [t_lo, t_hi] (`t_hi` may be inf)."""
        what = repr(self.text)
        return _finite(self._interval(self._tree.body, (float(t_lo), float(t_hi)), what), what)

    def _interval(self, node: ast.AST, t: Interval, what: str) -> Interval:
        if isinstance(node, ast.Constant):
            return node.value, node.value
        if isinstance(node, ast.Name):
            return t if node.id == "t" else (CONSTANTS[node.id], CONSTANTS[node.id])
        if isinstance(node, ast.UnaryOp):
            lo, hi = self._interval(node.operand, t, what)
            return (-hi, -lo) if isinstance(node.op, ast.USub) else (lo, hi)
        if isinstance(node, ast.Call):
            inner = self._interval(node.args[0], t, what)
            return _sound(_function(node.func.id, inner, what))
        assert isinstance(node, ast.BinOp)
        a, b = self._interval(node.left, t, what), self._interval(node.right, t, what)
        if isinstance(node.op, ast.Add):
            out = (a[0] + b[0], a[1] + b[1])
        elif isinstance(node.op, ast.Sub):
            out = (a[0] - b[1], a[1] - b[0])
        elif isinstance(node.op, ast.Mult):
            out = _mul(a, b)
        elif isinstance(node.op, ast.Div):
            out = _div(a, b, what)
        else:
            out = _pow(a, b, what)
        return _sound(out)


def _parse(text: str) -> ast.Expression:
    if len(text) > MAX_LENGTH:
        raise ExpressionError(f"the expression has {len(text)} characters (at most {MAX_LENGTH})")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except (SyntaxError, RecursionError, MemoryError, ValueError) as exc:
        raise ExpressionError(f"not a valid expression: {text!r} ({exc})") from None
    nodes = list(ast.walk(tree))
    if len(nodes) > MAX_NODES:
        raise ExpressionError(f"{text!r} has {len(nodes)} parts (at most {MAX_NODES})")
    for node in nodes:
        if not isinstance(node, _ALLOWED):
            raise ExpressionError(f"{type(node).__name__} is not allowed in {text!r}")
        if isinstance(node, ast.Constant) and (
            isinstance(node.value, bool) or not isinstance(node.value, int | float)
        ):
            raise ExpressionError(f"only numbers are allowed as constants in {text!r}")
        if isinstance(node, ast.Constant) and not math.isfinite(float(node.value)):
            raise ExpressionError(f"the number {node.value} is not finite in {text!r}")
        if isinstance(node, ast.Name) and node.id not in FUNCTIONS | CONSTANTS | {"t": None}:
            raise ExpressionError(f"unknown name {node.id!r} in {text!r} (use t, pi, e)")
        if isinstance(node, ast.Call) and (
            not isinstance(node.func, ast.Name)
            or node.func.id not in FUNCTIONS
            or len(node.args) != 1
            or node.keywords
        ):
            raise ExpressionError(f"only one-argument calls of {sorted(FUNCTIONS)} in {text!r}")
    if _depth(tree) > MAX_DEPTH:
        raise ExpressionError(f"{text!r} nests deeper than {MAX_DEPTH} levels")
    return ast.fix_missing_locations(_Floats().visit(tree))


def compile_time_function(
    text: str, t_on: float = 0.0, t_off: float = math.inf, limit: float | None = None
) -> TimeFunction:
    """Validate `text` and return f(t). It must be defined and bounded over [t_on, t_off];
    with `limit`, |f(t)| must stay within it there. Raises `ExpressionError` saying why not."""
    f = TimeFunction(text)
    lo, hi = f.bounds(t_on, t_off)
    if limit is not None and max(-lo, hi) > limit:
        window = f"{t_on:g} s ≤ t ≤ {t_off:g} s" if math.isfinite(t_off) else f"t ≥ {t_on:g} s"
        raise ExpressionError(
            f"{text!r} can reach {max(-lo, hi):.4g} for {window}, beyond the limit of {limit:g}"
        )
    return f


def compile_array_function(
    text: str, t_on: float = 0.0, t_off: float = math.inf, limit: float | None = None
) -> Callable[[np.ndarray], np.ndarray]:
    """Validate `text` as `compile_time_function` does and return f over numpy arrays of t."""
    return compile_time_function(text, t_on, t_off, limit).on_array
