"""Statistics that let a comparison decide: an exact Mann-Whitney test that handles ties, A12 with a
bootstrap interval, equivalence (TOST) on A12, the power of the declared test, verdicts in words,
declared families of tests with Holm's correction, Friedman's test with a critical-difference diagram,
and a seed planner.

Pure functions on numpy arrays and pandas frames (:func:`cd_diagram` alone writes a file). Every random
draw comes from the ``numpy.random.Generator`` the caller passes, never the global RNG, so a result is
reproducible from the generator's seed.

Conventions:

* values may be ``-inf`` / ``+inf`` (ranked below / above every finite value, e.g. runs that all fell);
  NaN is refused (``ValueError``): a missing run is not a rank, and dropping it silently would change n;
* Mann-Whitney U is that of the first sample, U = R_x - n(n+1)/2 with midranks, so A12 = U / (n m);
  two-sided p = 2 min(P(U <= u), P(U >= u)), capped at 1, under the permutation distribution of the
  observed values (midranks, ties kept): scipy's convention for its exact test and its
  ``permutation_test``; with ties that distribution need not be symmetric, and doubling the smaller
  tail keeps every p at or above 2 / C(n+m, n), the smallest the facts of a 5 vs 5 campaign allow
  (2/252 = 0.0079, so Holm over k tests can pass only for k <= 6);
* the power of a test is the probability of a significant result (p < alpha / family size, the first
  step of Holm's rule, which a single true effect in a family of m must pass) in the direction of the
  effect.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache
from typing import NamedTuple

import numpy as np
from scipy import stats

from .stats import MIN_CI_RUNS, a12

EXACT = "exact"
EXACT_TIES = "exact (midranks)"
MONTE_CARLO = "permutation (Monte Carlo)"

MAX_SPLITS = 10**15
"""Largest number of splits C(n + m, n) counted exactly: float64 counts stay exact integers below 2**53."""
_MAX_WORK = 5 * 10**8
"""Largest counting work (items x group size x rank-sum range) done exactly: about a second at most."""


def _sample(values: Sequence[float] | np.ndarray, name: str) -> np.ndarray:
    """A 1-d float array; NaN refused (a missing run is not a rank), ``-inf``/``+inf`` kept."""
    a = np.asarray(values, dtype=float).ravel()
    if np.isnan(a).any():
        raise ValueError(f"{name} holds NaN: drop or replace missing runs before testing (a NaN has no rank)")
    return a


class MannWhitney(NamedTuple):
    """U of the first sample, the two-sided p-value and the method that gave it."""

    U: float
    p: float
    method: str


def _tie_sizes(pooled: np.ndarray) -> tuple[int, ...]:
    """Sizes of the runs of equal values of ``pooled`` in ascending order (all 1 without ties)."""
    s = np.sort(pooled)
    edges = np.flatnonzero(s[1:] != s[:-1]) + 1
    return tuple(int(v) for v in np.diff(np.concatenate([[0], edges, [len(s)]])))


@lru_cache(maxsize=4096)
def _rank_sum_counts(sizes: tuple[int, ...], k: int) -> np.ndarray:
    """``counts[s]``: the number of ways to choose ``k`` of the pooled values (tie groups of ``sizes``, in
    ascending order) whose doubled midranks sum to ``s``. Counting over tie groups (c of a group of t in
    C(t, c) ways) is complete enumeration of the C(N, k) splits, done in N k S steps, not C(N, k)."""
    n_total = sum(sizes)
    smax = k * (2 * n_total - k + 1)  # doubled sum of the k largest ranks, an upper bound with midranks
    cnt = np.zeros((k + 1, smax + 1))
    cnt[0, 0] = 1.0
    below = 0
    for t in sizes:
        w = 2 * below + t + 1  # doubled midrank of the group
        new = cnt.copy()
        for c in range(1, min(t, k) + 1):
            if c * w > smax:
                break
            new[c:, c * w:] += math.comb(t, c) * cnt[: k + 1 - c, : smax + 1 - c * w]
        cnt = new
        below += t
    out = cnt[k]
    out.setflags(write=False)
    return out


def _exact_p(sizes: tuple[int, ...], k: int, obs2: int) -> float:
    """Two-sided p of a doubled rank sum ``obs2`` of ``k`` values among tie groups ``sizes``."""
    counts = _rank_sum_counts(sizes, k)
    low, high = counts[: obs2 + 1].sum(), counts[obs2:].sum()
    return min(1.0, 2 * float(min(low, high) / counts.sum()))


def _countable(n: int, m: int) -> bool:
    """Whether counting the permutation distribution is little work (about a second at most)."""
    k, total = min(n, m), n + m
    return total * (k + 1) * k * (2 * total - k + 1) <= _MAX_WORK


def _exact_ok(n: int, m: int, max_splits: int) -> bool:
    """Whether the permutation distribution is counted exactly: C(n+m, n) <= max_splits and little work."""
    return math.comb(n + m, n) <= max_splits and _countable(n, m)


def _doubled_ranks(pooled: np.ndarray) -> np.ndarray:
    return np.rint(2 * stats.rankdata(pooled, axis=-1)).astype(np.int64)


def mann_whitney(
    x: Sequence[float] | np.ndarray, y: Sequence[float] | np.ndarray, *, rng: np.random.Generator | None = None,
    max_splits: int = MAX_SPLITS, n_resamples: int = 9999,
) -> MannWhitney:
    """Two-sided Mann-Whitney U test, exact whenever it can be counted, ties included.

    Rule: midranks for ties; ``-inf``/``+inf`` rank below/above every finite value; NaN raises
    ``ValueError``. With C(n+m, n) <= ``max_splits`` (and a counting work under about a second) the
    p-value is exact: scipy's exact method without ties (method "exact"), the complete permutation
    distribution of the midrank sum with ties ("exact (midranks)"). Otherwise a Monte-Carlo permutation
    test with ``n_resamples`` (R) shuffles drawn from ``rng`` ("permutation (Monte Carlo)"),
    p = 2 (k + 1) / (R + 1), capped at 1, with k the shuffles whose U is at least as extreme on the
    observed U's smaller side (each one-sided p is (k + 1) / (R + 1), never below 1 / (R + 1)).
    Why: scipy's default falls back to the normal approximation with ties and can report a p below the
    smallest one the permutation distribution allows (0.0075 < 2/252 at 5 vs 5); this never does.
    """
    a, b = _sample(x, "x"), _sample(y, "y")
    n, m = len(a), len(b)
    if n == 0 or m == 0:
        raise ValueError("both samples need at least one value")
    pooled = np.concatenate([a, b])
    ranks2 = _doubled_ranks(pooled)
    obs2 = int(ranks2[:n].sum())
    u = (obs2 - n * (n + 1)) / 2
    sizes = _tie_sizes(pooled)
    if _exact_ok(n, m, max_splits):
        if len(sizes) == n + m:
            res = stats.mannwhitneyu(a, b, alternative="two-sided", method="exact")
            return MannWhitney(float(res.statistic), float(res.pvalue), EXACT)
        if n <= m:
            return MannWhitney(u, _exact_p(sizes, n, obs2), EXACT_TIES)
        return MannWhitney(u, _exact_p(sizes, m, int(ranks2[n:].sum())), EXACT_TIES)
    if rng is None:
        raise ValueError(f"C({n + m}, {n}) splits are too many to count: the Monte-Carlo test needs rng")
    k_low = k_high = done = 0
    chunk = max(1, 2_000_000 // (n + m))
    while done < n_resamples:
        r = min(chunk, n_resamples - done)
        sums = rng.permuted(np.broadcast_to(ranks2, (r, n + m)), axis=1)[:, :n].sum(axis=1)
        k_low, k_high = k_low + int((sums <= obs2).sum()), k_high + int((sums >= obs2).sum())
        done += r
    return MannWhitney(u, min(1.0, 2 * (min(k_low, k_high) + 1) / (n_resamples + 1)), MONTE_CARLO)


# --- A12 and its bootstrap interval ------------------------------------------------------------------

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


# --- power -----------------------------------------------------------------------------------------------

@lru_cache(maxsize=1024)
def _critical_u(n_a: int, n_b: int, level: float) -> int | None:
    """The smallest U above n_a n_b / 2 whose two-sided p (no ties) is below ``level``: the test's
    rejection region on A's side is U >= it. None when even complete separation is not significant.
    The p-values are the exact ones of :func:`mann_whitney` (counted distribution) while counting is cheap,
    else the normal approximation with continuity correction, which at such sizes (N > ~150) matches them."""
    nm = n_a * n_b
    u = np.arange(nm + 1)
    if _countable(n_a, n_b) and math.comb(n_a + n_b, n_a) < 1e300:
        counts = _rank_sum_counts((1,) * (n_a + n_b), n_a)
        idx = 2 * u + n_a * (n_a + 1)  # the doubled rank sum of each U
        low, high = np.cumsum(counts)[idx], np.cumsum(counts[::-1])[::-1][idx]
        p = np.minimum(1.0, 2 * np.minimum(low, high) / counts.sum())
    else:
        sigma = math.sqrt(nm * (n_a + n_b + 1) / 12)
        p = np.minimum(1.0, 2 * stats.norm.sf((np.abs(u - nm / 2) - 0.5) / sigma))
    ok = (p < level) & (u > nm / 2)
    return int(u[ok].min()) if ok.any() else None


def _shift_thresholds(n_a: int, n_b: int, u_crit: int, rng: np.random.Generator, n_sim: int) -> np.ndarray:
    """For ``n_sim`` pairs of standard-normal samples, the shift delta above which A = X + delta reaches
    U >= ``u_crit`` against Y: U(delta) = #{(i, j): y_j - x_i < delta}, so that shift is the
    ``u_crit``-th smallest difference. The power at any delta is then the share of thresholds below it,
    exactly the share of significant simulated tests, for every delta from one set of draws."""
    out = np.empty(n_sim)
    chunk = max(1, 4_000_000 // (n_a * n_b))
    for start in range(0, n_sim, chunk):
        r = min(chunk, n_sim - start)
        x, y = rng.standard_normal((r, n_a)), rng.standard_normal((r, n_b))
        d = (y[:, None, :] - x[:, :, None]).reshape(r, -1)
        out[start:start + r] = np.partition(d, u_crit - 1, axis=1)[:, u_crit - 1]
    return out


def _check_sizes(n_a: int, n_b: int, alpha: float, family_size: int) -> float:
    if n_a < 1 or n_b < 1 or family_size < 1 or not 0 < alpha < 1:
        raise ValueError(f"need n_a, n_b, family_size >= 1 and 0 < alpha < 1 (got {n_a}, {n_b}, {family_size}, {alpha})")
    return alpha / family_size


def power_at(
    a12_value: float, n_a: int, n_b: int, *, rng: np.random.Generator, alpha: float = 0.05, family_size: int = 1,
    n_sim: int = 4000,
) -> float:
    """Power of :func:`mann_whitney` at an effect ``a12_value`` with ``n_a`` and ``n_b`` runs.

    Rule: the probability that the test gives p < alpha / family_size (Holm's first step: a single true
    effect in a family of m must pass it) in the direction of the effect, under a normal location shift:
    A ~ N(delta, 1), B ~ N(0, 1), A12 = Phi(delta / sqrt 2); ``n_sim`` simulated campaigns drawn from
    ``rng``. Symmetric: A12 0.2 has the power of 0.8. Why: the power of the very test the report runs
    (its exact rejection region), not of a t-test.
    """
    level = _check_sizes(n_a, n_b, alpha, family_size)
    u_crit = _critical_u(n_a, n_b, level)
    if u_crit is None:
        return 0.0
    e = max(a12_value, 1 - a12_value)
    if e >= 1:
        return 1.0
    delta = math.sqrt(2) * float(stats.norm.ppf(e))
    return float(np.mean(_shift_thresholds(n_a, n_b, u_crit, rng, n_sim) < delta))


def min_detectable_a12(
    n_a: int, n_b: int, *, rng: np.random.Generator, alpha: float = 0.05, family_size: int = 1, power: float = 0.8,
    n_sim: int = 4000,
) -> float:
    """The smallest A12 (>= 0.5; its mirror 1 - A12 likewise) that :func:`mann_whitney` detects with
    ``power`` at ``n_a`` vs ``n_b`` runs in a family of ``family_size`` tests; NaN when none below 1 does.

    Rule: as :func:`power_at` (normal location shift, p < alpha / family_size in the effect's direction),
    from one set of ``n_sim`` simulated campaigns: the shift at which the share of significant ones first
    reaches ``power``, returned as A12 = Phi(delta / sqrt 2). NaN when even complete separation is not
    significant: 5 vs 5 has a smallest p of 2/252 = 0.0079, which Holm over 7 (0.05 / 7 = 0.0071)
    never passes. Why: "not detected" means little without the effect the campaign could have seen.
    """
    level = _check_sizes(n_a, n_b, alpha, family_size)
    if not 0 < power < 1:
        raise ValueError(f"power lies in (0, 1), got {power}")
    u_crit = _critical_u(n_a, n_b, level)
    if u_crit is None:
        return math.nan
    thresholds = np.sort(_shift_thresholds(n_a, n_b, u_crit, rng, n_sim))
    delta = max(0.0, float(thresholds[math.ceil(power * n_sim) - 1]))
    return float(stats.norm.cdf(delta / math.sqrt(2)))


__all__ = ["A12CI", "EXACT", "EXACT_TIES", "MAX_SPLITS", "MONTE_CARLO", "MannWhitney", "Tost", "a12_ci", "mann_whitney",
           "min_detectable_a12", "power_at", "tost_a12"]
