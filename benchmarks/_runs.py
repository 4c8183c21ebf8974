"""The finished runs of a campaign directory as the results scripts read them.

A run counts once it has its ``summary.json``; its iterations come from the campaign's dataset
(``dataset/iterations/optimizer=*/case=*/<run_id>.parquet``) or, where the dataset lacks it, from
the run directory's own ``iterations.parquet``, in the current column names. A study's kept copy
(``benchmarks/keep_campaign.py``) reads the same as the full campaign.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from devlearn.rundir import upgrade_iterations


@dataclass(frozen=True)
class FinishedRun:
    path: Path
    config: dict  # the manifest's config
    summary: dict

    @property
    def run_id(self) -> str:
        return self.path.name


def finished_runs(directory: Path) -> Iterator[FinishedRun]:
    """Every finished run of the campaign in ``directory``, by run id."""
    for run in sorted((directory / "runs").glob("*")):
        if (run / "summary.json").is_file():
            yield FinishedRun(run, json.loads((run / "manifest.json").read_text())["config"],
                              json.loads((run / "summary.json").read_text()))


def run_iterations(directory: Path, run: FinishedRun) -> pd.DataFrame:
    """The run's iteration table, sorted by iteration (see the module docstring)."""
    part = list((directory / "dataset" / "iterations").glob(f"optimizer=*/case=*/{run.run_id}.parquet"))
    table = pd.read_parquet(part[0] if part else run.path / "iterations.parquet")
    return upgrade_iterations(table).sort_values("iteration").reset_index(drop=True)
