"""What an export reads from a campaign directory: its iterations table, its record and what its
runs say of themselves, grouped as benchmarking formats group runs.

* a **function** is one (robot and task, maturation case): ``acroban-walk-case1``. The named cases
  keep one id in every campaign (``case1`` .. ``case4``: 1 .. 4, ``none``: 5), so that exports of
  two campaigns merge in a reader; other cases (``alpha=A,beta=B,D=N``) take 6, 7, ... in the
  campaign's case order;
* an **algorithm** is what the report compares (:func:`~devlearn.campaign.naming.algorithm_labels`):
  the optimizer, with the schedule, curriculum and variant when the grid has those axes;
* a **run** is one seed; its **dimension** is the length of its parameter vector.

Only the iterations table is read (one row per iteration: the evaluation count, the best so far, the
batch's best, psi, the released joints, the fall share), since a kept campaign
(``benchmarks/results/*/campaign``) holds no per-rollout table. The best so far is the loop's best
(:attr:`~devlearn.loop.LoopState.best`), known at the end of each iteration: an export's rows are
at those evaluation counts, as the learner reports it.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from ..campaign.dataset import load_table
from ..campaign.directory import CAMPAIGN_FILE, VERIFIED_DIR, CampaignDirectory
from ..campaign.naming import REPAIR_RUNS, algorithm_labels, runs_line, score_of
from ..campaign.spec import merge_options
from ..errors import ConfigError, DamagedError
from ..rundir import BEST, MANIFEST, RunDirectory, read_json_object

TRACE_COLUMNS = ("iteration", "evaluations", "best_fitness", "batch_max_fitness", "psi", "n_released", "fall_rate")
NAMED_CASES = ("case1", "case2", "case3", "case4", "none")  # function ids 1..5 in every campaign
TASK_WORDS = {"distance walked": "walk", "distance": "walk", "minus the reach cost": "reach"}


@dataclass(frozen=True)
class Function:
    """One (robot and task, case): the unit a benchmarking format calls a function."""

    id: int
    name: str  # "acroban-walk-case1"
    case: str


@dataclass(frozen=True)
class RunTrace:
    """One run (one seed) as its iterations table holds it."""

    run_id: str
    seed: int
    dimension: int
    table: pd.DataFrame  # TRACE_COLUMNS, one row per iteration, in order
    best_params: tuple[float, ...] | None = None  # best.json's point, when it holds a best that stood


@dataclass(frozen=True)
class Group:
    """The runs of one algorithm on one function."""

    algorithm: str
    info: str  # the axes in words: "optimizer hill-climber, schedule gradient"
    function: Function
    runs: tuple[RunTrace, ...]


@dataclass(frozen=True)
class CampaignTraces:
    """A campaign as an export reads it."""

    path: Path
    name: str
    profile: str
    score: dict[str, str]  # name, unit, failure (devlearn.campaign.naming.score_of)
    groups: tuple[Group, ...]
    missing: dict[str, str] = field(default_factory=dict)  # runs left out (allow_incomplete) -> why
    runs: int = 0  # runs exported

    @property
    def functions(self) -> list[Function]:
        return list({g.function.id: g.function for g in self.groups}.values())


def function_ids(cases: list[str]) -> dict[str, int]:
    """Each case's function id: a named case's own (1..5), others 6, 7, ... in ``cases``' order.
    Fixed ids for the named cases, so that two campaigns' exports of case1 are one function."""
    ids = {c: NAMED_CASES.index(c) + 1 for c in cases if c in NAMED_CASES}
    for c in cases:
        if c not in ids:
            ids[c] = len(NAMED_CASES) + 1 + sum(1 for v in ids.values() if v > len(NAMED_CASES))
    return ids


def slug(text: str) -> str:
    """``text`` as a file-name part: letters, digits, ``.``, ``_`` and ``-`` kept, any other run of
    characters one ``-`` (a case ``alpha=0.5,beta=0.2,D=3`` or a label ``cma/linear``)."""
    return re.sub(r"[^A-Za-z0-9._-]+", "-", text).strip("-") or "x"


def folder(algorithm: str) -> str:
    """An algorithm's folder: its label with ``__`` between the axes, as in run ids
    (``hill-climber/linear`` -> ``hill-climber__linear``), so that two labels never share one."""
    return "__".join(slug(part) for part in algorithm.split("/"))


def problem_name(record: dict, manifests: list[dict], score: dict[str, str]) -> str:
    """``<robot>-<task>``: the grid's oracle (for ``mjcf``, its joint table's folder), and the task
    in a word (``walk``, ``reach``; else the score's name)."""
    oracle = str(record["grid"]["oracle"])
    robot = oracle
    if oracle == "mjcf":
        joints = record["grid"].get("oracle_options", {}).get("joints") or next(
            (m.get("config", {}).get("oracle_options", {}).get("joints") for m in manifests), None)
        if joints:
            p = Path(str(joints))
            robot = p.parent.name if p.stem == "joints" and p.parent.name else p.stem
    return f"{slug(robot)}-{TASK_WORDS.get(score['name'], slug(score['name']))}"


def _describe(row: pd.Series, record: dict) -> str:
    grid = record["grid"]
    parts = [f"optimizer {row['optimizer']}", f"schedule {row['schedule']}"]
    if "curricula" in grid and "curriculum" in row:
        parts.append(f"curriculum {row['curriculum']}")
    if "variants" in grid and "variant" in row:
        parts.append(f"variant {row['variant']}")
    return ", ".join(parts)


class _Dimensions:
    """A run's parameter count: its ``best.json``'s point, else its oracle's layout (built once per
    oracle and options: a kept campaign may lack its run directories)."""

    def __init__(self, record: dict):
        self.record = record
        self.built: dict[str, int] = {}

    def __call__(self, run_dir: Path, manifest: dict | None, variant: str | None) -> tuple[int, tuple[float, ...] | None]:
        best = run_dir / BEST
        if best.is_file():
            d = read_json_object(best, "rerun the same devlearn campaign command to repair it")
            params = d.get("params")
            if isinstance(params, list) and params:
                stood = not d.get("fallen") and d.get("status", "ok") == "ok"
                return len(params), (tuple(float(v) for v in params) if stood else None)
        grid = self.record["grid"]
        if manifest is not None:
            oracle, options = manifest["config"]["oracle"], manifest["config"].get("oracle_options", {})
        else:
            options = grid.get("oracle_options", {})
            if variant is not None:
                options = merge_options(options, grid["variants"][variant].get("oracle_options", {}))
            oracle = grid["oracle"]
        key = json.dumps([oracle, options], sort_keys=True)
        if key not in self.built:
            from .. import registry

            self.built[key] = int(registry.oracles.get(oracle)(options).layout.dim)
        return self.built[key], None


def _check(cd: CampaignDirectory, run_ids: list[str], present: set[str]) -> dict[str, str]:
    """The runs of the grid that cannot be exported, with why: checked against their seals where the
    directory has seals (as a rerun checks them), else missing from the iterations table (a kept
    campaign keeps no seals)."""
    if (cd.path / VERIFIED_DIR).is_dir():
        return dict(cd.verify(run_ids).bad)
    return {r: "not in dataset/iterations" for r in run_ids if r not in present}


def read_campaign(path: str | Path, *, allow_incomplete: bool = False) -> CampaignTraces:
    """The runs of a campaign directory, grouped by (algorithm, function), seeds in order.

    Like a report, an export covers every run of the grid: a run that is missing, damaged or not
    finished is a :class:`DamagedError` naming it (an export that leaves runs out reads as the
    campaign's result), unless ``allow_incomplete`` exports the whole runs and lists the others in
    ``missing``."""
    p = Path(path)
    if not (p / CAMPAIGN_FILE).is_file():
        raise ConfigError("campaign directory", f"{p} holds no {CAMPAIGN_FILE}", "a directory written by devlearn campaign")
    cd = CampaignDirectory(p)
    record = cd.record()
    if not isinstance(record.get("runs"), list) or not isinstance(record.get("grid"), dict):
        raise DamagedError(p / CAMPAIGN_FILE, "has no grid and list of runs", "restore it from a backup")
    run_ids = [str(r) for r in record["runs"]]
    files = {f.stem for f in (p / "dataset" / "iterations").glob("optimizer=*/case=*/*.parquet")
             if not f.name.startswith(".")}
    bad = _check(cd, run_ids, files)
    if bad and not allow_incomplete:
        kept = len(run_ids) - len(bad)
        raise DamagedError(p, f"{len(bad)} of {len(run_ids)} runs are missing or damaged: {runs_line(bad)}",
                           f"{REPAIR_RUNS}, or pass --allow-incomplete (allow_incomplete=True) to export the "
                           f"{kept} whole runs")
    keep = [r for r in run_ids if r not in bad]
    its = load_table(p / "dataset", "iterations", keep)
    if its.empty:
        raise ConfigError("campaign directory", f"{p} holds no finished run yet", "run devlearn campaign first")
    lacking = [c for c in (*TRACE_COLUMNS, "run_id", "seed", "schedule") if c not in its.columns]
    if lacking:
        raise DamagedError(p / "dataset" / "iterations", f"lacks the columns {', '.join(lacking)}", REPAIR_RUNS)
    its["algorithm"] = algorithm_labels(its, record)
    manifests = {r: RunDirectory(p / "runs" / r).manifest() for r in keep if (p / "runs" / r / MANIFEST).is_file()}
    score = score_of(manifests.values(), record["grid"].get("oracle"))
    problem = problem_name(record, list(manifests.values()), score)
    ids = function_ids([str(c) for c in record["grid"]["cases"]])
    dims = _Dimensions(record)
    groups = []
    order = {r: i for i, r in enumerate(run_ids)}  # grid order: optimizer, schedule, ..., case, seed
    first = its.groupby("run_id", sort=False).head(1).assign(_order=lambda d: d["run_id"].map(order))
    for (algorithm, case), heads in first.sort_values("_order").groupby(["algorithm", "case"], sort=False):
        traces = []
        for row in heads.sort_values("seed").itertuples(index=False):
            run = its[its["run_id"] == row.run_id]
            variant = getattr(row, "variant", None) if "variants" in record["grid"] else None
            dim, best = dims(p / "runs" / row.run_id, manifests.get(row.run_id), None if _missing(variant) else variant)
            table = run.loc[:, list(TRACE_COLUMNS)].sort_values("iteration").reset_index(drop=True)
            traces.append(RunTrace(str(row.run_id), int(row.seed), dim, table, best))
        fn = Function(ids[str(case)], f"{problem}-{case}", str(case))
        groups.append(Group(str(algorithm), _describe(heads.iloc[0], record), fn, tuple(traces)))
    return CampaignTraces(p, str(record.get("name", p.name)), str(record.get("profile", "")), score, tuple(groups),
                          {} if not bad else dict(bad), sum(len(g.runs) for g in groups))


def _missing(v: object) -> bool:
    return v is None or (isinstance(v, float) and math.isnan(v))


__all__ = ["CampaignTraces", "Function", "Group", "NAMED_CASES", "RunTrace", "TRACE_COLUMNS", "folder", "function_ids",
           "problem_name", "read_campaign", "slug"]
