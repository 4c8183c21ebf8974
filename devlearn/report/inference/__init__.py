"""Statistics that let a comparison decide: an exact Mann-Whitney test that handles ties, A12 with a
bootstrap interval, equivalence (TOST) on A12, the power of the declared test, verdicts in words,
declared families of tests with Holm's correction, Friedman's test with a critical-difference diagram,
and a seed planner; one module each (:mod:`.ranks`, :mod:`.effect`, :mod:`.power`, :mod:`.verdicts`,
:mod:`.friedman`, :mod:`.planner`), read here as one.

Pure functions on numpy arrays and pandas frames (:func:`cd_diagram` alone writes a file). Every random
draw comes from the ``numpy.random.Generator`` the caller passes, never the global RNG, so a result is
reproducible from the generator's seed.

Conventions:

* values may be ``-inf`` / ``+inf`` (ranked below / above every finite value, e.g. runs that all fell);
  NaN is refused (``ValueError``): a missing run is not a rank, and dropping it silently would change n;
* Mann-Whitney U is that of the first sample, U = R_x - n(n+1)/2 with midranks, so A12 = U / (n m);
  two-sided p = 2 min(P(U <= u), P(U >= u)), capped at 1, under the permutation distribution of the
  observed values (midranks, ties kept): scipy's convention for its exact test and its
  ``permutation_test``; with ties that distribution need not be symmetric, and doubling the smaller
  tail keeps every p at or above 2 / C(n+m, n) (2/252 = 0.0079 at 5 vs 5, so Holm over k such tests
  can pass only for k <= 6);
* the power of a test is the probability of a significant result (p < alpha / family size, the first
  step of Holm's rule, which a single true effect in a family of m must pass) in the direction of the
  effect.
"""

from __future__ import annotations

from .effect import A12CI, Tost, a12_ci, tost_a12
from .friedman import FriedmanResult, cd_diagram, friedman_cd
from .planner import PLANNER_EXACT_SPLITS, SeedPlan, plan_seeds
from .power import min_detectable_a12, power_at
from .ranks import EXACT, EXACT_TIES, MAX_SPLITS, MONTE_CARLO, MannWhitney, mann_whitney
from .verdicts import DECLARED_COLUMNS, HIGHER, LOWER, Comparison, declared_tests, verdict

__all__ = [
    "A12CI", "DECLARED_COLUMNS", "EXACT", "EXACT_TIES", "HIGHER", "LOWER", "MAX_SPLITS", "MONTE_CARLO", "Comparison",
    "FriedmanResult", "MannWhitney", "Tost", "a12_ci", "cd_diagram", "declared_tests", "friedman_cd", "mann_whitney",
    "PLANNER_EXACT_SPLITS", "SeedPlan", "min_detectable_a12", "plan_seeds", "power_at", "tost_a12", "verdict",
]
