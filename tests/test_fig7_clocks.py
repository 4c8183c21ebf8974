"""benchmarks/fig7_clocks.py pools one cell's seeds from several campaign directories, once each."""

import json
from pathlib import Path

import pandas as pd
import pytest

import devlearn  # noqa: F401  (imported first: the checkout on the path below must not shadow the installed package)

ROOT = Path(__file__).resolve().parent.parent


def _campaign(path: Path, case: str, seeds: list[int], curve: list[float]) -> Path:
    for seed in seeds:
        rd = path / "runs" / f"hill-climber__gradient__{case}__seed{seed}"
        rd.mkdir(parents=True)
        (rd / "manifest.json").write_text(json.dumps({"config": {"case": case, "seed": seed}}))
        (rd / "summary.json").write_text(json.dumps({"best_fitness": curve[-1] + seed / 100, "fall_rate": 0.1,
                                                     "psi_final": 0.5}))
        pd.DataFrame({"iteration": range(len(curve)), "best_fitness": curve}).to_parquet(rd / "iterations.parquet")
    return path


@pytest.fixture
def fig7_clocks(monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT))  # the benchmarks are scripts of the checkout, not of the package
    from benchmarks import fig7_clocks

    return fig7_clocks


def test_a_label_given_twice_pools_its_seeds(tmp_path, fig7_clocks):
    old = _campaign(tmp_path / "three", "case1", [0, 1, 2], [0.01, 0.12, 0.31])
    new = _campaign(tmp_path / "two", "case1", [3, 4], [0.01, 0.02, 0.05])
    runs = pd.concat([fig7_clocks.load_runs("gradient/paper", d) for d in (old, new)], ignore_index=True)
    assert fig7_clocks.duplicate_seeds(runs) == ""
    cell = fig7_clocks.cell_table(runs).iloc[0]
    assert cell["seeds"] == 5 and cell["best_median_m"] == pytest.approx(0.31)  # of 0.08, 0.09, 0.31, 0.32, 0.33
    assert cell["to_10cm"] == "1 (3/5)" and cell["to_30cm"] == "2 (3/5)"


def test_a_seed_found_in_two_directories_is_named(tmp_path, fig7_clocks):
    a = _campaign(tmp_path / "a", "case3", [0, 1], [0.1, 0.2])
    b = _campaign(tmp_path / "b", "case3", [1, 2], [0.1, 0.2])
    runs = pd.concat([fig7_clocks.load_runs("linear/paper", d) for d in (a, b)], ignore_index=True)
    assert fig7_clocks.duplicate_seeds(runs) == "linear/paper case3 seed 1"


def test_a_case_given_by_its_formula_is_a_cell_after_the_papers(tmp_path, fig7_clocks):
    runs = pd.concat([fig7_clocks.load_runs("gradient/paper", _campaign(tmp_path / c, c, [0], [0.0, 0.1]))
                      for c in ("alpha=0.5,beta=1.0708,D=2", "case1", "none")], ignore_index=True)
    cells = fig7_clocks.cell_table(runs)
    assert list(cells["case"]) == ["case1", "none", "alpha=0.5,beta=1.0708,D=2"]
    fig7_clocks.figure(runs, "gradient", tmp_path / "curves")
    assert (tmp_path / "curves.png").stat().st_size > 0


def test_two_clocks_in_one_order_are_tested_case_by_case(tmp_path, fig7_clocks):
    runs = pd.concat([fig7_clocks.load_runs("gradient/paper", _campaign(tmp_path / "g", "case1", [0, 1, 2], [0.0, 0.01])),
                      fig7_clocks.load_runs("linear/paper", _campaign(tmp_path / "l", "case1", [0, 1, 2], [0.0, 0.4]))],
                     ignore_index=True)
    clock = fig7_clocks.tests(runs).query("family == 'clock'")
    assert len(clock) == 1 and clock.iloc[0]["clock"] == "gradient vs linear"
    assert clock.iloc[0]["A12"] == 0.0  # every linear run beats every gradient run


def _fallen(path: Path, case: str, seeds: list[int], n_iterations: int) -> Path:
    """Runs in which every rollout fell: no best (summary None), no best-so-far curve (NaN)."""
    for seed in seeds:
        rd = path / "runs" / f"hill-climber__linear__{case}__seed{seed}"
        rd.mkdir(parents=True)
        (rd / "manifest.json").write_text(json.dumps({"config": {"case": case, "seed": seed}}))
        (rd / "summary.json").write_text(json.dumps({"best_fitness": None, "fall_rate": 1.0, "psi_final": 4.0}))
        pd.DataFrame({"iteration": range(n_iterations), "best_fitness": [float("nan")] * n_iterations}).to_parquet(
            rd / "iterations.parquet")
    return path


def test_the_legend_says_where_every_rollout_fell_and_the_iterations_are_whole(tmp_path, fig7_clocks):
    """A cell with no line to draw says why in its legend entry (it named a line that was not
    there); a cell where some runs never stood says how many; the iteration axis ticks integers only."""
    import matplotlib.pyplot as plt

    runs = pd.concat([fig7_clocks.load_runs("linear/paper", _campaign(tmp_path / "c1", "case1", [0, 1], [0.0, 0.1, 0.2])),
                      fig7_clocks.load_runs("linear/paper", _fallen(tmp_path / "none", "none", [0, 1], 3)),
                      fig7_clocks.load_runs("linear/paper", _fallen(tmp_path / "c3", "case3", [1], 3)),
                      fig7_clocks.load_runs("linear/paper", _campaign(tmp_path / "c3b", "case3", [0], [0.0, 0.1, 0.3]))],
                     ignore_index=True)
    fig = fig7_clocks.draw(runs, "linear")
    (ax,) = fig.axes
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "none paper (n=2, every rollout fell)" in labels
    assert "case1 paper (n=2, band: range)" in labels
    assert "case3 paper (n=2, band: range, every rollout fell in 1 of 2 runs)" in labels
    ticks = [t for t in ax.get_xticks() if ax.get_xlim()[0] <= t <= ax.get_xlim()[1]]
    assert len(ticks) >= 2 and all(float(t).is_integer() for t in ticks), ticks  # 2 iterations: 0, 1, 2, not 0.25
    plt.close(fig)
