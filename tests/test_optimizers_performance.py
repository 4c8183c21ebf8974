"""Evidence that each optimizer works: on shifted sphere, Rosenbrock and Rastrigin
in 10 and 153 dimensions, through the optimizer contract, at the same rollout budget as
random-search, every optimizer beats it by an asserted margin; CMA-ES reaches 1e-8 on the 10-D sphere.

Budgets and margins. Each run is 3,000 rollouts (a third of the paper's 9,200, to keep the suite
fast); a cell compares medians over 3 seeds. Random search's best-of-3,000 is very concentrated in
153 dimensions (Rastrigin: 2639 +/- 20 over seeds), so a ratio of 0.9 there is more than ten of its
standard deviations; elsewhere the margins are 0.7 (153-D sphere and Rosenbrock, where nevergrad's
PSO is the weakest at about 0.6) and 0.1 or 0.75 in 10-D. Measured ratios are printed by
``benchmarks/optimizers_table.py``.

``ng:<Name>`` runs nevergrad on its own bounds; it is held to what a nevergrad user gets: within 3x
of nevergrad alone.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from devlearn import minimize
from devlearn.registry import optimizers
from devlearn.seeding import optimizer_rng
from devlearn.testfunctions import get_function, growing_box, nevergrad_alone

BUDGET = 3000
SEEDS = (0, 1, 2)
OPTIMIZERS = ["cma", "pso", "pi2", "pgpe"]
MARGIN = {  # optimizer median <= MARGIN * random-search median
    ("sphere", 10): 0.1, ("rosenbrock", 10): 0.1, ("rastrigin", 10): 0.75,
    ("sphere", 153): 0.7, ("rosenbrock", 153): 0.7, ("rastrigin", 153): 0.9,
}


def run(fn, optimizer, budget, box):
    """``optimizer`` on the test function ``fn`` through devlearn.minimize (its result)."""
    return minimize(fn, bounds=fn.box, optimizer=optimizer, budget=budget, vectorized=True, box=box)


@functools.lru_cache(maxsize=None)
def median_best(name: str, fname: str, dim: int, growing: bool = False) -> float:
    fn = get_function(fname, dim)
    box = growing_box(fn) if growing else fn.box
    return float(np.median([
        run(fn, optimizers.get(name)(dim, optimizer_rng(seed)), BUDGET, box).fun for seed in SEEDS
    ]))


@pytest.mark.slow
@pytest.mark.parametrize("fname,dim", list(MARGIN))
@pytest.mark.parametrize("name", OPTIMIZERS)
def test_beats_random_search_at_equal_budget(name, fname, dim):
    ours, floor = median_best(name, fname, dim), median_best("random-search", fname, dim)
    assert ours <= MARGIN[fname, dim] * floor, f"{name} {ours:.4g} vs random-search {floor:.4g}"


@pytest.mark.slow
@pytest.mark.parametrize("fname", ["sphere", "rastrigin"])
@pytest.mark.parametrize("name", OPTIMIZERS)
def test_beats_random_search_in_a_growing_box(name, fname):
    """10-D, the box released in 5 groups from 10 % of the domain (the optimum is outside it at first)."""
    ours, floor = median_best(name, fname, 10, True), median_best("random-search", fname, 10, True)
    # Rastrigin: PGPE's sigma, stretched with the box (widen=scale), is at 0.62 after 3,000 rollouts
    # (0.2 at 9,200); random search's best-of-3,000 varies by ~10 % over seeds in 10-D
    margin = {"sphere": 0.5, "rastrigin": 0.7}[fname]
    assert ours <= margin * floor, f"{name} {ours:.4g} vs random-search {floor:.4g}"


def test_cma_reaches_1e_8_on_the_10d_sphere():
    fn = get_function("sphere", 10)
    for seed in SEEDS:
        result = run(fn, optimizers.get("cma")(10, optimizer_rng(seed)), 2000, fn.box)
        assert result.fun < 1e-8, (seed, result.fun)


def test_the_budget_is_exact_whatever_the_batch_size():
    fn = get_function("sphere", 3)
    for name, opts in [("cma", {"popsize": 7}), ("pso", {"batch_size": 30}), ("pgpe", {"pairs": 4})]:
        r = run(fn, optimizers.get(name)(3, optimizer_rng(0), opts), 100, fn.box)
        assert r.nfev == 100 and r.trace[-1][0] == 100


@pytest.mark.slow
@pytest.mark.parametrize("method", ["TwoPointsDE", "PSO"])
@pytest.mark.parametrize("fname", ["sphere", "rosenbrock"])
def test_nevergrad_through_devlearn_is_within_3x_of_nevergrad_alone(method, fname):
    """10-D, 1,000 evaluations, median of 3 seeds (the bar this adapter was held to; the table measures 20-D and NGOpt)."""
    fn = get_function(fname, 10)
    ours = np.median([run(fn, optimizers.get(f"ng:{method}")(10, optimizer_rng(s)), 1000, fn.box).fun
                      for s in SEEDS])
    alone = np.median([nevergrad_alone(fn, method, 1000, s) for s in SEEDS])
    assert ours <= 3 * alone, f"ng:{method} {ours:.4g} vs nevergrad alone {alone:.4g}"
