"""devlearn reevaluate: a run's best and its optimizer's recommendation re-scored under declared
conditions, keyed so that workers, order, interruptions and other conditions change no row; a
campaign's tables resume, refuse another declaration, and a kept study is re-evaluated elsewhere."""

import copy
import hashlib
import json
import math
import shutil
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from devlearn.campaign import load_table, parse_campaign, run_campaign
from devlearn.campaign.analysis import Condition, Reevaluation
from devlearn.campaign.directory import CampaignDirectory
from devlearn.campaign.measures import measure_table, parse_measure
from devlearn.campaign.reevaluate import condition_oracles, jittered, reevaluate_run, run_config
from devlearn.campaign.reevaluations import (
    OUT_DIR,
    load_reevaluation,
    reevaluate_campaign,
    reevaluate_one,
    sidecar,
)
from devlearn.cli import main
from devlearn.errors import ConfigError, DamagedError
from devlearn.evaluation import Evaluation
from devlearn.maturation import MotorSpace, get_case
from devlearn.oracles.synthetic import SyntheticOracle
from devlearn.run import RunConfig, run
from devlearn.rundir import BEST, RunDirectory

ROOT = Path(__file__).resolve().parent.parent
REEVAL = {"rollouts": 3, "points": ["best", "recommendation"],
          "conditions": [{"label": "noise", "oracle_options": {"noise": 0.01}},
                         {"label": "jit", "jitter": 1e-3, "rollouts": 2}]}
CAMPAIGN = {
    "campaign": {"name": "reeval"},
    "grid": {"oracle": "synthetic", "cases": ["case1"], "seeds": 1, "iterations": 2,
             "optimizers": [{"name": "hill-climber", "options": {"initial_samples": 6, "batch_size": 3}},
                            {"name": "cma", "options": {"popsize": 4}},
                            {"name": "pi2", "options": {"batch_size": 4}}]},
    "analysis": {"reevaluation": REEVAL},
    "execution": {"workers": 1},
}
ROWS = {"hill-climber": 3 + 2 + 2, "cma": 2 * (3 + 2), "pi2": 2 * (3 + 2)}  # a missing point: one row per condition


@pytest.fixture(scope="module")
def campaign_dir(tmp_path_factory):
    """A finished synthetic campaign whose declared re-evaluation the campaign itself ran."""
    out = tmp_path_factory.mktemp("reeval") / "c"
    result = run_campaign(parse_campaign(copy.deepcopy(CAMPAIGN)), out, progress=False)
    assert result.complete
    return out, result


@pytest.fixture
def copy_of(campaign_dir, tmp_path):
    """A private copy of the campaign directory (a test that changes it)."""
    dest = tmp_path / "copy"
    shutil.copytree(campaign_dir[0], dest)
    return dest


def _declared() -> Reevaluation:
    from devlearn.campaign.analysis import parse_reevaluation

    return parse_reevaluation(copy.deepcopy(REEVAL))


def _tree(path: Path) -> dict[str, str]:
    return {str(f.relative_to(path)): hashlib.sha256(f.read_bytes()).hexdigest()
            for f in sorted(path.rglob("*")) if f.is_file()}


def test_the_campaign_reevaluates_every_run_once_its_grid_is_done(campaign_dir):
    out, result = campaign_dir
    assert result.reevaluation["done"] == 3 and result.reevaluation["rows"] == sum(ROWS.values())
    df = load_reevaluation(out)
    runs = load_table(out / "dataset", "runs")
    assert list(df.columns[:10]) == ["run_id", "optimizer", "schedule", "case", "seed", "point", "condition", "rollout",
                                     "status", "fitness"]
    assert {"sim_time", "recorded_fitness", "clipped", "jitter", "oracle_options", "note", "metric.energy"} <= set(df.columns)
    assert df.groupby("optimizer").size().to_dict() == ROWS
    ident = ["run_id", "optimizer", "schedule", "case", "seed"]  # as the dataset names its runs
    assert (df[ident].drop_duplicates().sort_values("run_id").reset_index(drop=True)
            .equals(runs[ident].sort_values("run_id").reset_index(drop=True)))
    ok = df[df["status"] != "missing"]
    assert (ok["status"] == "ok").all() and np.isfinite(ok["fitness"]).all()
    assert set(ok.loc[ok["condition"] == "noise", "oracle_options"]) == {'{"noise": 0.01}'}
    noise = ok[(ok["condition"] == "noise") & (ok["point"] == "best")]
    assert noise.groupby("run_id")["fitness"].nunique().min() == 3  # the noise is drawn per rollout
    for run_id, g in ok[ok["point"] == "best"].groupby("run_id"):  # best.json's point, its fitness recorded beside
        best = json.loads((out / "runs" / run_id / BEST).read_text())
        assert (g["recorded_fitness"] == best["fitness"]).all()
    for f in (out / OUT_DIR).glob("*.json"):
        meta = json.loads(f.read_text())
        assert meta["declaration"] == _declared().to_json() and meta["rows"] == ROWS[meta["run_id"].split("__")[0]]


def test_the_reevaluated_measures_read_the_best_and_rank_a_missing_point_as_a_fall(campaign_dir):
    out, _ = campaign_dir
    df = load_reevaluation(out)
    table = measure_table([parse_measure("reeval:noise"), parse_measure("reeval:jit:stood")],
                          load_table(out / "dataset", "iterations"), df).set_index("run_id")
    for run_id, g in df[(df["condition"] == "noise") & (df["point"] == "best")].groupby("run_id"):
        assert table.loc[run_id, "reeval:noise"] == pytest.approx(float(np.median(g["fitness"])))
    assert (table["reeval:jit:stood"] == 1.0).all()
    hc = df[df["optimizer"] == "hill-climber"].copy()
    hc.loc[hc["point"] == "best", "status"] = "missing"  # a run without a best: one row, no rollout stood
    iterations = load_table(out / "dataset", "iterations")
    one = measure_table([parse_measure("reeval:noise")], iterations[iterations["run_id"] == hc["run_id"].iloc[0]], hc)
    assert one["reeval:noise"].iloc[0] == -math.inf


def test_recommendations_of_cma_and_pi2_and_none_for_the_hill_climber(campaign_dir):
    out, _ = campaign_dir
    df = load_reevaluation(out)
    rec = df[df["point"] == "recommendation"]
    hc = rec[rec["optimizer"] == "hill-climber"]
    assert len(hc) == 2 and (hc["status"] == "missing").all() and (hc["rollout"] == -1).all()
    assert hc["fitness"].isna().all() and hc["note"].str.contains("no recommendation of its own").all()
    for name in ("cma", "pi2"):
        rows = rec[rec["optimizer"] == name]
        assert len(rows) == 5 and (rows["status"] == "ok").all() and (rows["clipped"] == 0).all()
        rd = RunDirectory(out / "runs" / rows["run_id"].iloc[0])
        mean = rd.load_checkpoint()["optimizer"].recommendation()
        config = run_config(rd)
        oracle = SyntheticOracle(config.oracle_options)
        box = MotorSpace(oracle.layout, get_case(config.case)).box(rd.summary()["psi_final"])
        assert mean is not None and box.contains(mean)
        best = json.loads((rd.path / BEST).read_text())["params"]
        assert not np.array_equal(mean, best)  # another point than the best


def test_rows_do_not_depend_on_workers_order_or_the_other_conditions(campaign_dir, tmp_path):
    out, _ = campaign_dir
    serial = load_reevaluation(out)
    with ThreadPoolExecutor(3) as pool:  # chunks finish in any order, gathered in ask order
        reevaluate_campaign(out, _declared(), out=tmp_path / "threads", executor=pool, chunks=3)
    pd.testing.assert_frame_equal(load_reevaluation(out, tmp_path / "threads"), serial)

    conditions = _declared().conditions
    more = Reevaluation((Condition("extra", {"noise": 0.05}, 2), *reversed(conditions)), _declared().points)
    run_dir = out / "runs" / serial["run_id"].iloc[-1]  # a cma/pi2 run: both points
    other = reevaluate_run(run_dir, more, identity={"run_id": run_dir.name})
    for label in ("noise", "jit"):
        a = serial[(serial["run_id"] == run_dir.name) & (serial["condition"] == label)]
        b = other[other["condition"] == label]
        cols = ["point", "rollout", "status", "fitness", "sim_time", "metric.energy"]
        pd.testing.assert_frame_equal(a[cols].reset_index(drop=True), b[cols].reset_index(drop=True))


def test_a_rerun_resumes_after_a_lost_table_and_an_interruption(copy_of):
    before = load_reevaluation(copy_of)
    tables = sorted((copy_of / OUT_DIR).glob("*.parquet"))
    tables[0].unlink()  # a lost table
    sidecar(tables[1]).unlink()  # killed between the table and its JSON
    r = reevaluate_campaign(copy_of)
    assert sorted(r.done) == sorted(t.stem for t in tables[:2]) and r.kept == [tables[2].stem]
    assert r.redone == {tables[0].stem: f"{tables[0].name} is missing or not the table its JSON records"}
    pd.testing.assert_frame_equal(load_reevaluation(copy_of), before)

    shutil.rmtree(copy_of / OUT_DIR)
    seen = []

    def stop_after_one(run_id, outcome):
        seen.append(run_id)
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        reevaluate_campaign(copy_of, on_run=stop_after_one)
    r = reevaluate_campaign(copy_of)
    assert r.kept == seen and len(r.done) == 2
    pd.testing.assert_frame_equal(load_reevaluation(copy_of), before)


def test_an_interrupted_campaign_resumes_its_reevaluation(copy_of, monkeypatch):
    import devlearn.campaign.reevaluations as rc
    from devlearn.campaign import CampaignInterrupted

    before = load_reevaluation(copy_of)
    shutil.rmtree(copy_of / OUT_DIR)
    calls = []
    real = rc.reevaluate_run

    def ctrl_c_at_the_second(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(rc, "reevaluate_run", ctrl_c_at_the_second)
    campaign = parse_campaign(copy.deepcopy(CAMPAIGN))
    with pytest.raises(CampaignInterrupted, match="re-evaluating"):
        run_campaign(campaign, copy_of, progress=False)
    monkeypatch.setattr(rc, "reevaluate_run", real)
    result = run_campaign(campaign, copy_of, progress=False)
    assert result.reevaluation["kept"] == 1 and result.reevaluation["done"] == 2
    pd.testing.assert_frame_equal(load_reevaluation(copy_of), before)


def test_an_unfinished_run_is_skipped_and_named(copy_of, capsys):
    run_id = json.loads((copy_of / "campaign.json").read_text())["runs"][1]
    (copy_of / "runs" / run_id / "summary.json").unlink()
    (copy_of / "verified" / f"{run_id}.json").unlink()
    shutil.rmtree(copy_of / OUT_DIR)
    code, stdout, err = cli(["reevaluate", str(copy_of)], capsys)
    assert code == 0 and json.loads(stdout)["skipped"] == {run_id: "not finished"} and json.loads(stdout)["done"] == 2
    assert "1 runs not re-evaluated" in err


def test_another_declaration_is_refused_and_changes_nothing(copy_of):
    tree = _tree(copy_of / OUT_DIR)
    changed = Reevaluation((Condition("noise", {"noise": 0.02}, 3), Condition("new")), ("best",))
    with pytest.raises(ConfigError, match="another declaration.*points best,recommendation -> best.*added: new.*"
                                          "removed: jit.*changed: noise"):
        reevaluate_campaign(copy_of, changed)
    assert _tree(copy_of / OUT_DIR) == tree
    r = reevaluate_campaign(copy_of, changed, out=copy_of / "elsewhere")  # another --out takes it
    assert len(r.done) == 3 and r.rows == 3 * 4


def test_changed_run_files_redo_its_table_and_damage_skips_it(copy_of):
    before = load_reevaluation(copy_of)
    run_id = sorted(p.name for p in (copy_of / "runs").iterdir())[0]
    meta = sidecar(copy_of / OUT_DIR / f"{run_id}.parquet")
    d = json.loads(meta.read_text())
    meta.write_text(json.dumps({**d, "sources": {**d["sources"], "checkpoint.pkl": "0" * 64}}))  # a rerun's checkpoint
    r = reevaluate_campaign(copy_of)
    assert r.redone == {run_id: "the run's files changed since its table was made"} and len(r.kept) == 2
    pd.testing.assert_frame_equal(load_reevaluation(copy_of), before)
    best = copy_of / "runs" / run_id / BEST
    best.write_text(best.read_text().replace('"index"', '"index" ', 1))  # the same record, other bytes
    r = reevaluate_campaign(copy_of)
    assert r.skipped == {run_id: f"runs/{run_id}/best.json changed since it was sealed"} and len(r.kept) == 2


def test_jitter_moves_each_parameter_by_at_most_eps_of_its_range_inside_the_motor_space(rng):
    layout = SyntheticOracle().layout
    whole = MotorSpace(layout, get_case("none")).box(0.0)
    x = layout.neutral()
    x[:5] = whole.up[:5]  # at a bound: clipped back inside
    for eps in (1e-6, 0.01):
        y = np.array([jittered(x, eps, rng, whole) for _ in range(200)])
        assert np.all(np.abs(y - x) <= eps * whole.width * (1 + 1e-12)) and whole.contains(y)
        assert np.all(np.abs(y - x).max(axis=0)[whole.width > 0] > 0.5 * eps * whole.width[whole.width > 0])
    assert np.array_equal(jittered(x, 0.0, rng, whole), x)


def test_a_diverged_rollout_has_no_number(campaign_dir, monkeypatch):
    out, _ = campaign_dir
    monkeypatch.setattr(SyntheticOracle, "evaluate",
                        lambda self, params, seeds: [Evaluation(math.nan, "diverged", 0.1) for _ in params])
    run_dir = sorted((out / "runs").iterdir())[0]
    df = reevaluate_run(run_dir, Reevaluation((Condition("c", {}, 2),)))
    assert list(df["status"]) == ["diverged", "diverged"] and df["fitness"].isna().all()


def cli(args, capsys):
    code = main(args)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_the_cli_reevaluates_and_errors_are_one_line(campaign_dir, tmp_path, capsys):
    out, _ = campaign_dir
    code, stdout, err = cli(["reevaluate", str(out), "--condition", "loud", "noise=0.05", "--condition", "plain",
                             "--rollouts", "2", "--points", "best,recommendation", "--out", str(tmp_path / "r")], capsys)
    summary = json.loads(stdout)
    assert code == 0 and summary["done"] == 3 and summary["table"] == str(tmp_path / "r") and not err
    assert summary["rows"] == 2 * (2 * 2 * 2) + 2 * 2 + 2  # cma, pi2: 2 points x 2 conditions x 2; hc: its best, 2 missing
    df = load_reevaluation(out, tmp_path / "r")
    assert set(df["oracle_options"]) == {'{"noise": 0.05}', "{}"} and set(df.loc[df["status"] == "ok", "rollout"]) == {0, 1}
    for args, words in ((["--condition", "x", "nosie=0.1"], ("condition 'x'", "'nosie'", "unknown option")),
                        (["--condition", "x", "noise"], ("key=value",)),
                        (["--points", "mean"], ("points", "mean")),
                        (["--conditions-from", str(tmp_path / "none.toml")], ("not found",))):
        code, stdout, err = cli(["reevaluate", str(out), *args, "--out", str(tmp_path / "bad")], capsys)
        line = err.strip()
        assert code == 2 and "\n" not in line and all(w in line for w in words), (args, line)
    run_dir = sorted((out / "runs").iterdir())[0]
    code, _, err = cli(["reevaluate", str(run_dir)], capsys)
    assert code == 2 and "declares no re-evaluation" in err
    broken = tmp_path / "broken"
    shutil.copytree(run_dir, broken)
    (broken / BEST).write_text((broken / BEST).read_text() + " ")
    code, _, err = cli(["reevaluate", str(broken), "--condition", "plain"], capsys)
    assert code == 1 and "best.json" in err and "\n" not in err.strip()


def test_a_run_directory_is_reevaluated_into_its_own_file_and_resumed(campaign_dir, tmp_path):
    out, _ = campaign_dir
    run_dir = tmp_path / "run"
    shutil.copytree(out / "runs" / "cma__gradient__case1__seed0", run_dir)
    r = reevaluate_one(run_dir, _declared())
    assert r.out == run_dir / "reevaluation.parquet" and r.done == ["run"] and r.rows == 10
    assert reevaluate_one(run_dir, _declared()).kept == ["run"]
    RunDirectory(run_dir).check_whole()  # the run is still whole: its seal covers its own files only


def test_a_kept_study_is_reevaluated_elsewhere_with_conditions_from_a_file(campaign_dir, tmp_path, monkeypatch, capsys):
    monkeypatch.syspath_prepend(str(ROOT))
    from benchmarks.keep_campaign import keep

    out, _ = campaign_dir
    kept = tmp_path / "kept"
    keep(out, kept)  # manifests, summaries, best.json, iterations: no rollouts, no log, no checkpoint
    record = json.loads((kept / "campaign.json").read_text())
    del record["analysis"]  # as the kept studies, which declare none
    (kept / "campaign.json").write_text(json.dumps(record))
    assert not list(kept.rglob("checkpoint.pkl")) and not (kept / "dataset" / "evaluations").exists()
    check = CampaignDirectory(kept).verify(record["runs"])
    assert not check.bad and len(check.kept) == 3  # a kept copy (kept.json) reads as kept, not damaged
    conditions = tmp_path / "conditions.toml"
    conditions.write_text("[analysis.reevaluation]\n" + "rollouts = 3\npoints = [\"best\", \"recommendation\"]\n"
                          "[[analysis.reevaluation.conditions]]\nlabel = \"noise\"\noracle_options = { noise = 0.01 }\n"
                          "[[analysis.reevaluation.conditions]]\nlabel = \"jit\"\njitter = 1e-3\nrollouts = 2\n")
    tree = _tree(kept)
    code, _, err = cli(["reevaluate", str(kept)], capsys)
    assert code == 2 and "declares no [analysis.reevaluation]" in err
    code, _, err = cli(["reevaluate", str(kept), "--conditions-from", str(conditions)], capsys)
    assert code == 2 and "kept study" in err and "--out" in err
    code, stdout, _ = cli(["reevaluate", str(kept), "--conditions-from", str(conditions), "--out", str(tmp_path / "r")],
                          capsys)
    assert code == 0 and json.loads(stdout)["done"] == 3 and _tree(kept) == tree  # the kept tree untouched
    df = load_reevaluation(kept, tmp_path / "r")
    rec = df[df["point"] == "recommendation"]
    assert (rec["status"] == "missing").all() and rec["note"].str.contains("no checkpoint").all()
    full = load_reevaluation(out)  # the same declaration on the whole campaign: the same best rows, keyed
    cols = ["run_id", "condition", "rollout", "status", "fitness", "metric.energy"]
    pd.testing.assert_frame_equal(df.loc[df["point"] == "best", cols].reset_index(drop=True),
                                  full.loc[full["point"] == "best", cols].reset_index(drop=True))
    run_id = record["runs"][0]  # a kept run whose files disagree is skipped, named
    best = kept / "runs" / run_id / BEST
    record = json.loads(best.read_text())
    best.write_text(json.dumps({**record, "fitness": record["fitness"] + 1}))
    r = reevaluate_campaign(kept, _declared(), out=tmp_path / "r2")
    assert r.skipped == {run_id: "its best.json's fitness is not its summary's best"}


def test_on_acroban_a_condition_reaches_the_oracle(tmp_path):
    config = RunConfig(oracle="acroban", optimizer="hill-climber", case="none", iterations=1, seed=3,
                       oracle_options={"t_end": 0.5}, optimizer_options={"initial_samples": 2, "batch_size": 2})
    run(config, tmp_path / "run")
    reeval = Reevaluation((Condition("towed"), Condition("no-lead", {"trolley_pull": 0.0}),
                           Condition("alone", {"trolley_mode": "absent"})))
    oracles = condition_oracles(_acroban(config), reeval.conditions)
    assert oracles["no-lead"].options.trolley_pull == 0.0 and oracles["towed"].options.trolley_pull == 1.0
    df = reevaluate_one(tmp_path / "run", reeval, out=tmp_path / "re.parquet")
    assert df.rows == 3
    t = pd.read_parquet(tmp_path / "re.parquet").set_index("condition")
    assert t.loc["towed", "fitness"] == t.loc["towed", "recorded_fitness"]  # the run's own oracle, rebuilt: its record
    assert t.loc["no-lead", "fitness"] != t.loc["towed", "fitness"]  # the option reached the oracle
    assert t.loc["alone", "metric.hand_force"] == 0.0 and "metric.hand_support" in t.columns
    with pytest.raises(ConfigError, match="condition 'x'.*'trolley_pul'"):
        reevaluate_one(tmp_path / "run", Reevaluation((Condition("x", {"trolley_pul": 0}),)), out=tmp_path / "x.parquet")
    with pytest.raises(DamagedError):  # a damaged best is refused, never re-scored
        (tmp_path / "run" / BEST).write_text("{}")
        reevaluate_one(tmp_path / "run", reeval, out=tmp_path / "y.parquet")


def _acroban(config):
    from devlearn import registry

    return registry.oracles.get(config.oracle)(config.oracle_options)


@pytest.mark.parametrize("name, options", [("cma", {"popsize": 6}), ("pi2", {"batch_size": 6}), ("pgpe", {"pairs": 3}),
                                           ("ng:TwoPointsDE", {"batch_size": 6}), ("hill-climber", {"batch_size": 6}),
                                           ("random-search", {"batch_size": 6})])
def test_an_optimizer_recommends_a_point_in_the_box_and_changes_nothing(name, options):
    from devlearn import registry
    from devlearn.box import Box
    from devlearn.optimizers import Feedback

    box = Box(np.array([-1.0, -1.0, -1.0, 0.0]), np.array([1.0, 1.0, 0.5, 0.0]))  # the last parameter frozen
    opt = registry.optimizers.get(name)(4, np.random.default_rng(1), options)
    assert opt.recommendation() is None  # nothing asked yet
    for _ in range(3):
        x = opt.ask(box)
        opt.tell(Feedback.from_loss(x, ((x - 0.3) ** 2).sum(axis=1)))
    twin = copy.deepcopy(opt)
    rec = opt.recommendation()
    if name in ("hill-climber", "random-search"):  # their result is the loop's best
        assert rec is None
        return
    assert rec is not None and rec.shape == (4,) and box.contains(rec) and rec[3] == 0.0
    assert np.array_equal(opt.ask(box), twin.ask(box))  # asking for it drew nothing
