"""Statistics of a campaign, with scipy.stats: bootstrap confidence intervals, Mann-Whitney U tests
with Holm's correction and the Vargha-Delaney A12 effect size, and COCO-style runtimes to targets.

Conventions (stated in the report):

* bands (:func:`median_band`): with at least ``MIN_CI_RUNS`` (5) runs, the percentile bootstrap
  95 % interval of the median over runs, ``n_resamples`` resamples drawn from a
  ``numpy.random.Generator`` seeded by the caller (never the global RNG), so a report is
  reproducible; with 2 to 4 runs the min-max range, labelled "range", never "CI"; one run, no band;
* Mann-Whitney U: two-sided, scipy's default method (exact for small samples without ties);
  the p-values of one table (one family of comparisons) are adjusted together by Holm's step-down
  method;
* A12 = P(X > Y) + P(X = Y) / 2 = U_X / (n_X n_Y), read with Vargha and Delaney's (2000)
  thresholds: |A12 - 0.5| < 0.06 negligible, < 0.14 small, < 0.21 medium, otherwise large;
* runtime to a target: the number of rollouts up to and including the first one that stayed up
  (status ``ok``) and travelled at least the target; a run that never does is unsuccessful and
  contributes its whole budget to the expected running time (ERT = rollouts spent by all runs
  until success or budget / number of successes, COCO's aRT).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np
import pandas as pd
from scipy import stats


def bootstrap_median_ci(
    data: np.ndarray, rng: np.random.Generator, *, n_resamples: int = 2000, confidence: float = 0.95
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(median, low, high) over axis 0 of ``data`` (runs x points), percentile bootstrap.

    ``-inf`` is a value ranked below every other (a run that has not yet had a rollout that stayed
    up); a median or bound that falls on it is ``-inf``. Columns with NaN are skipped (NaN result).
    With fewer than 2 runs low = high = NaN.
    """
    data = np.asarray(data, dtype=float)
    if data.ndim == 1:
        data = data[:, None]
    if np.isneginf(data).any():  # percentiles cannot interpolate -inf: bootstrap a finite stand-in
        finite = data[np.isfinite(data)]
        lo, hi = (finite.min(), finite.max()) if finite.size else (0.0, 0.0)
        floor = lo - 1e6 * (1.0 + hi - lo)
        # any statistic at or below the midpoint of floor and the largest value involves the stand-in
        cut = (floor + hi) / 2
        out = bootstrap_median_ci(np.where(np.isneginf(data), floor, data), rng, n_resamples=n_resamples,
                                  confidence=confidence)
        return tuple(np.where(v <= cut, -np.inf, v) for v in out)  # type: ignore[return-value]
    med = np.median(data, axis=0)
    low = np.full(data.shape[1], np.nan)
    high = np.full(data.shape[1], np.nan)
    ok = ~np.isnan(data).any(axis=0)
    if data.shape[0] >= 2 and ok.any():
        sub = data[:, ok]
        const = np.all(sub == sub[:1], axis=0)  # every run equal: the interval is that value
        lo, hi = sub[0].copy(), sub[0].copy()
        if (~const).any():
            res = stats.bootstrap((sub[:, ~const],), np.median, axis=0, vectorized=True, n_resamples=n_resamples,
                                  confidence_level=confidence, method="percentile", rng=rng)
            lo[~const], hi[~const] = res.confidence_interval.low, res.confidence_interval.high
        low[ok], high[ok] = lo, hi
    return med, low, high


MIN_CI_RUNS = 5
CI, RANGE = "95 % CI", "range"


def median_band(data: np.ndarray, rng: np.random.Generator, *, n_resamples: int = 2000
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, str]:
    """(median, low, high, kind) over axis 0 of ``data`` (runs x points): the bootstrap 95 % CI of the
    median (``kind`` "95 % CI") from ``MIN_CI_RUNS`` = 5 runs on, the min-max range ("range") with
    2 to 4, no band ("", NaN) with one. Under 5 runs the resamples are too few to be an interval
    (3 runs have 10 distinct resamples, whose medians are the 3 values): calling their spread a
    95 % CI would claim a coverage it has not. The generator is drawn from only for a CI.
    ``-inf`` ranks below every value, as in :func:`bootstrap_median_ci`; a column with NaN has no band."""
    data = np.asarray(data, dtype=float)
    if data.ndim == 1:
        data = data[:, None]
    n = data.shape[0]
    if n >= MIN_CI_RUNS:
        return (*bootstrap_median_ci(data, rng, n_resamples=n_resamples), CI)
    med = np.median(data, axis=0)
    if n < 2:
        nan = np.full(data.shape[1], np.nan)
        return med, nan, nan.copy(), ""
    ok = ~np.isnan(data).any(axis=0)
    low, high = np.full(data.shape[1], np.nan), np.full(data.shape[1], np.nan)
    low[ok], high[ok] = data[:, ok].min(axis=0), data[:, ok].max(axis=0)
    return med, low, high, RANGE


def holm(pvalues: Sequence[float]) -> np.ndarray:
    """Holm's step-down adjusted p-values (same order as given; NaN stays NaN and is not counted)."""
    p = np.asarray(pvalues, dtype=float)
    out = np.full_like(p, np.nan)
    idx = np.flatnonzero(~np.isnan(p))
    m = len(idx)
    if m == 0:
        return out
    order = idx[np.argsort(p[idx], kind="stable")]
    running = 0.0
    for rank, k in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p[k]))
        out[k] = running
    return out


def a12(x: Sequence[float] | np.ndarray, y: Sequence[float] | np.ndarray) -> float:
    """Vargha-Delaney A12: the probability that a value of ``x`` exceeds one of ``y`` (ties count half)."""
    a, b = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if len(a) == 0 or len(b) == 0:
        return math.nan
    gt = (a[:, None] > b[None, :]).sum()
    eq = (a[:, None] == b[None, :]).sum()
    return float((gt + 0.5 * eq) / (len(a) * len(b)))


def a12_magnitude(a: float) -> str:
    if math.isnan(a):
        return ""
    d = abs(a - 0.5)
    return "negligible" if d < 0.06 else "small" if d < 0.14 else "medium" if d < 0.21 else "large"


def pairwise_tests(samples: dict[str, np.ndarray], *, alpha: float = 0.05) -> pd.DataFrame:
    """Every pair of groups: Mann-Whitney U (two-sided), Holm-adjusted p, A12 and its magnitude.

    ``samples`` maps a group label to its values (one per run); groups with fewer than 2 values
    get no test (NaN)."""
    rows = []
    for a, b in itertools.combinations(samples, 2):
        x, y = np.asarray(samples[a], dtype=float), np.asarray(samples[b], dtype=float)
        if len(x) >= 2 and len(y) >= 2:
            if np.all(np.concatenate([x, y]) == x[0]):
                u, p = len(x) * len(y) / 2.0, 1.0  # every value equal: no evidence of a difference
            else:
                res = stats.mannwhitneyu(x, y, alternative="two-sided")
                u, p = float(res.statistic), float(res.pvalue)
        else:
            u, p = math.nan, math.nan
        eff = a12(x, y)
        rows.append({"A": a, "B": b, "n_A": len(x), "n_B": len(y), "median_A": float(np.median(x)) if len(x) else math.nan,
                     "median_B": float(np.median(y)) if len(y) else math.nan, "U": u, "p": p, "A12": eff,
                     "effect": a12_magnitude(eff)})
    df = pd.DataFrame(rows, columns=["A", "B", "n_A", "n_B", "median_A", "median_B", "U", "p", "A12", "effect"])
    df["p_holm"] = holm(df["p"].to_numpy()) if len(df) else []
    df["significant"] = df["p_holm"] < alpha
    return df


def first_hits(evaluations: pd.DataFrame, targets: Sequence[float]) -> pd.DataFrame:
    """Per run and target: rollouts up to the first standing rollout reaching the target (NaN if never),
    and the run's total rollouts. ``evaluations`` needs run_id, evaluation, status, fitness."""
    rows = []
    for run_id, ev in evaluations.groupby("run_id", sort=True):
        ev = ev.sort_values("evaluation")
        budget = int(ev["evaluation"].max()) + 1 if len(ev) else 0
        ok = (ev["status"] == "ok").to_numpy()
        fit = ev["fitness"].to_numpy(dtype=float)
        idx = ev["evaluation"].to_numpy()
        for t in targets:
            hit = np.flatnonzero(ok & (fit >= t))
            rows.append({"run_id": run_id, "target": float(t), "budget": budget,
                         "rollouts": float(idx[hit[0]] + 1) if len(hit) else math.nan})
    return pd.DataFrame(rows, columns=["run_id", "target", "budget", "rollouts"])


def ert(rollouts: Sequence[float], budgets: Sequence[float]) -> float:
    """Expected running time (COCO aRT): rollouts spent until success or budget, over all runs,
    divided by the number of successes (inf when none succeeded)."""
    r = np.asarray(rollouts, dtype=float)
    b = np.asarray(budgets, dtype=float)
    success = ~np.isnan(r)
    if not success.any():
        return math.inf
    return float((np.where(success, r, b).sum()) / success.sum())


def ecdf_of_hits(hits: pd.DataFrame, grid: np.ndarray) -> np.ndarray:
    """Fraction of (run, target) pairs reached within each budget of ``grid`` (COCO's runtime ECDF;
    unsuccessful pairs are never counted, so the curve may stay below 1)."""
    r = hits["rollouts"].to_numpy(dtype=float)
    if len(r) == 0:
        return np.full(len(grid), np.nan)
    r = np.where(np.isnan(r), np.inf, r)
    return (r[None, :] <= np.asarray(grid, dtype=float)[:, None]).mean(axis=1)


__all__ = ["CI", "MIN_CI_RUNS", "RANGE", "a12", "a12_magnitude", "bootstrap_median_ci", "ecdf_of_hits", "ert",
           "first_hits", "holm", "median_band", "pairwise_tests"]
