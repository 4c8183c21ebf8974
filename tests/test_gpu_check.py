"""benchmarks/gpu_check.py's jax-free parts: the known gaits it carries to the device, and the
budget that keeps each stage inside a lent machine's minutes. The stages themselves need JAX and
MJX (``--reduced`` runs them on JAX's CPU backend)."""

from __future__ import annotations

import math
import time

import numpy as np

from benchmarks._report import Report
from benchmarks.gpu_check import Budget, known_gaits
from devlearn.oracles.acroban import AcrobanOracle


def test_the_known_gaits_are_kept_best_gaits_of_the_acroban_default_oracle():
    dim = AcrobanOracle({"t_end": 0.1}).layout.dim
    gaits, runs = known_gaits(16, dim)
    assert gaits.shape == (16, dim) and len(set(runs)) == 16
    assert np.isfinite(gaits).all()
    assert gaits.tobytes() == known_gaits(16, dim)[0].tobytes()  # the same gaits every time


def test_a_stage_that_would_overrun_the_budget_is_not_started_and_says_so():
    rep = Report("gpu_check.py")
    budget = Budget(100.0, rep, None, watchdog=False)  # the watchdog would end the test process
    assert budget.fits("throughput", 50.0)
    assert not budget.fits("solver variant", 150.0)
    assert rep.lines[-1].startswith("solver variant: not run (150 s needed")
    time.sleep(0.05)
    assert 99.0 < budget.left() < 99.96  # counted from the budget's start
    assert math.isinf(Budget(math.inf, rep, None).left())
