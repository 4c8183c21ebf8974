"""devlearn.report.analysis.cells: the cells of a campaign in the order the summary (and the bootstraps
it draws) goes through them, which benchmarks/compare_table.py follows too."""

from pathlib import Path

import pandas as pd

from devlearn.report.analysis import cells
from devlearn.report.data import CampaignData


def _data(rows: list[tuple[str, str, int]], grid_cases: list[str]) -> CampaignData:
    runs = pd.DataFrame(rows, columns=["algorithm", "case", "seed"])
    empty = pd.DataFrame()
    return CampaignData(Path("."), {"grid": {"cases": grid_cases}}, runs, empty, empty, {}, {})


def test_case_major_in_the_grid_order_optimizers_as_first_seen_empty_cells_left_out():
    data = _data([("cma", "none", 0), ("hill-climber", "case1", 0), ("cma", "case1", 0), ("cma", "case1", 1)],
                 grid_cases=["case1", "case2", "none"])
    got = [(case, alg, list(r["seed"])) for case, alg, r in cells(data)]
    assert got == [("case1", "cma", [0, 1]), ("case1", "hill-climber", [0]), ("none", "cma", [0])]
