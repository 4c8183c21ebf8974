"""A12 with a bootstrap interval, and equivalence on A12 (TOST)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from scipy import stats

from ..stats import MIN_CI_RUNS, a12
from .ranks import _sample


class A12CI(NamedTuple):
    """A12 = P(X > Y) + P(X = Y)/2 of the samples and its percentile bootstrap interval (NaN bounds when
    either group has fewer than ``MIN_CI_RUNS`` values)."""

    a12: float
    low: float
    high: float
    confidence: float


def _boot_a12(a: np.ndarray, b: np.ndarray, rng: np.random.Generator, n_resamples: int) -> np.ndarray:
    """A12 of ``n_resamples`` stratified resamples: each group resampled with replacement from itself."""
    n, m = len(a), len(b)
    out = np.empty(n_resamples)
    chunk = max(1, 2_000_000 // (n + m))
    for start in range(0, n_resamples, chunk):
        r = min(chunk, n_resamples - start)
        pooled = np.concatenate([a[rng.integers(0, n, (r, n))], b[rng.integers(0, m, (r, m))]], axis=1)
        rank_sum = stats.rankdata(pooled, axis=1)[:, :n].sum(axis=1)
        out[start:start + r] = (rank_sum - n * (n + 1) / 2) / (n * m)
    return out


def _percentile(boot: np.ndarray, confidence: float) -> tuple[float, float]:
    tail = (1 - confidence) / 2
    low, high = np.quantile(boot, [tail, 1 - tail])
    return float(low), float(high)


def a12_ci(
    x: Sequence[float] | np.ndarray, y: Sequence[float] | np.ndarray, *, rng: np.random.Generator,
    confidence: float = 0.95, n_resamples: int = 9999,
) -> A12CI:
    """A12 of ``x`` over ``y`` with a stratified percentile bootstrap interval.

    Rule: each group is resampled with replacement from itself (the design fixes n and m), A12 is
    recomputed on every resample (midranks; ``-inf``/``+inf`` ranked as values), and the bounds are the
    (1 - confidence)/2 and (1 + confidence)/2 quantiles. With fewer than ``MIN_CI_RUNS`` (5) values in a
    group no interval is drawn (NaN bounds), as for the report's bands: a handful of runs has too few
    distinct resamples to be an interval. Percentile, not BCa: A12 is bounded in [0, 1] and sits at a
    bound whenever the groups separate completely (common at 5 seeds); BCa's bias correction is then
    infinite, the percentile interval stays defined and inside [0, 1]. At complete separation every
    resample gives the same A12 and the interval is [1, 1]: the bootstrap cannot see past the sample,
    read the exact p-value for the evidence.
    """
    a, b = _sample(x, "x"), _sample(y, "y")
    est = a12(a, b)
    if min(len(a), len(b)) < MIN_CI_RUNS:
        return A12CI(est, math.nan, math.nan, confidence)
    return A12CI(est, *_percentile(_boot_a12(a, b, rng, n_resamples), confidence), confidence)


# --- equivalence ---------------------------------------------------------------------------------------

class Tost(NamedTuple):
    """Two one-sided tests on A12 against the margin: the larger of their p-values and the (1 - 2 alpha)
    percentile interval; ``equivalent`` when p < alpha."""

    p: float
    p_lower: float
    p_upper: float
    low: float
    high: float
    equivalent: bool


def _tost_from_boot(boot: np.ndarray | None, margin: float, alpha: float) -> Tost:
    if boot is None:  # too few runs for a bootstrap: equivalence cannot be shown
        return Tost(1.0, 1.0, 1.0, math.nan, math.nan, False)
    r = len(boot)
    low, high = _percentile(boot, 1 - 2 * alpha)
    if boot.min() == boot.max():  # a single value is no interval (constant groups): nothing shown
        return Tost(1.0, 1.0, 1.0, low, high, False)
    p_lower = (int((boot <= 0.5 - margin).sum()) + 1) / (r + 1)
    p_upper = (int((boot >= 0.5 + margin).sum()) + 1) / (r + 1)
    p = max(p_lower, p_upper)
    return Tost(p, p_lower, p_upper, low, high, p < alpha)


def _check_margin(margin: float) -> None:
    if not 0 < margin < 0.5:
        raise ValueError(f"an A12 margin lies in (0, 0.5), got {margin}")


def tost_a12(
    x: Sequence[float] | np.ndarray, y: Sequence[float] | np.ndarray, *, margin: float, rng: np.random.Generator,
    alpha: float = 0.05, n_resamples: int = 9999,
) -> Tost:
    """Equivalence of ``x`` and ``y`` within an A12 ``margin``: equivalent when A12 is shown inside
    [0.5 - margin, 0.5 + margin] (margin 0.14: [0.36, 0.64], Vargha and Delaney's "small").

    Rule: two one-sided tests at level ``alpha`` on the stratified bootstrap distribution of A12 (as in
    :func:`a12_ci`): H0- A12 <= 0.5 - margin with p- = (#resamples <= 0.5 - margin + 1) / (R + 1), H0+
    A12 >= 0.5 + margin likewise; p = max(p-, p+) and equivalence when p < alpha, which is (to the
    resolution of the resamples) the (1 - 2 alpha) percentile interval lying inside the margin. With fewer
    than ``MIN_CI_RUNS`` values in a group, or a bootstrap distribution of a single value (both groups
    constant), equivalence is not shown (p = 1). Why: a non-significant difference test is not evidence of
    sameness; only an interval narrow enough to fit in a declared margin is.
    """
    _check_margin(margin)
    a, b = _sample(x, "x"), _sample(y, "y")
    boot = _boot_a12(a, b, rng, n_resamples) if min(len(a), len(b)) >= MIN_CI_RUNS else None
    return _tost_from_boot(boot, margin, alpha)
