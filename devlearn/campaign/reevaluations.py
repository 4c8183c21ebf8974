"""A campaign's re-evaluation: every finished run's table under one declaration, resumable.

``devlearn reevaluate DIR`` (and ``devlearn campaign`` once its grid's runs are finished) scores
every finished run of a campaign under its declared ``[analysis.reevaluation]`` (the record's first
declaration, :func:`~devlearn.campaign.analysis.analysis_from_record`) or under conditions given
from elsewhere, into::

    DIR/reevaluation/<run_id>.parquet   the run's rows (:mod:`.reevaluate`), written atomically
    DIR/reevaluation/<run_id>.json      the declaration it was made under and its hash, the table's
                                        size and SHA-256, and the run files it was made from

Rules:

* **Which runs.** Those a report would read: checked against their seals as
  :meth:`~.directory.CampaignDirectory.verify` checks them. A run trimmed as a kept study keeps it
  (``benchmarks/keep_campaign.py``: manifest, summary and best.json, no log, no checkpoint, no
  per-rollout data) has no seal to check and its dataset lacks the evaluations that ``verify``
  asks for, so it is checked against what the keep script keeps (:func:`kept_run_damage`). Runs
  not finished or damaged are skipped and named.
* **Resume.** A run whose JSON names this declaration, whose table matches it and whose run
  files are those it was made from is kept as it is; any other is made (again). A kill leaves at
  worst a table without its JSON, which the next call makes again: the rows are keyed
  (:mod:`devlearn.seeding`), so they come out the same.
* **Another declaration.** A directory whose tables were made under another declaration is
  refused in one line (a :class:`ConfigError`, exit 2) before anything is evaluated: a table made
  under a declaration stays that declaration's; re-evaluate into another ``--out``, or delete the
  directory to redo it.
* **Kept studies** are never written into unless ``out`` says so: their tree is a study's record.
* One writer at a time: the output directory's ``.reevaluate.lock`` (:mod:`devlearn.locks`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from concurrent.futures import Executor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from ..errors import ConfigError, DamagedError
from ..locks import directory_lock
from ..provenance import config_hash, provenance
from ..results import parquet_bytes, read_parquet
from ..rundir import BEST, CHECKPOINT, LOG, MANIFEST, SUMMARY, RunDirectory, file_seal, read_json_object, upgrade_iterations
from ..storage import atomic_write_bytes, atomic_write_json
from .analysis import Reevaluation, analysis_from_record
from .directory import CAMPAIGN_FILE, CampaignDirectory
from .reevaluate import check_conditions, reevaluate_run, run_config

OUT_DIR = "reevaluation"
LOCK_FILE = ".reevaluate.lock"
IDENTITY = ("run_id", "optimizer", "schedule", "curriculum", "variant", "case", "seed")  # as the dataset's tables
_SOURCES = (MANIFEST, BEST, CHECKPOINT)  # the run files a table is made from
_KEPT_REMEDY = "restore it from the study's history (git)"
_AGAIN = "rerun devlearn reevaluate to make it again"


def declaration_hash(reevaluation: Reevaluation) -> str:
    """The hash a table's JSON records of the declaration it was made under."""
    return config_hash(reevaluation.to_json())


def sidecar(table: Path) -> Path:
    """The JSON beside a table file (``X.parquet`` -> ``X.json``)."""
    return table.with_suffix(".json")


def _sources(run_dir: Path) -> dict[str, str | None]:
    return {n: file_seal(run_dir / n)["sha256"] if (run_dir / n).is_file() else None for n in _SOURCES}


def is_trimmed(run_dir: Path) -> bool:
    """A finished run trimmed as a kept study keeps it: manifest and summary, no log, no checkpoint."""
    return ((run_dir / MANIFEST).is_file() and (run_dir / SUMMARY).is_file()
            and not (run_dir / LOG).exists() and not (run_dir / CHECKPOINT).exists())


def _same(a: Any, b: Any) -> bool:
    fa = math.nan if a is None else float(a)
    fb = math.nan if b is None else float(b)
    return (math.isnan(fa) and math.isnan(fb)) or fa == fb


def kept_run_damage(run_dir: Path, iterations: Path | None = None) -> str | None:
    """Why a trimmed run (:func:`is_trimmed`) is not whole, or None: what the keep script keeps,
    checked for agreement, since it keeps no seal. Its manifest holds a run config; its summary is
    complete; ``best.json`` is there when the summary has a best, with the same fitness; and its
    dataset iterations file (``iterations``, when given) reads back with as many rows as the
    summary's batches and the summary's best as its last."""
    rd = RunDirectory(run_dir)
    try:
        run_config(rd)
        summary = rd.summary()
        if summary.get("complete") is not True:
            return "its summary does not mark it complete"
        best = summary.get("best_fitness")
        if (run_dir / BEST).exists():
            record = read_json_object(run_dir / BEST, _KEPT_REMEDY)
            if not isinstance(record.get("params"), list):
                return "its best.json holds no params"
            if record.get("fallen") is not True and not _same(record.get("fitness"), best):
                return "its best.json's fitness is not its summary's best"
        elif best is not None:
            return "its summary records a best but best.json is missing"
        if iterations is not None:
            if not iterations.is_file():
                return "its dataset iterations file is missing"
            its = upgrade_iterations(read_parquet(iterations))
            if len(its) != summary.get("batches", len(its)):
                return f"its dataset iterations file has {len(its)} rows, its summary {summary.get('batches')} batches"
            if len(its) and not _same(its["best_fitness"].iloc[-1], best):
                return "its dataset iterations file ends with another best than its summary's"
    except (DamagedError, ConfigError) as exc:
        return str(exc)
    return None


def _iterations_file(cd: CampaignDirectory, run_id: str) -> Path | None:
    found = sorted((cd.dataset / "iterations").glob(f"optimizer=*/case=*/{run_id}.parquet"))
    return found[0] if found else None


def _identity(cd: CampaignDirectory, run_id: str) -> dict[str, Any]:
    """The columns that name a campaign's run, as its dataset tables have them: ``run_id``, the
    ``optimizer`` label and ``case`` (the partitions), ``schedule``, the curriculum and variant when
    the grid has them, and ``seed`` (from its iterations file)."""
    f = _iterations_file(cd, run_id)
    if f is None:
        raise DamagedError(cd.dataset / "iterations", f"holds no file of run {run_id}", "rerun the campaign to repair it")
    first = read_parquet(f).iloc[0]
    row: dict[str, Any] = {"run_id": run_id, "optimizer": f.parent.parent.name.split("=", 1)[1],
                           "case": f.parent.name.split("=", 1)[1]}
    for col in ("schedule", "curriculum", "variant"):
        if col in first.index:
            row[col] = str(first[col])
    row["seed"] = int(first["seed"])
    return {k: row[k] for k in IDENTITY if k in row}


@dataclass
class ReevaluationResult:
    """What a re-evaluation call did, run by run."""

    out: Path
    declaration: str  # its hash
    done: list[str] = field(default_factory=list)  # tables made by this call
    kept: list[str] = field(default_factory=list)  # tables already made under this declaration
    redone: dict[str, str] = field(default_factory=dict)  # run_id -> why its table was made again
    skipped: dict[str, str] = field(default_factory=dict)  # run_id -> why it was not re-evaluated
    rows: int = 0  # rows of the tables done and kept
    wall_time_s: float = 0.0

    def to_json(self) -> dict[str, Any]:
        return {"out": str(self.out), "declaration": self.declaration, "done": len(self.done), "kept": len(self.kept),
                "redone": dict(self.redone), "skipped": dict(self.skipped), "rows": self.rows,
                "wall_time_s": self.wall_time_s}


def _finished(table: Path, digest: str, run_dir: Path) -> tuple[bool, str]:
    """(True, "") when ``table`` is whole and was made under declaration ``digest`` from the run's
    current files; else (False, why it must be made again: "" when it was never made)."""
    meta = sidecar(table)
    if not meta.exists():
        return False, ""
    try:
        d = read_json_object(meta, "")
    except DamagedError:
        return False, f"{meta.name} does not read back"
    if d.get("declaration_hash") != digest:
        return False, "another declaration"  # the caller refused such a directory already
    want = d.get("table", {})
    if not table.is_file() or file_seal(table) != want:
        return False, f"{table.name} is missing or not the table its JSON records"
    if d.get("sources") != _sources(run_dir):
        return False, "the run's files changed since its table was made"
    return True, ""


def check_declaration(metas: list[Path], reevaluation: Reevaluation, where: Path) -> None:
    """Refuse tables (their JSON files ``metas``, in ``where``) made under another declaration
    (module docstring), naming what changed."""
    digest = declaration_hash(reevaluation)
    for meta in metas:
        try:
            d = read_json_object(meta, "") if meta.is_file() else {}
        except DamagedError:
            continue  # its table is made again
        if d.get("declaration_hash") not in (None, digest):
            changes = _declaration_changes(d.get("declaration", {}), reevaluation.to_json())
            raise ConfigError("--out", f"{where} holds re-evaluations made under another declaration "
                              f"({'; '.join(changes) or 'hash ' + str(d.get('declaration_hash'))})",
                              "the same declaration, another --out, or delete it to redo it under this one")


def _declaration_changes(old: dict, new: dict) -> list[str]:
    """What changed between two declarations, in a few words: points, conditions added, removed, changed."""
    out = []
    if old.get("points") != new.get("points"):
        out.append(f"points {','.join(old.get('points') or [])} -> {','.join(new.get('points') or [])}")
    a = {c.get("label"): c for c in old.get("conditions", [])}
    b = {c.get("label"): c for c in new.get("conditions", [])}
    for word, labels in (("added", [k for k in b if k not in a]), ("removed", [k for k in a if k not in b]),
                         ("changed", [k for k in a if k in b and a[k] != b[k]])):
        if labels:
            out.append(f"conditions {word}: {', '.join(map(str, labels))}")
    return out


def write_table(table: Path, df: pd.DataFrame, reevaluation: Reevaluation, run_dir: Path) -> None:
    """The table, then its JSON (which marks it finished): both atomic."""
    atomic_write_bytes(table, parquet_bytes(df))
    atomic_write_json(sidecar(table), {
        "run_id": str(df["run_id"].iloc[0]) if len(df) else run_dir.name, "rows": len(df),
        "declaration": reevaluation.to_json(), "declaration_hash": declaration_hash(reevaluation),
        "table": file_seal(table), "sources": _sources(run_dir), "provenance": provenance(),
        "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    })


def is_kept_study(path: Path) -> bool:
    """A campaign directory kept by ``benchmarks/keep_campaign.py``: checksums of evaluations it dropped."""
    return (path / "dataset" / "evaluations.sha256").is_file() and not (path / "dataset" / "evaluations").is_dir()


def campaign_reevaluation(record: dict, given: Reevaluation | None, path: Path) -> Reevaluation:
    """``given``, else the record's declared re-evaluation; neither is one line."""
    if given is not None:
        return given
    analysis = analysis_from_record(record)
    if analysis is None or analysis.reevaluation is None:
        raise ConfigError("reevaluate", f"{path} declares no [analysis.reevaluation]",
                          "--conditions-from FILE (a campaign file's [analysis.reevaluation]) or --condition LABEL KEY=VALUE")
    return analysis.reevaluation


def reevaluate_campaign(path: str | Path, reevaluation: Reevaluation | None = None, *, out: str | Path | None = None,
                        executor: Executor | None = None, chunks: int = 1,
                        on_run: Callable[[str, str], None] | None = None) -> ReevaluationResult:
    """Re-evaluate every finished run of the campaign at ``path`` (module docstring) under
    ``reevaluation`` (default: the campaign's declared one) into ``out`` (default
    ``path/reevaluation``; a kept study needs one). ``on_run(run_id, outcome)`` after each run:
    ``"done"``, ``"kept"`` or ``"skipped"``."""
    p = Path(path)
    if not (p / CAMPAIGN_FILE).is_file():
        raise ConfigError("reevaluate PATH", f"{p} holds no {CAMPAIGN_FILE} (not a campaign directory)",
                          "a directory written by devlearn campaign, or a run directory")
    cd = CampaignDirectory(p)
    record = cd.record()
    reeval = campaign_reevaluation(record, reevaluation, p)
    if out is None:
        if is_kept_study(p):
            raise ConfigError("--out", f"{p} is a kept study (its tree is a study's record, not written into)",
                              "--out DIR for its re-evaluation")
        out = p / OUT_DIR
    out = Path(out)
    runs = record.get("runs")
    if not isinstance(runs, list):
        raise DamagedError(p / CAMPAIGN_FILE, "has no list of the grid's runs", "restore it from a backup")
    result = ReevaluationResult(out, declaration_hash(reeval))
    t0 = time.perf_counter()
    check = cd.verify(runs)
    whole = set(check.whole) | set(check.unsealed)
    for run_id in runs:
        rd = cd.runs / run_id
        if run_id in whole:
            continue
        if is_trimmed(rd):
            why = kept_run_damage(rd, _iterations_file(cd, run_id) or cd.dataset / "iterations" / f"{run_id}.parquet")
            if why is None:
                whole.add(run_id)
                continue
            result.skipped[run_id] = why
        else:
            result.skipped[run_id] = "no run directory (kept without one)" if not rd.exists() else check.bad[run_id]
    check_conditions([run_config(RunDirectory(cd.runs / r)) for r in runs if r in whole], reeval)
    out.mkdir(parents=True, exist_ok=True)
    with directory_lock(out, LOCK_FILE, "re-evaluation"):
        check_declaration(sorted(out.glob("*.json")), reeval, out)
        for run_id in runs:
            if run_id not in whole:
                if on_run:
                    on_run(run_id, "skipped")
                continue
            table = out / f"{run_id}.parquet"
            rd = cd.runs / run_id
            finished, why = _finished(table, result.declaration, rd)
            if finished:
                result.kept.append(run_id)
                result.rows += int(read_json_object(sidecar(table), "").get("rows", 0))
                if on_run:
                    on_run(run_id, "kept")
                continue
            if why:
                result.redone[run_id] = why
            df = reevaluate_run(rd, reeval, identity=_identity(cd, run_id), executor=executor, chunks=chunks)
            write_table(table, df, reeval, rd)
            result.done.append(run_id)
            result.rows += len(df)
            if on_run:
                on_run(run_id, "done")
    result.wall_time_s = time.perf_counter() - t0
    return result


def reevaluate_one(path: str | Path, reevaluation: Reevaluation, *, out: str | Path | None = None,
                   executor: Executor | None = None, chunks: int = 1) -> ReevaluationResult:
    """Re-evaluate one finished run directory into ``out`` (a ``.parquet`` file, its JSON beside
    it; default ``path/reevaluation.parquet``; a trimmed run needs one), by the rules of a
    campaign's runs (module docstring): checked against its seal, or against what a kept study
    keeps; kept when already made under this declaration; refused under another."""
    p = Path(path)
    rd = RunDirectory(p)
    rd.require_run("reevaluate PATH")
    if not rd.complete:
        raise ConfigError("reevaluate PATH", f"{p} is not finished (no {SUMMARY})", "finish it: devlearn run --resume")
    if is_trimmed(p):
        why = kept_run_damage(p)
        if why is not None:
            raise DamagedError(p, f"is not whole: {why}", "restore it from the study's history")
        if out is None:
            raise ConfigError("--out", f"{p} is a kept run (no log, no checkpoint: a study's record, not written into)",
                              "--out FILE.parquet for its re-evaluation")
    else:
        rd.check_whole("reevaluate PATH")
    check_conditions([run_config(rd)], reevaluation)
    table = Path(out) if out is not None else p / f"{OUT_DIR}.parquet"
    if table.suffix != ".parquet" or table.is_dir():
        raise ConfigError("--out", f"{table}: a run's re-evaluation is one file", "FILE.parquet (its JSON goes beside it)")
    result = ReevaluationResult(table, declaration_hash(reevaluation))
    t0 = time.perf_counter()
    table.parent.mkdir(parents=True, exist_ok=True)
    with directory_lock(table.parent, LOCK_FILE, "re-evaluation"):
        check_declaration([sidecar(table)], reevaluation, table)
        finished, why = _finished(table, result.declaration, p)
        if finished:
            result.kept.append(p.name)
            result.rows = int(read_json_object(sidecar(table), "").get("rows", 0))
        else:
            if why:
                result.redone[p.name] = why
            df = reevaluate_run(p, reevaluation, executor=executor, chunks=chunks)
            write_table(table, df, reevaluation, p)
            result.done.append(p.name)
            result.rows = len(df)
    result.wall_time_s = time.perf_counter() - t0
    return result


def load_reevaluation(path: str | Path, out: str | Path | None = None) -> pd.DataFrame:
    """Every run's re-evaluation rows of the campaign at ``path`` (from ``out``, default
    ``path/reevaluation``), one frame in the campaign's run order, with the columns that name a
    run as the dataset's tables have them (``run_id``, ``optimizer``, ``schedule``, ``case``,
    ``seed``, ...). Only finished tables are read (those with their JSON); a table whose file is
    not the one its JSON records is a :class:`DamagedError`. Empty when none is there."""
    p = Path(path)
    where = Path(out) if out is not None else p / OUT_DIR
    order: list[str] = []
    if (p / CAMPAIGN_FILE).is_file():
        order = list(CampaignDirectory(p).record().get("runs", []))
    frames = []
    metas = {m.stem: m for m in where.glob("*.json")} if where.is_dir() else {}
    for run_id in [r for r in order if r in metas] + sorted(r for r in metas if r not in order):
        table = where / f"{run_id}.parquet"
        want = read_json_object(metas[run_id], _AGAIN).get("table")
        if not table.is_file() or file_seal(table) != want:
            raise DamagedError(table, "is missing or not the table its JSON records", _AGAIN)
        frames.append(read_parquet(table))
    if not frames:
        return pd.DataFrame()
    return pd.concat(frames, ignore_index=True)


__all__ = ["IDENTITY", "LOCK_FILE", "OUT_DIR", "ReevaluationResult", "check_declaration", "declaration_hash",
           "is_kept_study", "is_trimmed", "kept_run_damage", "load_reevaluation", "reevaluate_campaign", "reevaluate_one",
           "sidecar",
           "write_table"]
