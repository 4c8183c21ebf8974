"""benchmarks/fig7_measures.py and order_amplitude.py: the kept Fig. 7 runs read with the way-there
measures, and the psi at which case 1's whole space is open."""

from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
KEPT = ROOT / "benchmarks" / "results" / "fig7_clocks" / "campaigns"


def test_the_order_family_reads_falls_and_time_to_target_from_the_kept_runs(monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT))  # the benchmarks are scripts of the checkout, not of the package
    from benchmarks import fig7_measures as F

    frame = pd.concat([F.load("linear/paper", str(KEPT / "linear-paper")),
                       F.load("linear/tip-first", str(KEPT / "linear-tip-first"))], ignore_index=True)
    assert len(frame) == 40
    comps = {(c.family, c.a): c for c in F.comparisons(frame)}
    falls = comps[("order/fall_share", "case1 paper")]
    assert len(falls.sample_a) == len(falls.sample_b) == 5
    assert falls.sample_a.max() < falls.sample_b.min()  # the paper order falls less in every seed (the page's table)
    reeval = [c for c in F.comparisons(frame) if c.metric.startswith("reeval")]
    assert not reeval  # without re-evaluation tables no re-evaluated measure is tested
    cells = F.cell_table(frame, np.random.default_rng(0))
    row = cells[(cells["order"] == "paper") & (cells["case"] == "case1")].iloc[0]
    assert row["final_best"] == np.median(frame[(frame["order"] == "paper") & (frame["case"] == "case1")]["final_best"])


def test_psi_full_opens_case_1s_last_group_wholly(monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT))
    from benchmarks.order_amplitude import psi_full
    from devlearn.maturation import CASES

    psi = psi_full()
    assert abs(psi - 9.1034) < 1e-3
    assert CASES["case1"].fraction(psi, np.arange(1, 9)).min() >= 1 - 1e-9
    assert CASES["case1"].fraction(psi - 0.1, np.arange(1, 9)).min() < 1
