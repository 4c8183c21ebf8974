"""Each deviation of the arm study's earlier set-up from the 2017 code, as a measured effect on rho.

Reads ``benchmarks/arm_pdff.py``'s ``runs.csv`` of the 2017 profile (the baseline) and of each
ablation folder (the same profile with one choice undone, the same seeds and targets), and writes
per ablation: the median per-run rho with its bootstrap 95 % CI and the share of runs with rho > 0
(as ``arm_pdff.py``), the papers' rho of its ``cells.csv``, and the paired effect: the median over
(seed, target) of rho(ablation) - rho(baseline) with its bootstrap 95 % CI (the runs pair up: the
same seed and target draw the same first samples until the choice makes them differ) and the
two-sided Wilcoxon signed-rank p of the paired differences. Runs whose rho is NaN (a tie) on either
side leave their pair out.

    python benchmarks/arm_pdff_ablations.py benchmarks/results/arm_pdff/p2017 \\
        benchmarks/results/arm_pdff/p2017_ablations --optimizer pi2 --arm human6 \\
        --out benchmarks/results/arm_pdff/p2017_ablations
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats as sps

if __package__ in (None, ""):  # run as a file (python benchmarks/X.py): the checkout on the path, as python -m gives
    sys.path[0] = str(Path(__file__).resolve().parents[1])

from benchmarks._report import Report, print_and_save_table
from benchmarks.arm_pdff import bootstrap_median_ci

KEY = ["seed", "target_x", "target_y"]


def ablation_row(name: str, base: pd.DataFrame, abl: pd.DataFrame, cells: pd.DataFrame | None,
                 rng: np.random.Generator) -> dict:
    """One ablation against the baseline (module docstring); ``cells``: the ablation's cells.csv row(s)."""
    r = abl["rho"].to_numpy(dtype=float)
    lo, hi = bootstrap_median_ci(r, rng)
    pair = base[KEY + ["rho"]].merge(abl[KEY + ["rho"]], on=KEY, suffixes=("_base", "_abl"))
    d = (pair["rho_abl"] - pair["rho_base"]).to_numpy(dtype=float)
    d = d[np.isfinite(d)]
    dlo, dhi = bootstrap_median_ci(d, rng)
    p = float(sps.wilcoxon(d).pvalue) if len(d) >= 5 and np.any(d) else math.nan
    finite = r[np.isfinite(r)]
    return {"ablation": name, "arm": ",".join(dict.fromkeys(abl["arm"].astype(str))), "runs": len(abl),
            "median_rho": float(np.nanmedian(r)), "ci_low": lo, "ci_high": hi,
            "share_rho_pos": float(np.mean(finite > 0)) if len(finite) else math.nan,
            "papers_rho": float(cells["papers_rho"].iloc[0]) if cells is not None else math.nan,
            "papers_peaks": str(cells["papers_peaks"].iloc[0]) if cells is not None else "",
            "pairs": len(d), "median_effect": float(np.median(d)) if len(d) else math.nan,
            "effect_low": dlo, "effect_high": dhi, "wilcoxon_p": p,
            "median_final_cost": float(abl["final_best_cost"].median())}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("baseline", help="arm_pdff.py's folder of the 2017 profile")
    ap.add_argument("ablations", help="a folder of ablation folders, each an arm_pdff.py output")
    ap.add_argument("--optimizer", default="pi2")
    ap.add_argument("--arm", default="human6", help="the baseline's arm (an ablation may run another)")
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    report = Report("arm_pdff_ablations.py")
    rng = np.random.default_rng(0)

    def runs(folder: Path, arm: str | None) -> pd.DataFrame:
        r = pd.read_csv(folder / "runs.csv")
        r = r[r["optimizer"] == args.optimizer]
        return r[r["arm"] == arm] if arm is not None else r

    def cells(folder: Path, arm: str | None) -> pd.DataFrame:
        c = pd.read_csv(folder / "cells.csv")
        c = c[c["optimizer"] == args.optimizer]
        return c[c["arm"] == arm] if arm is not None else c

    base_dir = Path(args.baseline)
    base = runs(base_dir, args.arm)
    rows = [ablation_row("(the 2017 profile)", base, base, cells(base_dir, args.arm), rng)]
    for folder in sorted(p for p in Path(args.ablations).iterdir() if (p / "runs.csv").exists()):
        abl = runs(folder, None)
        rows.append(ablation_row(folder.name, base, abl, cells(folder, None), rng))
    table = pd.DataFrame(rows)
    out = Path(args.out) if args.out else None
    print_and_save_table(table, out / "ablations.csv" if out is not None else None)
    for _, r in table.iterrows():
        report.say(f"{r['ablation']:22s} rho {r['median_rho']:+.2f} [{r['ci_low']:+.2f}, {r['ci_high']:+.2f}] "
                   f"papers {r['papers_rho']:+.2f} effect {r['median_effect']:+.2f} [{r['effect_low']:+.2f}, "
                   f"{r['effect_high']:+.2f}] p {r['wilcoxon_p']:.2g} ({r['pairs']} pairs)")
    report.save(str(out / "report.txt") if out is not None else None)


if __name__ == "__main__":
    main()
