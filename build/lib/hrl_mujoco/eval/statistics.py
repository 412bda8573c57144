"""Intervals over seeds."""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np


def finite(values: Iterable[float | None]) -> np.ndarray:
    """The finite values, as an array (None, NaN and infinities dropped)."""
    return np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)


def mean_ci(values: Iterable[float | None]) -> tuple[float, float]:
    """Mean and the half-width of its 95% confidence interval (Student t over seeds).

    (NaN, NaN) without values; the half-width is NaN for a single value.
    """
    from scipy import stats

    x = finite(values)
    if x.size == 0:
        return math.nan, math.nan
    if x.size == 1:
        return float(x[0]), math.nan
    half = stats.t.ppf(0.975, x.size - 1) * x.std(ddof=1) / math.sqrt(x.size)
    return float(x.mean()), float(half)
