"""95 % confidence intervals: Wilson's for rates, the bootstrap's for means."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["bootstrap_mean", "wilson"]

BOOTSTRAP_RESAMPLES = 2000
BOOTSTRAP_SEED = 0


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of a rate k / n, in % ((nan, nan) when n = 0)."""
    if n == 0:
        return (math.nan, math.nan)
    p = k / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (100.0 * max(0.0, centre - half), 100.0 * min(1.0, centre + half))


def bootstrap_mean(values: ArrayLike, level: float = 0.95) -> tuple[float, float, float]:
    """``(mean, low, high)``: the mean of the finite values and its percentile bootstrap
    interval (``scipy.stats.bootstrap``, :data:`BOOTSTRAP_RESAMPLES` resamples from a
    generator seeded with :data:`BOOTSTRAP_SEED`, so a summary is reproducible).  One
    value (or all equal): an interval of width 0; none: nan."""
    x = np.asarray(values, dtype=np.float64)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return (math.nan, math.nan, math.nan)
    mean = float(np.mean(x))
    if x.size == 1 or np.all(x == x[0]):
        return (mean, mean, mean)
    from scipy.stats import bootstrap

    res = bootstrap(
        (x,),
        np.mean,
        confidence_level=level,
        n_resamples=BOOTSTRAP_RESAMPLES,
        method="percentile",
        rng=np.random.default_rng(BOOTSTRAP_SEED),
    )
    ci = res.confidence_interval
    return (mean, float(ci.low), float(ci.high))
