"""Order or clock? Fig. 7 under several clocks and release orders, in one table, with tests.

Each ``--campaign LABEL=DIR`` is a Fig. 7 campaign directory (``benchmarks/paper_fig7.toml`` for
the gradient clock, ``benchmarks/order_or_clock.toml`` for the linear clock in either order),
labelled ``CLOCK/ORDER`` (e.g. ``gradient/paper``, ``linear/paper``, ``linear/tip-first``). A label
may be given several times: its cells then pool the seeds of those directories (a campaign
extended into a directory of its own, e.g. the committed three seeds and ``--profile seeds-3-4``),
and a seed found twice in one cell is refused. Only finished runs count (a run directory with
its ``summary.json``; its iterations from the campaign's dataset, or the run directory's own
table); the table says how many.

Per (clock, order, case): the final best distance (median, min, max over seeds), the iterations
to reach 10 and 30 cm (median over the runs that did, and how many did), the share of rollouts
that fell, and the final psi; written as ``cells.csv`` and as the page's table, ``cells.md``.
Tests (two-sided Mann-Whitney U on the final best, Holm-adjusted within each family, A12 effect
sizes; :mod:`devlearn.report.stats`):

* ``vs-none``: each case against ``none`` under the same clock and order;
* ``between-cases``: every pair of cases under the same clock and order;
* ``order``: each case, paper order against tip-first, under the same clock: the test that
  separates the order of release from the clock;
* ``clock``: each case, one clock against another, in the same order.

Figures: one per clock, the best so far against the iteration per case and order (median line,
and a band: the min-max range under 5 seeds, a bootstrap 95 % CI of the median from 5 on). A cell
whose every rollout fell has no best to draw: its legend entry says so (``every rollout fell``)
rather than naming a line that is not there, and one in which some runs never stood says how many.
The iteration axis has integer ticks only: an iteration 0.5 does not exist.

    python benchmarks/fig7_clocks.py --campaign gradient/paper=benchmarks/results/fig7_paper_acroban/campaign \\
        --campaign gradient/paper=out/fig7-s34 --campaign linear/paper=out/ooc-paper \\
        --campaign linear/tip-first=out/ooc-tip --out benchmarks/results/fig7_clocks
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

if __package__ in (None, ""):  # run as a file (python benchmarks/X.py): the checkout on the path, as python -m gives
    sys.path[0] = str(Path(__file__).resolve().parents[1])

from benchmarks._runs import finished_runs, run_iterations  # noqa: E402
from devlearn.report.stats import median_band, pairwise_tests  # noqa: E402

CASES = ("case1", "case2", "case3", "case4", "none")
FELL = -1.0  # m: the final best of a run in which every rollout fell, below every distance a gait that stood covers
TARGETS = (0.10, 0.30)


def load_runs(label: str, directory: Path) -> pd.DataFrame:
    """One row per finished run of the campaign in ``directory`` (its curve in ``curve``)."""
    clock, _, order = label.partition("/")
    rows = []
    for run in finished_runs(directory):
        summary, config, its = run.summary, run.config, run_iterations(directory, run)
        best = its["best_fitness"].to_numpy(float)
        first = {t: next((int(i) for i, b in zip(its["iteration"], best) if b >= t), None) for t in TARGETS}
        rows.append({"clock": clock, "order": order or "paper", "case": config["case"], "seed": config["seed"],
                     "best": summary["best_fitness"] if summary["best_fitness"] is not None else FELL,
                     "fall_rate": summary["fall_rate"], "psi_final": summary["psi_final"],
                     "it_10cm": first[0.10], "it_30cm": first[0.30], "curve": best})
    return pd.DataFrame(rows)


def ordered_cases(found: pd.Series) -> list[str]:
    """The paper's cases in its order, then any other found (a case given by its formula) by name."""
    return [*CASES, *sorted(set(found) - set(CASES))]


def duplicate_seeds(runs: pd.DataFrame) -> str:
    """The cells in which some seed appears more than once (``""`` when none), as the error names them."""
    dup = runs[runs.duplicated(["clock", "order", "case", "seed"], keep=False)]
    cells = dup.groupby(["clock", "order", "case"])["seed"].apply(lambda s: sorted(set(s)))
    return "; ".join(f"{clock}/{order} {case} seed {', '.join(map(str, seeds))}"
                     for (clock, order, case), seeds in cells.items())


def _median_hits(values: pd.Series) -> str:
    hit = [v for v in values if v is not None and not (isinstance(v, float) and math.isnan(v))]
    return f"{int(np.median(hit))} ({len(hit)}/{len(values)})" if hit else f"never (0/{len(values)})"


def cell_table(runs: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for (clock, order, case), g in runs.groupby(["clock", "order", "case"], sort=False):
        b = g["best"].to_numpy(float)
        rows.append({"clock": clock, "order": order, "case": case, "seeds": len(g), "runs_all_fell": int((b == FELL).sum()),
                     "best_median_m": float(np.median(b)), "best_min_m": float(b.min()),
                     "best_max_m": float(b.max()), "to_10cm": _median_hits(g["it_10cm"]),
                     "to_30cm": _median_hits(g["it_30cm"]), "falls": float(g["fall_rate"].mean()),
                     "psi_final_median": float(g["psi_final"].median())})
    out = pd.DataFrame(rows)
    out["case"] = pd.Categorical(out["case"], ordered_cases(out["case"]), ordered=True)
    return out.sort_values(["clock", "order", "case"]).reset_index(drop=True)


def markdown(cells: pd.DataFrame) -> str:
    """The cell table as the results page shows it (a run in which every rollout fell reads "fell")."""
    def metres(v: float) -> str:
        return "fell" if v == FELL else f"{v:.3f}"

    lines = ["| clock | order | case | seeds | best (median [min, max], m) | iteration to 10 cm | to 30 cm | falls | final psi |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in cells.itertuples():
        lines.append(f"| {r.clock} | {r.order} | {r.case} | {r.seeds} | {metres(r.best_median_m)} "
                     f"[{metres(r.best_min_m)}, {metres(r.best_max_m)}] | {r.to_10cm} | {r.to_30cm} | "
                     f"{r.falls:.0%} | {r.psi_final_median:.2f} |")
    return "\n".join(lines) + "\n"


def tests(runs: pd.DataFrame) -> pd.DataFrame:
    frames = []
    for (clock, order), g in runs.groupby(["clock", "order"], sort=False):
        samples = {c: g.loc[g["case"] == c, "best"].to_numpy(float) for c in ordered_cases(g["case"])
                   if (g["case"] == c).any()}
        if "none" in samples:
            vs = pairwise_tests({c: v for c, v in samples.items()})
            vs = vs[(vs["A"] == "none") | (vs["B"] == "none")].copy()
            vs["p_holm"] = _holm(vs["p"])
            frames.append(vs.assign(family="vs-none", clock=clock, order=order))
        gated = {c: v for c, v in samples.items() if c != "none"}
        frames.append(pairwise_tests(gated).assign(family="between-cases", clock=clock, order=order))
    for clock, g in runs.groupby("clock", sort=False):  # the order, under one clock
        fam = _across(g, "order", sorted(g["order"].unique()))
        if fam is not None:
            frames.append(fam.assign(family="order", clock=clock, order="paper vs tip-first"))
    for order, g in runs.groupby("order", sort=False):  # the clock, in one order
        clocks = list(dict.fromkeys(g["clock"]))
        fam = _across(g, "clock", clocks)
        if fam is not None:
            frames.append(fam.assign(family="clock", clock=" vs ".join(clocks), order=order))
    out = pd.concat(frames, ignore_index=True)
    out["significant"] = out["p_holm"] < 0.05
    return out[["family", "clock", "order", "A", "B", "n_A", "n_B", "median_A", "median_B", "U", "p", "p_holm",
                "A12", "effect", "significant"]]


def _across(g: pd.DataFrame, axis: str, values: list[str]) -> pd.DataFrame | None:
    """Each case's final bests compared across the ``values`` of column ``axis`` (the runs of
    ``g``), Holm-adjusted as one family; None when fewer than two values, or no case has them all."""
    if len(values) < 2:
        return None
    rows = []
    for case in ordered_cases(g["case"]):
        s = {v: g.loc[(g[axis] == v) & (g["case"] == case), "best"].to_numpy(float) for v in values}
        if all(len(x) for x in s.values()):
            rows.append(pairwise_tests({f"{case}/{v}": x for v, x in s.items()}))
    if not rows:
        return None
    fam = pd.concat(rows, ignore_index=True)
    fam["p_holm"] = _holm(fam["p"])
    return fam


def _holm(p: pd.Series) -> np.ndarray:
    from devlearn.report.stats import holm

    return holm(p.to_numpy(float))


def legend_label(case: str, order: str, cell: pd.DataFrame, band: str | None) -> str:
    """The legend entry of a cell: its runs and band, or that every rollout of it fell (no best, so
    no line), or how many of its runs had every rollout fall (no best to pool in the median)."""
    fell = int((cell["best"].to_numpy(float) == FELL).sum())
    n = len(cell)
    if fell == n:
        return f"{case} {order} (n={n}, every rollout fell)"
    fallen = f", every rollout fell in {fell} of {n} runs" if fell else ""
    return f"{case} {order} (n={n}, band: {band or 'none'}{fallen})"


def figure(runs: pd.DataFrame, clock: str, path: Path) -> None:
    fig = draw(runs, clock)
    fig.savefig(path.with_suffix(".png"), dpi=200, bbox_inches="tight")
    fig.savefig(path.with_suffix(".svg"), bbox_inches="tight", metadata={"Date": None})
    plt.close(fig)


def draw(runs: pd.DataFrame, clock: str):
    """The figure of one clock (module docstring), not yet saved."""
    g = runs[runs["clock"] == clock]
    fig, ax = plt.subplots(figsize=(8, 5))
    rng = np.random.default_rng(0)
    styles = {"paper": "-", "tip-first": "--"}
    colours = dict(zip(ordered_cases(runs["case"]), plt.rcParams["axes.prop_cycle"].by_key()["color"]))
    for (order, case), cell in g.groupby(["order", "case"], sort=False):
        curves = np.vstack([c for c in cell["curve"]])
        med, lo, hi, kind = median_band(curves, rng)
        x = np.arange(curves.shape[1])
        ax.plot(x, med, styles.get(order, ":"), color=colours[case], lw=1.8, label=legend_label(case, order, cell, kind))
        if kind:
            ax.fill_between(x, lo, hi, color=colours[case], alpha=0.12, lw=0)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("iteration")
    ax.set_ylabel("best distance so far (m)")
    ax.set_title(f"Fig. 7 under the {clock} clock")
    ax.legend(fontsize=8, loc="upper left")
    ax.grid(alpha=0.3)
    return fig


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--campaign", action="append", required=True, metavar="CLOCK/ORDER=DIR")
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args()
    frames = []
    for item in args.campaign:
        label, sep, directory = item.partition("=")
        if not sep:
            raise SystemExit(f"fig7_clocks.py: --campaign {item!r}: expected CLOCK/ORDER=DIR")
        frames.append(load_runs(label, Path(directory)))
    runs = pd.concat(frames, ignore_index=True)
    twice = duplicate_seeds(runs)
    if twice:
        raise SystemExit(f"fig7_clocks.py: --campaign: {twice}: the same run in two directories (give each seed once)")
    args.out.mkdir(parents=True, exist_ok=True)
    cells, tested = cell_table(runs), tests(runs)
    cells.to_csv(args.out / "cells.csv", index=False, float_format="%.4g")
    (args.out / "cells.md").write_text(markdown(cells))
    tested.to_csv(args.out / "tests.csv", index=False, float_format="%.4g")
    curves = pd.DataFrame([{"clock": r.clock, "order": r.order, "case": r.case, "seed": r.seed, "iteration": i,
                            "best_fitness": v} for r in runs.itertuples() for i, v in enumerate(r.curve)])
    curves.to_csv(args.out / "curves.csv", index=False, float_format="%.5g")
    for clock in runs["clock"].unique():
        figure(runs, clock, args.out / f"best_vs_iteration_{clock}")
    with pd.option_context("display.width", 220, "display.max_columns", 30):
        print(cells.to_string(index=False, float_format=lambda v: f"{v:.3g}"))
        print()
        print(tested.to_string(index=False, float_format=lambda v: f"{v:.3g}"))


if __name__ == "__main__":
    main()
