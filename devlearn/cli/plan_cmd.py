"""``devlearn plan --a DIR:axis=label --b DIR:axis=label --measure M``: seeds per cell from a pilot."""

from __future__ import annotations

import json
import sys

import numpy as np

from ..errors import ConfigError

EXAMPLE = """example:
  devlearn plan --a benchmarks/results/fig7_clocks/campaigns/linear-paper:case=case1 \\
      --b benchmarks/results/fig7_clocks/campaigns/linear-tip-first:case=case1 \\
      --measure final_best --measure fall_share --family-size 5 --target-a12 0.8
"""


def _probability(text: str, where: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise ConfigError(where, f"expected a number in (0, 1), got {text!r}") from None
    if not 0 < v < 1:
        raise ConfigError(where, f"expected a number in (0, 1), got {text!r}")
    return v


def add_parser(sub) -> None:
    p = sub.add_parser("plan", help="how many seeds per cell a comparison needs, simulated from a pilot campaign",
                       description="How many seeds per cell detect an effect at the given power, by simulating "
                                   "campaigns drawn from a pilot's own runs and testing each as the report does "
                                   "(exact Mann-Whitney, p below alpha over the family size).", epilog=EXAMPLE)
    p.add_argument("--a", required=True, metavar="DIR[:AXIS=LABEL,...]", help="the pilot's first cell")
    p.add_argument("--b", required=True, metavar="DIR[:AXIS=LABEL,...]", help="the pilot's second cell")
    p.add_argument("--measure", action="append", required=True, metavar="M",
                   help="a measure (devlearn.campaign.measures: final_best, fall_share, iterations_to:0.1, ...); repeatable")
    p.add_argument("--target-a12", action="append", default=[], metavar="A12",
                   help="an effect to plan for, as A12 (a location shift of the pilots' pooled shape); repeatable; "
                        "the pilots' own effect is always planned")
    p.add_argument("--family-size", type=int, default=1, help="tests in the Holm family the test will belong to")
    p.add_argument("--alpha", default="0.05", help="the family's level")
    p.add_argument("--power", default="0.8", help="the power to reach")
    p.add_argument("--n-max", type=int, default=60, help="the most seeds per cell tried")
    p.add_argument("--sims", type=int, default=1000, help="simulated campaigns per number of seeds")
    p.add_argument("--seed", type=int, default=0, help="seed of the simulation's generator")
    p.set_defaults(func=main)


def main(args) -> int:
    from ..campaign.measures import parse_measure
    from ..report.planning import Cell, plan

    if args.family_size < 1:
        raise ConfigError("--family-size", f"must be >= 1, got {args.family_size}")
    if args.n_max < 2 or args.sims < 100:
        raise ConfigError("--n-max / --sims", f"need n-max >= 2 and sims >= 100, got {args.n_max} and {args.sims}")
    a, b = Cell.parse(args.a, "--a"), Cell.parse(args.b, "--b")
    measures = [parse_measure(m, "--measure") for m in args.measure]
    targets = [None, *(_probability(t, "--target-a12") for t in args.target_a12)]
    rows = plan(a, b, measures, targets=targets, family_size=args.family_size, alpha=_probability(args.alpha, "--alpha"),
                power=_probability(args.power, "--power"), n_max=args.n_max, n_sim=args.sims,
                rng=np.random.default_rng(args.seed))
    for r in rows:
        what = "the pilot's own effect" if r.target_a12 is None else f"A12 {r.target_a12:g}"
        print(f"devlearn: plan: {r.measure}, {what} (pilot {r.n_a} vs {r.n_b} runs): {r.plan}", file=sys.stderr)
    print(json.dumps({"a": str(a), "b": str(b), "family_size": args.family_size, "plans": [r.to_json() for r in rows]},
                     indent=2))
    return 0
