"""How many seeds a cell needs: the declared tests' power simulated from pilot runs."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats

from ..stats import a12
from .power import _check_sizes, _no_tie_p
from .ranks import _countable, _doubled_ranks, _exact_p, _sample, _tie_sizes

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
