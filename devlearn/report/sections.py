"""The sections of a report: each adds its blocks to a :class:`~.document.Document`."""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from ..objectives import Objective, ObjectiveOptions
from . import formatting as fmt
from .analysis import Curves, Series, power_limit
from .data import REPAIR_RUNS, CampaignData
from .document import Bullets, Document, Figure, Heading, Paragraph, Table
from .figures import band_note, figure_files, panel_figure, pareto_figure, stage_figure
from .stats import CI, MIN_CI_RUNS, RANGE


def _ordered(components: dict, order: list | None) -> list[dict]:
    return [components[k] for k in (order or components)]


def intro(doc: Document, data: CampaignData) -> None:
    rec, grid = data.record, data.record["grid"]
    n_done, n_all = len(data.runs), data.expected_runs
    doc.add(Paragraph(f"{rec.get('description') or rec['name']}. Profile `{rec['profile']}` of "
                      f"`{rec.get('source', '')}`; {n_done} of {n_all} runs complete"
                      + ("" if n_done == n_all else " (the results below cover the complete runs only: the others "
                         "are listed under Missing or damaged runs)") + "; "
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
        "budget per run: " + " or ".join(budget) + f"; {'fall' if data.words.failure == 'fell' else 'failure'} penalty "
        f"{fmt.fall_penalty(grid.get('fall_penalty'), data.words)}; "
        f"motor space mode `{grid['motor_space_mode']}`",
    ]))


def integrity(doc: Document, data: CampaignData) -> None:
    """The runs left out (missing, damaged, unfinished) with why, and those no seal could check."""
    if data.missing:
        doc.add(Heading("Missing or damaged runs"),
                Paragraph(f"**Warning: {len(data.missing)} of {data.expected_runs} runs of the grid are left out of "
                          f"every table, figure and test below**; {REPAIR_RUNS} (then write the report again)."),
                Table(pd.DataFrame({"run": list(data.missing), "why": list(data.missing.values())}),
                      "Each run of the grid that is not whole, checked against its seal as a rerun of the campaign "
                      "checks it."))
    if data.unsealed:
        doc.add(Paragraph(f"{len(data.unsealed)} runs have no seal (written before seals, or the campaign was stopped "
                          "between a run's end and its seal), so their files could not be checked; rerun the same "
                          "devlearn campaign command to seal them: "
                          + ", ".join(f"`{r}`" for r in data.unsealed) + "."))


def interval_note(bands: Sequence[str]) -> str:
    """What a table's brackets are, from its rows' bands (a range is never called a CI)."""
    kinds = {b for b in bands if b}
    if kinds == {CI}:
        return "bootstrap 95 % CI"
    if kinds == {RANGE}:
        return f"min-max range: fewer than {MIN_CI_RUNS} seeds are too few for a CI"
    if kinds:
        return f"bootstrap 95 % CI with {MIN_CI_RUNS} seeds or more, else the min-max range"
    return "one seed: no interval"


def overview(doc: Document, summary: pd.DataFrame, data: CampaignData) -> None:
    w = data.words
    doc.add(Heading("Overview"),
            Table(fmt.overview_table(summary, w),
                  f"Every optimizer x case: final best {data.score_word} (median over seeds, "
                  f"{interval_note(summary['best_band'])}), share of rollouts that {w.failure} (mean over runs), psi "
                  "at the end (median). Details per case below."))


def figures(doc: Document, data: CampaignData, curves: Curves, figdir: Path, targets: Sequence[float],
            smooth: int) -> dict[str, Path]:
    """Draw every figure into ``figdir`` and add it; returns the files written."""
    algs, cases = data.algorithms, data.cases
    multi_alg = len(algs) > 1

    def per_case(series: list[Series]) -> list[Series]:
        return [s.swapped() for s in series] if multi_alg else series

    by_alg = dict(panels=algs, lines=cases, legend_title="case")
    by_case = dict(panels=cases, lines=algs, legend_title="optimizer") if multi_alg else by_alg
    figs = [
        ("best_vs_iteration", curves.best_vs_iteration, by_alg, dict(xlabel="iteration", ylabel=f"best {data.score_axis}"),
         f"Best {data.score_word} so far vs iteration: median over seeds; {{band}} (the hill-climber panel is the paper's "
         "Fig. 7)."),
        ("best_vs_rollouts", per_case(curves.best_vs_rollouts), by_case,
         dict(xlabel="rollouts", ylabel=f"best {data.score_axis}"),
         f"Best {data.score_word} so far vs rollouts (equal cost for every optimizer): median over seeds; {{band}}."),
        ("fall_rate", curves.fall_rate, by_alg,
         dict(xlabel="iteration", ylabel=f"{data.words.rate} (%)", scale=100.0, ylim=(-2, 102)),
         f"Share of each iteration's rollouts that {data.words.failure} (each run's moving average over {smooth} "
         "iterations; "
         "median over seeds; {band})."),
        ("psi", curves.psi, by_alg, dict(xlabel="iteration", ylabel="psi"),
         "The maturational clock psi after each iteration: median over seeds; {band}."),
        ("released_joints", curves.released_joints, by_alg,
         dict(xlabel="iteration", ylabel="released joints", step=True),
         "Joints with a non-zero motor space at the clock of each iteration: median over seeds; {band}. Lines "
         "that coincide are told apart by dash pattern, marker and width (the earlier line wider, underneath)."),
        ("ecdf_targets", per_case(curves.ecdf_targets), by_case,
         dict(xlabel="rollouts", ylabel="fraction of (run, target) pairs", logx=True, step=True,
              ylim=(-0.02, 1.02), band=False, reached=True),
         "Runtime ECDF (COCO style): fraction of (run, target) pairs, targets "
         + ", ".join(data.words.target(t) for t in targets) + ", reached by a rollout that ended ok within a "
         "number of rollouts; a run that never reaches a target is never counted. A line that reaches no target "
         "says so in the legend; a panel where none does says so in place of lines."),
    ]
    files: dict[str, Path] = {}
    doc.add(Heading("Learning curves"))
    for name, series, layout, labels, caption in figs:
        title = caption.split(":")[0].split(" (")[0]
        path = panel_figure(series, figdir / f"{name}.png", title=title, **layout, **labels)  # type: ignore[arg-type]
        files.update(figure_files(path))
        if name in ("fall_rate", "ecdf_targets"):
            doc.add(Heading(("Falls and maturation" if data.words.failure == "fell" else "Failures and maturation")
                            if name == "fall_rate" else f"Rollouts to {data.score_word} targets"))
        doc.add(Figure(f"figures/{name}.png", caption.replace("{band}", band_note(series))))
    return files


def results_per_case(doc: Document, data: CampaignData, summary: pd.DataFrame, targets: Sequence[float]) -> None:
    doc.add(Heading("Results per case"))
    for case in data.cases:
        doc.add(Heading(f"{case}", 3),
                Table(fmt.case_table(summary[summary["case"] == case], targets, data.words),
                      f"{case}: final best {data.score_word}, {data.words.rate} (share of all rollouts, mean over "
                      "runs), psi and "
                      "released joints at the end (median), expected rollouts to each target (ERT) with the runs "
                      "that reached it."))


def power_note(t: pd.DataFrame, alpha: float) -> list[Paragraph]:
    """A note when the sample sizes make significance impossible."""
    limit = power_limit(t)
    if limit is None or limit[1] < alpha:
        return []
    best, adjusted, n = limit
    return [Paragraph(f"Power: with these numbers of runs the exact test's smallest two-sided p is {best:.3g}, "
                      f"{adjusted:.3g} after Holm over {n} tests, so even complete separation of two groups "
                      f"cannot be significant at {alpha} (p-values with ties come from the normal approximation); "
                      "more seeds are needed.")]


EXPLORATORY = ("Exploratory: every pair, chosen by the report and not declared in the campaign file before its first "
               "run (see Declared tests, where the campaign declares any); scipy's Mann-Whitney U on the final best. "
               "A test that does not pass detects nothing: it does not show that the groups are alike.")


def case_comparisons(doc: Document, tests: Sequence[tuple[str, str, pd.DataFrame]], alpha: float,
                     words: fmt.Words = fmt.WALK, score_word: str = "distance") -> None:
    """``tests``: (optimizer, metric, tests table) as :func:`.analysis.case_tests` makes them (their
    metrics named as for a walk, renamed here for the campaign's task)."""
    doc.add(Heading("Comparisons between cases (exploratory)"), Paragraph(EXPLORATORY))
    names = {"fall rate": words.rate, "final best distance": f"final best {score_word}"}
    for alg, metric, t in tests:
        doc.add(Table(fmt.tests_table(t, as_percent=(metric == "fall rate"), words=words),
                      f"{alg}, {names.get(metric, metric)}: pairwise two-sided Mann-Whitney U over seeds, Holm-adjusted within "
                      f"this table; A12 = P(A > B)."), *power_note(t, alpha))


def optimizer_comparisons(doc: Document, tests: Sequence[tuple[str, pd.DataFrame]], alpha: float,
                          words: fmt.Words = fmt.WALK, score_word: str = "distance") -> None:
    doc.add(Heading("Comparisons between optimizers (exploratory)"), Paragraph(EXPLORATORY))
    for case, t in tests:
        doc.add(Table(fmt.tests_table(t, words=words),
                      f"{case}, final best {score_word}: pairwise two-sided Mann-Whitney U over "
                      "seeds, Holm-adjusted within this table; A12 = P(A > B)."),
                *power_note(t, alpha))


def methods(doc: Document, smooth: int, n_resamples: int, seed: int, alpha: float, words: fmt.Words = fmt.WALK) -> None:
    best = ("Best distance: the distance of the run's best, its rollout of lowest loss that did not fall (under "
            "the default objective the furthest; falling forward never counts as progress)." if words.failure == "fell" else
            f"Best score: the fitness of the run's best, its rollout of lowest loss that ended ok (a rollout that "
            f"{words.failure} never counts as progress).")
    doc.add(Heading("Methods"), Bullets([
        best + " A run none of whose rollouts has ended ok yet ranks below every run that has "
        "one (its value is -inf): a median or bound on such runs reads 'none stood' and is not drawn.",
        f"Bands and intervals: with {MIN_CI_RUNS} runs or more, the 95 % percentile-bootstrap CI of the median "
        f"over runs, {n_resamples} resamples, generator seed {seed}; with 2 to {MIN_CI_RUNS - 1} runs, the min-max "
        "range (so few runs have too few distinct resamples for the bootstrap to be a 95 % interval); none with "
        "1 run. Legends, captions and table headers say which.",
        "Tests: two-sided Mann-Whitney U (scipy.stats.mannwhitneyu) on one value per run; p-values adjusted by "
        f"Holm's method within each table; significant means adjusted p < {alpha}. Effect size: Vargha-Delaney "
        "A12 = P(A > B) + P(A = B)/2 (0.5: neither group tends to exceed the other; "
        "|A12 - 0.5| >= 0.06 small, 0.14 medium, 0.21 large).",
        f"Rollouts to a target: up to and including the first rollout that "
        f"{'stayed up' if words.failure == 'fell' else 'ended ok'} and reached the target. "
        "ERT (COCO's average running time) = rollouts spent by all runs until success or end of budget, divided "
        "by the number of runs that succeeded (∞ if none did).",
        f"{words.rate.capitalize()} per iteration: each run's moving average over {smooth} iterations, then median "
        "over runs.",
        "Figures: each PNG (at least 1,200 px wide) has beside it the same figure as SVG (vector) and a CSV of "
        "the numbers drawn; lines that coincide are told apart by dash pattern, marker and width.",
    ]))


def provenance(doc: Document, data: CampaignData, runs: pd.DataFrame) -> None:
    prov = [m.get("provenance", {}) for m in data.manifests.values()]

    def values(get) -> str:
        vals = sorted({str(get(p)) for p in prov})
        return ", ".join(vals) if vals else "—"

    libs = sorted({k for p in prov for k in p.get("libraries", {})})
    lib_text = "; ".join(f"{k} {values(lambda p, k=k: p.get('libraries', {}).get(k))}" for k in libs)
    wall = runs["wall_time_s"].to_numpy(dtype=float)
    doc.add(Heading("Provenance"), Bullets([
        f"devlearn: {values(lambda p: p.get('devlearn'))}; git commit: {values(lambda p: p.get('git_commit'))}",
        f"python: {values(lambda p: p.get('python'))}",
        f"MuJoCo: {values(lambda p: p.get('libraries', {}).get('mujoco'))}",
        f"libraries: {lib_text}",
        f"machine: {values(lambda p: p.get('machine', {}).get('platform'))} "
        f"({values(lambda p: p.get('machine', {}).get('node'))})",
        f"campaign grid hash: {data.record.get('grid_hash')}; campaign created {data.record.get('created')}",
        f"run wall time (every session of each run): total {np.nansum(wall):.1f} s, "
        f"median {np.nanmedian(wall):.2f} s",
    ]))
    doc.add(Heading("Appendix: runs"), Table(fmt.runs_shown(runs, data.words),
                                             "Every completed run: seed, config hash (of its run manifest), final "
                                             f"best {data.score_word}, {data.words.rate}, psi reached, rollouts, "
                                             "wall time."))


def _unit(o: Objective) -> str:
    return o.unit or "1"


def objectives(doc: Document, data: CampaignData, opts: ObjectiveOptions, points: pd.DataFrame, hv_series: list[Series],
               hv_table: pd.DataFrame, figdir: Path) -> dict[str, Path]:
    """Pareto fronts per case, the hypervolume against rollouts and its final values per cell."""
    objs = opts.objectives
    names = [o.name for o in objs]
    senses = ", ".join(f"{o.name} ({_unit(o)}, {'more' if o.maximize else 'less'} is better)" for o in objs)
    ref = opts.references or tuple(o.reference for o in objs)
    ref_text = ", ".join(f"{o.name} {r:g}" for o, r in zip(objs, ref))
    files: dict[str, Path] = {}
    doc.add(Heading("Several objectives"),
            Paragraph(f"The grid's objectives: {senses}, combined `{opts.combine}`. Only rollouts that stood "
                      "(status ok) and have a value for every objective count; falls are infeasible."))
    path = pareto_figure(points, figdir / "pareto_fronts.png", panels=data.cases, lines=data.algorithms,
                         axes_of=[(o.name, _unit(o), o.maximize) for o in objs[:2]],
                         title="Non-dominated rollouts per case")
    files.update(figure_files(path))
    more = (f" With {len(objs)} objectives the fronts are non-dominated in all of them and drawn in the first "
            "two only, so points may look dominated.") if len(objs) > 2 else ""
    doc.add(Heading("Pareto fronts", 3), Figure(
        "figures/pareto_fronts.png",
        f"Per case: every rollout that stood (grey) and, per optimizer, the non-dominated set of those rollouts "
        f"pooled over seeds (dark) and of each seed (light), in the objectives' own units ({', '.join(names)}). "
        "A front says which trade-offs were found, not how often: one lucky rollout makes a point." + more))
    if hv_table.empty:
        doc.add(Heading("Hypervolume", 3),
                Paragraph("No hypervolume: some objective has no finite reference (set `references`)."))
        return files
    path = panel_figure(hv_series, figdir / "hypervolume.png", panels=data.cases, lines=data.algorithms,
                        xlabel="rollouts", ylabel="hypervolume", title="Hypervolume vs rollouts", step=True,
                        legend_title="optimizer")
    files.update(figure_files(path))
    hv_unit = " x ".join(_unit(o) for o in objs)
    doc.add(Heading("Hypervolume", 3), Figure(
        "figures/hypervolume.png",
        f"Hypervolume ({hv_unit}) dominated by the rollouts that stood so far, against rollouts spent, per "
        f"optimizer: median over seeds and min-max band (not a confidence interval), up to the shortest run. "
        f"Reference point: {ref_text} (natural units); a rollout no better than it in every objective adds "
        "nothing. The value depends on the reference, so compare cells of this report only."),
        Table(fmt.hypervolume_table(hv_table),
              f"Final hypervolume ({hv_unit}) of each run's rollouts that stood: median [min, max] over seeds; "
              "pooled: of all seeds' rollouts together (at least each seed's)."))
    return files


def stages(doc: Document, data: CampaignData, segments: pd.DataFrame, curves: pd.DataFrame,
           figdir: Path) -> dict[str, Path]:
    """Learning curves per curriculum x case with the stage changes, and the stages per run."""
    panels = list(dict.fromkeys(zip(segments["group"], segments["case"])))
    panels.sort(key=lambda p: (data.cases.index(p[1]) if p[1] in data.cases else 0))
    path = stage_figure(curves, segments, figdir / "stage_curves.png", panels=panels,
                        title="Best score per iteration and curriculum stage", ylabel=data.score_axis)
    doc.add(Heading("Curriculum stages"), Figure(
        "figures/stage_curves.png",
        "Per curriculum x case, each seed: the furthest distance of the iteration's rollouts that stood (dots) and "
        "the run's best (line; it restarts when a stage begins, because the task changed); a dashed line "
        "before the first iteration of each new stage, labelled with its name. Distances of different stages "
        "are different tasks (with and without the trolley) and are not comparable as progress."),
        Table(fmt.stages_table(segments),
              "Every run's stages in order: the iteration it entered each (the stage changes), the iterations "
              "spent in it and the best distance of a rollout that stood there ('none stood' if none did)."))
    return figure_files(path)


