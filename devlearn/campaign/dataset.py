"""A campaign's Parquet dataset, hive-partitioned by optimizer and case.

When a run completes, its records are consolidated into three tables under ``DIR/dataset``::

    evaluations/optimizer=<label>/case=<case>/<run_id>.parquet   one row per rollout
    iterations/optimizer=<label>/case=<case>/<run_id>.parquet    one row per iteration
    runs/optimizer=<label>/case=<case>/<run_id>.parquet          one row per run

Each file is written atomically (temp file, fsync, ``os.replace``); temp files start with ``.``,
which Parquet dataset readers skip. Parameter vectors stay in the run directories
(``runs/<run_id>/evaluations.parquet``); the dataset holds no wall-clock time, so a campaign's
dataset is byte for byte the same however it was executed or interrupted.
"""

from __future__ import annotations

import math
from collections.abc import Collection
from pathlib import Path

import pandas as pd

from ..results import load_run, parquet_bytes, read_parquet
from ..rundir import RunDirectory, upgrade_iterations
from ..storage import atomic_write_bytes
from .spec import RunSpec

TABLES = ("evaluations", "iterations", "runs")
REPAIR = "rerun the same devlearn campaign command to repair it"


def partition_file(root: Path, table: str, spec: RunSpec) -> Path:
    return Path(root) / table / f"optimizer={spec.optimizer}" / f"case={spec.case}" / f"{spec.run_id}.parquet"


def consolidate(root: Path, spec: RunSpec, run_dir: Path) -> None:
    """Write the run's three dataset files (the ``runs`` row last); the campaign then seals them."""
    ev, its = load_run(run_dir)
    rd = RunDirectory(run_dir)
    manifest, summary = rd.manifest(), rd.summary()
    ident: dict = {"run_id": spec.run_id, "schedule": spec.schedule,
                   **({"curriculum": spec.curriculum} if spec.curriculum is not None else {}),  # a curriculum axis
                   **({"variant": spec.variant} if spec.variant is not None else {}),  # a variant axis
                   "seed": spec.seed}
    ev = ev.drop(columns=[c for c in ("params",) if c in ev.columns])
    ev = pd.concat([pd.DataFrame(ident, index=ev.index), ev], axis=1)
    its = pd.concat([pd.DataFrame(ident, index=its.index), its], axis=1)
    best = summary.get("best_fitness")
    row = {
        **ident, "oracle": spec.config.oracle, "config_hash": manifest["config_hash"],
        "iterations": int(summary["iterations"]), "evaluations": int(summary["evaluations"]),  # iterations as asked
        "best_fitness": math.nan if best is None else float(best),
        "psi_final": float(summary["psi_final"]),
        "fall_rate": math.nan if summary["fall_rate"] is None else float(summary["fall_rate"]),
        "n_released_final": int(its["n_released"].iloc[-1]) if len(its) else 0,
    }
    runs = pd.DataFrame([row])
    for table, df in (("evaluations", ev), ("iterations", its), ("runs", runs)):
        atomic_write_bytes(partition_file(root, table, spec), parquet_bytes(df))


def load_table(root: str | Path, table: str, run_ids: Collection[str] | None = None) -> pd.DataFrame:
    """One table of a campaign dataset, with the partition columns ``optimizer`` and ``case``.

    Any Parquet reader takes the dataset (``pd.read_parquet(root / table)``); this one reads file by
    file so that runs whose oracles report different metrics still line up (a missing column is NaN),
    skips temp files (names starting with ``.``) and sorts the rows by run and record. ``run_ids``:
    read only those runs' files (a report reads the runs it checked, never a damaged file). An
    iterations file of an older version is read in the current column names
    (:func:`~devlearn.rundir.upgrade_iterations`), file by file, since an extended campaign mixes both."""
    path = Path(root) / table
    keep = None if run_ids is None else set(run_ids)
    frames = []
    for f in sorted(path.glob("optimizer=*/case=*/*.parquet")):
        if f.name.startswith(".") or (keep is not None and f.stem not in keep):
            continue
        df = read_parquet(f, REPAIR)
        if table == "iterations":
            df = upgrade_iterations(df)
        df["optimizer"] = f.parent.parent.name.split("=", 1)[1]
        df["case"] = f.parent.name.split("=", 1)[1]
        frames.append(df)
    if not frames:
        return pd.DataFrame()
    df = pd.concat(frames, ignore_index=True)
    sort = [c for c in ("optimizer", "schedule", "case", "seed", "iteration", "evaluation") if c in df.columns]
    return df.sort_values(sort, kind="stable").reset_index(drop=True)


__all__ = ["REPAIR", "TABLES", "consolidate", "load_table", "partition_file"]
