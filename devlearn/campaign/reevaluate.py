"""One finished run's points re-scored under declared conditions: the rows of ``devlearn reevaluate``.

A learned gait's distance is chaotic in its parameters and the trolley's lead tows the robot, so a
run's final best is partly its luckiest rollout; a comparison reads what its points do again, under
noise, jitter or a changed task (:class:`~devlearn.campaign.analysis.Reevaluation`). Rules:

* **Points.** ``best``: ``best.json``'s point. A run whose best fell (nothing stood) or that has no
  ``best.json`` has no best: one row says so, no point is invented. ``recommendation``: the
  optimizer's own (:meth:`~devlearn.optimizers.base.Optimizer.recommendation`: a distribution's
  mean, nevergrad's ``recommend()``), read from the run's final checkpoint, which is unpickled only
  when its hash is the one the manifest records (:meth:`RunDirectory.load_checkpoint`). A run
  without a checkpoint (a kept study) or an optimizer without one has none, again one row saying
  why. Each point is clipped into the run's final box (``psi_final``: a box never shrinks, so a
  point the run asked lies in it); column ``clipped`` counts the parameters moved.
* **Conditions.** The run's oracle is built from its manifest's config as the run built it
  (:func:`devlearn.run.build`); a condition's options are merged over it
  (:meth:`~devlearn.oracles.base.Oracle.with_options`), so any option of that oracle works and a
  misspelled one is one line naming the condition. The run's own oracle options are the base, not a
  curriculum stage's: every point is scored on the same task. ``jitter`` moves each parameter by a
  uniform draw in ``[-jitter, +jitter]`` times its range in the whole motor space, clipped to it.
* **Seeds.** Rollout ``k`` of point ``p`` under condition ``label`` takes the oracle seed and the
  jitter stream of :func:`devlearn.seeding.reevaluation_seed` and :func:`~devlearn.seeding.jitter_rng`:
  addressed, never counted, so the rows are the same for any worker count, in any order, after an
  interruption, and adding a condition changes no other condition's rows.

The table (:data:`COLUMNS`, then ``metric.<name>`` for each metric the oracle reports, as in a
campaign's evaluations table): one row per rollout; a diverged or erroneous rollout has NaN
fitness, never a number; a missing point is one row with ``rollout`` -1, status ``missing`` and
the reason in ``note``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .. import registry
from ..box import Box
from ..errors import ConfigError, DamagedError
from ..evaluation import Evaluation
from ..executors import SerialExecutor
from ..loop import evaluate_batch
from ..maturation import MotorSpace, get_case
from ..oracles.base import Oracle
from ..run import RunConfig, build
from ..rundir import BEST, CHECKPOINT, RunDirectory
from ..seeding import jitter_rng, reevaluation_seed
from .analysis import POINTS, Condition, Reevaluation

MISSING = "missing"  # the status of a point the run lacks
COLUMNS = ("run_id", "point", "condition", "rollout", "status", "fitness", "sim_time", "recorded_fitness", "clipped",
           "jitter", "oracle_options", "note")
_REMEDY = "rerun the campaign (or devlearn run --resume) to repair the run"


@dataclass(frozen=True)
class Point:
    """A point of a run to re-score: its name (one of :data:`POINTS`), its parameters (None: the
    run has no such point, ``note`` says why), how many parameters were clipped into the final box,
    and the fitness the run recorded for it (NaN for a point never evaluated as such)."""

    name: str
    params: np.ndarray | None
    note: str = ""
    clipped: int = 0
    recorded_fitness: float = math.nan


def run_config(rd: RunDirectory) -> RunConfig:
    """The run's config as its manifest records it."""
    raw = rd.manifest().get("config")
    if not isinstance(raw, dict):
        raise DamagedError(rd.path / "manifest.json", "holds no run config", _REMEDY)
    return RunConfig.from_json(raw)


def final_box(rd: RunDirectory, motor_space: MotorSpace) -> Box:
    """The box at the psi the run ended with (its summary's ``psi_final``)."""
    psi = rd.summary().get("psi_final")
    if isinstance(psi, bool) or not isinstance(psi, (int, float)) or not math.isfinite(psi):
        raise DamagedError(rd.path / "summary.json", f"holds no finite psi_final ({psi!r})", _REMEDY)
    return motor_space.box(float(psi))


def _inside(name: str, x: Any, box: Box, path: Path) -> tuple[np.ndarray, int]:
    """``x`` as a finite vector of the box's dimension, clipped into it, and how many parameters moved."""
    v = np.asarray(x, dtype=float).reshape(-1)
    if v.size != box.dim or not np.all(np.isfinite(v)):
        raise DamagedError(path, f"holds a {name} of {v.size} values, not {box.dim} finite ones", _REMEDY)
    clipped = box.clip(v)
    return clipped, int(np.count_nonzero(clipped != v))


def best_point(rd: RunDirectory, box: Box) -> Point:
    """The run's best (``best.json``), or why it has none."""
    path = rd.file(BEST)
    if not path.exists():
        return Point("best", None, str(rd.summary().get("best_note", "the run records no best")))
    _, record = rd.best()
    if record.get("fallen") is True:
        return Point("best", None, "the run's best fell: no rollout stood (best.json holds the fallen candidate of "
                                   "lowest loss, which is no best)")
    x, clipped = _inside("best point", record["params"], box, path)
    fitness = record.get("fitness")
    return Point("best", x, "", clipped, math.nan if fitness is None else float(fitness))


def recommendation_point(rd: RunDirectory, box: Box, optimizer_name: str) -> Point:
    """The optimizer's own recommendation from the run's final checkpoint, or why there is none."""
    if not rd.file(CHECKPOINT).exists():
        return Point("recommendation", None, "no checkpoint: the optimizer's state was not kept (a kept study keeps none)")
    ck = rd.load_checkpoint()  # hash-checked against the manifest before it is unpickled
    optimizer = None if ck is None else ck.get("optimizer")
    rec = getattr(optimizer, "recommendation", lambda: None)()
    if rec is None:
        return Point("recommendation", None, f"optimizer {optimizer_name!r} has no recommendation of its own "
                                             "(its result is the loop's best)")
    x, clipped = _inside("recommendation", rec, box, rd.file(CHECKPOINT))
    return Point("recommendation", x, f"clipped {clipped} parameters into the run's final box" if clipped else "",
                 clipped)


def run_points(rd: RunDirectory, box: Box, optimizer_name: str, wanted: Sequence[str]) -> list[Point]:
    """The points ``wanted`` (names of :data:`POINTS`), in that order."""
    out = []
    for name in wanted:
        if name not in POINTS:
            raise ConfigError("points", f"unknown point {name!r}", POINTS)
        out.append(best_point(rd, box) if name == "best" else recommendation_point(rd, box, optimizer_name))
    return out


def jittered(x: np.ndarray, jitter: float, rng: np.random.Generator, whole: Box) -> np.ndarray:
    """``x`` with each parameter moved by a uniform draw in ``[-jitter, +jitter]`` times its range in
    ``whole`` (the layout's whole motor space), clipped to it; ``x`` itself when ``jitter`` is 0."""
    if jitter == 0:
        return np.array(x, dtype=float)
    return whole.clip(x + rng.uniform(-jitter, jitter, size=x.shape) * whole.width)


def condition_oracles(oracle: Oracle, conditions: Sequence[Condition]) -> dict[str, Oracle]:
    """The oracle of each condition (its options merged over the run's); an option the oracle lacks
    or a value out of range is one :class:`ConfigError` naming the condition."""
    out = {}
    for c in conditions:
        try:
            out[c.label] = oracle.with_options(c.oracle_options)
        except ConfigError as exc:
            raise ConfigError(f"re-evaluation condition {c.label!r}", str(exc)) from None
    return out


def check_conditions(configs: Iterable[RunConfig], reevaluation: Reevaluation) -> None:
    """Every condition's options on the oracle of each of ``configs`` (once per oracle and options):
    a misspelled option fails before anything is evaluated, not after hours of runs."""
    seen = set()
    for config in configs:
        key = json.dumps([config.oracle, config.oracle_options], sort_keys=True, default=str)
        if key not in seen:
            seen.add(key)
            condition_oracles(registry.oracles.get(config.oracle)(config.oracle_options), reevaluation.conditions)


def _metric_columns(df: pd.DataFrame) -> pd.DataFrame:
    """Metric columns as floats when every value is a number or missing, else as text (Parquet keeps
    one type per column)."""
    for col in [c for c in df.columns if c.startswith("metric.")]:
        values = df[col]
        if values.map(lambda v: v is None or (isinstance(v, (int, float)) and not isinstance(v, bool))).all():
            df[col] = values.astype(float)
        else:
            df[col] = values.map(lambda v: None if v is None else v if isinstance(v, str) else json.dumps(v))
    return df


def _row(identity: dict, point: Point, c: Condition, k: int, record: Evaluation | None) -> dict:
    row: dict[str, Any] = {
        **identity, "point": point.name, "condition": c.label, "rollout": k,
        "status": MISSING if record is None else record.outcome,
        "fitness": math.nan if record is None else record.fitness,
        "sim_time": math.nan if record is None else record.sim_time,
        "recorded_fitness": point.recorded_fitness, "clipped": point.clipped, "jitter": c.jitter,
        "oracle_options": json.dumps(c.oracle_options, sort_keys=True), "note": point.note,
    }
    if record is not None:
        metrics = record.to_json()["metrics"]
        error = metrics.pop("error", None)
        if error is not None:
            row["note"] = str(error)
        row.update({f"metric.{k}": v for k, v in metrics.items()})
    return row


def reevaluate_run(run_dir: str | Path, reevaluation: Reevaluation, *, identity: dict | None = None,
                   executor: Executor | None = None, chunks: int = 1) -> pd.DataFrame:
    """The re-evaluation table of one finished run (see the module docstring), its rows ordered by
    point (as declared), condition (as declared) and rollout. ``identity``: the columns that name
    the run (a campaign's ``run_id``, ``optimizer`` label, axes and ``seed``); by default the run
    directory's name and its config's optimizer, schedule, case and seed. The caller checks the run
    first (its seal, or what a kept study keeps). Each condition's rows are one batch on
    ``executor`` in ``chunks`` chunks (default: this process)."""
    rd = RunDirectory(run_dir)
    config = run_config(rd)
    comps = build(config)  # the run's own path: its oracle, its motor space
    oracles = condition_oracles(comps.oracle, reevaluation.conditions)
    whole = MotorSpace(comps.oracle.layout, get_case("none")).box(0.0)
    points = run_points(rd, final_box(rd, comps.motor_space), config.optimizer, reevaluation.points)
    ident = identity if identity is not None else {"run_id": rd.path.name, "optimizer": config.optimizer,
                                                   "schedule": config.schedule, "case": config.case, "seed": config.seed}
    executor = executor if executor is not None else SerialExecutor()
    rows: list[dict] = []
    for point in points:  # a missing point: one row saying why
        if point.params is None:
            rows += [_row(ident, point, c, -1, None) for c in reevaluation.conditions]
    for c in reevaluation.conditions:
        todo = [(point, point.params, k) for point in points if point.params is not None for k in range(c.rollouts)]
        if not todo:
            continue
        params = np.array([jittered(x, c.jitter, jitter_rng(config.seed, config.run_key, c.label,
                                                            POINTS.index(point.name), k), whole)
                           for point, x, k in todo])
        seeds = [reevaluation_seed(config.seed, config.run_key, c.label, POINTS.index(point.name), k)
                 for point, _, k in todo]
        records = evaluate_batch(oracles[c.label], params, seeds, executor, chunks)
        rows += [_row(ident, point, c, k, r) for (point, _, k), r in zip(todo, records)]
    order = {p.name: i for i, p in enumerate(points)}
    cond = {c.label: i for i, c in enumerate(reevaluation.conditions)}
    rows.sort(key=lambda r: (order[r["point"]], cond[r["condition"]], r["rollout"]))
    df = pd.DataFrame(rows)
    first = [*ident, *[c for c in COLUMNS if c not in ident]]
    return _metric_columns(df[first + sorted(c for c in df.columns if c not in first)])


__all__ = ["COLUMNS", "MISSING", "Point", "best_point", "check_conditions", "condition_oracles", "final_box", "jittered",
           "reevaluate_run", "recommendation_point", "run_config", "run_points"]
