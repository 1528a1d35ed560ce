"""Statistics of a campaign's rows: per-group description, paired tests, claim fractions.

The interval of a metric's mean is a percentile bootstrap (`n_boot` resamples) from a generator
seeded by (stats_seed, CRC-32 of what is being estimated): the same rows give the same summary,
and one group's numbers do not depend on which other groups exist. The interval of a claim's
fraction (k of n seeds) is a Wilson score interval (`wilson_ci`): a bootstrap of 0/1 outcomes
cannot leave [k/n, k/n] when k is 0 or n, so 6 of 6 would read "1.000-1.000"; for the same
reason a metric whose every value is 0 or 1 (a yes/no per seed) also gets its count and Wilson
interval. Paired comparisons use only seeds on which both controllers ran and gave a finite
value: scipy's Wilcoxon signed-rank test, the median paired difference with its percentile
bootstrap interval, and on how many seeds a was lower (a win count) with its Wilson interval.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Sequence
from typing import Any

import numpy as np


def rng_for(stats_seed: int, label: str) -> np.random.Generator:
    return np.random.default_rng([stats_seed, zlib.crc32(label.encode())])


def bootstrap_ci(
    x: np.ndarray, rng: np.random.Generator, n_boot: int, level: float = 0.95, stat=np.mean
) -> tuple[float, float]:
    """Percentile bootstrap interval of `stat` (the mean, or e.g. np.median) of `x`."""
    if x.size == 0:
        return (math.nan, math.nan)
    if x.size == 1:
        return (float(x[0]), float(x[0]))
    idx = rng.integers(0, x.size, size=(n_boot, x.size))
    means = stat(x[idx], axis=1)
    a = (1.0 - level) / 2.0
    lo, hi = np.quantile(means, [a, 1.0 - a])
    return (float(lo), float(hi))


def finite(values: Sequence[Any]) -> np.ndarray:
    return np.array(
        [float(v) for v in values if v is not None and math.isfinite(float(v))], dtype=float
    )


def describe(values: Sequence[Any], rng: np.random.Generator, n_boot: int) -> dict[str, Any]:
    """n, missing (None/non-finite), mean, median, 5-95 % range and the bootstrap CI of the mean."""
    x = finite(values)
    nan = math.nan
    if x.size == 0:
        return {"n": 0, "missing": len(values), "mean": nan, "median": nan, "p5": nan,
                "p95": nan, "ci95": [nan, nan]}  # fmt: skip
    p5, p95 = np.quantile(x, [0.05, 0.95])
    return {
        "n": int(x.size),
        "missing": len(values) - int(x.size),
        "mean": float(np.mean(x)),
        "median": float(np.median(x)),
        "p5": float(p5),
        "p95": float(p95),
        "ci95": list(bootstrap_ci(x, rng, n_boot)),
        **_counted(x),
    }


def _counted(x: np.ndarray) -> dict[str, Any]:
    """A yes/no metric (every value 0 or 1): how many 1s and their Wilson interval."""
    if x.size == 0 or not np.all((x == 0.0) | (x == 1.0)):
        return {}
    k = int(np.sum(x))
    return {"holds": k, "wilson95": list(wilson_ci(k, int(x.size)))}


def paired(
    a: Sequence[Any], b: Sequence[Any], rng: np.random.Generator | None = None, n_boot: int = 2000
) -> dict[str, Any]:
    """Paired comparison of a against b (same seeds, same order): n pairs, the median of
    d = a − b and its bootstrap 95 % interval (with `rng`), on how many seeds a was lower
    (``a_lower``, its Wilson 95 % interval; ties count for neither), Wilcoxon signed-rank."""
    pairs = [
        (float(x), float(y))
        for x, y in zip(a, b, strict=True)
        if x is not None and y is not None and math.isfinite(float(x)) and math.isfinite(float(y))
    ]
    n = len(pairs)
    nan = math.nan
    out: dict[str, Any] = {"n": n, "median_diff": nan, "median_diff_ci95": [nan, nan],
                           "a_lower": 0, "a_lower_ci95": [nan, nan], "b_lower": 0,
                           "fraction_a_lower": nan, "wilcoxon_statistic": None,
                           "p_value": None}  # fmt: skip
    if n == 0:
        return out
    xa, xb = np.array(pairs).T
    d = xa - xb
    out["median_diff"] = float(np.median(d))
    if rng is not None:
        out["median_diff_ci95"] = list(bootstrap_ci(d, rng, n_boot, stat=np.median))
    k = int(np.sum(d < 0))
    out["a_lower"], out["b_lower"] = k, int(np.sum(d > 0))
    out["a_lower_ci95"] = list(wilson_ci(k, n))
    out["fraction_a_lower"] = float(np.mean(d < 0))
    if n >= 2 and np.any(d != 0):
        from scipy.stats import wilcoxon  # here: scipy.stats costs ~0.5-1 s to import

        res = wilcoxon(xa, xb)
        out["wilcoxon_statistic"] = float(res.statistic)
        out["p_value"] = float(res.pvalue)
    return out


def wilson_ci(holds: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion: `holds` successes in `n` trials.

    The set of p the two-sided score test (normal approximation, variance p(1-p)/n at p itself)
    does not reject at `level`. Chosen over Clopper-Pearson because its coverage is close to
    the nominal level on average over p for the seed counts campaigns use (6 to a few hundred),
    where Clopper-Pearson guarantees at least the nominal level by being conservative (for 6 of
    6 at 95 %: 0.54-1 against Wilson's 0.61-1, a wider interval than the data support). Unlike
    the Wald interval or a bootstrap it stays inside [0, 1] and has non-zero width at 0/n and
    n/n (Wilson 1927; Brown, Cai & DasGupta 2001 recommend it for small n). Computed by
    scipy's `binomtest(...).proportion_ci(method="wilson")`; (nan, nan) when n is 0.
    """
    if n <= 0:
        return (math.nan, math.nan)
    from scipy.stats import binomtest  # here: see `paired`

    ci = binomtest(holds, n).proportion_ci(confidence_level=level, method="wilson")
    return (float(ci.low), float(ci.high))


def fraction(holds: Sequence[bool], level: float = 0.95) -> dict[str, Any]:
    """Fraction of seeds on which a claim holds, with its Wilson interval (`wilson_ci`)."""
    n, k = len(holds), sum(bool(h) for h in holds)
    if n == 0:
        return {"n": 0, "holds": 0, "fraction": math.nan, "ci95": [math.nan, math.nan]}
    return {"n": n, "holds": k, "fraction": k / n, "ci95": list(wilson_ci(k, n, level))}
