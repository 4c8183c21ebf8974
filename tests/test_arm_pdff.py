"""benchmarks/arm_pdff.py's statistics: peaks with their ties, the papers' curve, the profiles' options."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

# the benchmarks are scripts of the checkout, not of the installed package (pytest's console script
# does not put the checkout on the path)
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from benchmarks.arm_pdff import optimizer_options, papers_curve, peaks, rho_of_peaks  # noqa: E402


def test_a_peak_within_the_tolerance_of_another_is_a_tie():
    curves = np.array([[0.1, 0.5], [0.3, 0.5 * (1 + 1e-12)], [0.2, 0.1]])
    peak, gap = peaks(curves, rtol=1e-9)
    assert list(peak) == [1, -1] and gap < 1e-9
    assert math.isnan(rho_of_peaks(peak))
    peak, gap = peaks(curves, rtol=1e-15)  # below the gap: the larger one wins
    assert list(peak) == [1, 1] and gap > 0
    assert rho_of_peaks(np.array([0, 3, 7])) == 1.0


def test_the_papers_curve_averages_runs_then_normalises_each_update():
    largest = np.array([[[1.0, 3.0], [2.0, 2.0]], [[3.0, 1.0], [4.0, 0.0]]])  # 2 runs, 2 updates, 2 joints
    assert np.allclose(papers_curve(largest), [[0.5, 0.5], [0.75, 0.25]])


def test_the_page_profile_keeps_its_options_and_the_2017_one_takes_the_codes():
    assert optimizer_options("pi2", 20, 0.0024) == {"batch_size": 20, "eliteness": 10.0, "learning_rate": 1.0,
                                                    "sigma0": 0.0024, "min_std": 0.0024}
    assert optimizer_options("cma", 20, 0.0024) == {"popsize": 20, "diagonal": False, "sigma0": 0.0024}
    code = optimizer_options("pi2", 20, width=92.0, covar_bounds=(0.05, 0.05, 10.0), first_is_mean=True,
                             code_start=True)
    assert code["covar_bounds"] == (0.05, 0.05, 10.0) and code["covar_block"] == 5 and code["covar_init"] == 0.05
    assert code["first_is_mean"]
    cma = optimizer_options("cma-sep", 20, width=92.0, covar_bounds=(0.05, 0.05, 10.0), code_start=True)
    assert cma["diagonal"] and np.isclose(cma["sigma0"], math.sqrt(0.05) / 92) and cma["min_std"] == cma["sigma0"]
    assert np.isclose(cma["max_std"], math.sqrt(10) / 92)


def test_a_joint_frozen_throughout_ties_and_is_left_out_of_the_cases_rho():
    from benchmarks.arm_cases_table import rho_of_peaked
    from benchmarks.arm_pdff import run_statistics

    updates = np.arange(30.0)[:, None]
    shares = np.hstack([np.exp(-((updates - c) ** 2) / 20) for c in (3, 10, 20)] + [np.zeros((30, 1))])
    peak = run_statistics(shares, 1)[0]
    assert list(peak) == [3, 10, 20, -1]  # the frozen hand's share is 0 at every update: a tie, not update 1
    assert rho_of_peaked(peak) == 1.0 and math.isnan(rho_of_peaks(peak))
