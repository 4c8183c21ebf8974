"""The tests a campaign declared, run on its runs: the measures per cell, the declared families,
Friedman's test with a critical-difference diagram, and the tests declared too late.

The rule (:mod:`devlearn.campaign.analysis`): the report runs exactly the comparisons the campaign
file declared before its first run; a declaration amended after runs had finished is run too, and
labelled exploratory with how many runs had finished. A measure a run lacks (a ``reeval:`` measure
before ``devlearn reevaluate`` ran) leaves that run out of the test, and the table says how many
runs each side had; a side with fewer than 2 is "not measured".
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ..campaign.analysis import Analysis, Comparison, analysis_from_record
from ..campaign.measures import Measure, measure_table, parse_measure
from ..campaign.spec import AXES
from . import inference
from .data import CampaignData
from .document import Document, Figure, Heading, Paragraph, Table
from .stats import median_band

DEFAULT_MEASURES = ("final_best", "fall_share", "fall_share_last_quarter", "rollouts_to:0.1", "rollouts_to:0.3", "auc")


@dataclass
class Declared:
    """What the section shows: the measures per run and per cell, the tests and Friedman's results."""

    measures: pd.DataFrame  # one row per run: its cell's axes, seed, and every measure
    cells: pd.DataFrame  # one row per (cell, measure): n, median, low, high, band
    tests: pd.DataFrame  # inference.declared_tests' columns plus comparison, cell, status
    friedman: list[tuple[str, Measure, inference.FriedmanResult | None, str]]  # name, measure, result, why none


def axis_labels(data: CampaignData) -> dict[str, list[str]]:
    """The labels of each axis present in the runs, in the grid's order."""
    rec, order = data.record, data.record.get("order", {})
    grid_order = {"optimizer": order.get("optimizers", list(rec["grid"]["optimizers"])),
                  "schedule": order.get("schedules", list(rec["grid"]["schedules"])),
                  "curriculum": order.get("curricula", list(rec["grid"].get("curricula") or {})),
                  "variant": order.get("variants", list(rec["grid"].get("variants") or {})),
                  "case": list(rec["grid"]["cases"])}
    out: dict[str, list[str]] = {}
    for ax in AXES:
        if ax not in data.runs.columns:
            out[ax] = []
            continue
        present = set(data.runs[ax].astype(str))
        out[ax] = [v for v in grid_order[ax] if v in present] + sorted(present - set(grid_order[ax]))
    return out


def run_measures(data: CampaignData, measures: Sequence[Measure], reevaluation: pd.DataFrame | None) -> pd.DataFrame:
    """One row per run: its axes, its seed and each measure (:func:`~devlearn.campaign.measures.measure_table`)."""
    values = measure_table(list(measures), data.iterations, reevaluation)
    cols = [ax for ax in AXES if ax in data.runs.columns] + ["seed", "run_id"]
    cells = data.runs[cols].astype({ax: str for ax in AXES if ax in data.runs.columns})
    return cells.merge(values, on="run_id", how="left")


def cell_table(frame: pd.DataFrame, measures: Sequence[Measure], labels: dict[str, list[str]],
               rng: np.random.Generator, n_resamples: int) -> pd.DataFrame:
    """Per cell and measure: runs measured, median and its band (:func:`.stats.median_band`)."""
    axes = [ax for ax, ls in labels.items() if ls]
    rows = []
    for key, g in frame.groupby(axes, sort=False):
        cell = dict(zip(axes, key if isinstance(key, tuple) else (key,)))
        for m in measures:
            v = g[m.name].to_numpy(dtype=float)
            v = v[~np.isnan(v)]
            med, lo, hi, band = (median_band(v, rng, n_resamples=n_resamples) if len(v) else
                                 (np.array([math.nan]), np.array([math.nan]), np.array([math.nan]), ""))
            rows.append({**cell, "measure": m.name, "better": m.better, "n": len(v), "median": float(med[0]),
                         "low": float(lo[0]), "high": float(hi[0]), "band": band})
    return pd.DataFrame(rows)


def _side_label(cell: dict[str, str], axes: Sequence[str]) -> str:
    return "/".join(cell[ax] for ax in axes)


def _sample(frame: pd.DataFrame, cell: dict[str, str], measure: str) -> np.ndarray:
    mask = np.ones(len(frame), dtype=bool)
    for ax, v in cell.items():
        mask &= (frame[ax] == v).to_numpy()
    values = frame.loc[mask, measure].to_numpy(dtype=float)
    return values[~np.isnan(values)]


def comparison_rows(comparisons: Sequence[Comparison], frame: pd.DataFrame, labels: dict[str, list[str]]
                    ) -> tuple[list[inference.Comparison], list[dict]]:
    """The declared tests as :class:`.inference.Comparison` rows, and beside each what it compares
    (the comparison's name, the cell it holds fixed)."""
    rows, meta = [], []
    for comp in comparisons:
        for a, b in comp.pairs(labels):
            compared = [ax for ax in AXES if ax in a and a[ax] != b[ax]]
            context = [ax for ax in AXES if ax in a and ax not in compared and labels.get(ax) and len(labels[ax]) > 1]
            for m in comp.metrics:
                rows.append(inference.Comparison(comp.family_of(a), m.name, _side_label(a, compared),
                                                 _side_label(b, compared), _sample(frame, a, m.name),
                                                 _sample(frame, b, m.name), m.better, comp.margin))
                meta.append({"comparison": comp.name, "cell": _side_label(a, context) or "all"})
    return rows, meta


def run_tests(comparisons: Sequence[Comparison], frame: pd.DataFrame, labels: dict[str, list[str]],
              rng: np.random.Generator, alpha: float, power: float, status: str, n_resamples: int) -> pd.DataFrame:
    rows, meta = comparison_rows(comparisons, frame, labels)
    table = inference.declared_tests(rows, rng=rng, alpha=alpha, power=power, n_resamples=n_resamples)
    if table.empty:
        return table
    extra = pd.DataFrame(meta)
    table.insert(0, "cell", extra["cell"])
    table.insert(0, "comparison", extra["comparison"])
    table.insert(0, "status", status)
    not_measured = (table["n_A"] < 2) | (table["n_B"] < 2)
    table.loc[not_measured, "verdict"] = "not measured (fewer than 2 runs with this measure: run devlearn reevaluate?)"
    return table


def friedman_results(analysis: Analysis, frame: pd.DataFrame, labels: dict[str, list[str]], alpha: float
                     ) -> list[tuple[str, Measure, inference.FriedmanResult | None, str]]:
    """Each declared Friedman test: blocks = the other axes' cells x seed, treatments = one axis."""
    out: list[tuple[str, Measure, inference.FriedmanResult | None, str]] = []
    for f in analysis.friedman:
        sub = frame
        for ax, vs in f.only.items():
            sub = sub[sub[ax].isin(vs)]
        blocks = [ax for ax, ls in labels.items() if ls and ax != f.treatments] + ["seed"]
        table = sub.pivot_table(index=blocks, columns=f.treatments, values=f.metric.name, aggfunc="first", dropna=False)
        table = table[[t for t in labels[f.treatments] if t in table.columns]]
        try:
            res = inference.friedman_cd(table, alpha=alpha, higher_is_better=f.metric.better == "higher")
            out.append((f.name, f.metric, res, ""))
        except ValueError as exc:
            out.append((f.name, f.metric, None, str(exc)))
    return out


def declared(data: CampaignData, reevaluation: pd.DataFrame | None, rng: np.random.Generator,
             n_resamples: int = 2000) -> Declared | None:
    """The declared analysis of a campaign run on its whole runs; None when it declares none."""
    analysis = analysis_from_record(data.record)
    amendments = data.record.get("amendments", [])
    if analysis is None and not amendments:
        return None
    later = [(a, analysis_from_record({"analysis": a["analysis"]})) for a in amendments]
    measures: dict[str, Measure] = {name: parse_measure(name) for name in DEFAULT_MEASURES}
    for an in [analysis, *(x for _, x in later)]:
        for m in (an.measures if an is not None else ()):
            measures.setdefault(m.name, m)
    if reevaluation is not None and len(reevaluation):
        has_rec = "point" in reevaluation.columns and (
            (reevaluation["point"] == "recommendation") & (reevaluation["status"] != "missing")).any()
        for cond in dict.fromkeys(reevaluation["condition"].astype(str)):
            for name in (f"reeval:{cond}", f"reeval:{cond}:stood", *([f"reeval:{cond}:recommendation"] if has_rec else [])):
                measures.setdefault(name, parse_measure(name))
    frame = run_measures(data, list(measures.values()), reevaluation)
    labels = axis_labels(data)
    cells = cell_table(frame, list(measures.values()), labels, rng, n_resamples)
    tests = []
    if analysis is not None:
        tests.append(run_tests(analysis.comparisons, frame, labels, rng, analysis.alpha, analysis.power, "declared",
                               n_resamples))
    for record, an in later:
        if an is not None:
            tests.append(run_tests(an.comparisons, frame, labels, rng, an.alpha, an.power,
                                   f"exploratory (declared after {record['runs_finished']} runs had finished)",
                                   n_resamples))
    tests = [t for t in tests if not t.empty]
    friedman = friedman_results(analysis, frame, labels, analysis.alpha) if analysis is not None else []
    return Declared(frame, cells, pd.concat(tests, ignore_index=True) if tests else pd.DataFrame(), friedman)


# -- formatting and the section -------------------------------------------------------------------------------


def _value(v: float, measure: str) -> str:
    if math.isnan(v):
        return "—"
    if math.isinf(v):
        return ("never" if v > 0 else "none stood") if measure.startswith(("iterations_to", "rollouts_to", "final",
                                                                                "reeval", "auc")) else f"{v}"
    if "fall_share" in measure or measure.endswith(":stood"):
        return f"{100 * v:.1f} %"
    if measure.startswith(("iterations_to", "rollouts_to")):
        return f"{v:.0f}"
    return f"{v:.3f}"


def cells_shown(cells: pd.DataFrame, labels: dict[str, list[str]]) -> pd.DataFrame:
    """Cells as rows, measures as columns: ``median [low, high]`` (or the median alone)."""
    axes = [ax for ax, ls in labels.items() if ls and len(ls) > 1] or ["case"]
    out = []
    for key, g in cells.groupby(axes, sort=False):
        row = dict(zip(axes, key if isinstance(key, tuple) else (key,)))
        row["runs"] = str(int(g["n"].max()))
        for r in g.itertuples(index=False):
            shown = _value(r.median, r.measure)
            if not math.isnan(r.low):
                shown += f" [{_value(r.low, r.measure)}, {_value(r.high, r.measure)}]"
            row[r.measure] = shown
        out.append(row)
    return pd.DataFrame(out)


def tests_shown(t: pd.DataFrame) -> pd.DataFrame:
    return pd.DataFrame({
        "family": t["family"], "cell": t["cell"], "measure": t["metric"], "A": t["A"], "B": t["B"],
        "n": [f"{a}/{b}" for a, b in zip(t["n_A"], t["n_B"])],
        "median A": [_value(v, m) for v, m in zip(t["median_A"], t["metric"])],
        "median B": [_value(v, m) for v, m in zip(t["median_B"], t["metric"])],
        "p (exact)": [("—" if math.isnan(v) else f"{v:.3g}") for v in t["p"]],
        "p (Holm)": [("—" if math.isnan(v) else f"{v:.3g}") for v in t["p_holm"]],
        "verdict": t["verdict"],
    })


def section(doc: Document, result: Declared, labels: dict[str, list[str]], figdir: Path) -> dict[str, Path]:
    """The report's section "Declared tests": measures per cell, each family's tests, Friedman."""
    files: dict[str, Path] = {}
    doc.add(Heading("Measures per cell"),
            Paragraph("The end and the way there, per run, then the median over its cell's runs with the 95 % "
                      "bootstrap CI of the median from 5 runs (the min-max range with 2 to 4). final_best: the "
                      "run's best at its end; fall_share: its share of rollouts that fell (fall_share_last_quarter: "
                      "in the last quarter of its rollouts); rollouts_to:T: rollouts until its best first reached "
                      "T; auc: its mean best over its rollouts; reeval:C: the median score of its best gait over "
                      "the re-evaluation condition C's keyed rollouts, a fall below every rollout that stood "
                      "(devlearn.campaign.measures)."),
            Table(cells_shown(result.cells, labels), "Measures per cell."))
    t = result.tests
    doc.add(Heading("Declared tests"))
    if t.empty:
        doc.add(Paragraph("The campaign declares no comparison."))
    for status, g in t.groupby("status", sort=False) if not t.empty else ():
        doc.add(Paragraph(f"**{status}**: exact two-sided Mann-Whitney U over runs (ties kept, never a p below "
                          "what the sample sizes allow), Holm-adjusted within each family; A12 = P(A > B) in raw "
                          "values with its bootstrap 95 % CI; TOST on A12 where a margin is declared; each "
                          "verdict that detects nothing says from which A12 the test had 80 % power."))
        for family, fg in g.groupby("family", sort=False):
            doc.add(Table(tests_shown(fg), f"Family {family}: {len(fg)} tests."))
    for name, measure, res, why in result.friedman:
        doc.add(Heading(f"Friedman: {name}", 3))
        if res is None:
            doc.add(Paragraph(f"Not run on {measure.name}: {why}."))
            continue
        path = inference.cd_diagram(res, figdir / f"cd_{name}.png", title=f"{name}: {measure.name}")
        files[f"figures/cd_{name}.png"] = path
        ranks = ", ".join(f"{k} {v:.2f}" for k, v in res.mean_ranks.items())
        doc.add(Paragraph(f"{measure.name} ({'higher' if measure.better == 'higher' else 'lower'} is better) over "
                          f"{res.n_blocks} blocks: Friedman chi-square {res.statistic:.2f}, p {res.p:.3g}; mean ranks "
                          f"(1 = best): {ranks}" + (f"; Nemenyi's critical difference {res.cd:.2f}" if res.cd else "")
                          + (f"; {res.dropped} incomplete blocks left out" if res.dropped else "") + "."),
                Figure(f"figures/cd_{name}.png", f"Critical-difference diagram, {measure.name}: treatments joined by "
                       "a bar are not told apart by the post-hoc test."))
    return files


__all__ = ["DEFAULT_MEASURES", "Declared", "axis_labels", "cell_table", "comparison_rows", "declared",
           "friedman_results", "run_measures", "section"]
