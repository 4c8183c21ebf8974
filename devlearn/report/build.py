"""``make_report``: figures, tables and tests of a campaign directory, as Markdown and HTML.

Written under ``<campaign>/report`` (or ``out``)::

    report.md, report.html      the report (figures referenced by relative path)
    figures/*.png, *.csv        each figure and the numbers drawn in it
    tables/*.csv                every table at full precision (summary, runtimes, tests, runs)

What is plotted and tested (see :mod:`.stats` for the conventions):

* best distance so far (the global best of the candidates that stayed up; -inf, ranked below any
  distance and not drawn, until one has) per
  iteration and per rollout: median over runs and 95 % bootstrap band, per optimizer x case
  (the hill-climber panel is the paper's Fig. 7);
* fall rate per iteration (each run's share of fallen rollouts, moving average over
  ``smooth`` iterations, then median and band over runs); psi and the number of released joints;
* the runtime ECDF to distance ``targets`` (COCO style, unsuccessful runs never counted);
* per case: final best distance (median, 95 % CI), fall rate, psi reached, expected rollouts to each
  target; pairwise two-sided Mann-Whitney U tests with Holm's correction and A12 effect sizes
  between cases (per optimizer) and between optimizers (per case).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import ConfigError
from ..storage import atomic_write_bytes
from .data import CampaignData, final_best, load_campaign_data
from .document import Bullets, Document, Figure, Heading, Paragraph, Table, to_html, to_markdown
from .figures import Series, panel_figure, write_csv
from .stats import bootstrap_median_ci, ecdf_of_hits, ert, first_hits, pairwise_tests

DEFAULT_TARGETS = (0.05, 0.10, 0.20, 0.30)
FORMATS = ("md", "html")


@dataclass
class ReportResult:
    path: Path
    files: dict[str, Path] = field(default_factory=dict)
    tables: dict[str, pd.DataFrame] = field(default_factory=dict)


# -- numbers -------------------------------------------------------------------------------------
def _m(v: float) -> str:
    if v is None or math.isnan(v):
        return "—"
    return "none stood" if v == -math.inf else f"{v:.3f}"


def _ci(med: float, lo: float, hi: float) -> str:
    if math.isnan(lo):
        return _m(med)
    return f"{_m(med)} [{_m(lo)}, {_m(hi)}]"


def _pct(v: float) -> str:
    return "—" if math.isnan(v) else f"{100 * v:.1f} %"


def _p(v: float) -> str:
    if math.isnan(v):
        return "—"
    return "<0.001" if v < 1e-3 else f"{v:.3f}"


def _ert(v: float) -> str:
    return "∞" if math.isinf(v) else "—" if math.isnan(v) else f"{v:.0f}"


def _cm(t: float) -> str:
    return f"{100 * t:g} cm"


# -- curves --------------------------------------------------------------------------------------
def _pivot(its: pd.DataFrame, col: str) -> pd.DataFrame:
    return its.pivot(index="run_id", columns="iteration", values=col).sort_index(axis=1)


def _curve(panel: str, line: str, x: np.ndarray, m: np.ndarray, rng, n_resamples: int) -> Series:
    med, lo, hi = bootstrap_median_ci(m, rng, n_resamples=n_resamples)
    return Series(panel, line, np.asarray(x, dtype=float), med, lo, hi, m.shape[0])


def _best_matrix(its: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    piv = _pivot(its, "global_best_fitness").ffill(axis=1).fillna(-np.inf)
    return piv.columns.to_numpy(), piv.to_numpy(dtype=float)


def _best_by_rollouts(its: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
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


# -- the report ----------------------------------------------------------------------------------
def make_report(
    campaign_dir: str | Path,
    out: str | Path | None = None,
    *,
    formats: Sequence[str] = FORMATS,
    targets: Sequence[float] = DEFAULT_TARGETS,
    seed: int = 0,
    n_resamples: int = 2000,
    smooth: int = 10,
    alpha: float = 0.05,
) -> ReportResult:
    """Write the report of a campaign directory (see the module docstring)."""
    for f in formats:
        if f not in FORMATS:
            raise ConfigError("--format", f"unknown format {f!r}", FORMATS)
    targets = sorted(float(t) for t in targets)
    if not targets or any(not (math.isfinite(t) and t > 0) for t in targets):
        raise ConfigError("--targets", f"must be distances > 0 (m), got {targets}")
    if n_resamples < 100:
        raise ConfigError("--resamples", f"must be >= 100, got {n_resamples}")
    data = load_campaign_data(campaign_dir)
    out = Path(out) if out is not None else data.path / "report"
    figdir, tabdir = out / "figures", out / "tables"
    rng = np.random.default_rng(seed)
    res = ReportResult(out)
    doc = Document(f"Campaign report: {data.record['name']}")
    algs, cases = data.algorithms, data.cases
    multi_alg = len(algs) > 1
    its, evs, runs = data.iterations, data.evaluations, data.runs

    _intro(doc, data)
    overview_at = len(doc.blocks)  # the overview table goes here once the summary is computed

    # Figures -------------------------------------------------------------------------------------
    doc.add(Heading("Learning curves"))
    curves_it, curves_ro, falls, psi, rel, ecdf = [], [], [], [], [], []
    hits_all = []
    for alg in algs:
        for case in cases:
            cell = its[(its["algorithm"] == alg) & (its["case"] == case)]
            if cell.empty:
                continue
            x, m = _best_matrix(cell)
            curves_it.append(_curve(alg, case, x, m, rng, n_resamples))
            x, m = _best_by_rollouts(cell)
            s = _curve(alg, case, x, m, rng, n_resamples)
            curves_ro.append(s)
            fr = _smoothed(_pivot(cell, "fall_rate"), smooth)
            falls.append(_curve(alg, case, fr.columns.to_numpy(), fr.to_numpy(dtype=float), rng, n_resamples))
            p = _pivot(cell, "psi_next").ffill(axis=1)
            psi.append(_curve(alg, case, p.columns.to_numpy(), p.to_numpy(dtype=float), rng, n_resamples))
            r = _pivot(cell, "n_released").ffill(axis=1)
            rel.append(_curve(alg, case, r.columns.to_numpy(), r.to_numpy(dtype=float), rng, n_resamples))
            ev_cell = evs[(evs["algorithm"] == alg) & (evs["case"] == case)]
            hits = first_hits(ev_cell, targets)
            hits.insert(0, "case", case)
            hits.insert(0, "algorithm", alg)
            hits_all.append(hits)
            budget = float(hits["budget"].max()) if len(hits) else 1.0
            grid = np.unique(np.concatenate([[1.0, budget], hits["rollouts"].dropna().to_numpy(dtype=float)]))
            y = ecdf_of_hits(hits, grid)
            nan = np.full(len(grid), np.nan)
            ecdf.append(Series(alg, case, grid, y, nan, nan, int(ev_cell["run_id"].nunique())))
    hits_all = pd.concat(hits_all, ignore_index=True) if hits_all else pd.DataFrame()

    def swap(series: list[Series]) -> list[Series]:
        return [Series(s.line, s.panel, s.x, s.median, s.low, s.high, s.n) for s in series]

    by_alg = dict(panels=algs, lines=cases, legend_title="case")
    by_case = dict(panels=cases, lines=algs, legend_title="optimizer")
    figs = [
        ("best_vs_iteration", curves_it, by_alg, dict(xlabel="iteration", ylabel="best distance (m)"),
         "Best distance so far vs iteration: median and 95 % bootstrap band over seeds (the hill-climber "
         "panel is the paper's Fig. 7)."),
        ("best_vs_rollouts", swap(curves_ro) if multi_alg else curves_ro, by_case if multi_alg else by_alg,
         dict(xlabel="rollouts", ylabel="best distance (m)"),
         "Best distance so far vs rollouts (equal cost for every optimizer): median and 95 % bootstrap band."),
        ("fall_rate", falls, by_alg, dict(xlabel="iteration", ylabel="fall rate (%)", scale=100.0, ylim=(-2, 102)),
         f"Share of each iteration's rollouts that fell (each run's moving average over {smooth} iterations; "
         "median and 95 % bootstrap band over seeds)."),
        ("psi", psi, by_alg, dict(xlabel="iteration", ylabel="psi"),
         "The maturational clock psi after each iteration: median and 95 % bootstrap band."),
        ("released_joints", rel, by_alg, dict(xlabel="iteration", ylabel="released joints", step=True),
         "Joints with a non-zero motor space at the clock of each iteration: median and 95 % bootstrap band."),
        ("ecdf_targets", swap(ecdf) if multi_alg else ecdf, by_case if multi_alg else by_alg,
         dict(xlabel="rollouts", ylabel="fraction of (run, target) pairs", logx=True, step=True, ylim=(-0.02, 1.02),
              band=False),
         "Runtime ECDF (COCO style): fraction of (run, target) pairs, targets "
         + ", ".join(_cm(t) for t in targets) + ", reached by a rollout that stayed up within a number of rollouts; "
         "a run that never reaches a target is never counted."),
    ]
    for name, series, layout, labels, caption in figs:
        title = caption.split(":")[0].split(" (")[0]
        path = panel_figure(series, figdir / f"{name}.png", title=title, **layout, **labels)
        res.files[f"figures/{name}.png"] = path
        res.files[f"figures/{name}.csv"] = path.with_suffix(".csv")
        if name in ("fall_rate", "ecdf_targets"):
            doc.add(Heading("Falls and maturation" if name == "fall_rate" else "Rollouts to distance targets"))
        doc.add(Figure(f"figures/{name}.png", caption))

    # Tables --------------------------------------------------------------------------------------
    doc.add(Heading("Results per case"))
    summary_rows = []
    for case in cases:
        for alg in algs:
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
            h = hits_all[(hits_all["algorithm"] == alg) & (hits_all["case"] == case)]
            for t in targets:
                ht = h[h["target"] == t]
                row[f"ert_{t:g}"] = ert(ht["rollouts"], ht["budget"])
                row[f"success_{t:g}"] = int(ht["rollouts"].notna().sum())
                row[f"median_rollouts_{t:g}"] = float(ht["rollouts"].median()) if ht["rollouts"].notna().any() else math.nan
            summary_rows.append(row)
    summary = pd.DataFrame(summary_rows)
    res.tables["summary"] = summary
    overview = pd.DataFrame({
        "optimizer": summary["algorithm"], "case": summary["case"], "runs": summary["runs"].astype(str),
        "final best (m), median [95 % CI]": [_ci(a, b, c) for a, b, c in
                                             zip(summary["best_median"], summary["best_ci_low"], summary["best_ci_high"])],
        "fall rate": [_pct(v) for v in summary["fall_rate_mean"]],
        "psi reached": [f"{v:.2f}" for v in summary["psi_median"]],
    })
    doc.blocks[overview_at:overview_at] = [
        Heading("Overview"),
        Table(overview, "Every optimizer x case: final best distance (median over seeds, bootstrap 95 % CI), share of "
                        "rollouts that fell (mean over runs), psi at the end (median). Details per case below."),
    ]
    write_csv(summary, tabdir / "summary.csv")
    res.files["tables/summary.csv"] = tabdir / "summary.csv"
    for case in cases:
        s = summary[summary["case"] == case]
        shown = pd.DataFrame({
            "optimizer": s["algorithm"], "runs": s["runs"].astype(str),
            "final best (m), median [95 % CI]": [_ci(a, b, c) for a, b, c in zip(s["best_median"], s["best_ci_low"], s["best_ci_high"])],
            "fall rate": [_pct(v) for v in s["fall_rate_mean"]],
            "psi reached": [f"{v:.2f}" for v in s["psi_median"]],
            "released joints": [f"{v:g}" for v in s["released_median"]],
            **{f"rollouts to {_cm(t)}: ERT (hits)": [f"{_ert(e)} ({k}/{n})" for e, k, n in
                                                     zip(s[f"ert_{t:g}"], s[f"success_{t:g}"], s["runs"])]
               for t in targets},
        })
        doc.add(Heading(f"{case}", 3), Table(shown, f"{case}: final best distance, fall rate (share of all rollouts, "
                                                     "mean over runs), psi and released joints at the end (median), "
                                                     "expected rollouts to each target (ERT) with the runs that reached it."))

    # Tests ---------------------------------------------------------------------------------------
    tests = []
    if len(cases) > 1:
        doc.add(Heading("Comparisons between cases"))
        for alg in algs:
            for metric, col, label in (("final best distance", "best", "m"), ("fall rate", "fall_rate", "")):
                samples = {}
                for case in cases:
                    r = runs[(runs["algorithm"] == alg) & (runs["case"] == case)]
                    if not r.empty:
                        samples[case] = final_best(r) if col == "best" else r["fall_rate"].to_numpy(dtype=float)
                t = pairwise_tests(samples, alpha=alpha)
                t.insert(0, "metric", metric)
                t.insert(0, "family", f"{alg}: cases")
                tests.append(t)
                doc.add(Table(_tests_table(t, percent=(col == "fall_rate")),
                              f"{alg}, {metric}: pairwise two-sided Mann-Whitney U over seeds, Holm-adjusted within "
                              f"this table; A12 = P(A > B)."), *_power_note(t, alpha))
    if multi_alg:
        doc.add(Heading("Comparisons between optimizers"))
        for case in cases:
            samples = {alg: final_best(runs[(runs["algorithm"] == alg) & (runs["case"] == case)]) for alg in algs
                       if not runs[(runs["algorithm"] == alg) & (runs["case"] == case)].empty}
            t = pairwise_tests(samples, alpha=alpha)
            t.insert(0, "metric", "final best distance")
            t.insert(0, "family", f"{case}: optimizers")
            tests.append(t)
            doc.add(Table(_tests_table(t), f"{case}, final best distance: pairwise two-sided Mann-Whitney U over "
                                           "seeds, Holm-adjusted within this table; A12 = P(A > B)."),
                    *_power_note(t, alpha))
    tests_df = pd.concat(tests, ignore_index=True) if tests else pd.DataFrame()
    res.tables["tests"] = tests_df
    write_csv(tests_df, tabdir / "tests.csv")
    res.files["tables/tests.csv"] = tabdir / "tests.csv"
    write_csv(hits_all, tabdir / "first_hits.csv")
    res.files["tables/first_hits.csv"] = tabdir / "first_hits.csv"

    _methods(doc, targets, smooth, n_resamples, seed, alpha)
    runs_table = _provenance(doc, data)
    res.tables["runs"] = runs_table
    write_csv(runs_table, tabdir / "runs.csv")
    res.files["tables/runs.csv"] = tabdir / "runs.csv"

    if "md" in formats:
        atomic_write_bytes(out / "report.md", to_markdown(doc).encode())
        res.files["report.md"] = out / "report.md"
    if "html" in formats:
        atomic_write_bytes(out / "report.html", to_html(doc).encode())
        res.files["report.html"] = out / "report.html"
    return res


def _power_note(t: pd.DataFrame, alpha: float) -> list[Paragraph]:
    """A note when the sample sizes make significance impossible (exact two-sided Mann-Whitney U:
    the smallest p for groups of n and m is 2 / C(n + m, n); Holm multiplies the smallest by the
    number of tests)."""
    ok = t.dropna(subset=["p"])
    if ok.empty:
        return []
    best = min(2.0 / math.comb(int(a) + int(b), int(a)) for a, b in zip(ok["n_A"], ok["n_B"]))
    adjusted = min(1.0, best * len(ok))
    if adjusted < alpha:
        return []
    return [Paragraph(f"Power: with these numbers of runs the exact test's smallest two-sided p is {best:.3g}, "
                      f"{adjusted:.3g} after Holm over {len(ok)} tests, so even complete separation of two groups "
                      f"cannot be significant at {alpha} (p-values with ties come from the normal approximation); "
                      "more seeds are needed.")]


def _tests_table(t: pd.DataFrame, percent: bool = False) -> pd.DataFrame:
    fmt = _pct if percent else _m
    return pd.DataFrame({
        "A": t["A"], "B": t["B"], "n": [f"{a}/{b}" for a, b in zip(t["n_A"], t["n_B"])],
        "median A": [fmt(v) for v in t["median_A"]], "median B": [fmt(v) for v in t["median_B"]],
        "U": [("—" if math.isnan(v) else f"{v:g}") for v in t["U"]],
        "p": [_p(v) for v in t["p"]], "p (Holm)": [_p(v) for v in t["p_holm"]],
        "A12": [("—" if math.isnan(v) else f"{v:.2f}") for v in t["A12"]], "effect": t["effect"],
        "significant": ["yes" if s else "no" for s in t["significant"]],
    })


def _ordered(components: dict, order: list | None) -> list[dict]:
    return [components[k] for k in (order or components)]


def _intro(doc: Document, data: CampaignData) -> None:
    rec, grid = data.record, data.record["grid"]
    n_done, n_all = len(data.runs), data.expected_runs
    doc.add(Paragraph(f"{rec.get('description') or rec['name']}. Profile `{rec['profile']}` of `{rec.get('source', '')}`; "
                      f"{n_done} of {n_all} runs complete"
                      + ("" if n_done == n_all else " (the results below cover the completed runs only)") + "; "
                      f"report written {time.strftime('%Y-%m-%d %H:%M:%S %Z')}."))
    budget = []
    if grid.get("iterations") is not None:
        budget.append(f"{grid['iterations']} learning iterations after iteration 0")
    if grid.get("evaluations") is not None:
        budget.append(f"{grid['evaluations']} rollouts")
    doc.add(Heading("Setup"), Bullets([
        f"oracle: `{grid['oracle']}` with options {grid['oracle_options'] or '{}'}",
        "optimizers: " + "; ".join(f"`{c['label']}` = {c['name']} {c['options'] or '{}'}"
                                   for c in _ordered(grid["optimizers"], rec.get("order", {}).get("optimizers"))),
        "schedules: " + "; ".join(f"`{c['label']}` = {c['name']} {c['options'] or '{}'}"
                                  for c in _ordered(grid["schedules"], rec.get("order", {}).get("schedules"))),
        f"cases: {', '.join(grid['cases'])}",
        f"seeds: {', '.join(str(s) for s in grid['seeds'])} (each case x optimizer cell draws independent streams)",
        "budget per run: " + " or ".join(budget) + f"; fall penalty {_fall_penalty(grid.get('fall_penalty'))}; motor space mode "
        f"`{grid['motor_space_mode']}`",
    ]))


def _methods(doc: Document, targets, smooth: int, n_resamples: int, seed: int, alpha: float) -> None:
    doc.add(Heading("Methods"), Bullets([
        "Best distance: the furthest distance of a rollout that did not fall, so far in the run (falling forward "
        "never counts as progress). A run none of whose rollouts has stayed up yet ranks below every run that has "
        "one (its value is -inf): a median or bound on such runs reads 'none stood' and is not drawn.",
        f"Bands and intervals: percentile bootstrap of the median over runs, {n_resamples} resamples, "
        f"generator seed {seed}; none with fewer than 2 runs.",
        "Tests: two-sided Mann-Whitney U (scipy.stats.mannwhitneyu) on one value per run; p-values adjusted by "
        f"Holm's method within each table; significant means adjusted p < {alpha}. Effect size: Vargha-Delaney "
        "A12 = P(A > B) + P(A = B)/2 (0.5: no effect; |A12 - 0.5| >= 0.06 small, 0.14 medium, 0.21 large).",
        "Rollouts to a target: up to and including the first rollout that stayed up and reached the target. "
        "ERT (COCO's average running time) = rollouts spent by all runs until success or end of budget, divided "
        "by the number of runs that succeeded (∞ if none did).",
        f"Fall rate per iteration: each run's moving average over {smooth} iterations, then median over runs.",
    ]))


def _provenance(doc: Document, data: CampaignData) -> pd.DataFrame:
    man = data.manifests
    prov = [m.get("provenance", {}) for m in man.values()]

    def values(get) -> str:
        vals = sorted({str(get(p)) for p in prov})
        return ", ".join(vals) if vals else "—"

    libs = sorted({k for p in prov for k in p.get("libraries", {})})
    lib_text = "; ".join(f"{k} {values(lambda p, k=k: p.get('libraries', {}).get(k))}" for k in libs)
    wall = [data.summaries[r].get("wall_time_s", math.nan) for r in data.runs["run_id"]]
    doc.add(Heading("Provenance"), Bullets([
        f"devlearn: {values(lambda p: p.get('devlearn'))}; git commit: {values(lambda p: p.get('git_commit'))}",
        f"python: {values(lambda p: p.get('python'))}",
        f"MuJoCo: {values(lambda p: p.get('libraries', {}).get('mujoco'))}",
        f"libraries: {lib_text}",
        f"machine: {values(lambda p: p.get('machine', {}).get('platform'))} "
        f"({values(lambda p: p.get('machine', {}).get('node'))})",
        f"campaign grid hash: {data.record.get('grid_hash')}; campaign created {data.record.get('created')}",
        f"run wall time (last session of each run): total {np.nansum(wall):.1f} s, median {np.nanmedian(wall):.2f} s",
    ]))
    table = pd.DataFrame({
        "run_id": data.runs["run_id"], "optimizer": data.runs["optimizer"], "schedule": data.runs["schedule"],
        "case": data.runs["case"], "seed": data.runs["seed"], "config_hash": data.runs["config_hash"],
        "best_fitness": data.runs["best_fitness"], "fall_rate": data.runs["fall_rate"],
        "psi_final": data.runs["psi_final"], "evaluations": data.runs["evaluations"], "wall_time_s": wall,
    })
    shown = pd.DataFrame({
        "run": table["run_id"], "seed": table["seed"].astype(str), "config hash": table["config_hash"],
        "best (m)": [_m(v) for v in table["best_fitness"]], "fall rate": [_pct(v) for v in table["fall_rate"]],
        "psi": [f"{v:.2f}" for v in table["psi_final"]], "rollouts": table["evaluations"].astype(str),
        "wall (s)": [("—" if v is None or math.isnan(v) else f"{v:.1f}") for v in table["wall_time_s"]],
    })
    doc.add(Heading("Appendix: runs"), Table(shown, "Every completed run: seed, config hash (of its run manifest), "
                                                    "final best distance, fall rate, psi reached, rollouts, wall time."))
    return table


__all__ = ["DEFAULT_TARGETS", "ReportResult", "make_report"]


def _fall_penalty(value: float | None) -> str:
    return "the oracle's fitness scale" if value is None else f"{value} m"
