"""Fig. 7's kept campaigns read with the measures that decide: the way there, re-evaluation, power.

``fig7_clocks.py`` tests the final best alone. This script reads the same kept campaigns (each
``--campaign CLOCK/ORDER=DIR[@REEVAL]``, ``REEVAL`` the directory ``devlearn reevaluate DIR --out
REEVAL`` wrote) with :mod:`devlearn.campaign.measures` -- the final best, the fall share over the run
and over its last 100 iterations, the iteration to 10 cm, the area under the curve, and the best
gait's distance and stood share under each re-evaluation condition (noise, the trolley without its
lead, half its lead, no trolley) -- and tests them with :func:`devlearn.report.inference.declared_tests`
(exact Mann-Whitney with ties, Holm per family, A12 with its bootstrap CI, the power line).

These tests are chosen after the data: they are exploratory, and the table says so. The confirmatory
tests of the order are declared in ``order_power.toml`` before its runs. Families, one per measure:

* ``order/M``: paper order against tip-first, cases 1, 3 and 4, under the linear clock (3 tests);
* ``clock/M``: the gradient against the linear clock, paper order, cases 1, 3 and 4 (3 tests);
* ``vs-none/M``: each gated case against ``none`` under the same clock and order;
* ``above/M``: with a campaign labelled ``gradient-above/paper`` (``case1_above_threshold.toml``:
  case 1 opened above the amplitude threshold), its runs against case 1 under the linear clock and
  under the gradient clock as the paper opens it (2 tests).

    python benchmarks/fig7_measures.py \\
        --campaign gradient/paper=benchmarks/results/fig7_paper_acroban/campaign@out/reeval/fig7 \\
        --campaign gradient/paper=benchmarks/results/fig7_clocks/campaigns/gradient-seeds-3-4@out/reeval/s34 \\
        --campaign linear/paper=benchmarks/results/fig7_clocks/campaigns/linear-paper@out/reeval/lp \\
        --campaign linear/tip-first=benchmarks/results/fig7_clocks/campaigns/linear-tip-first@out/reeval/lt \\
        --out benchmarks/results/fig7_measures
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

from benchmarks._runs import finished_runs, run_iterations  # noqa: E402
from devlearn.campaign.measures import measure_table, parse_measure  # noqa: E402
from devlearn.campaign.reevaluations import load_reevaluation  # noqa: E402
from devlearn.report.inference import Comparison, declared_tests  # noqa: E402
from devlearn.report.stats import median_band  # noqa: E402

CASES = ("case1", "case2", "case3", "case4", "none", "case1-above")  # case1-above: a case given by its formula
GATED = ("case1", "case3", "case4")
MEASURES = ("final_best", "reeval:jitter", "reeval:jitter:stood", "reeval:noise", "reeval:noise:stood", "reeval:no-lead",
            "reeval:no-lead:stood", "reeval:half-lead",
            "reeval:alone:stood", "fall_share", "fall_share_last:100", "iterations_to:0.1", "auc")
METRICS = ("metric.hand_pull", "metric.beyond_lead", "metric.trolley_travel", "metric.hand_support")


def load(label: str, spec: str) -> pd.DataFrame:
    """One row per finished run of a campaign: its cell, its measures, and the tow of its best under noise."""
    clock, _, order = label.partition("/")
    directory, _, reeval_dir = spec.partition("@")
    runs = list(finished_runs(Path(directory)))
    its = pd.concat([run_iterations(Path(directory), r).assign(run_id=r.run_id) for r in runs], ignore_index=True)
    reeval = load_reevaluation(directory, reeval_dir) if reeval_dir else pd.DataFrame()
    measures = [parse_measure(m) for m in MEASURES]
    table = measure_table(measures, its, reeval if len(reeval) else None)
    cells = pd.DataFrame([{"run_id": r.run_id, "clock": clock, "order": order or "paper",
                           "case": r.config["case"] if r.config["case"] in CASES else "case1-above",
                           "seed": r.config["seed"]} for r in runs])
    out = cells.merge(table, on="run_id")
    if len(reeval):  # the tow of the best gait under noise with the full lead: medians over its rollouts
        best = reeval[(reeval["point"] == "best") & (reeval["condition"] == "noise") & (reeval["status"] == "ok")]
        tow = best.groupby("run_id")[[m for m in METRICS if m in best.columns]].median()
        out = out.merge(tow, left_on="run_id", right_index=True, how="left")
    return out


def cell_table(runs: pd.DataFrame, rng: np.random.Generator) -> pd.DataFrame:
    cols = [c for c in [*MEASURES, *METRICS] if c in runs.columns]
    rows = []
    for (clock, order, case), g in runs.groupby(["clock", "order", "case"], sort=False):
        row: dict = {"clock": clock, "order": order, "case": case, "seeds": len(g)}
        for c in cols:
            v = g[c].to_numpy(dtype=float)
            v = v[~np.isnan(v)]
            med, lo, hi, band = median_band(v, rng, n_resamples=2000) if len(v) else ([math.nan],) * 3 + ("",)
            row.update({c: float(med[0]), f"{c} low": float(lo[0]), f"{c} high": float(hi[0])})
        rows.append(row)
    out = pd.DataFrame(rows)
    out["case"] = pd.Categorical(out["case"], [c for c in CASES if c in set(out["case"])], ordered=True)
    return out.sort_values(["clock", "order", "case"]).reset_index(drop=True)


def comparisons(runs: pd.DataFrame) -> list[Comparison]:
    def sample(clock: str, order: str, case: str, m: str) -> np.ndarray:
        v = runs.loc[(runs["clock"] == clock) & (runs["order"] == order) & (runs["case"] == case), m].to_numpy(float)
        return v[~np.isnan(v)]

    out = []
    for name in MEASURES:
        m = parse_measure(name)
        for case in GATED:
            out.append(Comparison(f"order/{name}", name, f"{case} paper", f"{case} tip-first",
                                  sample("linear", "paper", case, name), sample("linear", "tip-first", case, name), m.better))
        for case in GATED:
            out.append(Comparison(f"clock/{name}", name, f"{case} gradient", f"{case} linear",
                                  sample("gradient", "paper", case, name), sample("linear", "paper", case, name), m.better))
        for clock, order in (("gradient", "paper"), ("linear", "paper")):
            for case in GATED:
                out.append(Comparison(f"vs-none/{clock}/{name}", name, f"{case} {clock}", f"none {clock}",
                                      sample(clock, order, case, name), sample(clock, order, "none", name), m.better))
        above = sample("gradient-above", "paper", "case1-above", name)
        for clock in ("linear", "gradient"):
            out.append(Comparison(f"above/{name}", name, "case1 above, gradient", f"case1 {clock}", above,
                                  sample(clock, "paper", "case1", name), m.better))
    return [c for c in out if len(c.sample_a) and len(c.sample_b)]


def shown(cells: pd.DataFrame) -> str:
    def v(x: float, m: str) -> str:
        if math.isnan(x):
            return "—"
        if math.isinf(x):
            return "never" if x > 0 else "fell"
        if "share" in m or m.endswith(":stood"):
            return f"{100 * x:.0f} %"
        if m.startswith("iterations_to"):
            return f"{x:.0f}"
        if m.startswith("metric.hand_pull"):
            return f"{x:.2f} N"
        return f"{x:.3f}"

    cols = [c for c in [*MEASURES, *METRICS] if c in cells.columns]
    lines = ["| clock | order | case | seeds | " + " | ".join(cols) + " |", "|" + "---|" * (4 + len(cols))]
    for r in cells.to_dict("records"):
        lines.append(f"| {r['clock']} | {r['order']} | {r['case']} | {r['seeds']} | "
                     + " | ".join(v(r[c], c) for c in cols) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--campaign", action="append", required=True, metavar="CLOCK/ORDER=DIR[@REEVAL]")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--seed", type=int, default=0, help="seed of the bootstrap and power simulations")
    args = ap.parse_args(argv)
    frames = []
    for item in args.campaign:
        label, sep, spec = item.partition("=")
        if not sep:
            raise SystemExit(f"fig7_measures.py: --campaign {item!r}: expected CLOCK/ORDER=DIR[@REEVAL]")
        frames.append(load(label, spec))
    runs = pd.concat(frames, ignore_index=True)
    rng = np.random.default_rng(args.seed)
    cells = cell_table(runs, rng)
    tests = declared_tests(comparisons(runs), rng=rng, n_resamples=4000)
    tests.insert(0, "status", "exploratory (chosen after the data)")
    args.out.mkdir(parents=True, exist_ok=True)
    runs.to_csv(args.out / "runs.csv", index=False, float_format="%.6g")
    cells.to_csv(args.out / "cells.csv", index=False, float_format="%.5g")
    (args.out / "cells.md").write_text(shown(cells))
    tests.to_csv(args.out / "tests.csv", index=False, float_format="%.5g")
    with pd.option_context("display.width", 250, "display.max_columns", 40, "display.max_colwidth", 140):
        print(shown(cells))
        print(tests[["family", "A", "B", "n_A", "n_B", "p", "p_holm", "a12", "mde_a12", "verdict"]].to_string(index=False))
    return 0


if __name__ == "__main__":
    sys.exit(main())
