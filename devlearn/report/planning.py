"""How many seeds a comparison needs, planned from a pilot campaign's own runs.

A pilot's runs give each cell's distribution of a measure (:mod:`devlearn.campaign.measures`);
:func:`devlearn.report.inference.plan_seeds` simulates campaigns of n seeds per cell drawn from
them and tests each as the report will (the exact Mann-Whitney, Holm's first step over the family),
so the number of seeds comes from the pilot's ties, falls and skew, not from a normal guess. A
selector ``DIR:axis=label,...`` names one cell of a campaign directory (kept or live); two
selectors may come from two directories, as the release orders of ``order_or_clock.toml`` do.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ..campaign.dataset import load_table
from ..campaign.measures import Measure, measure_table
from ..campaign.spec import AXES
from ..errors import ConfigError
from .inference import SeedPlan, plan_seeds


@dataclass(frozen=True)
class Cell:
    """One cell of a campaign directory: the directory and the labels it fixes."""

    directory: Path
    labels: dict[str, str]

    @classmethod
    def parse(cls, text: str, where: str) -> Cell:
        """``DIR`` or ``DIR:axis=label,axis=label``; axes from :data:`~devlearn.campaign.spec.AXES`."""
        path, _, rest = text.partition(":")
        labels = {}
        for part in filter(None, rest.split(",")):
            axis, eq, label = part.partition("=")
            if not eq or axis not in AXES or not label:
                raise ConfigError(where, f"{part!r} is not AXIS=LABEL", f"DIR:axis=label,... with axes {', '.join(AXES)}")
            labels[axis] = label
        if not (Path(path) / "dataset" / "iterations").is_dir():
            raise ConfigError(where, f"{path} holds no campaign dataset (dataset/iterations)",
                              "a directory written by devlearn campaign, or a kept study's campaign/")
        return cls(Path(path), labels)

    def __str__(self) -> str:
        return f"{self.directory}:" + ",".join(f"{k}={v}" for k, v in self.labels.items())


def cell_values(cell: Cell, measure: Measure, reevaluation: pd.DataFrame | None = None) -> np.ndarray:
    """The measure's value for each run of the cell (NaN-free: a run without it is left out)."""
    its = load_table(cell.directory / "dataset", "iterations")
    runs = load_table(cell.directory / "dataset", "runs")
    for axis, label in cell.labels.items():
        if axis not in runs.columns:
            raise ConfigError(str(cell), f"the campaign has no {axis} axis", [a for a in AXES if a in runs.columns])
        runs = runs[runs[axis].astype(str) == label]
    if runs.empty:
        raise ConfigError(str(cell), "no finished run matches these labels")
    values = measure_table([measure], its[its["run_id"].isin(runs["run_id"])], reevaluation)[measure.name]
    v = values.to_numpy(dtype=float)
    return v[~np.isnan(v)]


@dataclass(frozen=True)
class PlanRow:
    measure: str
    target_a12: float | None
    n_a: int
    n_b: int
    plan: SeedPlan

    def to_json(self) -> dict:
        p = self.plan
        return {"measure": self.measure, "target_a12": self.target_a12, "pilot_runs": [self.n_a, self.n_b],
                "a12": p.a12, "model": p.model, "seeds_per_cell": p.n, "n_max": p.n_max,
                "power_by_seeds": {str(int(n)): float(pw) for n, pw in zip(p.curve["n"], p.curve["power"])},
                "reading": str(p)}


def plan(a: Cell, b: Cell, measures: list[Measure], *, targets: list[float | None], family_size: int, alpha: float,
         power: float, n_max: int, n_sim: int, rng: np.random.Generator) -> list[PlanRow]:
    """Seeds per cell for each measure: for the pilot's own effect (target None) and each target A12."""
    rows = []
    for m in measures:
        x, y = cell_values(a, m), cell_values(b, m)
        if min(len(x), len(y)) < 2:
            raise ConfigError(f"--measure {m.name}", f"the pilot has {len(x)} and {len(y)} runs with it; 2 a cell at least")
        for t in targets:
            rows.append(PlanRow(m.name, t, len(x), len(y), plan_seeds(
                x, y, rng=rng, target_a12=t, alpha=alpha, family_size=family_size, power=power, n_max=n_max,
                n_sim=n_sim)))
    return rows


__all__ = ["Cell", "PlanRow", "cell_values", "plan"]
