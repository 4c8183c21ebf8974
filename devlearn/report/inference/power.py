"""The power of the declared exact test, and the smallest A12 it detects."""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from scipy import stats

from .ranks import _countable, _rank_sum_counts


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
