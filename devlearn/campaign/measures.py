"""Per-run measures of a campaign: where a run ended, and the way there.

A comparison that reads only the final best compares the luckiest rollouts; these measures read the
whole run (its ``iterations`` table) and, for ``reeval:`` measures, the re-evaluation of its best
under declared conditions (:mod:`devlearn.campaign.reevaluate`). Each measure is named by a string,
as the campaign file's declared tests name it, and says which way is better:

* ``final_best`` (higher): the run's best at its end, ``-inf`` when no rollout stood;
* ``best_at:K`` (higher): the run's best at the end of iteration ``K`` (the first is 0), ``-inf``
  when no rollout had stood by then, NaN when the run has no iteration ``K``: how far learning
  has got at a fixed time, where a slower schedule can end at the same place;
* ``fall_share`` (lower): the share of the run's rollouts that failed (a walk: fell);
* ``fall_share_last:N`` (lower): the same over the run's last ``N`` iterations, where psi is largest;
* ``fall_share_last_quarter`` (lower): over the last quarter of the run's rollouts (by iteration);
* ``iterations_to:T`` (lower): the first iteration at whose end the run's best reached ``T``
  (``+inf``: never);
* ``rollouts_to:T`` (lower): the rollouts spent by the end of that iteration (``+inf``: never);
* ``auc`` (higher): the area under the best-so-far curve against rollouts, divided by the budget:
  the run's mean best over its rollouts. Before the first rollout that stood the best is charged
  ``floor`` (the lowest best any run being compared recorded): a run that has not stood yet has
  made no progress, and a fixed floor keeps the measure a ranking of whole runs;
* ``reeval:C`` (higher): the median score of the run's best over the ``K`` rollouts of the
  re-evaluation condition ``C``, a failed rollout ranked below every one that stood (the robust
  distance when ``C`` draws noise, the tow-free distance when ``C`` removes the trolley's lead);
* ``reeval:C:stood`` (higher): the share of those rollouts that did not fail;
* ``reeval:C:recommendation`` (higher): ``reeval:C`` of the optimizer's own recommendation (CMA-ES's,
  PI-BB's or PGPE's mean) instead of its best rollout; NaN for an optimizer without one.

Why these and not others: the fall share and the time to a target are where the release order is
known to act (trunk-first falls 3-4 times less), and the re-evaluated scores are what a gait does
beyond one lucky rollout.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Literal

import numpy as np
import pandas as pd

from ..errors import ConfigError

Better = Literal["higher", "lower"]
_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_PATTERNS: tuple[tuple[str, str, Better], ...] = (
    ("final_best", r"final_best", "higher"),
    ("best_at", r"best_at:(\d+)", "higher"),
    ("fall_share", r"fall_share", "lower"),
    ("fall_share_last", r"fall_share_last:(\d+)", "lower"),
    ("fall_share_last_quarter", r"fall_share_last_quarter", "lower"),
    ("iterations_to", rf"iterations_to:({_NUMBER})", "lower"),
    ("rollouts_to", rf"rollouts_to:({_NUMBER})", "lower"),
    ("auc", r"auc", "higher"),
    ("reeval_stood", r"reeval:([A-Za-z0-9][A-Za-z0-9._-]*):stood", "higher"),
    ("reeval_recommendation", r"reeval:([A-Za-z0-9][A-Za-z0-9._-]*):recommendation", "higher"),
    ("reeval", r"reeval:([A-Za-z0-9][A-Za-z0-9._-]*)", "higher"),
)
MEASURE_FORMS = ("final_best", "best_at:K", "fall_share", "fall_share_last:N", "fall_share_last_quarter",
                 "iterations_to:T", "rollouts_to:T", "auc", "reeval:CONDITION", "reeval:CONDITION:stood",
                 "reeval:CONDITION:recommendation")


@dataclass(frozen=True)
class Measure:
    """A parsed measure name: its kind, its argument (an iteration count, a target, a condition)
    and which way is better."""

    name: str
    kind: str
    argument: str | None
    better: Better

    @property
    def condition(self) -> str | None:
        """The re-evaluation condition a ``reeval:`` measure reads (None for the others)."""
        return self.argument if self.kind.startswith("reeval") else None


def parse_measure(name: str, where: str = "measure") -> Measure:
    """The measure ``name`` names (see the module docstring); a name of no known form is one
    ``ConfigError`` listing the forms."""
    if not isinstance(name, str):
        raise ConfigError(where, f"must be a measure name, got {name!r}", MEASURE_FORMS)
    for kind, pattern, better in _PATTERNS:
        m = re.fullmatch(pattern, name)
        if m:
            arg = m.group(1) if m.groups() else None
            if kind == "fall_share_last" and int(arg or 0) < 1:
                raise ConfigError(where, f"{name!r}: the number of iterations must be >= 1")
            if kind in ("iterations_to", "rollouts_to") and not math.isfinite(float(arg or "nan")):
                raise ConfigError(where, f"{name!r}: the target must be a finite number")
            return Measure(name, kind, arg, better)
    raise ConfigError(where, f"unknown measure {name!r}", MEASURE_FORMS)


def _batch_sizes(g: pd.DataFrame) -> np.ndarray:
    """Rollouts of each iteration, from the cumulative ``evaluations`` column."""
    ev = g["evaluations"].to_numpy(dtype=float)
    return np.diff(np.concatenate([[0.0], ev]))


def _fall_share(g: pd.DataFrame, keep: np.ndarray | None = None) -> float:
    """The share of failed rollouts over the iterations ``keep`` selects (all when None), each
    iteration weighted by its rollouts."""
    n = _batch_sizes(g)
    rate = g["fall_rate"].to_numpy(dtype=float)
    ok = np.isfinite(rate) & (np.ones(len(n), dtype=bool) if keep is None else keep)
    return float((n[ok] * rate[ok]).sum() / n[ok].sum()) if n[ok].sum() > 0 else math.nan


def run_measure(measure: Measure, iterations: pd.DataFrame, *, floor: float = math.nan,
                reevaluation: pd.DataFrame | None = None) -> float:
    """One run's value of ``measure`` from its ``iterations`` rows (columns ``iteration``,
    ``evaluations`` (cumulative), ``best_fitness``, ``fall_rate``) and, for ``reeval:`` measures,
    its re-evaluation rows (columns ``condition``, ``status``, ``fitness``, and ``point``, of which
    the ``best`` rows are read; :mod:`.reevaluate`: a run without a best has one ``missing`` row,
    ranked as a fall).
    NaN when the run lacks what the measure reads (a condition it was never re-evaluated under)."""
    g = iterations.sort_values("iteration")
    k = measure.kind
    best = g["best_fitness"].to_numpy(dtype=float)  # NaN until a rollout stood
    if k == "final_best":
        return float(best[-1]) if len(best) and np.isfinite(best[-1]) else -math.inf
    if k == "best_at":
        at = np.flatnonzero(g["iteration"].to_numpy() == int(measure.argument or 0))
        if not len(at):
            return math.nan
        return float(best[at[0]]) if np.isfinite(best[at[0]]) else -math.inf
    if k == "fall_share":
        return _fall_share(g)
    if k == "fall_share_last":
        return _fall_share(g, np.arange(len(g)) >= len(g) - int(measure.argument or 1))
    if k == "fall_share_last_quarter":  # the iterations that start in the last quarter of the rollouts
        ev = g["evaluations"].to_numpy(dtype=float)
        return _fall_share(g, ev - _batch_sizes(g) >= 0.75 * ev[-1]) if len(ev) else math.nan
    if k in ("iterations_to", "rollouts_to"):
        hit = np.flatnonzero(np.nan_to_num(best, nan=-np.inf) >= float(measure.argument or 0))
        if not len(hit):
            return math.inf
        col = "iteration" if k == "iterations_to" else "evaluations"
        return float(g[col].to_numpy()[hit[0]])
    if k == "auc":
        n = _batch_sizes(g)
        if n.sum() <= 0:
            return math.nan
        filled = np.where(np.isfinite(best), best, floor)
        return float((n * filled).sum() / n.sum())
    if k.startswith("reeval"):
        if reevaluation is None or not len(reevaluation):
            return math.nan
        rows = reevaluation[reevaluation["condition"] == measure.argument]
        point = "recommendation" if k == "reeval_recommendation" else "best"
        if "point" in rows.columns:  # a table of several points (:mod:`.reevaluate`)
            rows = rows[rows["point"] == point]
            if point == "recommendation" and (rows["status"] == "missing").all():
                return math.nan  # an optimizer without a recommendation: nothing to rank
        elif point == "recommendation":
            return math.nan
        if not len(rows):
            return math.nan
        stood = (rows["status"] == "ok").to_numpy()
        if k == "reeval_stood":
            return float(stood.mean())
        scores = np.where(stood, rows["fitness"].to_numpy(dtype=float), -np.inf)
        return float(np.median(scores))  # -inf when half of them or more failed
    raise AssertionError(k)


def auc_floor(iterations: pd.DataFrame) -> float:
    """The lowest best any run of ``iterations`` recorded: what ``auc`` charges before a run first
    stood (0 when no run ever stood: then every run's area is 0)."""
    best = iterations["best_fitness"].to_numpy(dtype=float)
    finite = best[np.isfinite(best)]
    return float(finite.min()) if finite.size else 0.0


def measure_table(measures: list[Measure], iterations: pd.DataFrame,
                  reevaluation: pd.DataFrame | None = None) -> pd.DataFrame:
    """One row per run (``run_id``) and one column per measure, from a campaign's iterations table
    and, when given, its re-evaluation table (column ``run_id`` too)."""
    floor = auc_floor(iterations)
    reeval = {r: g for r, g in reevaluation.groupby("run_id", sort=False)} if reevaluation is not None else {}
    rows = []
    for run_id, g in iterations.groupby("run_id", sort=False):
        rows.append({"run_id": run_id, **{m.name: run_measure(m, g, floor=floor, reevaluation=reeval.get(str(run_id)))
                                          for m in measures}})
    return pd.DataFrame(rows, columns=["run_id", *[m.name for m in measures]])


__all__ = ["MEASURE_FORMS", "Measure", "auc_floor", "measure_table", "parse_measure", "run_measure"]
