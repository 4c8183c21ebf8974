"""The hypervolume references of devlearn's objectives (devlearn.objectives.OBJECTIVES), measured.

A reference is the worst value a hypervolume counts. For energy, cost of transport and the head's
and torso's oscillations it is the 99th percentile over the rollouts that stood in a campaign's
dataset (by default the committed Fig. 7 campaign: random and learned gaits of the hill-climber
under every case; its per-rollout data is regenerated first, as ``benchmarks/results/fig7.md``
says), a property of the robot's motor space rather than of any multi-objective result.
The cost of transport is recomputed from energy and distance with the walk task's rule (the
distance floored at a tenth of the standing CoM height), since that campaign predates the metric.

    python benchmarks/objective_references.py [DATASET] > benchmarks/results/objective_references.txt
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

if __package__ in (None, ""):  # run as a file (python benchmarks/X.py): the checkout on the path, as python -m gives
    sys.path[0] = str(Path(__file__).resolve().parents[1])

from devlearn import registry
from devlearn.campaign.dataset import load_table
from devlearn.objectives import OBJECTIVES

DEFAULT = "benchmarks/results/fig7_paper_acroban/campaign/dataset"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dataset", nargs="?", default=DEFAULT)
    args = ap.parse_args(argv)
    if not any((Path(args.dataset) / "evaluations").rglob("*.parquet")):
        raise SystemExit(f"objective_references.py: {args.dataset} holds no per-rollout data (evaluations/); "
                         "regenerate it with the campaign command of its results page, then rerun")
    ev = load_table(args.dataset, "evaluations")
    ok = ev[ev["status"] == "ok"]
    oracle = registry.oracles.get("acroban")({})
    c = oracle.compiled
    model = c.model
    weight = float(model.body_subtreemass[1] * np.linalg.norm(model.opt.gravity))
    floor = 0.1 * c.standing_height
    cot = ok["metric.energy"] / (weight * np.maximum(ok["fitness"], floor))
    print(f"dataset {args.dataset}: {len(ok)} rollouts that stood (of {len(ev)}); robot weight {weight:.2f} N, "
          f"distance floor {floor:.4f} m")
    print(f"{'objective':20s} {'p50':>9s} {'p90':>9s} {'p99':>9s} {'reference':>10s}")
    for name, values in (("energy", ok["metric.energy"]), ("cost_of_transport", cot),
                         ("head_stability", ok["metric.head_oscillation"]),
                         ("torso_stability", ok["metric.torso_oscillation"])):
        q = np.nanquantile(values.to_numpy(dtype=float), [0.5, 0.9, 0.99])
        print(f"{name:20s} {q[0]:9.4f} {q[1]:9.4f} {q[2]:9.4f} {OBJECTIVES[name].reference:10.4g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
