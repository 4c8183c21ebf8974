"""Does the gradient clock follow learning when case 1 starts above the amplitude threshold?

Reads two campaigns of the hill-climber under the gradient clock: ``--above``, case 1 with group 1
opened at its whole range at psi = 0 (``benchmarks/case1_above_threshold.toml``), and ``--below``,
a Fig. 7 campaign whose ``case1`` runs are the paper's case 1 (the committed
``benchmarks/results/fig7_paper_acroban/campaign``; other cases are ignored). Only finished runs
count (a run directory with its ``summary.json``).

Per run: the final best distance, when the best was found and at which psi, the iterations at
which psi first reached 0.5 (the hips open), 1, 2 and 4 (the paper's final psi), the final psi,
and the share of rollouts that fell, over the run and in its last 100 iterations. Written as
``runs.csv`` and ``runs.md``; the figure ``clock_follows.png`` (and ``.svg``) shows per run the best
so far, psi and the fall rate (10-iteration mean) against the iteration.

    python benchmarks/case1_above.py --above out/case1-above \\
        --below benchmarks/results/fig7_paper_acroban/campaign --out benchmarks/results/threshold/case1_above
"""

from __future__ import annotations

import argparse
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

PSI_MARKS = (0.5, 1.0, 2.0, 4.0)
LAST = 100  # iterations: "late" falls are those of the run's last LAST iterations


def first(its: pd.DataFrame, column: str, value: float) -> int | None:
    hit = its.loc[its[column] >= value, "iteration"]
    return int(hit.iloc[0]) if len(hit) else None


def load(label: str, directory: Path, case: str | None) -> list[dict]:
    """One row per finished run of ``directory`` (of ``case`` only, when given)."""
    rows = []
    for run in finished_runs(directory):
        config, summary = run.config, run.summary
        if case is not None and config["case"] != case:
            continue
        its = run_iterations(directory, run)
        best = its["best_fitness"].to_numpy(float)
        found = int(np.nanargmax(best)) if np.isfinite(best).any() else None
        n_late = its["iteration"] > its["iteration"].max() - LAST
        rows.append({
            "campaign": label, "case": config["case"], "seed": config["seed"],
            "best_m": summary["best_fitness"], "found_at": None if found is None else int(its["iteration"][found]),
            "psi_at_best": None if found is None else float(its["psi"][found]),
            **{f"psi_{m:g}_at": first(its, "psi", m) for m in PSI_MARKS},
            "psi_final": summary["psi_final"], "falls": summary["fall_rate"],
            "falls_late": float(np.average(its["fall_rate"][n_late], weights=its["evaluations"].diff().fillna(
                its["evaluations"]).to_numpy(float)[n_late])),
            "_its": its,
        })
    return rows


def markdown(runs: pd.DataFrame) -> str:
    def it(v: float | None) -> str:
        return "never" if v is None or np.isnan(v) else str(int(v))

    lines = ["| campaign | seed | final best (m) | found at (psi) | psi 0.5 / 1 / 2 / 4 first at | final psi "
             "| falls (last 100 it.) |",
             "|---|---|---|---|---|---|---|"]
    for r in runs.itertuples():
        best = "every rollout fell" if r.best_m is None or np.isnan(r.best_m) else f"{r.best_m:.3f}"
        found = "-" if r.found_at is None or np.isnan(r.found_at) else f"{int(r.found_at)} ({r.psi_at_best:.2f})"
        marks = " / ".join(it(getattr(r, f"psi_{m:g}_at".replace(".", "_"))) for m in PSI_MARKS)
        lines.append(f"| {r.campaign} | {r.seed} | {best} | {found} | {marks} | {r.psi_final:.2f} | "
                     f"{r.falls:.0%} ({r.falls_late:.0%}) |")
    return "\n".join(lines) + "\n"


def figure(rows: list[dict], path: Path) -> None:
    fig, axes = plt.subplots(3, 1, figsize=(9, 9), sharex=True)
    colours = dict(zip(dict.fromkeys(r["campaign"] for r in rows), ("tab:grey", "tab:blue", "tab:orange")))
    for r in rows:
        its, c = r["_its"], colours[r["campaign"]]
        label = f"{r['campaign']}" if r["seed"] == min(q["seed"] for q in rows if q["campaign"] == r["campaign"]) else None
        axes[0].plot(its["iteration"], its["best_fitness"], color=c, lw=1.2, label=label)
        axes[1].plot(its["iteration"], its["psi"], color=c, lw=1.2)
        axes[2].plot(its["iteration"], its["fall_rate"].rolling(10, min_periods=1).mean(), color=c, lw=1.0)
    axes[0].set_ylabel("best distance so far (m)")
    axes[1].set_ylabel("psi")
    for m in PSI_MARKS:
        axes[1].axhline(m, color="k", lw=0.5, ls=":")
    axes[2].set_ylabel("rollouts that fell\n(10-iteration mean)")
    axes[2].set_xlabel("iteration")
    axes[2].xaxis.set_major_locator(MaxNLocator(integer=True))  # shared x: every panel's ticks; no iteration 0.5
    axes[0].legend(fontsize=9, loc="upper left")
    axes[0].set_title("Case 1 under the gradient clock, opened below and above the amplitude threshold\n"
                      "(one line per seed)")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path.with_suffix(".png"), dpi=150)
    fig.savefig(path.with_suffix(".svg"), metadata={"Date": None})
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--above", type=Path, required=True, help="the case1_above_threshold campaign directory")
    ap.add_argument("--below", type=Path, required=True, help="a Fig. 7 gradient campaign directory (its case1 runs)")
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args()
    rows = load("case 1 (paper: group 1 at 9.4 %)", args.below, "case1")
    rows += load("case 1 above the threshold (group 1 whole)", args.above, None)
    if not rows:
        raise SystemExit("case1_above.py: no finished runs in --above or --below")
    args.out.mkdir(parents=True, exist_ok=True)
    runs = pd.DataFrame([{k: v for k, v in r.items() if k != "_its"} for r in rows])
    runs.to_csv(args.out / "runs.csv", index=False, float_format="%.4g")
    (args.out / "runs.md").write_text(markdown(runs.rename(columns=lambda c: c.replace(".", "_"))))
    figure(rows, args.out / "clock_follows")
    print(markdown(runs.rename(columns=lambda c: c.replace(".", "_"))))


if __name__ == "__main__":
    main()
