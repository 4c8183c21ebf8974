"""The tow measures where people read them: the trolley's report table (each run's best rollout,
median per cell), the outcome lines of ``devlearn run``, and records written before the measures
("not recorded", never 0)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from devlearn import registry
from devlearn.attachments.trolley import report as trolley_report
from devlearn.campaign import Execution, parse_campaign, run_campaign
from devlearn.maturation import MotorSpace, get_case
from devlearn.narrative import describe
from devlearn.report import make_report
from devlearn.report.data import CampaignData, load_campaign_data
from devlearn.rundir import RunDirectory

TOW = ("metric.trolley_travel", "metric.beyond_lead", "metric.hand_pull")


def _data(evs: pd.DataFrame) -> CampaignData:
    runs = evs.drop_duplicates("run_id").reset_index(drop=True)
    record = {"grid": {"cases": ["case3"]}, "runs": list(runs["run_id"])}
    return CampaignData(None, record, runs, pd.DataFrame(), evs, {}, {})  # type: ignore[arg-type]


def _evs() -> pd.DataFrame:
    """Three runs: ``a`` whose lowest loss is not its furthest rollout, ``b`` with a tie, ``c`` where none stood."""
    evs = pd.DataFrame({
        "run_id": ["a", "a", "a", "b", "b", "b", "c"], "seed": [0, 0, 0, 1, 1, 1, 2],
        "evaluation": [0, 1, 2, 0, 1, 2, 0], "iteration": [0, 0, 1, 0, 0, 1, 0],
        "status": ["ok", "ok", "fell", "ok", "ok", "ok", "fell"],
        "fitness": [0.30, 0.20, 0.90, 0.10, 0.10, 0.05, 0.50],
        "loss": [-0.10, -0.25, 1.0, -0.10, -0.10, -0.05, 1.5],
        "metric.trolley_travel": [0.31, 0.21, 0.0, 0.11, 0.12, 0.0, 0.0],
        "metric.beyond_lead": [-0.06, -0.16, 0.0, -0.26, -0.27, 0.0, 0.0],
        "metric.hand_pull": [5.0, 3.0, 0.0, 1.0, 1.5, 0.0, 0.0],
    })
    return evs.assign(algorithm="hc", optimizer="hc", case="case3")


def test_each_runs_best_is_the_loops_and_the_cell_takes_their_median():
    data = _data(_evs())
    best = trolley_report.best_rollouts(data)
    assert list(best["run_id"]) == ["a", "b"]  # c: none stood
    assert list(best["evaluation"]) == [1, 0]  # a: the lowest loss, not the furthest; b: the earlier of a tie
    (row,) = trolley_report.tow_table(data).to_dict("records")
    assert (row["runs"], row["best_runs"]) == (3, 2)
    assert row["fitness"] == pytest.approx((0.20 + 0.10) / 2)
    assert row["trolley_travel"] == pytest.approx((0.21 + 0.11) / 2)
    assert row["beyond_lead"] == pytest.approx((-0.16 - 0.26) / 2)
    assert row["hand_pull"] == pytest.approx((3.0 + 1.0) / 2)
    shown = trolley_report.tow_shown(trolley_report.tow_table(data), "optimizer").iloc[0]
    assert shown["runs with a best"] == "2 of 3" and shown["beyond the lead (m)"] == "-0.210"
    assert shown["hand pull (N)"] == "+2.00"


def test_a_curriculum_runs_best_is_of_its_last_stage():
    evs = _evs().assign(stage=["easy", "easy", "hard", "easy", "hard", "hard", "easy"])
    best = trolley_report.best_rollouts(_data(evs))
    assert list(zip(best["run_id"], best["evaluation"])) == [("b", 1)]  # a's last stage has no rollout that stood
    fixed = _evs().assign(stage=None)  # a grid's fixed-task line beside staged ones: no stage name
    assert list(trolley_report.best_rollouts(_data(fixed))["evaluation"]) == [1, 0]


def test_records_without_the_measures_say_not_recorded_never_zero():
    evs = _evs()
    old = evs.drop(columns=list(TOW))
    assert trolley_report.has_trolley(_data(old.assign(**{"metric.hand_support": 0.0})))
    assert not trolley_report.has_trolley(_data(old))  # no trolley metric at all: no section
    shown = trolley_report.tow_shown(trolley_report.tow_table(_data(old)), "optimizer").iloc[0]
    assert shown["trolley travel (m)"] == shown["beyond the lead (m)"] == shown["hand pull (N)"] == "not recorded"
    # an extended campaign: one run recorded before the measures (NaN in the columns), one after
    mixed = evs.copy()
    mixed.loc[mixed["run_id"] == "b", list(TOW)] = np.nan
    shown = trolley_report.tow_shown(trolley_report.tow_table(_data(mixed)), "optimizer").iloc[0]
    assert shown["hand pull (N)"] == "+3.00 (1 of 2 runs)"
    none_stood = _data(evs[evs["run_id"] == "c"])
    assert trolley_report.tow_shown(trolley_report.tow_table(none_stood), "optimizer").iloc[0]["hand pull (N)"] == "—"


def test_the_outcome_lines_say_how_much_of_the_best_is_the_trolleys():
    (line,) = trolley_report.outcome_lines({"trolley_travel": 0.615, "beyond_lead": 0.2796, "hand_pull": 0.5603})
    assert "28.0 cm beyond its lead" in line and "travelled 61.5 cm" in line and "+0.56 N" in line
    (old,) = trolley_report.outcome_lines({"hand_support": 0.03, "trolley_free_at": None})
    assert old.count("not recorded") == 3
    assert trolley_report.outcome_lines({"energy": 1.0}) == []  # a robot without a trolley
    oracle = registry.oracles.get("synthetic")()
    space = MotorSpace(oracle.layout, get_case("case1"))
    summary = {"best_fitness": 0.64, "psi_final": 1.0, "status_counts": {"ok": 10}}
    lines = describe(summary, oracle, space, neutral=0.014, best_metrics={"trolley_travel": 0.615,
                                                                         "beyond_lead": 0.2796, "hand_pull": 0.56})
    assert lines[0].startswith("best distance walked 64.0 cm") and "beyond its lead" in lines[1]
    assert not any("trolley" in s for s in describe(summary, oracle, space, neutral=0.014))


@pytest.fixture(scope="module")
def staged(tmp_path_factory):
    """A small Acroban campaign with the trolley always, never, and withdrawn after a stage."""
    root = tmp_path_factory.mktemp("tow") / "campaign"
    campaign = parse_campaign({"grid": {
        "oracle": "acroban", "cases": ["case1"], "seeds": 1, "iterations": 2, "oracle_options": {"t_end": 1.0},
        "optimizers": [{"name": "hill-climber", "options": {"initial_samples": 6, "batch_size": 3}}],
        "curricula": [{"name": "fixed", "label": "trolley-always"}, {"name": "no-trolley"},
                      {"name": "trolley-withdrawal", "label": "staged",
                       "options": {"success_distance": 0.001, "patience": 1}}]}})
    run_campaign(campaign, root, execution=Execution(workers=1))
    return root


@pytest.mark.slow
def test_the_report_shows_the_tow_of_each_runs_best_beside_its_distance(staged):
    data = load_campaign_data(staged)
    best = trolley_report.best_rollouts(data)
    assert len(best) >= 2
    for _, row in best.iterrows():  # the report's best of a run is its best.json
        _, rec = RunDirectory(staged / "runs" / row["run_id"]).best()
        assert row["fitness"] == rec["fitness"]
        for col in TOW:
            assert row[col] == rec["metrics"][col.removeprefix("metric.")]
    res = make_report(staged, formats=("md",), n_resamples=200)
    md = (res.path / "report.md").read_text()
    assert "| case | curriculum | runs with a best | best distance (m) | trolley travel (m) |" in md
    table = pd.read_csv(res.files["figures/trolley_tow.csv"]).set_index("line")
    assert (table["best_runs"] == 1).all()
    alone, held = table.loc["no-trolley"], table.loc["trolley-always"]
    assert abs(alone["trolley_travel"]) < 1e-9 and alone["hand_pull"] == 0.0  # no trolley: no travel, no pull
    assert alone["beyond_lead"] == alone["fitness"]  # and no lead
    # a case-1 gait at psi 0 barely moves: about minus the 1 s lead beyond it, pulled forward by the trolley
    assert held["beyond_lead"] == pytest.approx(held["fitness"] - 0.04 * 1.0, abs=1e-12)
    assert held["hand_pull"] > 0 and 0 < held["trolley_travel"] < 0.04
