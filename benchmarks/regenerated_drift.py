"""How far a study regenerated on another machine is from its kept runs, run by run.

Records are exact under one devlearn and one MuJoCo on one CPU model (docs/faults.md). A kept
study regenerated at its own commit and versions on another CPU model differs in the last digits,
and a chaotic rollout can grow them into another run. This script reads each run's per-iteration
table in the kept copy and in the regenerated campaign and says which of the two it is:

* **the kept run, to rounding**: the same iterations, the same evaluations and the same fall
  share at every iteration (no rollout's status flipped), and every other number (psi, the
  iteration's and the run's best distance) within ``--rtol`` relative (default 1e-9) of the kept
  one; its best point is then the kept run's best point to the same rounding, and re-evaluating
  it measures the kept gait;
* **another run**: the first iteration at which a count or a status differs, or a number moves by
  more than ``--rtol``; the page reading its re-evaluation must say so.

    python benchmarks/regenerated_drift.py KEPT_CAMPAIGN REGENERATED_CAMPAIGN [--rtol 1e-9] [--out CSV]

Both arguments are campaign directories (``dataset/iterations`` under each); runs that the
regenerated campaign has not finished yet are listed as such.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

if __package__ in (None, ""):  # run as a file (python benchmarks/X.py): the checkout on the path, as python -m gives
    sys.path[0] = str(Path(__file__).resolve().parents[1])

from benchmarks._report import print_and_save_table

EXACT = ("iteration", "evaluations", "fall_rate", "n_released")  # counts and statuses: equal or another run
CLOSE = ("psi", "psi_next", "best_fitness", "global_best_fitness")  # numbers: equal to rounding


def _tables(campaign: Path) -> dict[str, pd.DataFrame]:
    root = campaign / "dataset" / "iterations"
    if not root.is_dir():
        raise SystemExit(f"{campaign}: no dataset/iterations: give a campaign directory")
    out = {}
    for f in sorted(root.rglob("*.parquet")):
        df = pd.read_parquet(f)
        for run_id, rows in df.groupby("run_id", sort=True):
            out[str(run_id)] = rows.sort_values("iteration").reset_index(drop=True)
    return out


def _relative(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """|a - b| / max(|a|, |b|, 1e-300), 0 where both are equal (NaN included)."""
    a, b = a.astype(float), b.astype(float)
    same = (a == b) | (np.isnan(a) & np.isnan(b))
    scale = np.maximum(np.maximum(np.abs(a), np.abs(b)), 1e-300)
    return np.where(same, 0.0, np.abs(a - b) / scale)


def compare(kept: pd.DataFrame, regenerated: pd.DataFrame, rtol: float) -> dict:
    """The verdict of one run (module docstring) and the largest relative difference of its numbers."""
    n = min(len(kept), len(regenerated))
    first = None if len(kept) == len(regenerated) else n
    worst = 0.0
    for col in EXACT:
        if col in kept and col in regenerated:
            a, b = kept[col].to_numpy()[:n], regenerated[col].to_numpy()[:n]
            bad = np.flatnonzero(~((a == b) | (pd.isna(a) & pd.isna(b))))
            if bad.size:
                first = int(bad[0]) if first is None else min(first, int(bad[0]))
    for col in CLOSE:
        if col in kept and col in regenerated:
            rel = _relative(kept[col].to_numpy()[:n], regenerated[col].to_numpy()[:n])
            worst = max(worst, float(rel.max(initial=0.0)))
            bad = np.flatnonzero(rel > rtol)
            if bad.size:
                first = int(bad[0]) if first is None else min(first, int(bad[0]))
    it = None if first is None else int(kept["iteration"].to_numpy()[min(first, len(kept) - 1)])
    return {"verdict": "kept run, to rounding" if first is None else "another run",
            "first_iteration_apart": it, "max_relative_difference": worst,
            "kept_final_best": float(kept["global_best_fitness"].iloc[-1]),
            "regenerated_final_best": float(regenerated["global_best_fitness"].iloc[-1])}


def main(argv: list[str] | None = None) -> pd.DataFrame:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("kept", type=Path)
    ap.add_argument("regenerated", type=Path)
    ap.add_argument("--rtol", type=float, default=1e-9)
    ap.add_argument("--out", type=Path)
    args = ap.parse_args(argv)
    kept, regen = _tables(args.kept), _tables(args.regenerated)
    rows = []
    for run_id, k in kept.items():
        r = regen.get(run_id)
        if r is None:  # a run's tables join the dataset when it finishes
            rows.append({"run_id": run_id, "verdict": "not regenerated yet"})
            continue
        rows.append({"run_id": run_id, **compare(k, r, args.rtol)})
    table = pd.DataFrame(rows)
    print_and_save_table(table, args.out)
    counts = table["verdict"].value_counts()
    print("; ".join(f"{v}: {c}" for v, c in counts.items()))
    return table


if __name__ == "__main__":
    main()
