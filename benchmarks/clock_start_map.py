"""Can the paper's gradient clock start from case 1? A map over its calibration, replayed offline.

Case 1's recorded learning curves (the iteration best and the global best of every iteration, from a
Fig. 7 campaign under the gradient clock) are fed back into :class:`GradientSchedule` with other
options: gain (the calibrated 5.3 per body height, x10, x100, x1000), the significance gate ``z``
(0: the paper's literal rule, 2: the default) and the signal (iteration best: the paper's fitBest;
global best). For each cell: the final psi, and the iteration at which psi first passes 0.5 (or
never), median over the campaign's seeds.

Why an offline replay answers the question. psi = 0.5 is where case 1 starts opening the legs (hip
roll opens at psi = tan(0.5) = 0.546, IV-A2). Below it the box is case 1's trunk box at 9-18 % of
the pelvis range and under 9 % of the spine's: below the amplitude threshold that
``benchmarks/threshold.py`` measures, where the robot drifts with the trolley whatever the gait.
So until psi passes 0.5 the curve the clock would see is the same noise around the same drift as
the recorded one (taken at psi ~ 0.01): the first passage of 0.5 depends on the recorded part of
the curve only. After the passage the feedback matters (the box grows, the curve changes): the
final psi of a cell that passes 0.5 is marked "closed loop needed" and is not a prediction.

A control tells learning from noise: the same replay on the curve with its iterations shuffled
(the same values, no trend; 20 shuffles per seed). A calibration whose clock passes 0.5 as often on
the shuffled curves moves on noise, not on learning.

With ``--closed-loop DIR`` (a campaign of ``benchmarks/clock_start_closed_loop.toml``: case 1 run
under the gradient clock at a cell's options, where the feedback matters) each cell also gets
what its runs did: how many passed 0.5 and when (median), the final psi, the final best and the
share of rollouts that fell (``closed_*`` columns; empty where no run had the cell's options).
Those runs are shorter than the replay (the file's ``iterations``): their final psi is at their
end, not at 300.

    python benchmarks/clock_start_map.py                                   # the committed Fig. 7 campaign
    python benchmarks/clock_start_map.py --campaign out/fig7 --out benchmarks/results/clock_start_map.csv
    python benchmarks/clock_start_map.py --closed-loop out/clock-closed --out benchmarks/results/threshold/clock_start_map.csv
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

from benchmarks._report import print_and_save_table
from benchmarks._runs import finished_runs, run_iterations
from devlearn.registry import schedules
from devlearn.rundir import upgrade_iterations
from devlearn.schedules.base import IterationSummary

ROOT = Path(__file__).resolve().parent
DEFAULT_CAMPAIGN = ROOT / "results" / "fig7_paper_acroban" / "campaign"
CALIBRATED_GAIN = 5.3
GAINS = (1, 10, 100, 1000)  # multiples of the calibrated gain
ZS = (0.0, 2.0)
SIGNALS = ("iteration-best", "global-best")
LEGS_OPEN_PSI = 0.5  # case 1 opens the hip roll at psi = tan(0.5) = 0.546
SHUFFLES = 20


def case1_curves(campaign: Path) -> dict[int, pd.DataFrame]:
    """seed -> the iterations table of case 1 under the gradient clock."""
    files = sorted((campaign / "dataset" / "iterations").rglob("*gradient__case1__seed*.parquet"))
    if not files:
        raise SystemExit(f"{campaign}: no case 1 iterations under the gradient clock (dataset/iterations/...)")
    out = {}
    for f in files:
        df = upgrade_iterations(pd.read_parquet(f)).sort_values("iteration")
        out[int(df["seed"].iloc[0])] = df
    return out


def replay(best: np.ndarray, global_best: np.ndarray, evaluations: np.ndarray, scale: float, *,
           gain: float, z: float, signal: str) -> tuple[float, int | None]:
    """(final psi, first iteration at which psi passes LEGS_OPEN_PSI or None) of the gradient clock
    fed the recorded curve."""
    s = schedules.get("gradient")({"gain": gain, "z": z, "signal": signal})
    passed = None
    for it in range(len(best)):
        psi = s.update(IterationSummary(it, int(evaluations[it]), 30, float(best[it]), float(global_best[it]),
                                        0.0, scale))
        if passed is None and psi > LEGS_OPEN_PSI:
            passed = it
    return s.psi, passed


def shuffled_global_best(best: np.ndarray) -> np.ndarray:
    return np.fmax.accumulate(np.where(np.isfinite(best), best, -np.inf))


def closed_loop(directory: Path) -> pd.DataFrame:
    """One row per finished gradient-clock run of ``directory``: its gain, z and signal, when psi
    first passed LEGS_OPEN_PSI (None: never), its final psi and best, the share of its rollouts that
    fell, and how many iterations it ran."""
    defaults = schedules.get("gradient")({}).options
    rows = []
    for run in finished_runs(directory):
        config, summary = run.config, run.summary
        if config["schedule"] != "gradient":
            continue
        its = run_iterations(directory, run)
        over = its.loc[its["psi_next"] > LEGS_OPEN_PSI, "iteration"]  # the update an iteration's result makes
        opts = {k: config["schedule_options"].get(k, getattr(defaults, k)) for k in ("gain", "z", "signal")}
        rows.append({**{k: (float(v) if k != "signal" else v) for k, v in opts.items()}, "seed": config["seed"],
                     "first_pass": int(over.iloc[0]) if len(over) else None, "psi_final": summary["psi_final"],
                     "best": summary["best_fitness"], "falls": summary["fall_rate"],
                     "iterations": int(its["iteration"].max())})
    return pd.DataFrame(rows)


def closed_columns(runs: pd.DataFrame, gain: float, z: float, signal: str) -> dict:
    """The ``closed_*`` columns of one cell from the runs at its options (NaN where none)."""
    if runs.empty:
        return {}
    cell = runs[np.isclose(runs["gain"], gain) & np.isclose(runs["z"], z) & (runs["signal"] == signal)]
    if cell.empty:
        return {k: math.nan for k in ("closed_runs", "closed_passing_0.5", "closed_first_pass_median",
                                      "closed_psi_final_median", "closed_best_median_m", "closed_falls")}
    passes = [p for p in cell["first_pass"] if p is not None and not (isinstance(p, float) and math.isnan(p))]
    best = cell["best"].astype(float)
    return {"closed_runs": len(cell), "closed_passing_0.5": len(passes),
            "closed_first_pass_median": float(np.median(passes)) if passes else math.nan,
            "closed_psi_final_median": float(cell["psi_final"].median()),
            "closed_best_median_m": float(best.median()) if best.notna().any() else math.nan,
            "closed_falls": float(cell["falls"].mean())}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--campaign", type=Path, default=DEFAULT_CAMPAIGN, help="a Fig. 7 campaign directory")
    ap.add_argument("--scale", type=float, default=0.381, help="the oracle's fitness scale (Acroban: its CoM height, m)")
    ap.add_argument("--closed-loop", type=Path, default=None,
                    help="a campaign of clock_start_closed_loop.toml: what the cells' runs did, closed loop")
    ap.add_argument("--out", type=Path, default=None, help="write the table as CSV here")
    args = ap.parse_args()
    curves = case1_curves(args.campaign)
    closed = closed_loop(args.closed_loop) if args.closed_loop else pd.DataFrame()
    if args.closed_loop and closed.empty:
        raise SystemExit(f"clock_start_map.py: --closed-loop {args.closed_loop}: no finished gradient-clock run")
    rng = np.random.default_rng(20261216)
    rows = []
    for mult in GAINS:
        for z in ZS:
            for signal in SIGNALS:
                finals, passes, control = [], [], []
                for df in curves.values():
                    best = df["batch_max_fitness"].to_numpy(float)
                    gbest = df["best_fitness"].to_numpy(float)
                    evs = df["evaluations"].to_numpy(int)
                    opts = dict(gain=CALIBRATED_GAIN * mult, z=z, signal=signal)
                    psi, passed = replay(best, gbest, evs, args.scale, **opts)
                    finals.append(psi)
                    passes.append(passed)
                    for _ in range(SHUFFLES):
                        b = rng.permutation(best)
                        control.append(replay(b, shuffled_global_best(b), evs, args.scale, **opts)[1] is not None)
                n_pass = sum(p is not None for p in passes)
                rows.append({
                    "gain": CALIBRATED_GAIN * mult, "gain_x": mult, "z": z, "signal": signal,
                    "seeds": len(curves), "seeds_passing_0.5": n_pass,
                    "first_pass_iteration_median": (float(np.median([p for p in passes if p is not None]))
                                                    if n_pass else math.nan),
                    "psi_final_median": float(np.median(finals)),
                    "psi_final_is": "closed loop needed" if n_pass else "offline replay (below the legs)",
                    "shuffled_pass_rate": float(np.mean(control)),
                    **closed_columns(closed, CALIBRATED_GAIN * mult, z, signal),
                })
    print_and_save_table(pd.DataFrame(rows), args.out)


if __name__ == "__main__":
    main()
