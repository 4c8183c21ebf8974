"""benchmarks/case1_above.py reads when psi passed each mark and how often the late rollouts fell."""

import json
from pathlib import Path

import numpy as np
import pandas as pd

import devlearn  # noqa: F401  (imported first: the checkout on the path below must not shadow the installed package)

ROOT = Path(__file__).resolve().parent.parent


def test_psi_marks_best_and_late_falls(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT))  # the benchmarks are scripts of the checkout, not of the package
    from benchmarks.case1_above import load, markdown

    run = tmp_path / "runs" / "hill-climber__gradient__case1__seed0"
    run.mkdir(parents=True)
    (run / "manifest.json").write_text(json.dumps({"config": {"case": "case1", "seed": 0}}))
    (run / "summary.json").write_text(json.dumps({"best_fitness": 0.3, "psi_final": 4.5, "fall_rate": 0.5}))
    n = 200
    psi = np.linspace(0.0, 4.5, n)  # passes 0.5 at iteration 23, 1 at 45, 2 at 89, 4 at 177
    best = np.minimum(np.arange(n) / 100, 0.3)  # 0.3 first at iteration 30
    falls = np.where(np.arange(n) >= 100, 0.9, 0.1)  # the last 100 iterations fell at 0.9
    pd.DataFrame({"iteration": np.arange(n), "psi": psi, "best_fitness": best, "fall_rate": falls,
                  "evaluations": 30 * np.arange(1, n + 1)}).to_parquet(run / "iterations.parquet")
    (row,) = load("c", tmp_path, "case1")
    assert (row["psi_0.5_at"], row["psi_1_at"], row["psi_2_at"], row["psi_4_at"]) == (23, 45, 89, 177)
    assert row["found_at"] == 30 and abs(row["falls_late"] - 0.9) < 1e-12
    assert load("c", tmp_path, "case2") == []  # another case's runs are not read
    table = markdown(pd.DataFrame([{k: v for k, v in row.items() if k != "_its"}]).rename(
        columns=lambda c: c.replace(".", "_")))
    assert "| c | 0 | 0.300 | 30 (0.68) | 23 / 45 / 89 / 177 | 4.50 | 50% (90%) |" in table
