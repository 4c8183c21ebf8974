"""How an optimizer explores each release group: the spread of its candidates per group, and whether
the distal groups' spread shrinks first (a proximo-distal order no schedule imposed).

Stulp & Oudeyer (ICDL 2012, "Emergent proximo-distal maturation through adaptive exploration") found
that PI^2 with covariance adaptation, left free, shrinks its exploration of the distal joints first
and most. :func:`group_spread` measures one batch of candidates per release group, relative to the
full box (uniform in the box: 1/sqrt(12) = 0.289, :data:`UNIFORM`); :func:`order_statistics` reads
one run's spreads as Spearman correlations between the group order (1 = trunk) and how far, and how
soon, each group's spread shrank (rho < 0: distal first). ``benchmarks/exploration.py`` applies them
to a campaign and says what each quantity means for each optimizer.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from scipy import stats as sps

from ..primitives import KEYPOINTS, PARAMS_PER_JOINT, PERIOD, PHASE

__all__ = ["PARAMS", "TAIL", "UNIFORM", "group_spread", "order_statistics"]

PARAMS = {"keypoints": list(range(PARAMS_PER_JOINT))[KEYPOINTS], "all": list(range(PARAMS_PER_JOINT)),
          "period": [PERIOD], "phase": [PHASE]}
UNIFORM = 1.0 / math.sqrt(12.0)
TAIL = 0.10  # the end: the last 10 % of a run's rollouts


def group_spread(params: np.ndarray, low: np.ndarray, up: np.ndarray, groups: np.ndarray,
                 which: str = "keypoints") -> np.ndarray:
    """The spread of one batch per release group, groups 1..G in order, shape (G,).

    ``params`` (n, J*9) joint-major, ``low``/``up`` (J*9,) the full box, ``groups`` (J,) 1-based.
    Per parameter: std over the batch (ddof=1) / (up - low); mean over the joint's ``which``
    parameters (:data:`PARAMS`); mean over the group's joints. A parameter of zero width is left out
    (NaN); fewer than 2 candidates give NaN."""
    x = np.asarray(params, dtype=float)
    groups = np.asarray(groups)
    J = len(groups)
    if x.ndim != 2 or x.shape[1] != J * PARAMS_PER_JOINT:
        raise ValueError(f"params must be (n, {J * PARAMS_PER_JOINT}), got {x.shape}")
    G = int(groups.max())
    if len(x) < 2:
        return np.full(G, np.nan)
    width = (np.asarray(up, dtype=float) - np.asarray(low, dtype=float)).reshape(J, PARAMS_PER_JOINT)
    sd = x.std(axis=0, ddof=1).reshape(J, PARAMS_PER_JOINT)
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(width > 0, sd / np.where(width > 0, width, 1.0), np.nan)
    per_joint = np.nanmean(rel[:, PARAMS[which]], axis=1)
    return np.array([np.nanmean(per_joint[groups == g]) if (groups == g).any() else np.nan for g in range(1, G + 1)])


def order_statistics(evaluations: np.ndarray, spread: np.ndarray) -> dict:
    """The proximo-distal statistics of one run: ``evaluations`` (T,) rollouts so far after each
    iteration, ``spread`` (T, G) per group.

    ``rho_end``: Spearman's rho between the group order and the spread relative to the first
    iteration's, averaged over the last :data:`TAIL` of the rollouts; ``rho_half``: the same with the
    rollouts at which that relative spread first falls to 0.5 (never: the budget + 1); ``p_*``: the
    one-sided p of rho < 0. A tie across all groups, or a NaN, gives NaN."""
    ev = np.asarray(evaluations, dtype=float)
    s = np.asarray(spread, dtype=float)
    G = s.shape[1]
    order = np.arange(1, G + 1)
    with np.errstate(divide="ignore", invalid="ignore"):  # a group frozen at the start (a gated --case): NaN
        rel = np.where(s[0] > 0, s / np.where(s[0] > 0, s[0], 1.0), np.nan)
    tail = ev >= ev[-1] - TAIL * (ev[-1] - ev[0])
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # an all-NaN group stays NaN
        end = np.nanmean(rel[tail], axis=0)
    half = np.array([ev[np.flatnonzero(rel[:, g] <= 0.5)[0]] if (rel[:, g] <= 0.5).any() else ev[-1] + 1
                     for g in range(G)])
    out = {"end_rel": end, "half_rollouts": half}
    for key, v in (("end", end), ("half", half)):
        if np.all(v == v[0]) or np.isnan(v).any():
            out[f"rho_{key}"], out[f"p_{key}"] = math.nan, math.nan
        else:
            r = sps.spearmanr(order, v, alternative="less")
            out[f"rho_{key}"], out[f"p_{key}"] = float(r.statistic), float(r.pvalue)
    return out
