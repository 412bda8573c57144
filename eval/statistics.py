"""Intervals over seeds, and tests of differences between methods.

Table I's cells are (method, noise, seed): each seed trains its own agent and evaluates it on
its own episodes, so the seeds are the independent replicates, and an interval must carry the
variation between trained agents, not only between episodes. Pooling the episodes of all seeds
(a Wilson interval on the pooled rate) would leave that out and come out too narrow for the
trained methods. So intervals are percentile bootstraps over the seeds: the seed means are
resampled with replacement, and the 2.5th and 97.5th percentiles of the resampled means are
the interval. A rate's interval then stays inside [0, 100] by construction. A claim "A beats B"
is judged on the bootstrap of the difference of the two methods' seed means (each resampled
within its own seeds): it holds when the whole 95% interval of the difference is above zero.
With 5 seeds a percentile bootstrap runs narrow (it resamples only 5 values), so a claim is
also put to Welch's t-test on the same seed means, and called "holds" only where both agree
(``judge``); where they disagree it is "marginal".
The resampling uses a fixed seed, so a table is reproducible to the digit.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

BOOTSTRAP_SAMPLES = 20000
BOOTSTRAP_SEED = 20261213


def finite(values: Iterable[float | None]) -> np.ndarray:
    """The finite values, as an array (None, NaN and infinities dropped)."""
    return np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)


def _resampled_means(x: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    picks = rng.integers(x.size, size=(BOOTSTRAP_SAMPLES, x.size))
    return x[picks].mean(axis=1)


def bootstrap_ci(values: Iterable[float | None]) -> tuple[float, float, float]:
    """(mean, low, high): the seed mean and its 95% percentile-bootstrap interval over seeds.
    NaN where there are no values; (mean, mean, mean) for a single one."""
    x = finite(values)
    if x.size == 0:
        return math.nan, math.nan, math.nan
    if x.size == 1:
        return float(x[0]), float(x[0]), float(x[0])
    means = _resampled_means(x, np.random.default_rng(BOOTSTRAP_SEED))
    lo, hi = np.percentile(means, [2.5, 97.5])
    return float(x.mean()), float(lo), float(hi)


def bootstrap_difference(a: Iterable[float | None], b: Iterable[float | None]
                         ) -> tuple[float, float, float]:
    """(mean(a) - mean(b), low, high): the 95% bootstrap interval of the difference of the seed
    means, each group resampled within itself."""
    x, y = finite(a), finite(b)
    if x.size == 0 or y.size == 0:
        return math.nan, math.nan, math.nan
    if x.size < 2 or y.size < 2:  # one seed has no spread to resample: no interval, no verdict
        return float(x.mean() - y.mean()), math.nan, math.nan
    rng = np.random.default_rng(BOOTSTRAP_SEED)
    diff = _resampled_means(x, rng) - _resampled_means(y, rng)
    lo, hi = np.percentile(diff, [2.5, 97.5])
    return float(x.mean() - y.mean()), float(lo), float(hi)


SIGNIFICANCE = 0.05  # two-sided, as the 95% bootstrap interval
POWER = 0.8  # for the seeds a marginal verdict would need
MAX_SEEDS = 1000  # per row: the search for those seeds stops here


@dataclass(frozen=True)
class Judgement:
    """A claim "A beats B" judged twice on the seed means: the percentile bootstrap of the
    difference and Welch's t-test (two-sided). Both must agree for "holds" or "does not hold";
    where they disagree the verdict is "marginal", with the seeds per row that a Welch test
    would need to decide a difference of this size at 80% power."""

    difference: tuple[float, float, float]  # mean(A) - mean(B), 95% bootstrap interval
    bootstrap: str  # verdict() of the interval
    welch_p: float  # two-sided p of Welch's t-test on the seed means (NaN: undefined)
    seeds_needed: int | None  # per row, for a marginal verdict (None otherwise or unknown)

    @property
    def welch(self) -> str:
        """The t-test's own verdict, in verdict()'s words."""
        mean = self.difference[0]
        if not math.isfinite(self.welch_p):
            return "undecided"
        if self.welch_p >= SIGNIFICANCE:
            return "not significant"
        return "holds" if mean > 0.0 else "does not hold"

    @property
    def verdict(self) -> str:
        if self.bootstrap.startswith("undecided"):
            return self.bootstrap
        if self.bootstrap == self.welch:
            return self.bootstrap
        if self.welch == "undecided":  # no spread on either side: the bootstrap alone
            return self.bootstrap
        return "marginal"

    def text(self, label: str, decimals: int = 1) -> str:
        mean, lo, hi = self.difference
        if not (math.isfinite(lo) and math.isfinite(hi)):
            return f"{label} {mean:+.{decimals}f} (no interval)"
        p = ("p undefined" if not math.isfinite(self.welch_p) else
             "p < 0.001" if self.welch_p < 0.001 else f"p = {self.welch_p:.3f}")
        more = (f"; about {self.seeds_needed} seeds per row would decide it"
                if self.verdict == "marginal" and self.seeds_needed else "")
        return (f"{label} {mean:+.{decimals}f} [{lo:+.{decimals}f}, {hi:+.{decimals}f}], "
                f"Welch {p}{more}")


def welch_p(a: Iterable[float | None], b: Iterable[float | None]) -> float:
    """Two-sided p of Welch's t-test on the seed means (NaN with fewer than 2 seeds a side or
    no spread at all)."""
    from scipy import stats

    x, y = finite(a), finite(b)
    if x.size < 2 or y.size < 2 or (x.var() == 0.0 and y.var() == 0.0):
        return math.nan
    with warnings.catch_warnings():  # a side of equal seeds (100% each) is a valid sample
        warnings.simplefilter("ignore", RuntimeWarning)
        return float(stats.ttest_ind(x, y, equal_var=False).pvalue)


def seeds_to_decide(a: Iterable[float | None], b: Iterable[float | None]) -> int | None:
    """Seeds per row (the same on both sides) for Welch's test to find the observed difference
    of means at 5% (two-sided) with 80% power, taking the observed seed variances as the true
    ones: the power from the noncentral t distribution on Welch-Satterthwaite's degrees of
    freedom. None without a difference or a spread, or past MAX_SEEDS."""
    from scipy import stats

    x, y = finite(a), finite(b)
    if x.size < 2 or y.size < 2:
        return None
    d, vx, vy = abs(x.mean() - y.mean()), x.var(ddof=1), y.var(ddof=1)
    if d == 0.0 or vx + vy == 0.0:
        return None
    for n in range(2, MAX_SEEDS + 1):
        se2 = (vx + vy) / n
        df = se2 * se2 / ((vx / n) ** 2 / (n - 1) + (vy / n) ** 2 / (n - 1))
        t = stats.t.ppf(1.0 - SIGNIFICANCE / 2.0, df)
        ncp = d / math.sqrt(se2)
        if stats.nct.sf(t, df, ncp) + stats.nct.cdf(-t, df, ncp) >= POWER:
            return n
    return None


def judge(a: Iterable[float | None], b: Iterable[float | None]) -> Judgement:
    """The claim "A beats B" (A's values larger) on the seed means, by both tests."""
    a, b = list(a), list(b)
    difference = bootstrap_difference(a, b)
    j = Judgement(difference, verdict(difference), welch_p(a, b), None)
    if j.verdict == "marginal":
        j = dataclasses.replace(j, seeds_needed=seeds_to_decide(a, b))
    return j


def verdict(difference: tuple[float, float, float]) -> str:
    """'holds' when the interval of A - B is above zero, 'does not hold' when it is below (B is
    better), 'not significant' when it holds zero."""
    _, lo, hi = difference
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return "undecided (a side has fewer than 2 seeds)"
    if lo > 0.0:
        return "holds"
    if hi < 0.0:
        return "does not hold"
    return "not significant"


def format_interval(value: tuple[float, float, float], decimals: int) -> str:
    """'mean [low, high]' (only the mean when the interval is a point; 'n/a' without values)."""
    mean, lo, hi = value
    if not math.isfinite(mean):
        return "n/a"
    text = f"{mean:.{decimals}f}"
    if lo == hi:
        return text
    return f"{text} [{lo:.{decimals}f}, {hi:.{decimals}f}]"

