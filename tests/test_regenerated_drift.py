"""benchmarks/regenerated_drift.py tells a regenerated run that is the kept one to rounding from one
that became another run: a page re-evaluating regenerated best points must know which it measures."""

from pathlib import Path

import numpy as np
import pandas as pd

import devlearn  # noqa: F401  (imported first: the checkout on the path below must not shadow the installed package)

ROOT = Path(__file__).resolve().parent.parent


def _campaign(root: Path, runs: dict[str, pd.DataFrame]) -> Path:
    folder = root / "dataset" / "iterations" / "optimizer=hill-climber"
    folder.mkdir(parents=True)
    for run_id, df in runs.items():
        df.assign(run_id=run_id).to_parquet(folder / f"{run_id}.parquet", index=False)
    return root


def _run(n: int = 6) -> pd.DataFrame:
    it = np.arange(n)
    return pd.DataFrame({"iteration": it, "evaluations": 200 + 30 * it, "fall_rate": np.linspace(0, 0.5, n),
                         "n_released": np.minimum(it, 3), "psi": 0.1 * it, "psi_next": 0.1 * (it + 1),
                         "best_fitness": 0.01 * it, "global_best_fitness": 0.01 * it})


def test_rounding_is_the_kept_run_and_a_flipped_fall_is_another(monkeypatch, tmp_path):
    monkeypatch.syspath_prepend(str(ROOT))
    from benchmarks.regenerated_drift import main

    rounded, flipped, moved = _run(), _run(), _run()
    rounded["psi"] *= 1 + 1e-13
    flipped.loc[3, "fall_rate"] += 1 / 30  # one rollout of iteration 3 fell on one side only
    moved.loc[4, "global_best_fitness"] *= 1 + 1e-6
    kept = _campaign(tmp_path / "kept", {"a": _run(), "b": _run(), "c": _run(), "d": _run()})
    regen = _campaign(tmp_path / "regen", {"a": rounded, "b": flipped, "c": moved})
    table = main([str(kept), str(regen), "--out", str(tmp_path / "drift.csv")]).set_index("run_id")
    assert table.loc["a", "verdict"] == "kept run, to rounding" and table.loc["a", "max_relative_difference"] < 1e-12
    assert table.loc["b", "verdict"] == "another run" and table.loc["b", "first_iteration_apart"] == 3
    assert table.loc["c", "verdict"] == "another run" and table.loc["c", "first_iteration_apart"] == 4
    assert table.loc["d", "verdict"] == "not regenerated yet"
    assert (tmp_path / "drift.csv").is_file()
