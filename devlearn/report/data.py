"""What a report is made from: a campaign directory's Parquet dataset, its campaign record and the
run manifests (provenance)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from ..campaign.dataset import load_table
from ..campaign.directory import KEPT_FILE
from ..campaign.engine import CAMPAIGN_FILE, CampaignDirectory
from ..campaign.naming import REPAIR_RUNS, algorithm_labels, curriculum_order, runs_line, score_of
from ..errors import ConfigError, DamagedError
from ..objectives import ObjectiveOptions
from ..options import build_options
from ..rundir import RunDirectory
from .formatting import Words


@dataclass
class CampaignData:
    path: Path
    record: dict  # campaign.json
    runs: pd.DataFrame  # one row per complete run
    iterations: pd.DataFrame
    evaluations: pd.DataFrame
    manifests: dict[str, dict]  # run_id -> manifest.json
    summaries: dict[str, dict]  # run_id -> summary.json
    missing: dict[str, str] = field(default_factory=dict)  # run_id -> why it is left out (missing, damaged)
    unsealed: list[str] = field(default_factory=list)  # runs reported without a seal to check them against

    @property
    def score(self) -> dict[str, str]:
        """What the runs' fitness is (``name``, ``unit``, ``failure``), from their manifests
        (:func:`~devlearn.campaign.naming.score_of`)."""
        return score_of(self.manifests.values())

    @property
    def words(self) -> Words:
        """How the report names and prints the score (its unit, its failure word)."""
        s = self.score
        return Words(s["unit"], s["failure"])

    @property
    def score_word(self) -> str:
        """The fitness in a word or two: ``"distance"``, ``"minus the reach cost"``, ``"fitness"``."""
        name = self.score["name"]
        return "distance" if name == "distance walked" else name

    @property
    def score_axis(self) -> str:
        """An axis label of the fitness: ``"distance (m)"``, ``"fitness"``."""
        unit = self.score["unit"]
        return f"{self.score_word} ({unit})" if unit else self.score_word

    @property
    def algorithms(self) -> list[str]:
        return list(dict.fromkeys(self.runs["algorithm"]))

    @property
    def cases(self) -> list[str]:
        order = self.record["grid"]["cases"]
        present = set(self.runs["case"])
        return [c for c in order if c in present]

    @property
    def expected_runs(self) -> int:
        return len(self.record.get("runs", []))

    @property
    def curricula(self) -> list[str]:
        """The curriculum labels, in the campaign file's order; [] when the grid has no curriculum axis."""
        if "curriculum" not in self.runs.columns:
            return []
        present = list(dict.fromkeys(self.runs["curriculum"].astype(str)))
        order = curriculum_order(self.record)
        return [c for c in order if c in present] + [c for c in present if c not in order]

    @property
    def objectives(self) -> ObjectiveOptions | None:
        """The grid's objectives when it names several (None: the distance alone, as in the paper)."""
        spec = self.record["grid"].get("objectives") or {}
        if len(spec.get("names") or ()) < 2:
            return None
        return build_options(ObjectiveOptions, spec, owner="the campaign record's objectives")


def load_campaign_data(path: str | Path, *, allow_incomplete: bool = False) -> CampaignData:
    """Load a campaign directory for reporting: only its whole runs, checked against their seals as a
    rerun of the campaign checks them (:meth:`~devlearn.campaign.directory.CampaignDirectory.verify`).

    A run of the grid that is missing, damaged or unfinished is a :class:`DamagedError` naming it:
    a report that silently leaves runs out reads as the campaign's result. ``allow_incomplete``
    reports the whole runs instead and lists the others in ``missing``."""
    p = Path(path)
    if not (p / CAMPAIGN_FILE).exists():
        raise ConfigError("campaign directory", f"{p} holds no {CAMPAIGN_FILE}", "a directory written by devlearn campaign")
    cd = CampaignDirectory(p)
    record = cd.record()
    if not isinstance(record.get("runs"), list):
        raise DamagedError(p / CAMPAIGN_FILE, "has no list of the grid's runs", "restore it from a backup")
    check = cd.verify(record["runs"])
    if check.bad and not allow_incomplete:
        kept = len(check.whole) + len(check.unsealed) + len(check.kept)
        raise DamagedError(p, f"{len(check.bad)} of {len(record['runs'])} runs are missing or damaged: "
                           f"{runs_line(check.bad)}", f"{REPAIR_RUNS}, or pass --allow-incomplete "
                           f"(allow_incomplete=True) to report the {kept} whole runs")
    if check.kept:
        raise ConfigError("campaign directory", f"{p} is a study's kept copy ({KEPT_FILE}): {len(check.kept)} of its runs "
                          "keep their iterations (and runs) tables but not the per-rollout table a report reads; rerun "
                          f"the same devlearn campaign command with --out {p} to regenerate it (checked against "
                          f"{KEPT_FILE}), then report it")
    keep = [r for r in record["runs"] if r not in check.bad]
    runs = load_table(p / "dataset", "runs", keep)
    if runs.empty:
        if check.bad:  # --allow-incomplete, and nothing whole to report: the runs it has are damage
            raise DamagedError(p, f"none of its {len(record['runs'])} runs is whole: {runs_line(check.bad)}",
                               REPAIR_RUNS)
        raise ConfigError("campaign directory", f"{p} holds no complete run yet", "run devlearn campaign first")
    its = load_table(p / "dataset", "iterations", keep)
    evs = load_table(p / "dataset", "evaluations", keep)
    order = record.get("order", {})
    opt_order = order.get("optimizers", list(record["grid"]["optimizers"]))
    sch_order = order.get("schedules", list(record["grid"]["schedules"]))
    case_order = record["grid"]["cases"]
    for df in (runs, its, evs):
        df["algorithm"] = algorithm_labels(df, record)
    key = {
        "optimizer": {k: i for i, k in enumerate(opt_order)},
        "schedule": {k: i for i, k in enumerate(sch_order)},
        "curriculum": {k: i for i, k in enumerate(curriculum_order(record))},
        "variant": {k: i for i, k in enumerate(order.get("variants", list(record["grid"].get("variants") or {})))},
        "case": {k: i for i, k in enumerate(case_order)},
    }

    def in_order(df: pd.DataFrame) -> pd.DataFrame:
        cols = [c for c in ("optimizer", "schedule", "curriculum", "variant", "case", "seed", "iteration", "evaluation")
                if c in df.columns]
        return df.sort_values(cols, key=lambda s: s.map(key[s.name]) if s.name in key else s,
                              kind="stable").reset_index(drop=True)

    runs, its, evs = in_order(runs), in_order(its), in_order(evs)
    manifests, summaries = {}, {}
    for run_id in runs["run_id"]:
        rd = RunDirectory(p / "runs" / run_id)
        manifests[run_id], summaries[run_id] = rd.manifest(), rd.summary()
    return CampaignData(p, record, runs, its, evs, manifests, summaries, dict(check.bad), list(check.unsealed))


def final_best(runs: pd.DataFrame) -> np.ndarray:
    """Final best distance per run; a run that never had a rollout that stayed up is ``-inf``
    (below every run that had one, whatever its distance: walking backwards beats always falling)."""
    return runs["best_fitness"].fillna(-np.inf).to_numpy(dtype=float)


__all__ = ["CampaignData", "final_best", "load_campaign_data", "runs_line", "REPAIR_RUNS"]
