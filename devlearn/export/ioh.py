"""IOHprofiler's format, as IOHexperimenter's Analyzer logger (``ioh`` 0.3 and later) writes it and IOHanalyzer and
``iohinspector`` read it::

    OUT/<algorithm>/IOHprofiler_f<id>_<function>.json                  one per (algorithm, function)
    OUT/<algorithm>/data_f<id>_<function>/IOHprofiler_f<id>_DIM<d>.dat  its runs, one file per dimension

The rules, each for the reason after it:

* **maximisation is declared** (``"maximization": true``) and ``raw_y`` is the best fitness so far
  in the score's unit (metres walked): the format allows it, and a distance then reads as itself in
  IOHanalyzer's and iohinspector's figures instead of as its negative;
* each run's block starts with its header line and a row at **evaluation 1** (readers split a file
  into runs where the evaluation count is 1), then has **one row per iteration**, at the evaluation
  count that iteration ended at (the loop's best is known there; every iteration, not only the
  improving ones, so that the extra columns show the whole development);
* ``raw_y`` is ``-inf`` at evaluation 1 (nothing is known before the first batch ends) and where no
  rollout has stood yet (devlearn's best is then undefined): below every distance, never a best;
* the **extra columns** ``psi`` (the clock the batch was drawn under), ``released_joints`` and
  ``fall_share`` (the share of the batch's rollouts that failed, a walk's falls) describe the batch the
  row's evaluation belongs to -- iteration 0's for the first row;
* one instance (1): every seed runs the same problem; the seed is a run attribute (``"seed"``);
* ``best``: the highest ``raw_y`` of the run, with its point from ``best.json`` when that is the
  run's final best (a kept campaign without run directories, or a curriculum's earlier stage: no
  point, ``x`` empty).

Numbers are written with Python's shortest round-trip form: a reader gets devlearn's floats exactly.
"""

from __future__ import annotations

import math
from pathlib import Path

from .. import __version__
from ..storage import dumps
from . import outdir
from .source import CampaignTraces, Group, RunTrace, folder, slug

FORMAT_VERSION = "0.4.2"  # the ioh (IOHexperimenter) release whose Analyzer logger writes this layout
SUITE = "devlearn"
COLUMNS = ("evaluations", "raw_y", "psi", "released_joints", "fall_share")


def num(v: float) -> str:
    """A float as text a reader parses back exactly (``-inf`` and ``nan`` spelled as both readers read them)."""
    v = float(v)
    if math.isnan(v):
        return "nan"
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return repr(v)


def rows(run: RunTrace) -> list[tuple[int, float, float, int, float]]:
    """The run's rows: (evaluations, raw_y, psi, released joints, fall share)."""
    t = run.table
    out = []
    if len(t) and int(t["evaluations"].iloc[0]) > 1:  # a start row, unless iteration 0 was one rollout
        out.append((1, -math.inf, float(t["psi"].iloc[0]), int(t["n_released"].iloc[0]), float(t["fall_rate"].iloc[0])))
    for r in t.itertuples(index=False):
        best = float(r.best_fitness)
        out.append((int(r.evaluations), best if math.isfinite(best) else -math.inf, float(r.psi), int(r.n_released),
                    float(r.fall_rate)))
    return out


def _best(run: RunTrace, lines: list[tuple[int, float, float, int, float]]) -> dict:
    finite = [(y, e) for e, y, *_ in lines if math.isfinite(y)]
    if not finite:
        return {"evals": lines[-1][0] if lines else 0, "y": None, "x": []}
    y = max(v for v, _ in finite)
    evals = next(e for v, e in finite if v == y)
    final = float(run.table["best_fitness"].iloc[-1])
    x = list(run.best_params) if run.best_params is not None and final == y else []
    return {"evals": evals, "y": y, "x": x}


def _dat(runs: list[RunTrace]) -> tuple[bytes, list[dict]]:
    text, meta = [], []
    for run in runs:
        lines = rows(run)
        text.append(" ".join(COLUMNS))
        text += [f"{e} {num(y)} {num(psi)} {n} {num(fall)}" for e, y, psi, n, fall in lines]
        meta.append({"instance": 1, "evals": lines[-1][0] if lines else 0, "best": _best(run, lines),
                     "seed": run.seed})
    return ("\n".join(text) + "\n").encode(), meta


def write_group(out: Path, src: CampaignTraces, group: Group) -> list[Path]:
    """One (algorithm, function): its meta-data file and one data file per dimension."""
    fn = group.function
    base = folder(group.algorithm)
    data_dir = f"data_f{fn.id}_{slug(fn.name)}"
    written, scenarios = [], []
    for dim in sorted({r.dimension for r in group.runs}):
        rel = f"{data_dir}/IOHprofiler_f{fn.id}_DIM{dim}.dat"
        data, runs = _dat([r for r in group.runs if r.dimension == dim])
        written.append(outdir.write(out, f"{base}/{rel}", data))
        scenarios.append({"dimension": dim, "path": rel, "runs": runs})
    unit = f" ({src.score['unit']})" if src.score["unit"] else ""
    meta = {
        "version": FORMAT_VERSION, "suite": SUITE, "function_id": fn.id, "function_name": fn.name,
        "maximization": True,
        "algorithm": {"name": group.algorithm, "info": f"devlearn {__version__}: {group.info}"},
        "experiment_attributes": [{"campaign": src.name}, {"profile": src.profile},
                                  {"score": f"{src.score['name']}{unit}"}, {"case": fn.case}],
        "run_attributes": ["seed"],
        "attributes": list(COLUMNS),
        "scenarios": scenarios,
    }
    written.append(outdir.write(out, f"{base}/IOHprofiler_f{fn.id}_{slug(fn.name)}.json",
                                (dumps(meta, indent=1) + "\n").encode()))
    return written


def write_ioh(src: CampaignTraces, out: Path) -> list[Path]:
    """Every (algorithm, function) of ``src`` into ``out`` (prepared by :func:`outdir.prepare`)."""
    files: list[Path] = []
    for group in src.groups:
        files += write_group(out, src, group)
    return files


__all__ = ["COLUMNS", "FORMAT_VERSION", "num", "rows", "write_ioh"]
