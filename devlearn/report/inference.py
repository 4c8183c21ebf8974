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
  tail keeps every p at or above 2 / C(n+m, n) (2/252 = 0.0079 at 5 vs 5, so Holm over k such tests
  can pass only for k <= 6);
* the power of a test is the probability of a significant result (p < alpha / family size, the first
  step of Holm's rule, which a single true effect in a family of m must pass) in the direction of the
  effect.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any, Literal, NamedTuple

import numpy as np
import pandas as pd
from scipy import stats

from .stats import MIN_CI_RUNS, a12, a12_magnitude, holm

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

@lru_cache(maxsize=256)
def _no_tie_p(n_a: int, n_b: int) -> np.ndarray:
    """Two-sided p of each U = 0 .. n_a n_b without ties: the exact ones of :func:`mann_whitney` (counted
    distribution) while counting is cheap, else the normal approximation with continuity correction,
    which at such sizes (N > ~150) matches them."""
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
    p.setflags(write=False)
    return p


@lru_cache(maxsize=1024)
def _critical_u(n_a: int, n_b: int, level: float) -> int | None:
    """The smallest U above n_a n_b / 2 whose two-sided p (no ties) is below ``level``: the test's
    rejection region on A's side is U >= it. None when even complete separation is not significant."""
    p = _no_tie_p(n_a, n_b)
    u = np.arange(len(p))
    ok = (p < level) & (u > (len(p) - 1) / 2)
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


# --- verdicts --------------------------------------------------------------------------------------------

HIGHER, LOWER = "higher is better", "lower is better"


def _higher_is_better(direction: str) -> bool:
    d = direction.strip().lower()
    if d in (HIGHER, "higher", "max", "maximize"):
        return True
    if d in (LOWER, "lower", "min", "minimize"):
        return False
    raise ValueError(f"direction is {HIGHER!r} or {LOWER!r}, got {direction!r}")


def _fmt_p(p: float) -> str:
    return "< 0.0001" if p < 1e-4 else f"{p:.2g}"


def _fmt_a12(a12_value: float, ci: tuple[float, float]) -> str:
    low, high = ci
    band = "" if math.isnan(low) or math.isnan(high) else f" [{low:.2f}, {high:.2f}]"
    return f"A12 {a12_value:.2f}{band}"


def _margin_text(margin: float) -> str:
    return f"A12 [{0.5 - margin:.2f}, {0.5 + margin:.2f}]"


def _power_text(mde: float, power: float) -> str:
    pct = f"{100 * power:.0f} %"
    if math.isnan(mde):
        return f"no A12 reaches {pct} power at this n and family size"
    hi, lo = math.ceil(mde * 100 - 1e-9) / 100, math.floor((1 - mde) * 100 + 1e-9) / 100  # never flatter
    return f"{pct} power only from A12 >= {hi:.2f} or <= {lo:.2f}"


def verdict(
    p_adj: float, alpha: float, a12_value: float, ci: tuple[float, float], mde: float, margin: float | None = None,
    tost: float | None = None, *, labels: tuple[str, str] = ("A", "B"), direction: str | None = None,
    power: float = 0.8, p_label: str = "Holm p",
) -> str:
    """One test in words.

    Rule: ``p_adj`` < ``alpha``: "A > B" (A's values larger, A12 > 0.5) or "A < B", with "A better" when a
    ``direction`` is given, the adjusted p and A12 with its interval; equivalence when a ``margin`` is
    declared and its (adjusted) TOST p ``tost`` < ``alpha``: "equivalent within A12 [0.36, 0.64]" (a
    significant difference inside the margin says both); otherwise "not detected" with the power line,
    the smallest A12 (``mde``, from :func:`min_detectable_a12`) the test finds with ``power``. NaN
    ``p_adj``: "no test". Why: a non-significant test is never "no difference"; it is a difference
    this campaign could not see, and the reader needs how large one it could.
    """
    a, b = labels
    if math.isnan(p_adj):
        return "no test (fewer than 2 runs in a group)"
    effect = _fmt_a12(a12_value, ci)
    tost_p = math.nan if tost is None else float(tost)
    equivalent = margin is not None and tost_p < alpha
    if p_adj < alpha:
        text = f"{a} {'>' if a12_value > 0.5 else '<'} {b}"
        if direction is not None:
            better = a if (a12_value > 0.5) == _higher_is_better(direction) else b
            text += f": {better} better"
        text += f" ({p_label} {_fmt_p(p_adj)}, {effect})"
        if margin is not None and equivalent:
            text += f"; inside the declared margin: equivalent within {_margin_text(margin)} (TOST p {_fmt_p(tost_p)})"
        return text
    if margin is not None and equivalent:
        return f"equivalent within {_margin_text(margin)} (TOST p {_fmt_p(tost_p)}, {effect})"
    text = f"not detected ({p_label} {_fmt_p(p_adj)}, {effect}; {_power_text(mde, power)})"
    if margin is not None:
        shown = "" if math.isnan(tost_p) else f" (TOST p {_fmt_p(tost_p)})"
        text += f"; equivalence within {_margin_text(margin)} not shown{shown}"
    return text


# --- declared families -----------------------------------------------------------------------------------

@dataclass(frozen=True)
class Comparison:
    """One declared test: ``a`` against ``b`` on ``metric`` within ``family`` (Holm's family), with the
    direction that is better and an optional A12 equivalence ``margin``."""

    family: str
    metric: str
    a: str
    b: str
    sample_a: Sequence[float] | np.ndarray
    sample_b: Sequence[float] | np.ndarray
    direction: str = HIGHER
    margin: float | None = None


DECLARED_COLUMNS = [
    "family", "metric", "A", "B", "direction", "n_A", "n_B", "median_A", "median_B", "U", "p", "method",
    "family_size", "p_holm", "significant", "better", "a12", "a12_low", "a12_high", "effect", "margin",
    "tost_p", "tost_p_holm", "equivalent", "mde_a12", "verdict",
]


def _comparison(row: Comparison | Mapping[str, Any] | Sequence[Any]) -> Comparison:
    if isinstance(row, Comparison):
        return row
    if isinstance(row, Mapping):
        return Comparison(**row)
    return Comparison(*row)


def declared_tests(
    rows: Sequence[Comparison | Mapping[str, Any] | Sequence[Any]], *, rng: np.random.Generator, alpha: float = 0.05,
    power: float = 0.8, confidence: float = 0.95, n_resamples: int = 9999, n_sim: int = 4000,
) -> pd.DataFrame:
    """Run declared comparisons, one row per test, with Holm's correction within each family.

    ``rows``: :class:`Comparison` objects, mappings with its field names, or sequences in its field order
    (family, metric, A, B, sample A, sample B, direction, optional margin). Per test: :func:`mann_whitney`
    (no test, NaN, when a group has fewer than 2 runs; NaN values raise), Holm over the tests of its
    family, A12 with its :func:`a12_ci` interval (``confidence``), TOST (:func:`tost_a12`, the same
    resamples) when a margin is declared, Holm over the family's TOST p-values, the min detectable A12
    (:func:`min_detectable_a12` at the test's n and its family's size) and the :func:`verdict`.

    Columns (:data:`DECLARED_COLUMNS`): family, metric, A, B, direction; n_A, n_B, median_A, median_B;
    U (of A), p (two-sided), method; family_size (tests with a p in the family), p_holm, significant
    (p_holm < alpha), better (the better label when significant, else ""); a12 (P(A > B) + ties / 2 in
    raw values, whatever the direction), a12_low, a12_high, effect (Vargha-Delaney magnitude); margin
    (NaN without), tost_p, tost_p_holm, equivalent (tost_p_holm < alpha); mde_a12 (NaN: none reachable);
    verdict.
    """
    comps = [_comparison(r) for r in rows]
    recs: list[dict[str, Any]] = []
    boots: list[np.ndarray | None] = []
    for c in comps:
        higher = _higher_is_better(c.direction)
        x = _sample(c.sample_a, f"{c.family}/{c.metric} {c.a}")
        y = _sample(c.sample_b, f"{c.family}/{c.metric} {c.b}")
        u, p, method = (mann_whitney(x, y, rng=rng) if min(len(x), len(y)) >= 2 else (math.nan, math.nan, ""))
        boots.append(_boot_a12(x, y, rng, n_resamples) if min(len(x), len(y)) >= MIN_CI_RUNS else None)
        margin = math.nan if c.margin is None else float(c.margin)
        if not math.isnan(margin):
            _check_margin(margin)
        recs.append({"family": c.family, "metric": c.metric, "A": c.a, "B": c.b, "direction": HIGHER if higher else LOWER,
                     "n_A": len(x), "n_B": len(y), "median_A": float(np.median(x)) if len(x) else math.nan,
                     "median_B": float(np.median(y)) if len(y) else math.nan, "U": float(u), "p": float(p),
                     "method": method, "a12": a12(x, y), "margin": margin})
    if not recs:
        return pd.DataFrame(columns=DECLARED_COLUMNS)
    df = pd.DataFrame(recs)
    df["family_size"] = df.groupby("family", sort=False)["p"].transform(lambda s: int(s.notna().sum())).astype(int)
    df["p_holm"] = np.nan
    df["tost_p"] = np.nan
    df["tost_p_holm"] = np.nan
    for i, boot in enumerate(boots):
        low, high = _percentile(boot, confidence) if boot is not None else (math.nan, math.nan)
        df.loc[i, ["a12_low", "a12_high"]] = [low, high]
        if not math.isnan(df.loc[i, "margin"]):
            df.loc[i, "tost_p"] = _tost_from_boot(boot, float(df.loc[i, "margin"]), alpha).p
    for _, idx in df.groupby("family", sort=False).groups.items():
        df.loc[idx, "p_holm"] = holm(df.loc[idx, "p"].to_numpy(dtype=float))
        has = [i for i in idx if not math.isnan(df.loc[i, "tost_p"])]
        if has:
            df.loc[has, "tost_p_holm"] = holm(df.loc[has, "tost_p"].to_numpy(dtype=float))
    df["significant"] = df["p_holm"] < alpha
    df["equivalent"] = df["tost_p_holm"] < alpha
    mdes: dict[tuple[int, int, int], float] = {}
    better, mde_col, verdicts = [], [], []
    for r in df.itertuples(index=False):
        key = (int(r.n_A), int(r.n_B), max(1, int(r.family_size)))
        if math.isnan(r.p):
            mde = math.nan
        else:
            if key not in mdes:
                mdes[key] = min_detectable_a12(*key[:2], family_size=key[2], alpha=alpha, power=power, rng=rng,
                                               n_sim=n_sim)
            mde = mdes[key]
        mde_col.append(mde)
        higher = r.direction == HIGHER
        better.append((r.A if (r.a12 > 0.5) == higher else r.B) if r.significant else "")
        row_margin = None if math.isnan(r.margin) else float(r.margin)
        verdicts.append(verdict(float(r.p_holm), alpha, float(r.a12), (float(r.a12_low), float(r.a12_high)), mde,
                                row_margin, None if row_margin is None else float(r.tost_p_holm), labels=(str(r.A), str(r.B)),
                                direction=str(r.direction), power=power,
                                p_label="Holm p" if r.family_size > 1 else "p"))
    df["better"] = better
    df["effect"] = [a12_magnitude(v) for v in df["a12"]]
    df["mde_a12"] = mde_col
    df["verdict"] = verdicts
    return df[DECLARED_COLUMNS].reset_index(drop=True)


# --- across cells: Friedman and the critical-difference diagram ----------------------------------------

@dataclass(frozen=True)
class FriedmanResult:
    """Friedman's omnibus test over blocks x treatments and its pairwise post-hoc p-values.

    ``mean_ranks``: per treatment, its mean rank within blocks, 1 = best (midranks for ties), sorted best
    first; ``pairwise_p``: treatments x treatments post-hoc p-values (1 on the diagonal); ``cd``: Nemenyi's
    critical difference of mean ranks at ``alpha`` (None with Conover's test, which has no single one);
    ``dropped``: blocks left out for holding NaN."""

    statistic: float
    p: float
    mean_ranks: pd.Series
    pairwise_p: pd.DataFrame
    cd: float | None
    n_blocks: int
    alpha: float
    posthoc: str
    dropped: int


def friedman_cd(
    table: pd.DataFrame, *, alpha: float = 0.05, higher_is_better: bool = True,
    posthoc: Literal["nemenyi", "conover"] = "nemenyi",
) -> FriedmanResult:
    """Friedman's test across cells and the post-hoc comparisons a critical-difference diagram draws.

    ``table``: rows = blocks (e.g. (case, seed)), columns = treatments (e.g. optimizers), values = one
    metric, higher better unless ``higher_is_better=False``; ``-inf``/``+inf`` rank as values; a block
    with a NaN is dropped (Friedman needs complete blocks; ``dropped`` counts them). Rule: the omnibus
    test is scipy's ``friedmanchisquare`` (tie-corrected chi-square; every block fully tied: statistic 0,
    p 1); the pairwise p-values come from scikit-posthocs: Nemenyi's test (``posthoc_nemenyi_friedman``,
    Demšar 2006, whose critical difference CD = q_alpha sqrt(k (k + 1) / (6 N)) the diagram shows) or
    Conover's (``posthoc_conover_friedman``, more powerful, Holm-adjusted). Why: one test across all
    cells first, so the pairwise tests are not a fishing trip, and a figure that shows which treatments
    the data cannot tell apart.
    """
    import scikit_posthocs as sp  # imports statsmodels (about 2 s): only when used

    if not 0 < alpha < 1:
        raise ValueError(f"alpha lies in (0, 1), got {alpha}")
    values = table.to_numpy(dtype=float)
    complete = ~np.isnan(values).any(axis=1)
    values = values[complete]
    n_blocks, k = values.shape
    if k < 3 or n_blocks < 2:
        raise ValueError(f"Friedman's test needs at least 3 treatments and 2 complete blocks, got {k} and {n_blocks}")
    oriented = -values if higher_is_better else values  # rank 1 = best
    ranks = stats.rankdata(oriented, axis=1)
    labels = [str(c) for c in table.columns]
    mean_ranks = pd.Series(ranks.mean(axis=0), index=labels, name="mean rank").sort_values(kind="stable")
    if np.all(oriented == oriented[:, :1]):
        statistic, p = 0.0, 1.0
    else:
        res = stats.friedmanchisquare(*oriented.T)
        statistic, p = float(res.statistic), float(res.pvalue)
    if posthoc == "nemenyi":
        pw = sp.posthoc_nemenyi_friedman(oriented)
        q = float(stats.studentized_range.ppf(1 - alpha, k, np.inf)) / math.sqrt(2)
        cd: float | None = q * math.sqrt(k * (k + 1) / (6 * n_blocks))
    elif posthoc == "conover":
        pw = sp.posthoc_conover_friedman(oriented, p_adjust="holm")
        cd = None
    else:
        raise ValueError(f"posthoc is 'nemenyi' or 'conover', got {posthoc!r}")
    pairwise = pd.DataFrame(np.asarray(pw, dtype=float), index=labels, columns=labels)
    return FriedmanResult(statistic, p, mean_ranks, pairwise, cd, n_blocks, alpha, posthoc, int((~complete).sum()))


def cd_diagram(result: FriedmanResult, path: str | Path, *, title: str | None = None) -> Path:
    """Write ``result`` as a critical-difference diagram (PNG, matplotlib's Agg canvas, no pyplot state):
    mean ranks on an axis with 1 = best on the left, a bar joining treatments whose post-hoc p >= alpha,
    Nemenyi's CD drawn above the axis, and the Friedman p in the title. Returns the path."""
    import io

    import scikit_posthocs as sp
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from ..storage import atomic_write_bytes

    k = len(result.mean_ranks)
    fig = Figure(figsize=(7.5, 1.6 + 0.32 * k))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    sp.critical_difference_diagram(result.mean_ranks, result.pairwise_p, alpha=result.alpha, cd=result.cd, ax=ax,
                                   label_fmt_left="{label} ({rank:.2f})", label_fmt_right="({rank:.2f}) {label}",
                                   label_props={"fontsize": 9})
    ax.set_xlim(1, k)  # the whole scale of ranks, 1 to k, as in Demšar's figures
    ax.set_xticks(range(1, k + 1))
    head = title or "Mean ranks (1 = best)"
    ax.set_title(f"{head}\nFriedman p {_fmt_p(result.p)}, {result.n_blocks} blocks; a bar joins treatments "
                 f"{result.posthoc.capitalize()} cannot tell apart (alpha {result.alpha:g})", fontsize=9, pad=22)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=150, bbox_inches="tight")
    path = Path(path)
    atomic_write_bytes(path, buf.getvalue())
    return path


# --- seed planner ----------------------------------------------------------------------------------------

PLANNER_EXACT_SPLITS = 200_000
"""Up to this many splits C(2n, n) the planner's simulated campaigns with ties get the exact tie-aware p
of :func:`mann_whitney`; beyond, the tie-corrected normal approximation (to stay fast; at n >= 11 per
cell it is close to the exact)."""


def _batch_significant(xs: np.ndarray, ys: np.ndarray, level: float, sign: int, exact_splits: int) -> np.ndarray:
    """Per simulated campaign (rows of ``xs`` vs ``ys``): whether :func:`mann_whitney` gives p < ``level``
    with U on the ``sign`` side of nm / 2 (+1: A larger)."""
    r, n = xs.shape
    m = ys.shape[1]
    pooled = np.concatenate([xs, ys], axis=1)
    ranks2 = _doubled_ranks(pooled)
    obs2 = ranks2[:, :n].sum(axis=1)
    u = (obs2 - n * (n + 1)) / 2
    side = u > n * m / 2 if sign > 0 else u < n * m / 2
    srt = np.sort(pooled, axis=1)
    tied = (srt[:, 1:] == srt[:, :-1]).any(axis=1)
    p = np.ones(r)
    plain = ~tied & side
    p[plain] = _no_tie_p(n, m)[u[plain].astype(np.int64)]
    rows = np.flatnonzero(tied & side)
    if math.comb(n + m, n) <= exact_splits and _countable(n, m):
        for i in rows:
            p[i] = _exact_p(_tie_sizes(srt[i]), n, int(obs2[i]))
    elif rows.size:  # normal approximation; the permutation variance of the rank sum carries the ties
        total = n + m
        dev2 = ((ranks2[rows] - (total + 1)) ** 2).sum(axis=1) / 4.0
        sd = np.sqrt(n * m / (total * (total - 1)) * dev2)
        z = (np.abs(u[rows] - n * m / 2) - 0.5) / np.where(sd > 0, sd, 1.0)
        p[rows] = np.where(sd > 0, np.minimum(1.0, 2 * stats.norm.sf(z)), 1.0)
    return side & (p < level)


def _location(v: np.ndarray) -> float:
    finite = v[np.isfinite(v)]
    return float(np.median(finite)) if finite.size else 0.0


def _shift_for_a12(shape: np.ndarray, target: float) -> tuple[float, float]:
    """The smallest shift delta >= 0 with A12(shape + delta, shape) >= ``target`` (>= 0.5) between two
    populations of the pooled ``shape``, and the A12 it gives (a discrete shape moves A12 in steps)."""
    with np.errstate(invalid="ignore"):  # inf - inf: NaN, a tie at any shift
        d = (shape[None, :] - shape[:, None]).ravel()  # y_j - x_i: x + delta beats y when d < delta
    tie_always = 0.5 * float(np.isnan(d).mean())  # -inf against -inf (or +inf against +inf): a tie at any shift
    d = np.sort(d[~np.isnan(d)])
    size = float(len(shape) ** 2)

    def a12_at(delta: float) -> float:
        below = np.searchsorted(d, delta, side="left")
        equal = np.searchsorted(d, delta, side="right") - below
        return float((below + 0.5 * equal) / size + tie_always)

    steps = np.unique(np.concatenate([[0.0], d[np.isfinite(d) & (d > 0)]]))  # A12 changes only at these
    cands = np.sort(np.concatenate([steps, (steps[:-1] + steps[1:]) / 2, steps[-1:] + 1.0]))  # at and between them
    for delta in cands:
        got = a12_at(float(delta))
        if got >= target - 1e-12:
            return float(delta), got
    raise ValueError(f"A12 {target:.3g} cannot be reached by shifting this pilot's shape: its ties (e.g. -inf) "
                     f"cap A12 at {a12_at(math.inf):.3g}")


@dataclass(frozen=True)
class SeedPlan:
    """The outcome of :func:`plan_seeds`: ``n`` seeds per cell reach ``power`` (None: not by ``n_max``);
    ``curve`` the power (column "power") at each n tried (column "n", ascending); ``a12`` the effect
    simulated; ``model`` "empirical" or "location shift"; ``level`` alpha / family size."""

    n: int | None
    curve: pd.DataFrame
    a12: float
    model: str
    level: float
    power: float
    n_max: int

    def __str__(self) -> str:
        pct = f"{100 * self.power:.0f} %"
        if self.n is None:
            best = self.curve["power"].max() if len(self.curve) else 0.0
            return (f"not reached by n_max = {self.n_max} (A12 {self.a12:.2f}, {self.model}; at most "
                    f"{100 * best:.0f} % power)")
        return f"{self.n} seeds per cell reach {pct} power (A12 {self.a12:.2f}, {self.model}, p < {self.level:.3g})"


def plan_seeds(
    pilot_a: Sequence[float] | np.ndarray, pilot_b: Sequence[float] | np.ndarray, *, rng: np.random.Generator,
    target_a12: float | None = None, alpha: float = 0.05, family_size: int = 1, power: float = 0.8, n_max: int = 50,
    n_sim: int = 1000, exact_splits: int = PLANNER_EXACT_SPLITS,
) -> SeedPlan:
    """How many seeds per cell (n vs n) make :func:`mann_whitney` detect the effect with ``power``.

    Rule: simulated campaigns of n runs per cell, drawn from ``rng``, each tested as the report tests
    (p < alpha / family_size, Holm's first step, in the effect's direction). ``target_a12=None``: each
    cell resampled with replacement from its own pilot (the observed effect, A12 of the pilots, ties and
    infinities included). A ``target_a12``: a location shift of the pooled pilot shape (each pilot
    centred on the median of its finite values), A = shape + delta, B = shape, delta the smallest that
    gives that A12 (below 0.5: A shifted down). n is searched by doubling from 2 and then bisection,
    ``n_sim`` campaigns at each n tried, assuming power grows with n; an n whose smallest possible p,
    2 / C(2n, n), is not below the level has power 0 without simulating. Why: the pilot's own shape (ties,
    falls at -inf, skew) rather than a normal one, and the very test the report will run.
    """
    a, b = _sample(pilot_a, "pilot_a"), _sample(pilot_b, "pilot_b")
    if min(len(a), len(b)) < 2:
        raise ValueError("each pilot needs at least 2 runs")
    level = _check_sizes(2, 2, alpha, family_size)
    if not 0 < power < 1 or n_max < 2:
        raise ValueError(f"need 0 < power < 1 and n_max >= 2 (got {power}, {n_max})")
    if target_a12 is None:
        effect, model = a12(a, b), "empirical"
        sign = 1 if effect >= 0.5 else -1

        def draw(n: int) -> tuple[np.ndarray, np.ndarray]:
            return rng.choice(a, (n_sim, n)), rng.choice(b, (n_sim, n))
    else:
        if not 0 < target_a12 < 1:
            raise ValueError(f"target_a12 lies in (0, 1), got {target_a12}")
        shape = np.concatenate([a - _location(a), b - _location(b)])
        sign = 1 if target_a12 >= 0.5 else -1
        delta, got = _shift_for_a12(shape, max(target_a12, 1 - target_a12))
        effect, model = (got if sign > 0 else 1 - got), "location shift"

        def draw(n: int) -> tuple[np.ndarray, np.ndarray]:
            return rng.choice(shape, (n_sim, n)) + sign * delta, rng.choice(shape, (n_sim, n))

    tried: dict[int, float] = {}

    def power_of(n: int) -> float:
        if n not in tried:
            if 2 / math.comb(2 * n, n) >= level:
                tried[n] = 0.0
            else:
                xs, ys = draw(n)
                tried[n] = float(_batch_significant(xs, ys, level, sign, exact_splits).mean())
        return tried[n]

    lo, hi, n = 1, None, 2
    while hi is None:
        if power_of(n) >= power:
            hi = n
        elif n >= n_max:
            break
        else:
            lo, n = n, min(2 * n, n_max)
    while hi is not None and hi - lo > 1:
        mid = (lo + hi) // 2
        if power_of(mid) >= power:
            hi = mid
        else:
            lo = mid
    curve = pd.DataFrame(sorted(tried.items()), columns=["n", "power"])
    return SeedPlan(hi, curve, effect, model, level, power, n_max)


__all__ = [
    "A12CI", "DECLARED_COLUMNS", "EXACT", "EXACT_TIES", "HIGHER", "LOWER", "MAX_SPLITS", "MONTE_CARLO", "Comparison",
    "FriedmanResult", "MannWhitney", "Tost", "a12_ci", "cd_diagram", "declared_tests", "friedman_cd", "mann_whitney",
    "PLANNER_EXACT_SPLITS", "SeedPlan", "min_detectable_a12", "plan_seeds", "power_at", "tost_a12", "verdict",
]
