"""The numbers of a report, as data frames and curve series: no formatting, no files.

Conventions are :mod:`.stats`'s. Every bootstrap draws from the one generator passed in, in a fixed
order (curves cell by cell, then the summary case by case), so a report is reproducible.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from .data import CampaignData, final_best
from .stats import bootstrap_median_ci, ecdf_of_hits, ert, first_hits, pairwise_tests


@dataclass
class Series:
    """One line of a figure: median and band over runs at each x."""

    panel: str
    line: str
    x: np.ndarray
    median: np.ndarray
    low: np.ndarray
    high: np.ndarray
    n: int

    def frame(self) -> pd.DataFrame:
        return pd.DataFrame({"panel": self.panel, "line": self.line, "x": self.x, "median": self.median,
                             "low": self.low, "high": self.high, "n": self.n})

    def swapped(self) -> Series:
        """The same line with panel and line exchanged (panels per case instead of per optimizer)."""
        return Series(self.line, self.panel, self.x, self.median, self.low, self.high, self.n)


@dataclass
class Curves:
    """Every figure's series, per (optimizer, case) cell, and the first hits of every target."""

    best_vs_iteration: list[Series] = field(default_factory=list)
    best_vs_rollouts: list[Series] = field(default_factory=list)
    fall_rate: list[Series] = field(default_factory=list)
    psi: list[Series] = field(default_factory=list)
    released_joints: list[Series] = field(default_factory=list)
    ecdf_targets: list[Series] = field(default_factory=list)
    hits: pd.DataFrame = field(default_factory=pd.DataFrame)


def _pivot(its: pd.DataFrame, col: str) -> pd.DataFrame:
    return its.pivot(index="run_id", columns="iteration", values=col).sort_index(axis=1)


def _curve(panel: str, line: str, x: np.ndarray, m: np.ndarray, rng: np.random.Generator,
           n_resamples: int) -> Series:
    med, lo, hi = bootstrap_median_ci(m, rng, n_resamples=n_resamples)
    return Series(panel, line, np.asarray(x, dtype=float), med, lo, hi, m.shape[0])


def best_matrix(its: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """Best distance so far per run (rows) and iteration; -inf until a rollout stood."""
    piv = _pivot(its, "global_best_fitness").ffill(axis=1).fillna(-np.inf)
    return piv.columns.to_numpy(), piv.to_numpy(dtype=float)


def best_by_rollouts(its: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """Best distance so far per run on a common grid of rollout counts (where every run has data)."""
    per_run = []
    for _, g in its.groupby("run_id", sort=True):
        g = g.sort_values("iteration")
        per_run.append((g["evaluations"].to_numpy(dtype=float),
                        g["global_best_fitness"].ffill().fillna(-np.inf).to_numpy(dtype=float)))
    start = max(ev[0] for ev, _ in per_run)
    end = min(ev[-1] for ev, _ in per_run)
    grid = np.unique(np.concatenate([ev[(ev >= start) & (ev <= end)] for ev, _ in per_run]))
    m = np.vstack([best[np.searchsorted(ev, grid, side="right") - 1] for ev, best in per_run])
    return grid, m


def _smoothed(piv: pd.DataFrame, window: int) -> pd.DataFrame:
    return piv.T.rolling(window, min_periods=1).mean().T if window > 1 else piv


def learning_curves(data: CampaignData, targets: Sequence[float], rng: np.random.Generator, n_resamples: int,
                    smooth: int) -> Curves:
    """The series of every figure, cell by cell (optimizer-major)."""
    its, evs = data.iterations, data.evaluations
    c = Curves()
    hits_all = []
    for alg in data.algorithms:
        for case in data.cases:
            cell = its[(its["algorithm"] == alg) & (its["case"] == case)]
            if cell.empty:
                continue
            x, m = best_matrix(cell)
            c.best_vs_iteration.append(_curve(alg, case, x, m, rng, n_resamples))
            x, m = best_by_rollouts(cell)
            c.best_vs_rollouts.append(_curve(alg, case, x, m, rng, n_resamples))
            fr = _smoothed(_pivot(cell, "fall_rate"), smooth)
            c.fall_rate.append(_curve(alg, case, fr.columns.to_numpy(), fr.to_numpy(dtype=float), rng, n_resamples))
            p = _pivot(cell, "psi_next").ffill(axis=1)
            c.psi.append(_curve(alg, case, p.columns.to_numpy(), p.to_numpy(dtype=float), rng, n_resamples))
            r = _pivot(cell, "n_released").ffill(axis=1)
            c.released_joints.append(_curve(alg, case, r.columns.to_numpy(), r.to_numpy(dtype=float), rng,
                                            n_resamples))
            ev_cell = evs[(evs["algorithm"] == alg) & (evs["case"] == case)]
            hits = first_hits(ev_cell, targets)
            hits.insert(0, "case", case)
            hits.insert(0, "algorithm", alg)
            hits_all.append(hits)
            budget = float(hits["budget"].max()) if len(hits) else 1.0
            grid = np.unique(np.concatenate([[1.0, budget], hits["rollouts"].dropna().to_numpy(dtype=float)]))
            y = ecdf_of_hits(hits, grid)
            nan = np.full(len(grid), np.nan)
            c.ecdf_targets.append(Series(alg, case, grid, y, nan, nan, int(ev_cell["run_id"].nunique())))
    c.hits = pd.concat(hits_all, ignore_index=True) if hits_all else pd.DataFrame()
    return c


def summary(data: CampaignData, hits: pd.DataFrame, targets: Sequence[float], rng: np.random.Generator,
            n_resamples: int) -> pd.DataFrame:
    """One row per (case, optimizer): final best (median, CI), falls, psi, rollouts to each target."""
    runs = data.runs
    rows = []
    for case in data.cases:
        for alg in data.algorithms:
            r = runs[(runs["algorithm"] == alg) & (runs["case"] == case)]
            if r.empty:
                continue
            fb = final_best(r)
            med, lo, hi = (float(v[0]) for v in bootstrap_median_ci(fb, rng, n_resamples=n_resamples))
            row = {"case": case, "algorithm": alg, "runs": len(r),
                   "best_median": med, "best_ci_low": lo, "best_ci_high": hi,
                   "never_stood": int(r["best_fitness"].isna().sum()),
                   "fall_rate_mean": float(r["fall_rate"].mean()), "psi_median": float(r["psi_final"].median()),
                   "released_median": float(r["n_released_final"].median()),
                   "rollouts_per_run": float(r["evaluations"].median())}
            h = hits[(hits["algorithm"] == alg) & (hits["case"] == case)]
            for t in targets:
                ht = h[h["target"] == t]
                row[f"ert_{t:g}"] = ert(ht["rollouts"], ht["budget"])
                row[f"success_{t:g}"] = int(ht["rollouts"].notna().sum())
                row[f"median_rollouts_{t:g}"] = (float(ht["rollouts"].median()) if ht["rollouts"].notna().any()
                                                 else math.nan)
            rows.append(row)
    return pd.DataFrame(rows)


def case_tests(data: CampaignData, alg: str, metric: str, alpha: float) -> pd.DataFrame:
    """Pairwise tests between the cases of one optimizer on ``metric`` (``best`` or ``fall_rate``)."""
    runs = data.runs
    samples = {}
    for case in data.cases:
        r = runs[(runs["algorithm"] == alg) & (runs["case"] == case)]
        if not r.empty:
            samples[case] = final_best(r) if metric == "best" else r["fall_rate"].to_numpy(dtype=float)
    t = pairwise_tests(samples, alpha=alpha)
    t.insert(0, "metric", "final best distance" if metric == "best" else "fall rate")
    t.insert(0, "family", f"{alg}: cases")
    return t


def optimizer_tests(data: CampaignData, case: str, alpha: float) -> pd.DataFrame:
    """Pairwise tests between the optimizers of one case on the final best distance."""
    runs = data.runs
    samples = {}
    for alg in data.algorithms:
        r = runs[(runs["algorithm"] == alg) & (runs["case"] == case)]
        if not r.empty:
            samples[alg] = final_best(r)
    t = pairwise_tests(samples, alpha=alpha)
    t.insert(0, "metric", "final best distance")
    t.insert(0, "family", f"{case}: optimizers")
    return t


def power_limit(t: pd.DataFrame) -> tuple[float, float, int] | None:
    """(smallest two-sided p, that p after Holm, tests) the exact Mann-Whitney U can reach with these
    sample sizes (2 / C(n + m, n); Holm multiplies the smallest by the number of tests)."""
    ok = t.dropna(subset=["p"])
    if ok.empty:
        return None
    best = min(2.0 / math.comb(int(a) + int(b), int(a)) for a, b in zip(ok["n_A"], ok["n_B"]))
    return best, min(1.0, best * len(ok)), len(ok)


def runs_table(data: CampaignData) -> pd.DataFrame:
    """One row per completed run, with its wall time over every session."""
    wall = [data.summaries[r].get("wall_time_s", math.nan) for r in data.runs["run_id"]]
    return pd.DataFrame({
        "run_id": data.runs["run_id"], "optimizer": data.runs["optimizer"], "schedule": data.runs["schedule"],
        "case": data.runs["case"], "seed": data.runs["seed"], "config_hash": data.runs["config_hash"],
        "best_fitness": data.runs["best_fitness"], "fall_rate": data.runs["fall_rate"],
        "psi_final": data.runs["psi_final"], "evaluations": data.runs["evaluations"], "wall_time_s": wall,
    })
