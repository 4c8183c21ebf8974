"""The trolley's section of a campaign report: how much the handle carried, when the hands came
free, and how much of the best walks is the trolley's.

It reads the metrics the trolley's hooks add to every record (``hand_support``, ``trolley_free_at``,
and the tow measures ``trolley_travel``, ``beyond_lead``, ``hand_pull``); a campaign whose dataset
lacks all of them has no such section. The tow measures are shown beside the distance of each run's
best rollout (:func:`tow_table`), because a learned distance can be the trolley's lead; a campaign
recorded before them says "not recorded", never 0. :func:`outcome_lines` says the same of one run's
best after ``devlearn run``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ...report.analysis import Series, _min_max_series, group_labels, group_order
from ...report.data import CampaignData
from ...report.document import Document, Figure, Heading, Table
from ...report.figures import figure_files, panel_figure, write_csv
from .hooks import TOW_METRICS

NOT_RECORDED = "not recorded"  # a measure the records lack (written before it existed): never 0
_OLDER = ("hand_support", "trolley_free_at")  # the trolley's older metrics: a campaign that had a trolley
_TOW_WORDS = {"trolley_travel": ("trolley travel", "m"), "beyond_lead": ("beyond the lead", "m"),
              "hand_pull": ("hand pull", "N")}


def support_curves(data: CampaignData) -> tuple[list[Series], list[Series]]:
    """Per case x line (curriculum, or optimizer): each run's median ``hand_support`` over the
    iteration's rollouts that stood, and its share of rollouts (fallen ones too) whose hands were free
    of the handle at some time (``trolley_free_at`` finite); median and min-max over runs. Either list
    is empty when the dataset lacks the metric."""
    evs = data.evaluations
    support: list[Series] = []
    free: list[Series] = []
    has_support, has_free = "metric.hand_support" in evs.columns, "metric.trolley_free_at" in evs.columns
    if not (has_support or has_free):
        return support, free
    lines = group_labels(data, evs)
    for case in data.cases:
        for line in group_order(data):
            cell = evs[(evs["case"] == case) & (lines == line)]
            if cell.empty:
                continue
            if has_support:
                stood = cell[(cell["status"] == "ok") & cell["metric.hand_support"].notna()]
                piv = pd.DataFrame(np.nan, index=sorted(cell["run_id"].unique()),
                                   columns=sorted(cell["iteration"].unique()))
                if not stood.empty:
                    piv = stood.pivot_table(index="run_id", columns="iteration", values="metric.hand_support",
                                            aggfunc="median").reindex(index=piv.index, columns=piv.columns)
                support.append(_min_max_series(case, line, piv.columns.to_numpy(), piv.to_numpy(dtype=float)))
            if has_free:
                f = cell.assign(_free=np.isfinite(pd.to_numeric(cell["metric.trolley_free_at"], errors="coerce")
                                                  .to_numpy(dtype=float)).astype(float))
                piv = f.pivot_table(index="run_id", columns="iteration", values="_free", aggfunc="mean")
                free.append(_min_max_series(case, line, piv.columns.to_numpy(), piv.to_numpy(dtype=float)))
    return support, free


def best_rollouts(data: CampaignData) -> pd.DataFrame:
    """Each run's best rollout as the loop keeps it (``LoopState.best``): the lowest loss among the
    rollouts that ended ok in the run's last stage, the earlier one on a tie (rows in evaluation
    order); the largest distance where an older dataset has no loss. Runs where none stood have none."""
    evs = data.evaluations
    if evs.empty or "status" not in evs.columns:
        return evs
    ok = evs[evs["status"] == "ok"]
    if "stage" in evs.columns:  # a curriculum's run: its best is of its current stage (none: one fixed task)
        stage = evs["stage"].fillna("").astype(str)
        last = stage.groupby(evs["run_id"], sort=False).last()
        ok = ok[stage[ok.index].to_numpy() == ok["run_id"].map(last).to_numpy()]
    key = ok["loss"] if "loss" in ok.columns else -ok["fitness"]
    key = pd.to_numeric(key, errors="coerce")
    ok, key = ok[np.isfinite(key.to_numpy(dtype=float))], key[np.isfinite(key.to_numpy(dtype=float))]
    if ok.empty:
        return ok
    return ok.loc[key.groupby(ok["run_id"], sort=False).idxmin()]


def tow_table(data: CampaignData) -> pd.DataFrame:
    """Per case x line: the runs, those with a best rollout, and the median over those bests of
    their distance and of each tow measure (NaN with 0 runs when no best recorded it); one row per
    cell that has runs. The numbers of :func:`tow_shown`, at full precision."""
    best = best_rollouts(data)
    run_lines = group_labels(data, data.runs)
    best_lines = group_labels(data, best) if not best.empty else pd.Series(dtype=str)
    rows = []
    for case in data.cases:
        for line in group_order(data):
            n_runs = int(((data.runs["case"] == case) & (run_lines == line)).sum())
            if not n_runs:
                continue
            cell = best[(best["case"] == case) & (best_lines == line)] if not best.empty else best
            fitness = pd.to_numeric(cell["fitness"], errors="coerce").dropna() if len(cell) else pd.Series(dtype=float)
            row: dict[str, Any] = {"case": case, "line": line, "runs": n_runs, "best_runs": len(cell),
                                   "fitness": float(fitness.median()) if len(fitness) else math.nan}
            for name in TOW_METRICS:
                col = f"metric.{name}"
                values = pd.to_numeric(cell[col], errors="coerce").dropna() if col in cell.columns else pd.Series(
                    dtype=float)
                row[name] = float(values.median()) if len(values) else math.nan
                row[f"{name}_runs"] = len(values)
            rows.append(row)
    return pd.DataFrame(rows)


def _tow_value(value: float, runs: int, of: int, unit: str) -> str:
    if not of:  # no run of the cell has a best
        return "—"
    if not runs:
        return NOT_RECORDED
    text = f"{value:+.3f}" if unit == "m" else f"{value:+.2f}"
    return text if runs == of else f"{text} ({runs} of {of} runs)"


def tow_shown(table: pd.DataFrame, what: str) -> pd.DataFrame:
    """The shown tow table: distances in m, the pull in N, signed; "not recorded" for a measure no
    best of the cell carries, "—" where no run has a best."""
    rows = []
    for r in table.to_dict("records"):
        row = {"case": r["case"], what: r["line"], "runs with a best": f"{r['best_runs']} of {r['runs']}",
               "best distance (m)": "—" if math.isnan(r["fitness"]) else f"{r['fitness']:.3f}"}
        for name in TOW_METRICS:
            word, unit = _TOW_WORDS[name]
            row[f"{word} ({unit})"] = _tow_value(r[name], r[f"{name}_runs"], r["best_runs"], unit)
        rows.append(row)
    return pd.DataFrame(rows)


def has_trolley(data: CampaignData) -> bool:
    """Whether the campaign's records have a trolley's metrics (any of its older ones or the tow measures)."""
    cols = data.evaluations.columns
    return any(f"metric.{name}" in cols for name in (*_OLDER, *TOW_METRICS))


def outcome_lines(metrics: Mapping[str, Any]) -> list[str]:
    """The line ``devlearn run`` prints about its best rollout's tow, from that record's metrics:
    none when the record has no trolley metric at all, "not recorded" for a tow measure it lacks."""
    from ...narrative import format_value

    if not any(name in metrics for name in (*_OLDER, *TOW_METRICS)):
        return []

    def shown(name: str) -> str:
        if name not in metrics:
            return NOT_RECORDED
        value = metrics[name]  # JSON writes NaN as null
        if not isinstance(value, (int, float)) or not math.isfinite(value):
            return "none"
        return f"{value:+.2f} N" if name == "hand_pull" else format_value(float(value), "m")

    return [f"the trolley: the best went {shown('beyond_lead')} beyond its lead, the trolley travelled "
            f"{shown('trolley_travel')}, the handle pulled the hands forward by {shown('hand_pull')} on average"]


def section_body(doc: Document, data: CampaignData, support: list[Series], free: list[Series],
                    figdir: Path, tow: pd.DataFrame | None = None) -> dict[str, Path]:
    lines = group_order(data)
    what = "curriculum" if data.curricula else "optimizer"
    files: dict[str, Path] = {}
    doc.add(Heading("The trolley's support"))
    if support:
        path = panel_figure(support, figdir / "trolley_support.png", panels=data.cases, lines=lines,
                            xlabel="iteration", ylabel="hand support (share of weight)",
                            title="Trolley support vs iteration", legend_title=what, every_point=True)
        files.update(figure_files(path))
        doc.add(Figure("figures/trolley_support.png",
                       f"Per case and {what}: each run's median over the iteration's rollouts that stood of the "
                       "handle's mean upward force on the hands, as a share of the robot's weight (negative: the "
                       "hands pulled down); median over seeds, min-max band. A mean over a rollout: it cannot "
                       "show when in the rollout the robot leaned on the handle."))
    if free:
        path = panel_figure(free, figdir / "hands_free.png", panels=data.cases, lines=lines, xlabel="iteration",
                            ylabel="rollouts with hands free (%)", scale=100.0, ylim=(-2, 102),
                            title="Rollouts whose hands came free", legend_title=what, every_point=True)
        files.update(figure_files(path))
        doc.add(Figure("figures/hands_free.png",
                       f"Per case and {what}: each run's share of the iteration's rollouts (fallen ones included) "
                       "whose hands were free of the handle at some time (the trolley absent, withdrawn, or the "
                       "grip let go); median over seeds, min-max band. It does not say why the hands came free."))
    if tow is not None and not tow.empty:
        path = figdir / "trolley_tow.csv"
        write_csv(tow, path)
        files["figures/trolley_tow.csv"] = path
        doc.add(Table(tow_shown(tow, what),
                      f"Per case and {what}: how much of the best walks is the trolley's. Each run's best rollout "
                      "(the lowest loss among the rollouts that stood, in its last stage); median over runs of its "
                      "distance, of the trolley's own travel to where the distance is read, of the distance beyond "
                      "the trolley's lead (pull x Vtarget x t until the trolley let the robot go: about 0 for a "
                      "robot the trolley merely tows, minus the lead for one that stands) and of the handle's "
                      "mean forward force on the hands (positive: the trolley pulls the robot forward). "
                      f"{NOT_RECORDED!r}: records written before these measures."))
    return files


def section(doc: Document, data: CampaignData, figdir: Path) -> dict[str, Path]:
    """Add the trolley's section when the dataset holds its metrics; returns the files written."""
    support, free = support_curves(data)
    if not (support or free or has_trolley(data)):
        return {}
    return section_body(doc, data, support, free, figdir, tow_table(data))
