"""How a campaign's runs are named when they are read: what is compared (the algorithm labels), what
their fitness is (the score), and the one line that names runs left out.

The report and the exports read a campaign with these, so that a run is called the same in a
report's figure, an IOHprofiler file and a COCO page. Pandas only: no plotting library is imported.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import pandas as pd

REPAIR_RUNS = "rerun the same devlearn campaign command to repair them"
SHOWN = 3  # runs named in the one line of a refusal or warning (the report lists them all)
WALK = {"name": "distance", "unit": "m", "failure": "fell"}  # a walk's score, named before manifests said it


def runs_line(runs: Mapping[str, str]) -> str:
    """``a (why), b (why), c (why) and 4 more``: the runs a refusal or warning names."""
    shown = ", ".join(f"{r} ({why})" for r, why in list(runs.items())[:SHOWN])
    return shown + (f" and {len(runs) - SHOWN} more" if len(runs) > SHOWN else "")


def score_of(manifests: Iterable[Mapping], oracle: str | None = None) -> dict[str, str]:
    """What the runs' fitness is (``name``, ``unit``, ``failure``), from the first manifest that says
    it. Runs recorded before manifests said it are a walk's when their oracle is a MuJoCo walker
    (``acroban``, ``mjcf``) or when there is no manifest at all (a kept campaign of those versions:
    every one was a walk), else an unnamed fitness; ``oracle`` is the grid's, for a campaign kept
    without its run directories."""
    manifests = list(manifests)
    for m in manifests:
        score = m.get("resolved_options", {}).get("score")
        if score:
            return {"name": str(score.get("name", "fitness")), "unit": str(score.get("unit", "")),
                    "failure": str(score.get("failure", "failed"))}
    oracles = {m.get("config", {}).get("oracle") for m in manifests} | ({oracle} if oracle else set())
    walk = bool(oracles & {"acroban", "mjcf"}) or not manifests
    return dict(WALK) if walk else {"name": "fitness", "unit": "", "failure": "failed"}


def curriculum_order(record: Mapping) -> list[str]:
    """The curriculum labels in the campaign file's order (campaign.json's objects have sorted keys:
    its ``order``, or else its run list, which is in grid order)."""
    order = record.get("order", {}).get("curricula")
    if order is None:
        labels = list(record["grid"].get("curricula") or {})
        order = []
        for run_id in record.get("runs", []):
            order += [c for c in labels if f"__{c}__" in run_id and c not in order]
    return list(order)


def algorithm_labels(df: pd.DataFrame, record: Mapping) -> pd.Series:
    """What is compared, one label per row of ``df``: the optimizer, with the schedule when the grid
    has several, the curriculum when it has a curriculum axis (its runs are different tasks, never
    pooled) and the variant when it has a variant axis (other oracle options: other records, never
    pooled). ``record`` is the campaign's ``campaign.json``."""
    grid = record["grid"]
    label = df["optimizer"].astype(str)
    if len(grid["schedules"]) != 1:
        label = label + "/" + df["schedule"].astype(str)
    if "curricula" in grid and "curriculum" in df.columns:
        label = label + "/" + df["curriculum"].astype(str)
    if "variants" in grid and "variant" in df.columns:
        label = label + "/" + df["variant"].astype(str)
    return label


__all__ = ["REPAIR_RUNS", "SHOWN", "algorithm_labels", "curriculum_order", "runs_line", "score_of"]
