"""Parts (b) and (c) of the arm study from a ``devlearn report`` of ``benchmarks/arm_cases.toml``.

The report already tests every pair of cases per optimizer (two-sided Mann-Whitney U, Holm's
correction within the optimizer's family, Vargha-Delaney A12); this script only reads its tables
(``tables/summary.csv``, ``tables/tests.csv``) and writes, per optimizer and case:

* the median final cost (minus the report's final best fitness) with its bootstrap 95 % CI;
* the share of rollouts that left their range (the arm's failure), mean over runs;
* against ``none``: A12 = P(the case's final cost < none's), the Holm-corrected p, and the verdict
  ("helps", "hurts" or "no difference" at ``--alpha``).

With ``--campaign DIR``, each cell also gets ``median_rho``: the median over runs of Spearman's rho
between a joint's rank from the shoulder and the update at which its recorded exploration share
peaks (``benchmarks/arm_pdff.py``'s statistic, on the shares the runs recorded): whether the
optimizer freed proximo-distally in that cell, on its own under ``none``, or as the schedule did.

Part (c) is the rows of the optimizers that free on their own under ``none`` (PI-BB from the
papers' small start, part (a)): whether an imposed schedule still helps them.

With ``--campaign DIR`` it also keeps what the study commits of the campaign within its 5 MB: the
per-iteration table of every run in one Parquet file (``iterations.parquet``; 400 files of a few
KB each would take more room than their rows), each joint's exploration share to 4 decimals and not
its magnitude (both are in the regenerated dataset), and ``dataset.sha256``, the checksum of every file
of the campaign's dataset, so that a rerun can be checked without committing it.

    python benchmarks/arm_cases_table.py out/arm-cases/report --campaign out/arm-cases \
        --out benchmarks/results/arm_pdff/cases

With ``--declared FILE``, it also runs the tests another campaign file declares (its
``[analysis]`` comparisons: the report's own code, :func:`devlearn.report.declared.run_tests`) on
this campaign's runs, read from ``--iterations`` (a kept ``iterations.parquet``) or the campaign's
dataset: ``declared_tests.csv`` and ``declared.md``. They are labelled exploratory: declared after
this campaign's runs were seen.

    python benchmarks/arm_cases_table.py benchmarks/results/arm_pdff/cases/report \
        --iterations benchmarks/results/arm_pdff/cases/iterations.parquet \
        --declared benchmarks/arm_cases_2017.toml --out benchmarks/results/arm_pdff/cases
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd

if __package__ in (None, ""):  # run as a file (python benchmarks/X.py): the checkout on the path, as python -m gives
    sys.path[0] = str(Path(__file__).resolve().parents[1])

from benchmarks._report import Report, print_and_save_table
from benchmarks.arm_pdff import rho_of_peaks, run_statistics
from devlearn.campaign.dataset import load_table
from devlearn.campaign.measures import measure_table
from devlearn.campaign.spec import AXES, load_campaign
from devlearn.report.declared import run_tests
from devlearn.report.inference import min_detectable_a12
from devlearn.rundir import sha256_file

BASELINE = "none"
COST_METRIC = "final best distance"  # the report's label of the final best fitness, whatever the task


def verdict(a12: float, p_holm: float, alpha: float, mde: float = math.nan) -> str:
    """"helps" when the case's cost is significantly lower than none's, "hurts" when higher, else
    "not detected" with the smallest A12 the test had 80 % power for (``mde``): a test that sees
    nothing is not "no difference"."""
    if not p_holm < alpha:
        if math.isnan(mde):
            return "not detected"
        return f"not detected (80 % power only from A12 >= {math.ceil(mde * 100 - 1e-9) / 100:.2f} or <= " \
               f"{math.floor((1 - mde) * 100 + 1e-9) / 100:.2f})"
    return "helps" if a12 > 0.5 else "hurts"


def case_table(summary: pd.DataFrame, tests: pd.DataFrame, alpha: float) -> pd.DataFrame:
    """One row per optimizer x case (module docstring)."""
    best = tests[tests["metric"] == COST_METRIC]
    rows = []
    algorithms, cases = list(dict.fromkeys(summary["algorithm"])), list(dict.fromkeys(summary["case"]))
    for alg, case in ((a, c) for a in algorithms for c in cases):  # optimizer-major, cases in the grid's order
        s = summary[(summary["algorithm"] == alg) & (summary["case"] == case)]
        if s.empty:
            continue
        r = s.iloc[0]
        row = {"optimizer": alg, "case": case, "runs": int(r["runs"]), "median_cost": -float(r["best_median"]),
               "cost_ci_low": -float(r["best_high"]), "cost_ci_high": -float(r["best_low"]),
               "failure_share": float(r["fall_rate_mean"]), "psi_final": float(r["psi_median"])}
        if case != BASELINE:
            t = best[(best["family"] == f"{alg}: cases") & (best["A"] == case) & (best["B"] == BASELINE)]
            flip = t.empty
            if flip:  # the pair was tested the other way round
                t = best[(best["family"] == f"{alg}: cases") & (best["A"] == BASELINE) & (best["B"] == case)]
            if not t.empty:
                a12 = float(t["A12"].iloc[0])
                a12 = 1.0 - a12 if flip else a12  # P(case's fitness > none's) = P(case's cost < none's)
                p = float(t["p_holm"].iloc[0])
                family = int(((best["family"] == f"{alg}: cases")).sum())  # Holm's family: the optimizer's pairs
                base = summary[(summary["algorithm"] == alg) & (summary["case"] == BASELINE)]
                n_none = int(base["runs"].iloc[0]) if not base.empty else int(r["runs"])
                mde = min_detectable_a12(int(r["runs"]), n_none, rng=np.random.default_rng(0), alpha=alpha,
                                         family_size=max(1, family))
                row.update({"A12_vs_none": a12, "p_holm_vs_none": p, "vs_none": verdict(a12, p, alpha, mde)})
        rows.append(row)
    return pd.DataFrame(rows)


def markdown(table: pd.DataFrame) -> str:
    """The table as the results page shows it."""
    rho = "median_rho" in table.columns
    lines = ["| optimizer | case | median final cost [95 % CI] | failures | A12 vs none | Holm p vs none | against none |"
             + (" PDFF rho (runs > 0) |" if rho else ""), "|---|---|---|---|---|---|---|" + ("---|" if rho else "")]
    for _, r in table.iterrows():
        vs = ("" if r["case"] == BASELINE or pd.isna(r.get("A12_vs_none"))
              else f"{r['A12_vs_none']:.2f} | {r['p_holm_vs_none']:.2g} | {r['vs_none']}")
        vs = vs or "- | - | (baseline)"
        lines.append(f"| {r['optimizer']} | {r['case']} | {r['median_cost']:.4g} [{r['cost_ci_low']:.3g}, "
                     f"{r['cost_ci_high']:.3g}] | {r['failure_share']:.1%} | {vs} |"
                     + ((f" {r['median_rho']:+.2f} ({r['runs_rho_positive']:.0%}{_tied(r)}) |"
                         if pd.notna(r["median_rho"]) else " - |") if rho else ""))
    return "\n".join(lines) + "\n"


def _tied(r: pd.Series) -> str:
    """", n joints tied" where a cell's runs left a median n joints without a peak."""
    n = r.get("median_tied_joints", 0)
    return f", {n:g} joints tied" if pd.notna(n) and n > 0 else ""


def _recorded(v: object) -> bool:
    """Whether an iteration's ``exploration_share`` holds values (a run without any reads as NaN)."""
    return isinstance(v, (list, tuple, np.ndarray)) and len(v) > 0


def rho_of_peaked(peak: np.ndarray) -> float:
    """Spearman's rho of (rank from the shoulder, peak update) over the joints whose peak is not a
    tie (-1: a joint the schedule kept frozen ties at share 0 at every update); NaN below 3 such
    joints."""
    ranks = np.flatnonzero(peak >= 0)
    if len(ranks) < 3:
        return math.nan
    return rho_of_peaks(peak[ranks][np.argsort(ranks)]) if np.any(peak[ranks] != peak[ranks][0]) else math.nan


def pdff_rho(iterations: pd.DataFrame, smooth: int = 9) -> pd.DataFrame:
    """(optimizer, case, median_rho, runs_rho_positive, median_tied_joints) from the recorded
    shares (module docstring): the rho over each run's joints with a peak, and how many had none (a
    tie, :func:`benchmarks.arm_pdff.peaks`: a frozen joint's share is 0 throughout); cells without
    recorded exploration are left out."""
    if "exploration_share" not in iterations.columns:
        return pd.DataFrame(columns=["optimizer", "case", "median_rho", "runs_rho_positive", "median_tied_joints"])
    rows = []
    recorded = iterations[iterations["exploration_share"].map(_recorded)]
    for (opt, case), cell in recorded.groupby(["optimizer", "case"], sort=False):
        rhos, tied = [], []
        for _, run in cell.groupby("run_id"):
            shares = np.vstack(run.sort_values("iteration")["exploration_share"].to_numpy()).astype(float)
            peak = run_statistics(shares, smooth)[0]
            rhos.append(rho_of_peaked(peak))
            tied.append(int(np.sum(peak < 0)))
        r = np.array(rhos)
        rows.append({"optimizer": opt, "case": case,
                     "median_rho": float(np.nanmedian(r)) if np.isfinite(r).any() else math.nan,
                     "runs_rho_positive": float(np.mean(r[np.isfinite(r)] > 0)) if np.isfinite(r).any() else math.nan,
                     "median_tied_joints": float(np.median(tied))})
    return pd.DataFrame(rows)


def declared_on(iterations: pd.DataFrame, campaign_file: Path, rng: np.random.Generator) -> pd.DataFrame:
    """The tests ``campaign_file`` declares, run on the runs of ``iterations`` (module docstring)."""
    analysis = load_campaign(campaign_file).analysis
    if analysis is None:
        raise SystemExit(f"{campaign_file} declares no [analysis]")
    runs = iterations.groupby("run_id", sort=False)[["optimizer", "case", "seed"]].first().reset_index()
    frame = runs.merge(measure_table(list(analysis.measures), iterations), on="run_id")
    labels = {ax: list(dict.fromkeys(frame[ax])) if ax in ("optimizer", "case") else [] for ax in AXES}
    return run_tests(analysis.comparisons, frame, labels, rng, analysis.alpha, analysis.power,
                     "exploratory (declared after these runs were seen)", 2000)


def declared_markdown(tests: pd.DataFrame) -> str:
    """The declared tests as the results page shows them: the medians are fitness (minus the cost)
    or iterations, as the measure reads."""
    lines = ["| family | measure | case | median case / none | A12 [95 % CI] | Holm p | verdict |",
             "|---|---|---|---|---|---|---|"]
    for _, r in tests.sort_values(["family", "A"], kind="stable").iterrows():
        lines.append(f"| {r['family']} | {r['metric']} | {r['A']} | {r['median_A']:.4g} / {r['median_B']:.4g} | "
                     f"{r['a12']:.2f} [{r['a12_low']:.2f}, {r['a12_high']:.2f}] | {r['p_holm']:.2g} | {r['verdict']} |")
    return "\n".join(lines) + "\n"


def keep_campaign(campaign: Path, out: Path) -> None:
    """``out/iterations.parquet`` and ``out/dataset.sha256`` (module docstring)."""
    its = load_table(campaign / "dataset", "iterations").drop(columns=["exploration_magnitude"], errors="ignore")
    if "exploration_share" in its.columns:  # 4 decimals of a share: what a figure can show, at a third of the bytes
        its["exploration_share"] = its["exploration_share"].map(
            lambda v: np.round(np.asarray(v, dtype=np.float32), 4) if _recorded(v) else None)
    its.to_parquet(out / "iterations.parquet", index=False, compression="zstd")
    root = campaign / "dataset"
    files = sorted(f for f in root.rglob("*.parquet") if not f.name.startswith("."))
    (out / "dataset.sha256").write_text("".join(f"{sha256_file(f)}  {f.relative_to(root)}\n" for f in files))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("report", help="a devlearn report directory of an arm_cases.toml campaign")
    ap.add_argument("--alpha", type=float, default=0.05)
    ap.add_argument("--campaign", default=None, help="the campaign directory: keep its iterations and checksums")
    ap.add_argument("--out", default=None, help="a folder for cases.csv and cases.md")
    ap.add_argument("--declared", default=None, help="a campaign file whose [analysis] to run on these runs")
    ap.add_argument("--iterations", default=None, help="a kept iterations.parquet (instead of --campaign's dataset)")
    args = ap.parse_args(argv)
    report = Report("arm_cases_table.py")
    tables = Path(args.report) / "tables"
    table = case_table(pd.read_csv(tables / "summary.csv"), pd.read_csv(tables / "tests.csv"), args.alpha)
    if args.campaign or args.iterations:  # the kept parquet holds the shares to 4 decimals: ties more often
        rho = pdff_rho(pd.read_parquet(args.iterations) if args.iterations
                       else load_table(Path(args.campaign) / "dataset", "iterations"))
        rho["optimizer"] = rho["optimizer"].str.replace(":", "-")  # the report's label of ng:<Name>
        table = table.merge(rho, on=["optimizer", "case"], how="left")
    out = Path(args.out) if args.out else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        (out / "cases.md").write_text(markdown(table))
        if args.campaign:
            keep_campaign(Path(args.campaign), out)
    print_and_save_table(table, out / "cases.csv" if out is not None else None)
    report.say(markdown(table))
    if args.declared:
        its = (pd.read_parquet(args.iterations) if args.iterations
               else load_table(Path(args.campaign) / "dataset", "iterations"))
        tests = declared_on(its, Path(args.declared), np.random.default_rng(0))
        if out is not None:
            tests.to_csv(out / "declared_tests.csv", index=False, float_format="%.6g")
            (out / "declared.md").write_text(declared_markdown(tests))
        report.say(declared_markdown(tests))
    report.save(str(out / "report.txt") if out is not None else None)


if __name__ == "__main__":
    main()
