"""The exact Mann-Whitney test, ties handled by midranks (conventions: :mod:`devlearn.report.inference`)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache
from typing import NamedTuple

import numpy as np
from scipy import stats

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
