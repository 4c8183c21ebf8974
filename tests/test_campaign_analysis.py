"""A campaign's variant axis and its declared analysis: parsing, the pairing rule, the record's
declaration kept as first written, and the per-run measures."""

import copy
import json
import math

import numpy as np
import pandas as pd
import pytest

from devlearn.campaign import parse_campaign
from devlearn.campaign.analysis import analysis_from_record
from devlearn.campaign.engine import run_campaign
from devlearn.campaign.measures import measure_table, parse_measure, run_measure
from devlearn.errors import ConfigError

BASE = {
    "campaign": {"name": "t"},
    "grid": {"oracle": "synthetic", "cases": ["case1", "none"], "seeds": 2, "iterations": 2,
             "optimizers": [{"name": "hill-climber", "options": {"initial_samples": 6, "batch_size": 3}}],
             "variants": [{"label": "plain"}, {"label": "other", "oracle_options": {"max_distance": 0.4}}]},
    "execution": {"workers": 1},
}

ANALYSIS = {
    "comparisons": [
        {"name": "variant", "metrics": ["final_best", "fall_share", "iterations_to:0.1"],
         "a": {"variant": "plain"}, "b": {"variant": "other"}, "margin": 0.14},
        {"name": "vs-none", "family": "maturation", "metrics": "auc", "a": {"case": "case1"}, "b": {"case": "none"},
         "family_by": ["variant"]},
    ],
    "reevaluation": {"rollouts": 3, "conditions": [{"label": "again"}]},
}


def _grid(**over):
    d = copy.deepcopy(BASE)
    d["grid"].update(over)
    return d


def test_variants_make_an_axis_with_their_own_streams_and_options():
    c = parse_campaign(_grid())
    runs = c.runs()
    assert c.n_runs == len(runs) == 1 * 1 * 2 * 2 * 2
    assert {r.variant for r in runs} == {"plain", "other"}
    assert runs[0].run_id == "hill-climber__gradient__plain__case1__seed0"
    keys = {(r.variant, r.case): r.config.run_key for r in runs}
    assert len(set(keys.values())) == 4  # every cell draws its own streams
    assert "2 variants" in c.size_text()
    assert c.grid()["variants"]["other"] == {"label": "other", "oracle_options": {"max_distance": 0.4}}
    assert {r.variant: r.config.oracle_options for r in runs} == {"plain": {}, "other": {"max_distance": 0.4}}


def test_variant_options_merge_over_the_grid_and_a_profile_can_change_them():
    d = _grid(oracle="acroban", oracle_options={"t_end": 1.0})
    d["grid"]["variants"][1]["oracle_options"] = {"trolley_pull": 0.5}
    d["profiles"] = {"half": {"variant_options": {"other": {"trolley_pull": 0.25}}},
                     "smoke": {"oracle": "synthetic"}}
    runs = {r.variant: r.config for r in parse_campaign(d).runs()}
    assert runs["other"].oracle_options == {"t_end": 1.0, "trolley_pull": 0.5}
    assert runs["plain"].oracle_options == {"t_end": 1.0}
    half = {r.variant: r.config for r in parse_campaign(d, profile="half").runs()}
    assert half["other"].oracle_options["trolley_pull"] == 0.25
    smoke = parse_campaign(d, profile="smoke")  # another oracle: the variants keep their labels, not their options
    assert {r.variant: r.config.oracle_options for r in smoke.runs()} == {"plain": {}, "other": {}}


@pytest.mark.parametrize("variants, message", [
    ([{"label": "a"}, {"label": "a"}], "duplicate label"),
    ([{"oracle_options": {}}], "invalid label None"),
    ([{"label": "a", "oracle_optoins": {}}], "unknown key"),
    ([], "non-empty array"),
])
def test_bad_variants_are_one_line(variants, message):
    with pytest.raises(ConfigError, match=message):
        parse_campaign(_grid(variants=variants))


def test_a_typo_in_a_profile_not_chosen_is_refused():
    d = _grid()
    d["profiles"] = {"other": {"seedz": 3}}
    with pytest.raises(ConfigError, match="profiles.other.*seedz"):
        parse_campaign(d)


def test_the_declared_analysis_expands_by_the_pairing_rule():
    d = _grid()
    d["analysis"] = ANALYSIS
    a = parse_campaign(d).analysis
    order, vs_none = a.comparisons
    labels = {"optimizer": ["hill-climber"], "schedule": ["gradient"], "curriculum": [], "variant": ["plain", "other"],
              "case": ["case1", "none"]}
    pairs = order.pairs(labels)
    assert [(p[0]["case"], p[0]["variant"], p[1]["variant"]) for p in pairs] == [
        ("case1", "plain", "other"), ("none", "plain", "other")]
    assert [(p[0]["variant"], p[0]["case"], p[1]["case"]) for p in vs_none.pairs(labels)] == [
        ("plain", "case1", "none"), ("other", "case1", "none")]
    assert order.family == "variant" and vs_none.family == "maturation"
    assert [vs_none.family_of(a) for a, _ in vs_none.pairs(labels)] == ["maturation/plain", "maturation/other"]
    assert order.family_of(pairs[0][0]) == "variant"
    assert order.margin == 0.14
    assert [m.name for m in a.measures] == ["final_best", "fall_share", "iterations_to:0.1", "auc"]
    assert a.reevaluation.condition("again").rollouts == 3


def test_a_list_of_labels_compares_each_against_the_other_side():
    d = _grid(optimizers=[{"name": "hill-climber"}, {"name": "random-search"}, {"name": "cma"}])
    d["analysis"] = {"comparisons": [{"name": "vs-hc", "metrics": ["final_best"], "family_by": ["case"],
                                      "a": {"optimizer": ["random-search", "cma"]}, "b": {"optimizer": "hill-climber"},
                                      "only": {"variant": "plain"}}]}
    c = parse_campaign(d)
    labels = {ax: c.labels(ax) for ax in ("optimizer", "schedule", "curriculum", "variant", "case")}
    comp = c.analysis.comparisons[0]
    pairs = comp.pairs(labels)
    assert [(p[0]["optimizer"], p[1]["optimizer"], p[0]["case"]) for p in pairs] == [
        ("random-search", "hill-climber", "case1"), ("random-search", "hill-climber", "none"),
        ("cma", "hill-climber", "case1"), ("cma", "hill-climber", "none")]
    assert {comp.family_of(p[0]) for p in pairs} == {"vs-hc/case1", "vs-hc/none"}


def test_pairwise_compares_every_pair_of_an_axis():
    d = _grid(optimizers=[{"name": "hill-climber"}, {"name": "random-search"}, {"name": "cma"}])
    d["analysis"] = {"comparisons": [{"name": "opt", "pairwise": "optimizer", "metrics": ["final_best"],
                                      "only": {"case": "case1", "variant": ["plain"]}}]}
    c = parse_campaign(d)
    labels = {ax: c.labels(ax) for ax in ("optimizer", "schedule", "curriculum", "variant", "case")}
    pairs = c.analysis.comparisons[0].pairs(labels)
    assert [(p[0]["optimizer"], p[1]["optimizer"]) for p in pairs] == [
        ("hill-climber", "random-search"), ("hill-climber", "cma"), ("random-search", "cma")]
    assert all(p[0]["case"] == "case1" and p[0]["variant"] == "plain" for p in pairs)


@pytest.mark.parametrize("analysis, message", [
    ({"comparisons": [{"name": "x", "metrics": ["final_bset"], "a": {"case": "case1"}, "b": {"case": "none"}}]},
     "unknown measure 'final_bset'"),
    ({"comparisons": [{"name": "x", "metrics": ["final_best"], "a": {"case": "case9"}, "b": {"case": "none"}}]},
     "unknown label 'case9'"),
    ({"comparisons": [{"name": "x", "metrics": ["final_best"], "a": {"case": "case1"}, "b": {"variant": "plain"}}]},
     "same axes"),
    ({"comparisons": [{"name": "x", "metrics": ["reeval:noise"], "a": {"case": "case1"}, "b": {"case": "none"}}]},
     "does not declare"),
    ({"comparisons": [{"name": "x", "metrics": ["final_best"], "pairwise": "seed"}]}, "unknown axis"),
    ({"comparisons": [{"name": "x", "metrics": ["final_best"], "a": {"case": "case1"}, "b": {"case": "none"},
                       "margin": 0.7}]}, "margin"),
    ({"comparisons": [{"name": "x", "metric": ["final_best"]}]}, "key 'metric': unknown key"),
    ({"alpha": 1.5}, "alpha"),
    ({"comparisons": [{"name": "x", "metrics": ["final_best"], "a": {"case": "case1"}, "b": {"case": "none"},
                       "family_by": ["case"]}]}, "family_by"),
    ({"reevaluation": {"conditions": [{"label": "a", "rollouts": 0}]}}, "rollouts"),
    ({"reevaluation": {"conditions": [{"label": "a", "jitter": -1}]}}, "jitter"),
    ({"reevaluation": {"points": ["mean"], "conditions": [{"label": "a"}]}}, "points"),
    ({"tests": []}, "key 'tests': unknown key"),
])
def test_bad_declarations_are_one_line(analysis, message):
    d = _grid()
    d["analysis"] = analysis
    with pytest.raises(ConfigError, match=message):
        parse_campaign(d)


def test_the_record_keeps_the_first_declaration_and_an_amendment_apart(tmp_path):
    d = _grid(cases=["case1"], seeds=1, iterations=1)
    d["analysis"] = ANALYSIS | {"comparisons": ANALYSIS["comparisons"][:1]}
    first = parse_campaign(d)
    out = tmp_path / "c"
    run_campaign(first, out, progress=False)
    record = json.loads((out / "campaign.json").read_text())
    declared = analysis_from_record(record)
    assert declared == first.analysis and "amendments" not in record
    run_campaign(first, out, progress=False)  # the same declaration again: nothing amended
    assert "amendments" not in json.loads((out / "campaign.json").read_text())
    d["analysis"] = ANALYSIS | {"alpha": 0.01, "comparisons": ANALYSIS["comparisons"][:1]}
    run_campaign(parse_campaign(d), out, progress=False)
    record = json.loads((out / "campaign.json").read_text())
    assert analysis_from_record(record) == declared  # the declaration before the data stays the declaration
    old_style = copy.deepcopy(record)
    old_style["analysis"]["comparisons"][0]["margin"] = [0.36, 0.64]  # as the first records wrote it
    assert analysis_from_record(old_style).comparisons[0].margin == pytest.approx(0.14)
    fresh = tmp_path / "fresh"
    d["analysis"] = ANALYSIS | {"comparisons": ANALYSIS["comparisons"][:1]}
    run_campaign(parse_campaign(d), fresh, progress=False)
    rec = json.loads((fresh / "campaign.json").read_text())
    rec["analysis"]["comparisons"][0]["margin"] = [0.36, 0.64]
    (fresh / "campaign.json").write_text(json.dumps(rec))
    run_campaign(parse_campaign(d), fresh, progress=False)  # resumed by this version: the same declaration
    assert "amendments" not in json.loads((fresh / "campaign.json").read_text())
    (amendment,) = record["amendments"]
    assert amendment["analysis"]["alpha"] == 0.01 and amendment["runs_finished"] == 2


def _its(best, falls, batch=10, first=20):
    n = len(best)
    ev = np.cumsum([first] + [batch] * (n - 1))
    return pd.DataFrame({"run_id": "r", "iteration": np.arange(n), "evaluations": ev, "best_fitness": best,
                         "fall_rate": falls})


def test_the_way_there_measures():
    its = _its([np.nan, 0.02, 0.05, 0.12, 0.12, 0.31], [1.0, 0.5, 0.0, 0.0, 0.2, 0.4])
    m = {name: run_measure(parse_measure(name), its, floor=-0.01) for name in (
        "final_best", "fall_share", "fall_share_last:2", "iterations_to:0.1", "rollouts_to:0.1", "iterations_to:0.5",
        "auc", "fall_share_last_quarter")}
    assert m["final_best"] == 0.31
    assert m["fall_share"] == pytest.approx((20 * 1.0 + 10 * 0.5 + 10 * 0.2 + 10 * 0.4) / 70)
    assert m["fall_share_last:2"] == pytest.approx(0.3)
    assert m["iterations_to:0.1"] == 3 and m["rollouts_to:0.1"] == 50 and m["iterations_to:0.5"] == math.inf
    assert m["auc"] == pytest.approx((20 * -0.01 + 10 * (0.02 + 0.05 + 0.12 + 0.12 + 0.31)) / 70)
    assert m["fall_share_last_quarter"] == pytest.approx(0.4)  # the last quarter of 70 rollouts starts at 52.5
    never = _its([np.nan, np.nan], [1.0, 1.0])
    assert run_measure(parse_measure("final_best"), never) == -math.inf


def test_the_best_at_an_iteration():
    its = _its([np.nan, 0.02, 0.05, 0.12], [1.0, 0.5, 0.0, 0.0])
    at = {k: run_measure(parse_measure(f"best_at:{k}"), its) for k in (0, 1, 3, 4)}
    assert at[0] == -math.inf and at[1] == 0.02 and at[3] == 0.12  # nothing stood by iteration 0
    assert math.isnan(at[4])  # the run has no iteration 4
    assert parse_measure("best_at:25").better == "higher"


def test_reevaluation_measures_rank_a_failed_rollout_below_every_one_that_stood():
    its = _its([0.1, 0.2], [0.0, 0.0])
    re = pd.DataFrame({"run_id": "r", "condition": ["n"] * 5 + ["m"],
                       "status": ["ok", "failed", "ok", "failed", "ok", "ok"], "fitness": [0.3, 9.0, 0.1, 9.0, 0.2, 0.4]})
    assert run_measure(parse_measure("reeval:n"), its, reevaluation=re) == pytest.approx(0.1)
    assert run_measure(parse_measure("reeval:n:stood"), its, reevaluation=re) == pytest.approx(0.6)
    re.loc[0, "status"] = "failed"
    assert run_measure(parse_measure("reeval:n"), its, reevaluation=re) == -math.inf  # most of them fell
    assert math.isnan(run_measure(parse_measure("reeval:x"), its, reevaluation=re))  # never re-evaluated so
    table = measure_table([parse_measure("final_best"), parse_measure("reeval:m")], its, re)
    assert table.to_dict("records") == [{"run_id": "r", "final_best": 0.2, "reeval:m": 0.4}]


@pytest.mark.parametrize("name", ["order_power.toml", "compare_optimizers_linear.toml", "order_tow.toml", "order_competence.toml",
                                  "order_amplitude_control.toml", "order_slope.toml"])
def test_shipped_declared_campaigns_expand_every_comparison(name):
    from pathlib import Path

    from devlearn.campaign import load_campaign

    path = Path(__file__).resolve().parent.parent / "benchmarks" / name
    for profile in ("paper", "smoke"):
        c = load_campaign(path, profile=profile)
        c.validate()
        labels = {ax: c.labels(ax) for ax in ("optimizer", "schedule", "curriculum", "variant", "case")}
        assert all(comp.pairs(labels) for comp in c.analysis.comparisons), profile
        assert c.analysis.reevaluation is not None and {m.condition for m in c.analysis.measures} - {None} <= {
            cond.label for cond in c.analysis.reevaluation.conditions}


def test_the_report_runs_the_declared_tests_and_keeps_amendments_exploratory(tmp_path):
    from devlearn.report import make_report

    d = _grid(seeds=3)
    d["analysis"] = ANALYSIS
    out = tmp_path / "c"
    run_campaign(parse_campaign(d), out, progress=False)
    d["analysis"] = ANALYSIS | {"comparisons": [dict(ANALYSIS["comparisons"][0], name="late", family="late")]}
    run_campaign(parse_campaign(d), out, progress=False)  # declared again after the runs: an amendment
    res = make_report(out, formats=("md",), n_resamples=200)
    tests = res.tables["declared_tests"]
    declared = tests[tests["status"] == "declared"]
    assert set(declared["family"]) == {"variant", "maturation/plain", "maturation/other"}
    assert len(declared[declared["family"] == "variant"]) == 3 * 2  # 3 measures x 2 cases
    late = tests[tests["family"] == "late"]
    assert len(late) == 6 and late["status"].str.startswith("exploratory (declared after 12 runs").all()
    reeval = tests[tests["metric"].str.startswith("reeval")]
    assert reeval.empty or reeval["verdict"].str.startswith("not measured").all()
    assert not tests["verdict"].str.contains("no difference").any()
    md = res.files["report.md"].read_text()
    assert "## Declared tests" in md and "## Measures per cell" in md and "exploratory" in md
    cells = res.tables["measures_per_cell"]
    assert {"final_best", "fall_share", "auc", "reeval:again", "reeval:again:stood"} <= set(cells["measure"])
    again = cells[cells["measure"] == "reeval:again"]
    assert (again["n"] == 3).all()  # the campaign re-evaluated every run's best under its declared condition
    final = cells[cells["measure"] == "final_best"].set_index(["variant", "case"])["median"]
    assert np.allclose(again.set_index(["variant", "case"])["median"].loc[final.index], final)  # no noise: the same


def test_plan_reads_two_cells_of_pilots_and_needs_more_seeds_for_a_smaller_effect(tmp_path, capsys):
    from devlearn.cli import main

    d = _grid(seeds=4)
    out = tmp_path / "pilot"
    run_campaign(parse_campaign(d), out, progress=False)
    args = ["plan", "--a", f"{out}:variant=plain,case=case1", "--b", f"{out}:variant=other,case=case1",
            "--measure", "final_best", "--target-a12", "0.9", "--target-a12", "0.7", "--sims", "200", "--n-max", "40"]
    assert main(args) == 0
    plans = json.loads(capsys.readouterr().out)["plans"]
    assert [p["target_a12"] for p in plans] == [None, 0.9, 0.7] and plans[0]["pilot_runs"] == [4, 4]
    big, small = plans[1]["seeds_per_cell"], plans[2]["seeds_per_cell"]
    assert big is not None and (small is None or small > big)
    assert main(["plan", "--a", f"{out}:variant=nope", "--b", str(out), "--measure", "final_best"]) == 2
    assert "no finished run matches" in capsys.readouterr().err
    assert main(["plan", "--a", f"{out}:colour=red", "--b", str(out), "--measure", "final_best"]) == 2
