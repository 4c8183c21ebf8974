"""Each deviation of the arm study's earlier set-up from the 2017 code, as a measured effect on rho.

Reads ``benchmarks/arm_pdff.py``'s ``runs.csv`` of the 2017 profile (the baseline) and of each
ablation folder (the same profile with one choice undone, the same seeds and targets), and writes
per ablation: the median per-run rho with its bootstrap 95 % CI and the share of runs with rho > 0
(as ``arm_pdff.py``), the papers' rho of its ``cells.csv``, and the effect: the ablation's median
rho minus the baseline's, with a bootstrap 95 % CI (both sides resampled, 10,000 times). The runs
pair up by (seed, target): the same seed draws the same samples until the choice makes a run
differ, and where the choice never binds (a bound never reached) the two runs are the same run.
``changed`` is the share of pairs whose final cost differs; ``wilcoxon_p`` the two-sided signed-rank
p of the paired rho differences (pairs with a NaN rho, a tie, left out).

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
    b = base["rho"].to_numpy(dtype=float)
    b, finite = b[np.isfinite(b)], r[np.isfinite(r)]
    boot = (np.median(rng.choice(finite, (10_000, len(finite))), axis=1)
            - np.median(rng.choice(b, (10_000, len(b))), axis=1)) if len(finite) > 1 and len(b) > 1 else np.full(2, np.nan)
    pair = base[KEY + ["rho", "final_best_cost"]].merge(abl[KEY + ["rho", "final_best_cost"]], on=KEY,
                                                          suffixes=("_base", "_abl"))
    changed = float(np.mean(pair["final_best_cost_abl"] != pair["final_best_cost_base"])) if len(pair) else math.nan
    d = (pair["rho_abl"] - pair["rho_base"]).to_numpy(dtype=float)
    d = d[np.isfinite(d)]
    p = float(sps.wilcoxon(d).pvalue) if len(d) >= 5 and np.any(d) else math.nan
    return {"ablation": name, "arm": ",".join(dict.fromkeys(abl["arm"].astype(str))), "runs": len(abl),
            "median_rho": float(np.nanmedian(r)), "ci_low": lo, "ci_high": hi,
            "share_rho_pos": float(np.mean(finite > 0)) if len(finite) else math.nan,
            "papers_rho": float(cells["papers_rho"].iloc[0]) if cells is not None else math.nan,
            "papers_peaks": str(cells["papers_peaks"].iloc[0]) if cells is not None else "",
            "effect": float(np.median(finite) - np.median(b)) if len(finite) and len(b) else math.nan,
            "effect_low": float(np.nanquantile(boot, 0.025)), "effect_high": float(np.nanquantile(boot, 0.975)),
            "pairs": len(pair), "changed": changed, "wilcoxon_p": p,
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
                   f"papers {r['papers_rho']:+.2f} effect {r['effect']:+.2f} [{r['effect_low']:+.2f}, "
                   f"{r['effect_high']:+.2f}] paired p {r['wilcoxon_p']:.2g} ({r['pairs']} pairs, {r['changed']:.0%} changed)")
    report.save(str(out / "report.txt") if out is not None else None)


if __name__ == "__main__":
    main()
