"""benchmarks/compare_leaders.py: the follow-ups of compare_optimizers_linear, declared from its finished
campaign by a rule fixed before its results exist. Checked on the campaign's own smoke profile (the
synthetic oracle, 80 runs of 36 rollouts, about 40 s here) and its declared re-evaluation: the leaders
are those friedman_cd's mean ranks name, the two files parse and hold the declared grids, and a source
that is not finished, not re-evaluated or not this campaign, or a file already there, is refused."""

from __future__ import annotations

import json
import math
import shutil
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from benchmarks import compare_leaders as cl
from devlearn.campaign import load_campaign, run_campaign
from devlearn.campaign.analysis import analysis_from_record
from devlearn.campaign.dataset import load_table
from devlearn.campaign.measures import measure_table, parse_measure
from devlearn.campaign.reevaluations import load_reevaluation
from devlearn.report.inference import friedman_cd

LINEAR = Path(__file__).resolve().parents[1] / "benchmarks" / "compare_optimizers_linear.toml"


@pytest.fixture(scope="module")
def source(tmp_path_factory) -> Path:
    """The source campaign's smoke profile, run and re-evaluated (the engine re-evaluates a finished grid)."""
    out = tmp_path_factory.mktemp("cmp-lin") / "smoke"
    result = run_campaign(load_campaign(LINEAR, profile="smoke"), out, source_text=LINEAR.read_text())
    assert result.complete and result.reevaluation is not None and not result.reevaluation.get("skipped")
    return out


@pytest.fixture(scope="module")
def written(source, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("declared")
    assert cl.main([str(source), "--any-profile", "--out-dir", str(out)]) == 0
    return out


def _copy(source: Path, tmp_path: Path) -> Path:
    dst = tmp_path / "copy"
    shutil.copytree(source, dst)
    return dst


def _expected_leaders(source: Path) -> list[str]:
    """The rule computed here from the dataset and the re-evaluation: friedman_cd on the (case, seed) x
    optimizer table of reeval:noise, then the ties as the rule breaks them."""
    runs = load_table(source / "dataset", "runs")
    its = load_table(source / "dataset", "iterations")
    values = measure_table([parse_measure("reeval:noise")], its, load_reevaluation(source))
    frame = runs[["run_id", "optimizer", "case", "seed"]].astype({"optimizer": str, "case": str}).merge(values, on="run_id")
    table = frame.pivot_table(index=["case", "seed"], columns="optimizer", values="reeval:noise", aggfunc="first")
    order = json.loads((source / "campaign.json").read_text())["order"]["optimizers"]
    res = friedman_cd(table[order], higher_is_better=True)
    medians = frame.groupby("optimizer")["reeval:noise"].median()
    others = [o for o in order if o != "hill-climber"]
    others.sort(key=lambda o: (res.mean_ranks[o], -medians[o], order.index(o)))
    return others[:2]


def test_the_leaders_are_the_two_best_mean_ranks_but_the_hill_climber(source, written):
    expected = _expected_leaders(source)
    for name in (cl.LEADERS_FILE, cl.NOISE_FILE):
        c = load_campaign(written / name)
        assert [o.label for o in c.optimizers] == ["hill-climber", *expected]
        assert f"Leaders: {', '.join(expected)}." in (written / name).read_text()


def test_the_files_hold_the_declared_grids(source, written):
    record = json.loads((source / "campaign.json").read_text())
    file = tomllib.loads(LINEAR.read_text())
    by_label = {o.get("label", o["name"]): o for o in file["grid"]["optimizers"]}
    declared_reeval = analysis_from_record(record).reevaluation.to_json()
    noise = next(c for c in declared_reeval["conditions"] if c["label"] == "noise")["oracle_options"]

    leaders = load_campaign(written / cl.LEADERS_FILE)
    assert leaders.name == "compare_leaders" and leaders.oracle == "acroban"
    assert leaders.cases == ("case1", "case4", "none") and leaders.seeds == tuple(range(5))
    assert leaders.evaluations == 9200 and leaders.fall_penalty == 2.0 and leaders.oracle_options == {}
    [sch] = leaders.schedules
    assert sch.name == "linear" and sch.options == {"rate": 4 / 9200, "per": "evaluation"}
    assert math.isclose(sch.options["rate"] * 9200, 4.0)

    noisy = load_campaign(written / cl.NOISE_FILE)
    assert noisy.name == "compare_noise" and noisy.cases == ("case1",) and noisy.seeds == tuple(range(5))
    assert noisy.evaluations == 2000 and noisy.schedules[0].options == {"rate": 0.002, "per": "evaluation"}
    assert noisy.oracle_options == noise

    for c in (leaders, noisy):
        for o in c.optimizers:  # the source file's names, labels and options
            assert (o.name, o.options) == (by_label[o.label]["name"], by_label[o.label].get("options", {}))
        assert c.analysis.reevaluation.to_json() == declared_reeval
        assert c.execution.executor == file["execution"]["executor"]
        assert [(f.name, f.metric.name, f.treatments) for f in c.analysis.friedman] == [
            ("robust-distance", "reeval:noise", "optimizer")]
        smoke = load_campaign(written / (cl.LEADERS_FILE if c is leaders else cl.NOISE_FILE), profile="smoke")
        assert smoke.oracle == "synthetic" and smoke.evaluations == 36 and len(smoke.seeds) == 2


def _families(campaign) -> dict[str, list[tuple[str, str, str, str]]]:
    """Each declared family's tests as (measure, A's optimizer, A's case, B's case)."""
    labels = {ax: campaign.labels(ax) for ax in ("optimizer", "schedule", "case")}
    out: dict[str, list[tuple[str, str, str, str]]] = {}
    for comp in campaign.analysis.comparisons:
        for a, b in comp.pairs(labels):
            for m in comp.metrics:
                out.setdefault(comp.family_of(a), []).append((m.name, a["optimizer"], a["case"], b["case"]))
    return out


def test_the_declared_families_are_those_asked_and_can_pass(written):
    leaders = load_campaign(written / cl.LEADERS_FILE)
    fams = _families(leaders)
    l1, l2 = [o.label for o in leaders.optimizers][1:]
    way = ("fall_share", "rollouts_to:0.1")
    for case in ("case1", "case4", "none"):
        assert sorted(fams[f"vs-hill-climber/{case}"]) == sorted(("reeval:noise", lx, case, case) for lx in (l1, l2))
        assert sorted(fams[f"vs-hill-climber-secondary/{case}"]) == sorted(
            (m, lx, case, case) for lx in (l1, l2) for m in way)
    for opt in ("hill-climber", l1, l2):
        assert sorted(fams[f"maturation/{opt}"]) == [("reeval:noise", opt, c, "none") for c in ("case1", "case4")]
        assert sorted(fams[f"maturation-secondary/{opt}"]) == sorted(
            (m, opt, c, "none") for c in ("case1", "case4") for m in way)
    assert len(fams) == 3 * 2 + 3 * 2
    noisy = _families(load_campaign(written / cl.NOISE_FILE))
    assert list(noisy) == ["vs-hill-climber"]
    assert sorted(noisy["vs-hill-climber"]) == sorted(
        (m, lx, "case1", "case1") for lx in (l1, l2) for m in ("reeval:noise", "fall_share"))
    # at 5 seeds a side the smallest exact p is 2/252: Holm passes a family of at most 6
    assert max(len(v) for v in [*fams.values(), *noisy.values()]) <= 6


def test_the_noise_while_learning_is_the_acroban_declarations_noise_condition(source, tmp_path):
    """From a record of the file's own grid (whose conditions keep their Acroban options), the noise
    campaign learns under exactly the condition's options, and both files re-evaluate as the source."""
    src = cl.read_source(source, any_profile=True)
    paper = load_campaign(LINEAR).analysis  # what a campaign.json of the full grid declares
    src = cl.Source(src.path, src.record, src.file, paper, src.reevaluation)
    leaders = cl.choose_leaders(src)
    (tmp_path / "n.toml").write_text(cl.noise_toml(src, leaders))
    (tmp_path / "l.toml").write_text(cl.leaders_toml(src, leaders))
    noise = next(c for c in paper.reevaluation.conditions if c.label == "noise").oracle_options
    assert noise and load_campaign(tmp_path / "n.toml").oracle_options == noise
    for f in ("n.toml", "l.toml"):
        assert load_campaign(tmp_path / f).analysis.reevaluation.to_json() == paper.reevaluation.to_json()
        assert load_campaign(tmp_path / f, profile="smoke").oracle_options == {}  # synthetic: the options dropped


def test_the_noise_campaigns_smoke_profile_runs(written, tmp_path):
    c = load_campaign(written / cl.NOISE_FILE, profile="smoke")
    result = run_campaign(c, tmp_path / "noise-smoke", source_text=(written / cl.NOISE_FILE).read_text())
    assert result.complete and len(result.completed) == c.n_runs == 6 and not result.failed


def test_ties_break_by_the_median_then_the_campaign_order():
    ranks = pd.Series({"a": 2.0, "b": 2.0, "hill-climber": 1.0, "c": 2.0, "d": 4.0})
    order = ["hill-climber", "d", "c", "b", "a"]
    assert cl.rank_leaders(ranks, 5, {"a": 0.1, "b": 0.3, "c": 0.3, "d": 0.9}, order) == ["c", "b", "a", "d"]
    assert cl.rank_leaders(ranks, 5, {"a": 0.1, "b": 0.3, "c": 0.3}, order, higher_is_better=False)[:2] == ["a", "c"]
    # a rank sum that differs by float rounding alone is a tie: 1/3 of 3 blocks summed two ways
    near = pd.Series({"x": np.mean([1.0, 2.0, 3.0]), "y": (1.0 + 2.0 + 3.0) / 3 + 1e-15})
    assert cl.rank_leaders(near, 3, {"x": 0.0, "y": 1.0}, ["x", "y"]) == ["y", "x"]


def _one_line_refusal(capsys, argv: list[str], *words: str) -> None:
    assert cl.main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.startswith("compare_leaders.py: error: ")
    for w in words:
        assert w in err


def test_refuses_an_unfinished_campaign(source, tmp_path, capsys):
    copy = _copy(source, tmp_path)
    run = json.loads((copy / "campaign.json").read_text())["runs"][3]
    (copy / "runs" / run / "summary.json").unlink()
    out = tmp_path / "out"
    out.mkdir()
    _one_line_refusal(capsys, [str(copy), "--any-profile", "--out-dir", str(out)], "not finished", run)
    assert list(out.iterdir()) == []


def test_refuses_a_missing_reevaluation(source, tmp_path, capsys):
    copy = _copy(source, tmp_path)
    run = json.loads((copy / "campaign.json").read_text())["runs"][0]
    (copy / "reevaluation" / f"{run}.json").unlink()
    _one_line_refusal(capsys, [str(copy), "--any-profile", "--out-dir", str(tmp_path)], "re-evaluation", run,
                      "devlearn reevaluate")
    shutil.rmtree(copy / "reevaluation")
    _one_line_refusal(capsys, [str(copy), "--any-profile", "--out-dir", str(tmp_path)], "missing")


def test_reads_a_reevaluation_made_elsewhere_under_the_declaration_alone(source, written, tmp_path, capsys):
    copy = _copy(source, tmp_path)
    shutil.move(copy / "reevaluation", tmp_path / "elsewhere")
    out = tmp_path / "out"
    out.mkdir()
    assert cl.main([str(copy), "--reevaluation", str(tmp_path / "elsewhere"), "--any-profile", "--out-dir", str(out)]) == 0
    assert (out / cl.LEADERS_FILE).read_text().split("[campaign]")[1] == (written / cl.LEADERS_FILE).read_text().split(
        "[campaign]")[1]
    sidecar = next((tmp_path / "elsewhere").glob("*.json"))
    meta = json.loads(sidecar.read_text())
    meta["declaration_hash"] = "0" * 16  # a table made under another declaration
    sidecar.write_text(json.dumps(meta))
    _one_line_refusal(capsys, [str(copy), "--reevaluation", str(tmp_path / "elsewhere"), "--any-profile",
                               "--out-dir", str(tmp_path), "--force"], "another declaration")


def test_refuses_another_campaign_and_a_smoke_source(source, tmp_path, capsys):
    _one_line_refusal(capsys, [str(source), "--out-dir", str(tmp_path)], "profile 'smoke'", "--any-profile")
    copy = _copy(source, tmp_path)
    record = json.loads((copy / "campaign.json").read_text())
    record["name"] = "compare_optimizers"
    (copy / "campaign.json").write_text(json.dumps(record))
    _one_line_refusal(capsys, [str(copy), "--any-profile", "--out-dir", str(tmp_path)], "not 'compare_optimizers_linear'")
    _one_line_refusal(capsys, [str(tmp_path / "nowhere"), "--out-dir", str(tmp_path)], "holds no campaign.json")
    assert not (tmp_path / cl.LEADERS_FILE).exists()


def test_refuses_to_overwrite_a_declaration_without_force(source, written, tmp_path, capsys):
    (tmp_path / cl.NOISE_FILE).write_text("# declared earlier\n")
    _one_line_refusal(capsys, [str(source), "--any-profile", "--out-dir", str(tmp_path)], "already exist", "--force")
    assert (tmp_path / cl.NOISE_FILE).read_text() == "# declared earlier\n"
    assert not (tmp_path / cl.LEADERS_FILE).exists()  # nothing written when one is refused
    assert cl.main([str(source), "--any-profile", "--out-dir", str(tmp_path), "--force"]) == 0
    assert (tmp_path / cl.NOISE_FILE).read_text() == (written / cl.NOISE_FILE).read_text()
