"""COCO's ``exdata`` layout, as COCO's ``bbob`` logger writes it and ``cocopp`` reads it::

    OUT/<algorithm>/bbobexp_f<id>.info                    one per (algorithm, function)
    OUT/<algorithm>/data_f<id>/bbobexp_f<id>_DIM<d>.dat   the target-triggered trace, one file per dimension
    OUT/<algorithm>/data_f<id>/bbobexp_f<id>_DIM<d>.tdat  the evaluation-triggered trace

``python -m cocopp OUT/*/`` (a folder per algorithm) then compares the algorithms. The rules, each
for the reason after it:

* **suite** ``bbob-largescale`` and function ids 1..24: cocopp processes only COCO's own suites and
  names functions by their numbers there; this suite has no reference algorithm (``bbob``'s
  best-2009 has no data in devlearn's dimensions, and cocopp stops on the missing entry). cocopp's
  pages therefore title f1 with the BBOB function of that number: the ``.info`` comment line says
  which devlearn function each id is;
* **f is the loss**, minus the fitness (COCO minimises), and **Fopt is minus the hardest target**:
  the precision ``Df = f - Fopt`` is then the distance still to walk to that target, clipped at 0 as
  COCO's logger clips f at Fopt, so cocopp's final target (Df below 1e-8) is the hardest target
  walked and each of the campaign's targets t is the precision ``hardest - t``;
* **instance = seed + 1**: COCO's trials are one per instance;
* rows at **evaluation 1** (cocopp wants the first evaluation; nothing is known before the first
  batch ends: Df and f are 3e21, COCO's logged value of an infinite f), then at the end of each
  iteration -- in the ``.dat`` only where Df improved (each first hit of a target among them), in
  the ``.tdat`` at every iteration;
* columns: f evaluations, g evaluations (0: no constraints), Df of the best so far, the batch's best
  f (2e21, COCO's logged value of a NaN f, when none of its rollouts stood), the best f so far;
  then **psi, released joints, fall share** of the row's batch. Past the fifth column COCO's logger
  writes the point (below 22 variables only), which cocopp reads and never uses: the extra columns
  ride there, named in each run's header line.
"""

from __future__ import annotations

import math
from pathlib import Path

from .. import __version__
from ..errors import ConfigError
from . import outdir
from .ioh import num
from .source import CampaignTraces, Group, RunTrace, folder

SUITE = "bbob-largescale"
MAX_FUNCTIONS = 24  # the suite's function numbers, as cocopp names them
COCO_VERSION = "2.8.2"  # the COCO release whose bbob logger writes this layout
LOGGED_INF, LOGGED_NAN = 3e21, 2e21  # COCO's logger writes these for an infinite and a NaN f
DEFAULT_TARGETS = {"m": (0.05, 0.10, 0.30)}  # per score unit: a walk's 5, 10 and 30 cm
HEADER = ("% f evaluations | g evaluations | best noise-free fitness - Fopt ({fopt:.12e}) + sum g_i+ | "
          "measured fitness | best measured fitness or single-digit g-values | psi | released joints | fall share")


def targets_for(score: dict[str, str], targets: tuple[float, ...] | None) -> tuple[float, ...]:
    """The targets in the score's unit: those given, else the unit's defaults (a walk's 5, 10 and
    30 cm); a score without defaults needs them given (a reach cost has no natural scale)."""
    if targets is None:
        if score["unit"] not in DEFAULT_TARGETS:
            raise ConfigError("--targets", f"the campaign's score ({score['name']}, unit {score['unit'] or 'none'!r}) "
                              "has no default targets", "comma-separated values in the score's unit")
        return DEFAULT_TARGETS[score["unit"]]
    if not targets or not all(math.isfinite(t) for t in targets):
        raise ConfigError("--targets", f"expected finite numbers, got {list(targets)}",
                          "comma-separated values in the score's unit")
    return tuple(sorted(float(t) for t in targets))


def _f(v: float) -> str:
    return f"{v:+.9e}"


def _line(evals: int, df: float, measured: float, best: float, psi: float, released: int, falls: float) -> str:
    return f"{evals} 0 {_f(df)} {_f(measured)} {_f(best)} {num(psi)} {released} {num(falls)}"


def traces(run: RunTrace, fopt: float) -> tuple[list[str], list[str], float]:
    """The run's ``.dat`` and ``.tdat`` lines and its final Df."""
    t = run.table
    dat, tdat = [], []
    best = math.inf  # the best loss so far (COCO's best f is the best so far: monotone)
    df = LOGGED_INF
    if len(t) and int(t["evaluations"].iloc[0]) > 1:
        start = _line(1, LOGGED_INF, LOGGED_INF, LOGGED_INF, float(t["psi"].iloc[0]), int(t["n_released"].iloc[0]),
                      float(t["fall_rate"].iloc[0]))
        dat.append(start)
        tdat.append(start)
    for r in t.itertuples(index=False):
        loss = -float(r.best_fitness)
        best = min(best, loss) if math.isfinite(loss) else best
        new_df = max(best - fopt, 0.0) if math.isfinite(best) else LOGGED_INF
        measured = -float(r.batch_max_fitness)
        line = _line(int(r.evaluations), new_df, measured if math.isfinite(measured) else LOGGED_NAN,
                     best if math.isfinite(best) else LOGGED_INF, float(r.psi), int(r.n_released), float(r.fall_rate))
        if new_df < df or not dat:
            dat.append(line)
        tdat.append(line)
        df = min(df, new_df)
    return dat, tdat, df


def check(src: CampaignTraces) -> None:
    """Refuse a campaign COCO cannot hold (more functions than its suites number), before anything is written."""
    for fn in src.functions:
        if fn.id > MAX_FUNCTIONS:
            raise ConfigError("--format coco", f"function {fn.name} has id {fn.id}; COCO's suites number at most "
                              f"{MAX_FUNCTIONS} functions", "a campaign of fewer cases, or --format ioh")


def write_group(out: Path, src: CampaignTraces, group: Group, targets: tuple[float, ...]) -> list[Path]:
    """One (algorithm, function): its ``.info`` file and its traces per dimension."""
    fn = group.function
    fopt = -max(targets)
    base = folder(group.algorithm)
    unit = src.score["unit"]
    header = HEADER.format(fopt=fopt)
    blocks, written = [], []
    for dim in sorted({r.dimension for r in group.runs}):
        dat, tdat, finals = [], [], []
        for run in (r for r in group.runs if r.dimension == dim):
            d, td, final = traces(run, fopt)
            dat += [header, *d]
            tdat += [header, *td]
            evals = int(run.table["evaluations"].iloc[-1]) if len(run.table) else 0
            finals.append(f"{run.seed + 1}:{evals}|{final:.1e}")
        rel = f"data_f{fn.id}/bbobexp_f{fn.id}_DIM{dim}"
        written.append(outdir.write(out, f"{base}/{rel}.dat", ("\n".join(dat) + "\n").encode()))
        written.append(outdir.write(out, f"{base}/{rel}.tdat", ("\n".join(tdat) + "\n").encode()))
        shown = " ".join(f"{t:g}" for t in targets)
        comment = (f"% devlearn {__version__} export of campaign {src.name} (profile {src.profile}): f{fn.id} is "
                   f"{fn.name}; algorithm {group.algorithm} ({group.info}); f is minus the {src.score['name']}"
                   f"{f' ({unit})' if unit else ''} and Fopt minus the hardest target ({max(targets):g}): targets "
                   f"{shown} are Df {' '.join(f'{max(targets) - t:g}' for t in targets)}; instance is seed + 1; "
                   "columns 6-8 are psi, released joints and fall share")
        blocks.append("\n".join([
            f"suite = '{SUITE}', funcId = {fn.id}, DIM = {dim}, Precision = 1.000e-08, algId = '{group.algorithm}', "
            f"coco_version = '{COCO_VERSION}', logger = 'bbob', data_format = 'bbob-new2'",
            comment, f"{rel}.dat, " + ", ".join(finals)]))
    written.append(outdir.write(out, f"{base}/bbobexp_f{fn.id}.info", ("\n".join(blocks) + "\n").encode()))
    return written


def write_coco(src: CampaignTraces, out: Path, targets: tuple[float, ...] | None = None) -> list[Path]:
    """Every (algorithm, function) of ``src`` into ``out`` (prepared by :func:`outdir.prepare`)."""
    chosen = targets_for(src.score, targets)
    check(src)
    files: list[Path] = []
    for group in src.groups:
        files += write_group(out, src, group, chosen)
    return files


__all__ = ["DEFAULT_TARGETS", "SUITE", "check", "targets_for", "traces", "write_coco"]
