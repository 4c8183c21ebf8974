"""Every optimizer under every maturation case (``benchmarks/compare_optimizers.toml``): tables, tests,
the answers they give, and each optimizer's and each case's best gait checked as walking.

For a campaign directory of ``compare_optimizers.toml`` (any profile; complete runs only):

* per case, one table over optimizers: the final best distance (median over seeds with a 95 %
  percentile-bootstrap CI, min and max; a run whose rollouts all fell counts as ``-inf``, below
  every run that had one stand), the share of rollouts that fell, the final psi (median), and the
  rollouts to the first standing rollout that reached 10 cm and 30 cm (median over the runs that did);
* falls: the share pooled over all the runs' rollouts, with a Wilson 95 % interval, and the per-run
  range. The Wilson interval treats the rollouts as independent; rollouts of one run are not (they
  share its search state), so it is an interval on the pooled share, narrower than one over seeds;
  the per-run min-max beside it shows the spread between seeds;
* tests (``tests.csv``), Mann-Whitney U, exact for these small samples:
  - per optimizer, each maturation case against ``none`` at the same budget, one-sided ("maturation
    better": a larger final best distance; and, as a second family, a smaller per-run fall rate),
    Holm-adjusted over that optimizer's cases;
  - per case, every pair of optimizers, two-sided, Holm-adjusted over the case's pairs, on the
    final best distance and on the fall rate;
  - p from the exact permutation distribution of U, also under ties (see :func:`mwu`; this is where
    the numbers may differ from ``devlearn report``'s, which takes scipy's default);
* the answers (does maturation help each optimizer, which optimizer is best under which case, which
  falls least), read from those numbers with their sample size;
* the best gait of each optimizer (over all its runs and cases) and of each case (over all
  optimizers) re-evaluated on its oracle, as ``fig7_table.py`` does, and rendered to
  ``OUT/gait_<optimizer>.png`` and ``OUT/gait_<case>.png``.

Writes ``OUT/tables.csv``, ``OUT/tests.csv``, ``OUT/gaits.csv``, ``OUT/compare.md`` (a markdown
fragment) and the strips; prints the fragment.

    python benchmarks/compare_table.py CAMPAIGN_DIR --out DIR [--frames 8] [--no-gaits] [--seed 0]
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats as sps

if __package__ in (None, ""):  # run as a file (python benchmarks/X.py): the checkout on the path, as python -m gives
    sys.path[0] = str(Path(__file__).resolve().parents[1])

from benchmarks._gaits import GAIT_HEADER, GAIT_RULE, best_run, check_gait, gait_row
from devlearn.report.analysis import cells
from devlearn.report.data import final_best, load_campaign_data
from devlearn.report.stats import a12, a12_magnitude, bootstrap_median_ci, first_hits, holm

TARGETS = (0.10, 0.30)
BASELINE = "none"
ALPHA = 0.05


def wilson(k: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson score interval of a proportion k/n (NaN for n = 0)."""
    if n == 0:
        return math.nan, math.nan
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return max(0.0, c - h), min(1.0, c + h)


def table(data, rng: np.random.Generator, n_resamples: int) -> pd.DataFrame:
    """One row per (case, optimizer)."""
    evs = data.evaluations
    rows = []
    for case, alg, r in cells(data):
        fb = final_best(r)
        med, lo, hi = (float(v[0]) for v in bootstrap_median_ci(fb, rng, n_resamples=n_resamples))
        e = evs[(evs["algorithm"] == alg) & (evs["case"] == case)]
        fell = int((e["status"] != "ok").sum())
        w_lo, w_hi = wilson(fell, len(e))
        row = {"case": case, "optimizer": alg, "runs": len(r), "seeds": " ".join(str(s) for s in r["seed"]),
               "best_median": med, "best_ci_low": lo, "best_ci_high": hi,
               "best_min": float(fb.min()), "best_max": float(fb.max()),
               "never_stood": int(r["best_fitness"].isna().sum()),
               "rollouts": len(e), "fell": fell, "fall_share": fell / len(e) if len(e) else math.nan,
               "fall_wilson_low": w_lo, "fall_wilson_high": w_hi,
               "fall_run_min": float(r["fall_rate"].min()), "fall_run_median": float(r["fall_rate"].median()),
               "fall_run_max": float(r["fall_rate"].max()),
               "psi_median": float(r["psi_final"].median()), "psi_min": float(r["psi_final"].min()),
               "psi_max": float(r["psi_final"].max()), "budget": float(r["evaluations"].median())}
        h = first_hits(e, TARGETS)
        for t in TARGETS:
            ht = h[h["target"] == t]["rollouts"]
            row[f"reached_{t:g}"] = int(ht.notna().sum())
            row[f"rollouts_to_{t:g}_median"] = float(ht.median()) if ht.notna().any() else math.nan
        rows.append(row)
    return pd.DataFrame(rows)


def mwu(x: np.ndarray, y: np.ndarray, alternative: str) -> tuple[float, float]:
    """(U of x, p) of the Mann-Whitney U test by the permutation distribution of U, which is exact
    here (every split of the pooled sample is enumerated while there are at most 10^6) and stays
    exact with ties -- runs that never stood all tie at ``-inf``, and scipy's default method falls
    back to the normal approximation under ties, which gives p = 0.03 for 3 against 3, below the
    exact minimum 0.05. Fewer than 2 values on a side: NaN."""
    if len(x) < 2 or len(y) < 2:
        return math.nan, math.nan
    if np.all(np.concatenate([x, y]) == x[0]):
        return len(x) * len(y) / 2.0, 1.0  # every value equal: no evidence of a difference
    res = sps.mannwhitneyu(x, y, alternative=alternative,
                           method=sps.PermutationMethod(n_resamples=10**6, rng=np.random.default_rng(0)))
    return float(res.statistic), float(res.pvalue)


def pairwise(samples: dict[str, np.ndarray]) -> pd.DataFrame:
    """Every pair of groups: two-sided :func:`mwu`, Holm over the pairs, A12 and its magnitude
    (the columns of ``devlearn.report.stats.pairwise_tests``, with the exact test under ties)."""
    rows = []
    for a, b in itertools.combinations(samples, 2):
        x, y = np.asarray(samples[a], dtype=float), np.asarray(samples[b], dtype=float)
        u, p = mwu(x, y, "two-sided")
        eff = a12(x, y)
        rows.append({"A": a, "B": b, "n_A": len(x), "n_B": len(y), "median_A": float(np.median(x)),
                     "median_B": float(np.median(y)), "U": u, "p": p, "A12": eff, "effect": a12_magnitude(eff)})
    df = pd.DataFrame(rows, columns=["A", "B", "n_A", "n_B", "median_A", "median_B", "U", "p", "A12", "effect"])
    df["p_holm"] = holm(df["p"].to_numpy()) if len(df) else []
    df["significant"] = df["p_holm"] < ALPHA
    return df


def maturation_tests(data, metric: str) -> pd.DataFrame:
    """Per optimizer: each maturation case against ``none``, one-sided MWU 'maturation better',
    Holm-adjusted over that optimizer's cases. ``metric``: ``best`` (greater is better) or
    ``fall_rate`` (smaller is better)."""
    runs = data.runs
    out = []
    for alg in data.algorithms:
        r0 = runs[(runs["algorithm"] == alg) & (runs["case"] == BASELINE)]
        rows = []
        for case in data.cases:
            if case == BASELINE or r0.empty:
                continue
            r = runs[(runs["algorithm"] == alg) & (runs["case"] == case)]
            if r.empty:
                continue
            x, y = (final_best(r), final_best(r0)) if metric == "best" else \
                (r["fall_rate"].to_numpy(dtype=float), r0["fall_rate"].to_numpy(dtype=float))
            u, p = mwu(x, y, "greater" if metric == "best" else "less")
            eff = a12(x, y)
            rows.append({"family": f"{alg}: cases vs {BASELINE}", "metric": _metric_name(metric), "alternative":
                         f"{case} {'>' if metric == 'best' else '<'} {BASELINE} (one-sided)", "A": case, "B": BASELINE,
                         "n_A": len(x), "n_B": len(y), "median_A": float(np.median(x)), "median_B": float(np.median(y)),
                         "U": u, "p": p, "A12": eff, "effect": a12_magnitude(eff)})
        if rows:
            t = pd.DataFrame(rows)
            t["p_holm"] = holm(t["p"].to_numpy())
            t["significant"] = t["p_holm"] < ALPHA
            out.append(t)
    return pd.concat(out, ignore_index=True) if out else pd.DataFrame()


def _metric_name(metric: str) -> str:
    return "final best distance" if metric == "best" else "fall rate"


def optimizer_tests(data, metric: str) -> pd.DataFrame:
    """Per case: every pair of optimizers, two-sided MWU, Holm over the case's pairs."""
    runs = data.runs
    out = []
    for case in data.cases:
        samples = {}
        for alg in data.algorithms:
            r = runs[(runs["algorithm"] == alg) & (runs["case"] == case)]
            if not r.empty:
                samples[alg] = final_best(r) if metric == "best" else r["fall_rate"].to_numpy(dtype=float)
        if len(samples) < 2:
            continue
        t = pairwise(samples)
        t.insert(0, "alternative", "A != B (two-sided)")
        t.insert(0, "metric", _metric_name(metric))
        t.insert(0, "family", f"{case}: optimizers")
        out.append(t)
    return pd.concat(out, ignore_index=True) if out else pd.DataFrame()


def min_p(n: int, m: int, two_sided: bool) -> float:
    """The smallest p the exact Mann-Whitney U can give with samples of n and m (no ties)."""
    return (2.0 if two_sided else 1.0) / math.comb(n + m, n)


# ---------------------------------------------------------------- formatting


def m(v: float) -> str:
    """A distance in metres; ``-inf`` (no rollout stood) as 'fell'."""
    if isinstance(v, float) and math.isnan(v):
        return "-"
    return "fell" if v == -math.inf else f"{v:.3f}"


def pct(v: float) -> str:
    return "-" if math.isnan(v) else f"{100 * v:.1f} %"


def hits_txt(row: pd.Series, t: float) -> str:
    k, med = row[f"reached_{t:g}"], row[f"rollouts_to_{t:g}_median"]
    return f"{int(med)} ({k}/{row['runs']})" if k else f"never (0/{row['runs']})"


def case_table(tab: pd.DataFrame, case: str) -> list[str]:
    lines = [f"**{case}**", "",
             "| optimizer | runs | final best (m): median [95 % CI] | min, max | fell: pooled share [Wilson 95 %] "
             "| fell per run: min-max | final psi (median) | rollouts to 10 cm (runs) | rollouts to 30 cm (runs) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for _, r in tab[tab["case"] == case].iterrows():
        never = f", {r['never_stood']} never stood" if r["never_stood"] else ""
        lines.append(f"| {r['optimizer']} | {r['runs']} | {m(r['best_median'])} [{m(r['best_ci_low'])}, "
                     f"{m(r['best_ci_high'])}] | {m(r['best_min'])}, {m(r['best_max'])}{never} | {pct(r['fall_share'])} "
                     f"[{pct(r['fall_wilson_low'])}, {pct(r['fall_wilson_high'])}] | {pct(r['fall_run_min'])}-"
                     f"{pct(r['fall_run_max'])} | {r['psi_median']:.2f} | {hits_txt(r, 0.10)} | {hits_txt(r, 0.30)} |")
    return lines + [""]


def answers(data, tab: pd.DataFrame, tests: pd.DataFrame) -> list[str]:
    """The three questions, answered from the numbers (with their sample size)."""
    lo, hi = int(tab["runs"].min()), int(tab["runs"].max())
    lines = ["### Answers, from these runs", "",
             f"Runs per cell: {lo if lo == hi else f'{lo}-{hi}'}. With n = 3 against 3 the exact one-sided "
             f"Mann-Whitney U cannot go below p = {min_p(3, 3, False):.3f} (two-sided {min_p(3, 3, True):.3f}) "
             "before Holm's correction, so no test below can be significant at 5 % after it; the effect size "
             "A12 and the medians carry the reading, and every answer is provisional.", ""]

    lines += ["**Does maturation help each optimizer?** Final best distance, each case against `none` "
              "(one-sided; A12 = P(case > none)):", ""]
    mt = tests[(tests["family"].str.endswith(f"vs {BASELINE}")) & (tests["metric"] == "final best distance")]
    for alg in data.algorithms:
        t = mt[mt["family"] == f"{alg}: cases vs {BASELINE}"]
        if t.empty:
            lines.append(f"- {alg}: no `none` runs (or no gated runs) yet.")
            continue
        better = [r for _, r in t.iterrows() if r["median_A"] > r["median_B"]]
        parts = [f"{r['A']} {m(r['median_A'])} (A12 {r['A12']:.2f}, p_holm {r['p_holm']:.2f})" for _, r in t.iterrows()]
        sig = [r["A"] for _, r in t.iterrows() if r["significant"]]
        verdict = (f"better than none in median under {', '.join(r['A'] for r in better)}" if better
                   else "no case beats none in median")
        lines.append(f"- **{alg}** (none: {m(t['median_B'].iloc[0])}): {verdict}; significant: "
                     f"{', '.join(sig) if sig else 'none'}. {'; '.join(parts)}.")
    lines.append("")

    lines += ["**Which optimizer is best under which case?** Highest median final best distance (ties: the "
              "higher max), and whether a pairwise test separates it from the others:", ""]
    ot = tests[(tests["family"].str.endswith(": optimizers")) & (tests["metric"] == "final best distance")]
    for case in data.cases:
        t = tab[tab["case"] == case]
        if t.empty:
            continue
        top = t.sort_values(["best_median", "best_max"], ascending=False, kind="stable").iloc[0]
        o = ot[(ot["family"] == f"{case}: optimizers") & ((ot["A"] == top["optimizer"]) | (ot["B"] == top["optimizer"]))]
        beaten = [r["B"] if r["A"] == top["optimizer"] else r["A"] for _, r in o.iterrows() if r["significant"]]
        ranking = ", ".join(f"{r['optimizer']} {m(r['best_median'])}" for _, r in
                            t.sort_values(["best_median", "best_max"], ascending=False, kind="stable").iterrows())
        if top["best_median"] == -math.inf:
            lines.append(f"- **{case}**: every optimizer's median run fell in all its rollouts. Order: {ranking}.")
            continue
        lines.append(f"- **{case}**: {top['optimizer']} ({m(top['best_median'])} m, median of {top['runs']}); "
                     f"separated by a test (Holm, 5 %) from: {', '.join(beaten) if beaten else 'no other optimizer'}. "
                     f"Order: {ranking}.")
    lines.append("")

    lines += ["**Which falls least?** Pooled share of rollouts that fell, per case and over all cases:", ""]
    for case in data.cases:
        t = tab[tab["case"] == case]
        if t.empty:
            continue
        low = t.sort_values("fall_share", kind="stable")
        lines.append(f"- {case}: " + ", ".join(f"{r['optimizer']} {pct(r['fall_share'])}" for _, r in low.iterrows()))
    n_opt = tab["optimizer"].nunique()
    common = [c for c in data.cases if (tab["case"] == c).sum() == n_opt]  # cases every optimizer has run
    if common:
        pooled = tab[tab["case"].isin(common)].groupby("optimizer", sort=False)[["fell", "rollouts"]].sum()
        pooled = (pooled["fell"] / pooled["rollouts"]).sort_values(kind="stable")
        lines.append(f"- pooled over the cases every optimizer has run ({', '.join(common)}): "
                     + ", ".join(f"{k} {pct(v)}" for k, v in pooled.items()))
    return lines + [""]


def tests_summary(tests: pd.DataFrame) -> list[str]:
    if tests.empty:
        return []
    lines = ["### Tests", "", "Mann-Whitney U ([`tests.csv`](tests.csv)); Holm per family. Significant after "
             "Holm at 5 %:", ""]
    sig = tests[tests["significant"].astype(bool)]
    if sig.empty:
        lines.append(f"- none of {len(tests)} tests.")
    for _, r in sig.iterrows():
        lines.append(f"- {r['family']}, {r['metric']}: {r['A']} vs {r['B']} ({r['alternative']}), p_holm "
                     f"{r['p_holm']:.3g}, A12 {r['A12']:.2f}")
    return lines + [""]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("campaign")
    ap.add_argument("--out", required=True)
    ap.add_argument("--frames", type=int, default=8)
    ap.add_argument("--no-gaits", action="store_true", help="skip re-evaluating and rendering the best gaits")
    ap.add_argument("--seed", type=int, default=0, help="seed of the bootstrap's numpy Generator")
    ap.add_argument("--resamples", type=int, default=10000)
    args = ap.parse_args()
    root = Path(args.campaign)
    if not (root / "dataset" / "runs").is_dir():
        sys.exit(f"compare_table.py: {root} has no dataset/runs (run the campaign first)")
    data = load_campaign_data(root, allow_incomplete=True)  # a campaign under way: its whole runs, counted below
    for df in (data.runs, data.evaluations):
        df["case"] = df["case"].astype(str)
        df["algorithm"] = df["algorithm"].astype(str)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(args.seed)

    tab = table(data, rng, args.resamples)
    tab.to_csv(out / "tables.csv", index=False)
    tests = pd.concat([maturation_tests(data, "best"), maturation_tests(data, "fall_rate"),
                       optimizer_tests(data, "best"), optimizer_tests(data, "fall_rate")], ignore_index=True)
    tests.to_csv(out / "tests.csv", index=False)

    n_complete, n_total = len(data.runs), data.expected_runs
    commits = sorted({mf.get("provenance", {}).get("git_commit", "?")[:7] for mf in data.manifests.values()})
    nodes = sorted({mf.get("provenance", {}).get("machine", {}).get("node", "?") for mf in data.manifests.values()})
    wall = [sm.get("wall_time_s", math.nan) for sm in data.summaries.values()]
    lines = [f"Runs made at commit {', '.join(commits)} on {', '.join(nodes)}; wall time per run: median "
             f"{np.nanmedian(wall) / 60:.1f} min [{np.nanmin(wall) / 60:.1f}, {np.nanmax(wall) / 60:.1f}]; "
             f"seeds {', '.join(str(x) for x in data.record['grid']['seeds'])}; budget "
             f"{data.record['grid']['evaluations']} rollouts per run.",
             f"Complete runs: {n_complete} of {n_total}"
             + ("" if n_complete == n_total else " (**partial campaign**: cells are missing or short of seeds)") + ".",
             f"Bootstrap: {args.resamples} percentile resamples of the median over seeds, numpy Generator seed "
             f"{args.seed}; with 3 seeds the interval can only span the three values, so it is wide.", ""]
    for case in data.cases:
        lines += case_table(tab, case)
    lines += answers(data, tab, tests)
    lines += tests_summary(tests)

    if not args.no_gaits:
        runs = data.runs
        gaits, done = [], {}

        def gait(kind: str, label: str, rs: pd.DataFrame) -> dict | None:
            run_id = best_run(rs)
            if run_id is None:
                return None
            png = out / f"gait_{label}.png"
            if run_id in done:  # the same gait: evaluate once, draw the strip under both names
                g = dict(done[run_id], frames=png.name)
                png.write_bytes((out / done[run_id]["frames"]).read_bytes())
            else:
                g = done[run_id] = check_gait(root, run_id, png, args.frames)
            recorded = float(rs.loc[rs["run_id"] == run_id, "best_fitness"].iloc[0])
            gaits.append({"of": kind, "label": label, **g, "recorded_distance": recorded})
            return g

        lines += ["### Each optimizer's best gait (over all its runs and cases), checked as walking", "",
                  GAIT_HEADER.format(label="optimizer"), GAIT_RULE]
        for alg in data.algorithms:
            lines.append(gait_row(alg, gait("optimizer", alg, runs[runs["algorithm"] == alg])))
        lines += ["", "### Each case's best gait (over all optimizers)", "", GAIT_HEADER.format(label="case"), GAIT_RULE]
        for case in data.cases:
            lines.append(gait_row(case, gait("case", case, runs[runs["case"] == case])))
        lines.append("")
        pd.DataFrame(gaits).to_csv(out / "gaits.csv", index=False)

    text = "\n".join(lines) + "\n"
    (out / "compare.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
