"""The paper's Fig. 7 numbers from a campaign directory, and each case's best gait checked as walking.

For a campaign of ``benchmarks/paper_fig7.toml`` (any profile), or any campaign of the hill-climber
over maturation cases (``benchmarks/case1_above_threshold.toml``: a case given by its formula), per
maturation case:

* the final best distance over seeds (median, min, max), the share of all rollouts that fell,
  the final psi (median), and the iterations each run took to reach 10 cm and 30 cm (median over
  the runs that did; "-" when none did), next to what the paper reports (V-B);
* the best gait of the case (the best run's ``best.json``) re-evaluated on its oracle: status,
  distance, the trolley's support (mean share of the weight on the handle), the CoM height at the
  end, the sideways drift, and a strip of frames rendered to ``OUT/gait_<case>.png``.

    python benchmarks/fig7_table.py CAMPAIGN_DIR --out benchmarks/results/fig7_paper_acroban [--frames 8]

Rendering needs an offscreen OpenGL (``MUJOCO_GL=egl``, set here when unset).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

if __package__ in (None, ""):  # run as a file (python benchmarks/X.py): the checkout on the path, as python -m gives
    sys.path[0] = str(Path(__file__).resolve().parents[1])

from benchmarks._gaits import GAIT_HEADER, GAIT_RULE, best_run, check_gait, gait_row
from devlearn.campaign.dataset import load_table

# What the paper says of each case (V-B, Fig. 7), in the table's columns.
PAPER = {
    "case1": ("about 0.30 m", "5 %", "4", "-", "about 300"),
    "case2": ("never walked", "about 80 %", "-", "-", "-"),
    "case3": ("walked only early", "-", "1, then stopped", "-", "-"),
    "case4": ("walked only early", "-", "1, then stopped", "-", "-"),
    "none": ("(not run)", "", "", "", ""),
}


def reached(its: pd.DataFrame, target: float) -> list[int]:
    """Per run: the first iteration whose best reached ``target`` (runs that never did are left out)."""
    out = []
    for _, g in its.groupby("run_id"):
        hit = g.loc[g["best_fitness"] >= target, "iteration"]
        if len(hit):
            out.append(int(hit.min()))
    return out


def hits(first: list[int], runs: int) -> str:
    """The median first iteration over the runs that reached a target, and how many did."""
    return f"{int(np.median(first))} ({len(first)}/{runs})" if first else f"- (0/{runs})"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("campaign")
    ap.add_argument("--out", required=True)
    ap.add_argument("--frames", type=int, default=8)
    args = ap.parse_args()
    root = Path(args.campaign)
    data = root / "dataset"
    if not (data / "runs").is_dir():
        sys.exit(f"fig7_table.py: {root} has no dataset/runs (run the campaign first)")
    runs = pd.read_parquet(data / "runs")
    its = load_table(data, "iterations")  # an older campaign's columns in the current names
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    found = set(runs["case"].astype(str))  # the paper's cases in its order, then any other (a formula) by name
    cases = [c for c in PAPER if c in found] + sorted(found - set(PAPER))
    print("| case | runs | final best (m): median [min, max] | paper | fall rate | paper | final psi (median) | paper "
          "| iterations to 10 cm | iterations to 30 cm | paper (30 cm) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for case in cases:
        r = runs[runs["case"].astype(str) == case]
        i = its[its["run_id"].isin(r["run_id"])]
        best = r["best_fitness"].to_numpy(dtype=float)
        stood = best[np.isfinite(best)]
        best_txt = (f"{np.median(stood):.3f} [{stood.min():.3f}, {stood.max():.3f}]" if len(stood) == len(best)
                    else f"{len(best) - len(stood)} of {len(best)} never stood") if len(stood) else "none stood"
        fall = float(np.average(r["fall_rate"], weights=r["evaluations"]))  # of all its rollouts: runs' shares
        t10, t30 = reached(i, 0.10), reached(i, 0.30)
        p = PAPER.get(case, ("",) * 5)
        print(f"| {case} | {len(r)} | {best_txt} | {p[0]} | {fall:.1%} | {p[1]} | {np.median(r['psi_final']):.2f} | "
              f"{p[2]} | {hits(t10, len(r))} | {hits(t30, len(r))} | {p[4]} |")

    print()
    print(GAIT_HEADER.format(label="case"))
    print(GAIT_RULE)
    for case in cases:
        run_id = best_run(runs[runs["case"].astype(str) == case])
        g = None if run_id is None else check_gait(root, run_id, out / f"gait_{case}.png", args.frames)
        print(gait_row(case, g))


if __name__ == "__main__":
    main()
