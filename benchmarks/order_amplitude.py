"""The order's amplitude confound, offline: what each release order's case-1 box holds at psi 1-4.

Under case 1's formula (IV-A2) psi = 4 does not open the whole space: the 8 release groups end at
fractions 0.78 (the first) down to 0.12 (the last), so whichever order releases a joint first also
leaves it with the larger amplitude -- tip-first ends with the ankles at 69-78 % of their ranges,
the paper's order with them at 12-22 %. A difference between the orders in falls or distance may
then be about which joints reached a large amplitude, not about order. This script measures it with
the learner out of the way: ``--n`` random gaits, uniform in each order's case-1 box at each psi
(as the hill-climber's first sample draws them), their fall share and the distance of those that
stood, beside the fraction each joint group is open at. It also prints psi_full, the psi at which
both orders' boxes are the whole space (the last group at fraction 1): the amplitude control's
clock reaches it before the end, so that both orders search the same box at the end.

    python benchmarks/order_amplitude.py --n 30 --out benchmarks/results/order_amplitude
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

from benchmarks._report import Report, print_and_save_table  # noqa: E402
from devlearn import registry  # noqa: E402
from devlearn.maturation import CASES, MotorSpace  # noqa: E402

ORDERS = ("paper", "tip-first")
PARTS = {"trunk": ("pelvis", "spine", "chest"), "hips": ("hip",), "knees": ("knee",), "ankles": ("ankle",)}


def psi_full(case_name: str = "case1", groups: int = 8) -> float:
    """The psi at which a gated case's last group opens wholly (fraction 1): the whole space."""
    c = CASES[case_name]
    return 1.0 / math.tan(c.beta) - (c.depth(groups) - groups) * math.tan(c.alpha)


def part_fractions(names: list[str], fractions: np.ndarray) -> dict[str, float]:
    """The mean open fraction of each body part's joints."""
    return {part: float(np.mean([f for n, f in zip(names, fractions) if any(k in n for k in keys)]))
            for part, keys in PARTS.items()}


def measure(order: str, psis: list[float], n: int, seed: int, threads: int) -> pd.DataFrame:
    oracle = registry.oracles.get("acroban")({"release_order": order, "threads": threads})
    layout = oracle.layout
    space = MotorSpace(layout, CASES["case1"])
    rows = []
    for k, psi in enumerate(psis):
        box = space.box(psi)
        # the same uniform draws in [0, 1] for both orders: the boxes alone differ
        u = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(k,))).random((n, layout.dim))
        params = box.low + u * (box.up - box.low)
        seeds = [np.random.SeedSequence(seed, spawn_key=(k, i)) for i in range(n)]
        records = oracle.evaluate(params, seeds)
        stood = np.array([r.status == "ok" for r in records])
        dist = np.array([r.fitness if r.fitness is not None else np.nan for r in records], dtype=float)[stood] * 100
        fr = part_fractions(list(layout.joints.names), space.fractions(psi))
        rows.append({"order": order, "psi": psi, "n": n, "falls": float(1 - stood.mean()),
                     "median_cm": float(np.median(dist)) if dist.size else math.nan,
                     "p90_cm": float(np.percentile(dist, 90)) if dist.size else math.nan,
                     "max_cm": float(dist.max()) if dist.size else math.nan,
                     **{f"open_{part}": v for part, v in fr.items()}})
    return pd.DataFrame(rows)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=30, help="random gaits per order and psi")
    ap.add_argument("--psi", default="1,2,3,4", help="comma-separated psi values")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--out", type=Path, help="directory for amplitude.csv and amplitude.txt")
    args = ap.parse_args(argv)
    psis = [float(p) for p in args.psi.split(",")]
    table = pd.concat([measure(o, psis, args.n, args.seed, args.threads) for o in ORDERS], ignore_index=True)
    shown = table.copy()
    shown["falls"] = [f"{100 * v:.0f} %" for v in shown["falls"]]
    for c in [c for c in shown.columns if c.startswith("open_")]:
        shown[c] = [f"{100 * v:.0f} %" for v in shown[c]]
    for c in ("median_cm", "p90_cm", "max_cm"):
        shown[c] = [("-" if math.isnan(v) else f"{v:.2f}") for v in shown[c]]
    rep = Report("order_amplitude.py")
    rep.say(f"psi_full (case 1, 8 groups: both orders' boxes are the whole space): {psi_full():.4f}")
    rep.say("")
    rep.say(shown.to_string(index=False))
    if args.out is not None:
        print_and_save_table(table, args.out / "amplitude.csv")
        rep.save(str(args.out / "amplitude.txt"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
