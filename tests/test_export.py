"""devlearn export: IOHprofiler's and COCO's formats, read back by the tools that read them
(iohinspector, cocopp), and by the rules of each format the module docstrings state."""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from devlearn.campaign import load_table, parse_campaign, run_campaign
from devlearn.cli import main as cli_main
from devlearn.errors import ConfigError, DamagedError
from devlearn.export import export_campaign
from devlearn.export.coco import LOGGED_INF
from devlearn.export.outdir import MARKER
from devlearn.export.source import function_ids, read_campaign

ROOT = Path(__file__).resolve().parent.parent
KEPT = ROOT / "benchmarks" / "results" / "fig7_paper_acroban" / "campaign"
GRID = {"campaign": {"name": "export-test"},
        "grid": {"oracle": "synthetic", "cases": ["case1", "none"], "seeds": 2, "iterations": 3,
                 "optimizers": [{"name": "hill-climber", "options": {"initial_samples": 6, "batch_size": 4}}]}}


@pytest.fixture(scope="module")
def campaign(tmp_path_factory) -> Path:
    """A finished campaign of 4 runs (2 cases x 2 seeds) on the synthetic oracle: about a second."""
    out = tmp_path_factory.mktemp("export") / "campaign"
    assert run_campaign(parse_campaign(GRID), out).complete
    return out


def _iterations(campaign: Path):
    return load_table(campaign / "dataset", "iterations")


# --- read back by the real tools -------------------------------------------------------------------


def test_iohinspector_reads_devlearns_best_so_far_and_maturation_columns(campaign, tmp_path):
    iohinspector = pytest.importorskip("iohinspector")
    export_campaign(campaign, "ioh", tmp_path / "ioh")
    dm = iohinspector.DataManager()
    dm.add_folder(str(tmp_path / "ioh"))
    assert sorted(dm.overview["function_name"].unique()) == ["synthetic-fitness-case1", "synthetic-fitness-none"]
    assert set(dm.overview["dimension"]) == {153} and set(dm.overview["algorithm_name"]) == {"hill-climber"}
    data = dm.load(monotonic=False, include_meta_data=True).to_pandas()
    its = _iterations(campaign)
    for (fname, run), got in data.groupby(["function_name", "run_id"]):
        case = fname.rsplit("-", 1)[1]
        seed = sorted(its[its["case"] == case]["seed"].unique())[run - 1]  # runs are listed in seed order
        want = its[(its["case"] == case) & (its["seed"] == seed)].sort_values("iteration")
        got = got.sort_values("evaluations")
        assert got["evaluations"].iloc[0] == 1 and got["raw_y"].iloc[0] == -math.inf  # nothing known yet
        rows = got.iloc[1:]
        assert list(rows["evaluations"]) == list(want["evaluations"])
        np.testing.assert_array_equal(rows["raw_y"], want["best_fitness"].fillna(-np.inf))  # exactly devlearn's
        np.testing.assert_array_equal(rows["psi"], want["psi"])
        np.testing.assert_array_equal(rows["released_joints"], want["n_released"])
        np.testing.assert_array_equal(rows["fall_share"], want["fall_rate"])
    best = dm.overview.to_pandas().groupby("function_name")["best_y"].max()
    runs = load_table(campaign / "dataset", "runs")
    assert best["synthetic-fitness-case1"] == runs[runs["case"] == "case1"]["best_fitness"].max()


def test_cocopp_processes_the_coco_export_and_writes_its_pages(campaign, tmp_path):
    pytest.importorskip("cocopp")
    export_campaign(campaign, "coco", tmp_path / "coco")
    env = {**os.environ, "MPLBACKEND": "Agg"}
    res = subprocess.run([sys.executable, "-m", "cocopp", "-o", str(tmp_path / "pp"), str(tmp_path / "coco" / "hill-climber")],
                         cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    assert "ALL done" in res.stdout and "Traceback" not in res.stderr
    pages = {p.name for p in (tmp_path / "pp").rglob("*.html")}
    assert {"index.html", "pptable.html", "pprldistr.html"} <= pages


# --- the formats' rules -----------------------------------------------------------------------------


def test_ioh_meta_data_declares_maximisation_seeds_and_the_extra_columns(campaign, tmp_path):
    export_campaign(campaign, "ioh", tmp_path / "ioh")
    meta = json.loads((tmp_path / "ioh" / "hill-climber" / "IOHprofiler_f5_synthetic-fitness-none.json").read_text())
    assert meta["maximization"] is True and meta["function_id"] == 5
    assert meta["attributes"] == ["evaluations", "raw_y", "psi", "released_joints", "fall_share"]
    (scenario,) = meta["scenarios"]
    assert scenario["dimension"] == 153 and [r["seed"] for r in scenario["runs"]] == [0, 1]
    assert all(r["instance"] == 1 for r in scenario["runs"])
    dat = (tmp_path / "ioh" / "hill-climber" / scenario["path"]).read_text().splitlines()
    assert sum(line.startswith("evaluations ") for line in dat) == 2 and sum(line.startswith("1 ") for line in dat) == 2


def test_coco_precision_is_the_distance_short_of_the_hardest_target(campaign, tmp_path):
    export_campaign(campaign, "coco", tmp_path / "coco", targets=(0.001, 0.003))
    info = (tmp_path / "coco" / "hill-climber" / "bbobexp_f1.info").read_text().splitlines()
    assert info[0].startswith("suite = 'bbob-largescale', funcId = 1, DIM = 153,")
    its = _iterations(campaign)
    finals = dict(e.split(":") for e in info[2].split(", ")[1:])
    for seed in (0, 1):
        run = its[(its["case"] == "case1") & (its["seed"] == seed)]
        evals, df = finals[str(seed + 1)].split("|")  # instance = seed + 1
        assert int(evals) == run["evaluations"].iloc[-1]
        assert float(df) == float(f"{max(0.003 - run['best_fitness'].max(), 0.0):.1e}")
    dat = (tmp_path / "coco" / "hill-climber" / "data_f1" / "bbobexp_f1_DIM153.dat").read_text()
    for block in dat.split("% f evaluations")[1:]:
        rows = [line.split() for line in block.splitlines()[1:]]
        assert rows[0][0] == "1" and float(rows[0][2]) == LOGGED_INF and all(len(r) == 8 for r in rows)
        dfs = [float(r[2]) for r in rows]
        assert dfs == sorted(dfs, reverse=True) and len(set(dfs)) == len(dfs)  # a row where Df improved
        assert all(d >= 0 for d in dfs)


def test_function_ids_are_fixed_for_named_cases_and_follow_the_order_for_others():
    assert function_ids(["none", "alpha=0.5,beta=0.2,D=3", "case2", "alpha=1,beta=1,D=1"]) == {
        "none": 5, "case2": 2, "alpha=0.5,beta=0.2,D=3": 6, "alpha=1,beta=1,D=1": 7}


def test_a_score_without_a_unit_needs_targets_for_coco(campaign, tmp_path, monkeypatch):
    import devlearn.export.source as source

    monkeypatch.setattr(source, "score_of", lambda *a, **k: {"name": "minus the reach cost", "unit": "", "failure": "failed"})
    with pytest.raises(ConfigError, match="--targets.*no default targets"):
        export_campaign(campaign, "coco", tmp_path / "coco")
    assert not (tmp_path / "coco").exists()  # refused before anything is written
    export_campaign(campaign, "coco", tmp_path / "coco", targets=(-0.5,))


# --- what it reads ----------------------------------------------------------------------------------


def test_a_kept_campaign_exports_from_its_iterations_table_alone(tmp_path):
    assert not (KEPT / "dataset" / "evaluations").exists()
    src = read_campaign(KEPT)
    assert [f.name for f in src.functions] == [f"acroban-walk-{c}" for c in ("case1", "case2", "case3", "case4", "none")]
    assert src.runs == 15 and {r.dimension for g in src.groups for r in g.runs} == {153}
    res = export_campaign(KEPT, "ioh", tmp_path / "ioh")
    assert res.algorithms == ["hill-climber"] and res.runs == 15


def test_without_run_directories_the_dimension_comes_from_the_oracle(campaign, tmp_path):
    bare = tmp_path / "bare"
    shutil.copytree(campaign, bare, ignore=shutil.ignore_patterns("runs", "verified", "evaluations"))
    src = read_campaign(bare)
    assert {r.dimension for g in src.groups for r in g.runs} == {153}
    assert all(r.best_params is None for g in src.groups for r in g.runs)


def test_a_missing_run_is_refused_unless_allowed(campaign, tmp_path):
    part = tmp_path / "part"
    shutil.copytree(campaign, part)
    gone = next((part / "dataset" / "iterations").rglob("*.parquet"))
    gone.unlink()
    with pytest.raises(DamagedError, match=rf"1 of 4 runs are missing or damaged: {gone.stem}"):
        export_campaign(part, "ioh", tmp_path / "ioh")
    res = export_campaign(part, "ioh", tmp_path / "ioh", allow_incomplete=True)
    assert res.runs == 3 and list(res.missing) == [gone.stem]


# --- where it writes --------------------------------------------------------------------------------


def test_an_export_replaces_its_own_files_and_refuses_others(campaign, tmp_path):
    out = tmp_path / "out"
    first = export_campaign(campaign, "coco", out)
    stale = out / "hill-climber" / "bbobexp_f9.info"
    stale.write_text("")
    (out / MARKER).write_text((out / MARKER).read_text() + "hill-climber/bbobexp_f9.info\n")  # as if exported before
    second = export_campaign(campaign, "coco", out)
    assert not stale.exists() and sorted(second.files) == sorted(first.files)
    (out / "notes.txt").write_text("mine")
    with pytest.raises(ConfigError, match="holds files no devlearn export wrote"):
        export_campaign(campaign, "ioh", out)
    assert (out / "notes.txt").read_text() == "mine"


def test_the_cli_prints_a_json_summary_and_refuses_in_one_line(campaign, tmp_path, capsys):
    assert cli_main(["export", str(campaign), "--format", "ioh", "--out", str(tmp_path / "ioh")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["runs"] == 4 and out["functions"] == ["synthetic-fitness-case1", "synthetic-fitness-none"]
    assert cli_main(["export", str(campaign), "--format", "coco", "--out", str(tmp_path / "c"), "--targets", "a"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--targets" in err


def test_coco_refuses_more_functions_than_its_suites_number_before_writing(campaign, tmp_path, monkeypatch):
    import devlearn.export.coco as coco

    monkeypatch.setattr(coco, "MAX_FUNCTIONS", 4)  # the campaign's `none` is function 5
    with pytest.raises(ConfigError, match="synthetic-fitness-none has id 5; COCO's suites number at most 4"):
        export_campaign(campaign, "coco", tmp_path / "coco")
    assert not (tmp_path / "coco").exists()
