"""Final losses of every devlearn optimizer on sphere, Rosenbrock and Rastrigin.

Each optimizer runs through the optimizer contract (:func:`devlearn.minimize`) for
the same rollout budget -- by default the paper's, 200 + 30 x 300 = 9,200 -- on the whole domain
("fixed") and on a box that grows like a maturational schedule ("growing", see
:func:`devlearn.testfunctions.growing_box`). The table gives the median over seeds of the best
loss found (every function has minimum 0).

    python benchmarks/optimizers_table.py                      # 10 and 153 dimensions, 3 seeds
    python benchmarks/optimizers_table.py --dims 10 --budget 2000 --seeds 1
    python benchmarks/optimizers_table.py --optimizers cma,pi2,pgpe --dims 153 --boxes growing --widen scale

``--nevergrad`` instead puts devlearn's ``ng:<Name>`` (nevergrad on its own bounds, the unit cube
mapped onto the box: :mod:`devlearn.optimizers.nevergrad_adapter`) side by side with nevergrad
alone (:func:`devlearn.testfunctions.nevergrad_alone`: a bounded ``ng.p.Array``, the same budget
announced and the same 30 workers) on the fixed box, with the ratio of the medians:

    python benchmarks/optimizers_table.py --nevergrad --dims 20 --budget 2000   # results/nevergrad_bounds.md
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

if __package__ in (None, ""):  # run as a file (python benchmarks/X.py): the checkout on the path, as python -m gives
    sys.path[0] = str(Path(__file__).resolve().parents[1])

from devlearn import minimize
from devlearn.blackbox import announce_budget
from devlearn.registry import optimizers
from devlearn.seeding import optimizer_rng
from devlearn.testfunctions import FUNCTIONS, get_function, growing_box, nevergrad_alone

DEFAULT_OPTIMIZERS = ["random-search", "hill-climber", "cma", "pso", "pi2", "pgpe"]
NEVERGRAD_METHODS = ["TwoPointsDE", "PSO", "NGOpt"]


def best(fn, optimizer, budget: int, box) -> float:
    """The best value ``optimizer`` finds on ``fn`` in ``budget`` evaluations within ``box``."""
    return minimize(fn, bounds=fn.box, optimizer=optimizer, budget=budget, vectorized=True, box=box).fun


def make(name: str, dim: int, seed: int, budget: int, options: dict | None = None):
    """Optimizer ``name`` seeded as a run, told the budget when it takes one (nevergrad's)."""
    cls = optimizers.get(name)
    return cls(dim, optimizer_rng(seed), announce_budget(cls, options, budget))


def nevergrad_table(methods: list[str], functions: list[str], dims: list[int], budget: int, seeds: int) -> None:
    """devlearn's ng:<Name> against nevergrad alone, fixed box, median best loss over seeds."""
    print(f"best loss (median of {seeds} seeds) after {budget} evaluations, fixed box; "
          "ratio = devlearn / nevergrad alone")
    print(f"{'function':<11}{'dim':>4} {'method':<12}{'devlearn':>12}{'nevergrad':>12}{'ratio':>8}")
    for fname in functions:
        for dim in dims:
            fn = get_function(fname, dim)
            for method in methods:
                ours = np.median([
                    best(fn, optimizers.get(f"ng:{method}")(dim, optimizer_rng(seed), {"budget": budget}),
                         budget, fn.box) for seed in range(seeds)])  # budget announced as alone
                alone = np.median([nevergrad_alone(fn, method, budget, seed) for seed in range(seeds)])
                print(f"{fname:<11}{dim:>4} {method:<12}{ours:>12.4g}{alone:>12.4g}{ours / alone:>8.2f}")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--optimizers", default=",".join(DEFAULT_OPTIMIZERS), help="comma-separated registry names")
    p.add_argument("--functions", default=",".join(FUNCTIONS))
    p.add_argument("--dims", default="10,153")
    p.add_argument("--boxes", default="fixed,growing")
    p.add_argument("--budget", type=int, default=200 + 30 * 300, help="rollouts per run (default: the paper's)")
    p.add_argument("--seeds", type=int, default=3)
    p.add_argument("--nevergrad", action="store_true", help="devlearn's ng:<Name> next to nevergrad alone")
    p.add_argument("--methods", default=",".join(NEVERGRAD_METHODS), help="nevergrad names for --nevergrad")
    p.add_argument("--widen", choices=["keep", "scale"], help="the widen option of every optimizer listed "
                   "(cma, pi2, pgpe take it; default: each one's own)")
    args = p.parse_args(argv)
    if args.nevergrad:
        t0 = time.perf_counter()
        nevergrad_table(args.methods.split(","), args.functions.split(","), [int(d) for d in args.dims.split(",")],
                        args.budget, args.seeds)
        print(f"({time.perf_counter() - t0:.0f} s)")
        return 0
    names = args.optimizers.split(",")
    options = {"widen": args.widen} if args.widen else None
    for n in names:
        optimizers.get(n)  # fail early on a misspelled name
    dims = [int(d) for d in args.dims.split(",")]
    rows = []
    t0 = time.perf_counter()
    for fname in args.functions.split(","):
        for dim in dims:
            fn = get_function(fname, dim)
            for box_kind in args.boxes.split(","):
                box = fn.box if box_kind == "fixed" else growing_box(fn)
                cells = []
                for name in names:
                    losses = [
                        best(fn, make(name, dim, seed, args.budget, options), args.budget, box)
                        for seed in range(args.seeds)
                    ]
                    cells.append(float(np.median(losses)))
                rows.append((fname, dim, box_kind, cells))
    width = max(12, *(len(n) + 1 for n in names))
    print(f"best loss (median of {args.seeds} seeds) after {args.budget} evaluations; minimum 0 everywhere")
    print(f"{'function':<11}{'dim':>4} {'box':<8}" + "".join(f"{n:>{width}}" for n in names))
    for fname, dim, box_kind, cells in rows:
        print(f"{fname:<11}{dim:>4} {box_kind:<8}" + "".join(f"{c:>{width}.3g}" for c in cells))
    print(f"({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
