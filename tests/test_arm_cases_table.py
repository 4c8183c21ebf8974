"""benchmarks/arm_cases_table.py reads the report's tests the right way round."""

from pathlib import Path

import pandas as pd
import pytest

import devlearn  # noqa: F401  (imported first: the checkout on the path below must not shadow the installed package)

ROOT = Path(__file__).resolve().parent.parent


def test_a12_is_the_chance_that_the_case_costs_less_than_none(monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT))  # the benchmarks are scripts of the checkout, not of the package
    from benchmarks.arm_cases_table import case_table, markdown

    summary = pd.DataFrame({"algorithm": ["pi2"] * 3, "case": ["case1", "case2", "none"], "runs": [20] * 3,
                            "best_median": [-0.001, -0.05, -0.01], "best_low": [-0.002, -0.06, -0.02],
                            "best_high": [-0.0005, -0.04, -0.005], "fall_rate_mean": [0.0, 0.5, 0.1],
                            "psi_median": [4.0] * 3})
    tests = pd.DataFrame({"family": ["pi2: cases"] * 2, "metric": ["final best distance"] * 2,
                          "A": ["case1", "none"], "B": ["none", "case2"], "A12": [0.9, 0.8],
                          "p_holm": [0.001, 0.2]})
    t = case_table(summary, tests, 0.05).set_index("case")
    assert t.loc["case1", "median_cost"] == pytest.approx(0.001) and t.loc["case1", "cost_ci_high"] == 0.002
    assert t.loc["case1", "vs_none"] == "helps" and t.loc["case1", "A12_vs_none"] == 0.9
    assert t.loc["case2", "A12_vs_none"] == pytest.approx(0.2)
    assert t.loc["case2", "vs_none"].startswith("not detected (80 % power only from A12 >= 0.")  # never "no difference"
    assert "(baseline)" in markdown(t.reset_index())
