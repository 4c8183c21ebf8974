"""``make_report``: figures, tables and tests of a campaign directory, as Markdown and HTML.

A report covers every run of the grid, each checked against its seal as a rerun of the campaign
checks it; a missing or damaged run is refused, or with ``allow_incomplete`` left out and listed
("Missing or damaged runs"), so that no table drops runs silently.

Written under ``<campaign>/report`` (or ``out``)::

    report.md, report.html      the report (figures referenced by relative path)
    figures/*.png, *.svg, *.csv each figure (PNG at least 1,200 px wide, SVG) and the numbers drawn in it
    tables/*.csv                every table at full precision (summary, runtimes, tests, runs)

What is plotted and tested (:mod:`.analysis` computes it, :mod:`.sections` writes it up):

* best distance so far (the global best of the candidates that stayed up; -inf, ranked below any
  distance and not drawn, until one has) per iteration and per rollout: median over runs and a band
  (a 95 % bootstrap CI from 5 runs, the min-max range below: :func:`.stats.median_band`), per
  optimizer x case (the hill-climber panel is the paper's Fig. 7);
* fall rate per iteration (each run's share of fallen rollouts, moving average over ``smooth``
  iterations, then median and band over runs); psi and the number of released joints;
* the runtime ECDF to distance ``targets`` (COCO style, unsuccessful runs never counted);
* several objectives (grid ``objectives`` with several names): per case, each optimizer's
  non-dominated rollouts that stood (pooled over seeds and per seed); the hypervolume of the rollouts
  that stood so far against rollouts spent (median, min-max over seeds) and its final value;
* a curriculum axis: best distance per iteration per curriculum x case with the stage changes, and
  each run's stages (entered at which iteration, best distance in each);
* exploration per joint against updates, when the iterations recorded it (:mod:`.joint_exploration`);
* the trolley (``hand_support`` / ``trolley_free_at`` metrics in the dataset): median support of the
  rollouts that stood and share of rollouts whose hands came free, per iteration;
* per case: final best distance (median and the same band), fall rate, psi reached, expected rollouts to each
  target; pairwise two-sided Mann-Whitney U tests with Holm's correction and A12 effect sizes
  between cases (per optimizer) and between optimizers (per case).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from .. import registry
from ..campaign.reevaluations import load_reevaluation
from ..errors import ConfigError, DevlearnWarning
from ..storage import atomic_write_bytes
from . import analysis, declared, joint_exploration, sections
from .data import REPAIR_RUNS, load_campaign_data, runs_line
from .document import Document, to_html, to_markdown
from .figures import write_csv

DEFAULT_TARGETS = (0.05, 0.10, 0.20, 0.30)
FORMATS = ("md", "html")


@dataclass
class ReportResult:
    path: Path
    files: dict[str, Path] = field(default_factory=dict)
    tables: dict[str, pd.DataFrame] = field(default_factory=dict)


def _check(formats: Sequence[str], targets: Sequence[float], n_resamples: int) -> list[float]:
    for f in formats:
        if f not in FORMATS:
            raise ConfigError("--format", f"unknown format {f!r}", FORMATS)
    sorted_targets = sorted(float(t) for t in targets)
    if not sorted_targets or any(not (math.isfinite(t) and t > 0) for t in sorted_targets):
        raise ConfigError("--targets", f"must be distances > 0 (m), got {sorted_targets}")
    if n_resamples < 100:
        raise ConfigError("--resamples", f"must be >= 100, got {n_resamples}")
    return sorted_targets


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
    allow_incomplete: bool = False,
) -> ReportResult:
    """Write the report of a campaign directory (see the module docstring).

    Every run of the grid must be whole (checked against its seal as a rerun checks it): else a
    :class:`~devlearn.errors.DamagedError` names the runs, since a report that leaves runs out
    silently reads as the campaign's result. ``allow_incomplete`` reports the whole runs, lists the
    others in the report and warns (:class:`~devlearn.errors.DevlearnWarning`, one line on stderr)."""
    targets = _check(formats, targets, n_resamples)
    data = load_campaign_data(campaign_dir, allow_incomplete=allow_incomplete)
    if data.missing:
        warnings.warn(f"{data.path}: {len(data.missing)} of {data.expected_runs} runs are missing or damaged and left "
                      f"out of the report: {runs_line(data.missing)}; {REPAIR_RUNS}", DevlearnWarning, stacklevel=2)
    out = Path(out) if out is not None else data.path / "report"
    rng = np.random.default_rng(seed)
    res = ReportResult(out)

    curves = analysis.learning_curves(data, targets, rng, n_resamples, smooth)
    summary = analysis.summary(data, curves.hits, targets, rng, n_resamples)
    case_tests = [(alg, label, analysis.case_tests(data, alg, metric, alpha)) for alg in data.algorithms
                  for metric, label in (("best", "final best distance"), ("fall_rate", "fall rate"))
                  ] if len(data.cases) > 1 else []
    optimizer_tests = [(case, analysis.optimizer_tests(data, case, alpha)) for case in data.cases
                       ] if len(data.algorithms) > 1 else []
    runs = analysis.runs_table(data)
    opts = data.objectives
    if opts is not None:
        points = analysis.pareto_points(data, opts)
        hv_series, hv_table = (analysis.hypervolume_curves(data, opts) if np.all(np.isfinite(opts.reference_point))
                               else ([], pd.DataFrame()))
    segments = analysis.stage_segments(data) if data.curricula else pd.DataFrame()

    declared_result = declared.declared(data, load_reevaluation(data.path), rng, n_resamples)

    doc = Document(f"Campaign report: {data.record['name']}")
    sections.intro(doc, data)
    sections.integrity(doc, data)
    sections.overview(doc, summary, data)
    if declared_result is not None:
        res.files.update(declared.section(doc, declared_result, declared.axis_labels(data), out / "figures"))
    res.files.update(sections.figures(doc, data, curves, out / "figures", targets, smooth))
    if opts is not None:
        res.files.update(sections.objectives(doc, data, opts, points, hv_series, hv_table, out / "figures"))
    if not segments.empty:
        res.files.update(sections.stages(doc, data, segments, analysis.stage_curves(data), out / "figures"))
    res.files.update(joint_exploration.section(doc, data, out / "figures"))
    for entry in registry.attachments.entries():  # each attachment's own section (the trolley's support)
        res.files.update(entry.obj.report_section(doc, data, out / "figures"))
    sections.results_per_case(doc, data, summary, targets)
    if case_tests:
        sections.case_comparisons(doc, case_tests, alpha, data.words, data.score_word)
    if optimizer_tests:
        sections.optimizer_comparisons(doc, optimizer_tests, alpha, data.words, data.score_word)
    sections.methods(doc, smooth, n_resamples, seed, alpha, data.words)
    sections.provenance(doc, data, runs)

    tests = [t for *_, t in case_tests] + [t for _, t in optimizer_tests]
    tables = {"summary": summary, "tests": pd.concat(tests, ignore_index=True) if tests else pd.DataFrame(),
              "first_hits": curves.hits, "runs": runs}
    if declared_result is not None:
        tables.update({"declared_tests": declared_result.tests, "measures": declared_result.measures,
                       "measures_per_cell": declared_result.cells})
    if opts is not None and not hv_table.empty:
        tables["hypervolume"] = hv_table
    if not segments.empty:
        tables["stages"] = segments
    for name, table in tables.items():
        write_csv(table, out / "tables" / f"{name}.csv")
        res.files[f"tables/{name}.csv"] = out / "tables" / f"{name}.csv"
    res.tables.update({k: v for k, v in tables.items() if k != "first_hits"})
    for f, render in (("md", to_markdown), ("html", to_html)):
        if f in formats:
            atomic_write_bytes(out / f"report.{f}", render(doc).encode())
            res.files[f"report.{f}"] = out / f"report.{f}"
    return res


__all__ = ["DEFAULT_TARGETS", "ReportResult", "make_report"]
