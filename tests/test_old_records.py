"""Records written before the run's best had one name still read, and an old run still resumes.

The fixtures under ``tests/data/old_format`` were written by devlearn itself before the rename
(``make.py`` there says how); the tests copy them, since reading or resuming may write.
"""

import json
import math
import pickle
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from devlearn.campaign.dataset import load_table
from devlearn.loop import LoopState
from devlearn.results import ITERATION_COLUMNS, load_run
from devlearn.run import RunConfig, run
from devlearn.rundir import RunDirectory

OLD = Path(__file__).parent / "data" / "old_format"
# the config make.py ran (a function of 3 coordinates, 2 iterations)
FUNCTION = RunConfig(oracle="function", oracle_options={"function": "sphere", "dim": 3}, case="none",
                     optimizer_options={"initial_samples": 4, "batch_size": 3}, iterations=2, seed=0)


def old_copy(name: str, tmp_path: Path) -> Path:
    dst = tmp_path / name
    shutil.copytree(OLD / name, dst)
    return dst


def raw_rows(path: Path) -> list[dict]:
    return [json.loads(line) for line in (path / "log.jsonl").read_text().splitlines()]


def test_an_old_log_reads_in_the_current_names(tmp_path):
    path = old_copy("run_finished", tmp_path)
    old = raw_rows(path)
    assert all("global_best_fitness" in r for r in old)  # the fixture is of the old format
    rows = RunDirectory(path).log_rows()
    assert all("global_best_fitness" not in r for r in rows)
    assert [r["batch_max_fitness"] for r in rows] == [r["best_fitness"] for r in old]
    assert [r["best_fitness"] for r in rows] == [r["global_best_fitness"] for r in old]
    assert [r["candidates"] for r in rows] == [r["candidates"] for r in old]


@pytest.mark.parametrize("parquet", [True, False])
def test_an_old_iterations_table_reads_in_the_current_columns(parquet, tmp_path):
    path = old_copy("run_finished", tmp_path)
    if not parquet:  # an unfinished run's tables come from its log
        (path / "summary.json").unlink()
    old = pd.read_parquet(OLD / "run_finished" / "iterations.parquet")
    _, its = load_run(path)
    assert list(its.columns) == ITERATION_COLUMNS
    assert its["batch_max_fitness"].tolist() == old["best_fitness"].tolist()
    assert its["best_fitness"].tolist() == old["global_best_fitness"].tolist()


def test_an_old_summary_reads_with_its_fallen_best_apart(tmp_path):
    stood = RunDirectory(old_copy("run_finished", tmp_path))
    assert stood.summary()["fallen_best_fitness"] is None
    assert stood.summary()["best_fitness"] == json.loads((stood.path / "best.json").read_text())["fitness"]
    fell = RunDirectory(old_copy("run_fallen", tmp_path))
    best = json.loads((fell.path / "best.json").read_text())
    assert best["fallen"] is True
    assert fell.summary()["best_fitness"] is None and fell.summary()["fallen_best_fitness"] == best["fitness"]


def test_an_old_checkpoint_holds_its_best_in_the_current_fields(tmp_path):
    stood = RunDirectory(old_copy("run_finished", tmp_path))
    state = stood.load_checkpoint()["state"]
    assert isinstance(state, LoopState) and state.fallen_best is None
    best = json.loads((stood.path / "best.json").read_text())
    assert state.best_fitness == best["fitness"] and state.best.params.tolist() == best["params"]
    # a run where nothing stood kept no fallen best in its state: it is found again in its log
    fell = RunDirectory(old_copy("run_fallen", tmp_path))
    state = fell.load_checkpoint()["state"]
    assert state.best is None and math.isnan(state.best_fitness)
    fallen = json.loads((fell.path / "best.json").read_text())
    kept = {k: v for k, v in fallen.items() if k not in ("fallen", "oracle", "oracle_options")}
    assert state.fallen_best.to_json() == kept


def test_an_old_finished_run_is_still_whole_and_resumes_as_complete(tmp_path):
    path = old_copy("run_finished", tmp_path)
    rd = RunDirectory(path)
    assert rd.check_finished() == []
    assert rd.best()[1]["fitness"] == rd.summary()["best_fitness"]
    assert run(FUNCTION, path, resume=True).was_complete


def test_an_old_unfinished_run_resumes_to_the_records_of_a_new_run(tmp_path):
    path = old_copy("run_partial", tmp_path)
    params, rec = RunDirectory(path).best()  # before it finishes, its best is the old checkpoint's
    # its hill-climber holds last_local, an attribute written and never read, since removed: it still resumes
    assert "last_local" in vars(RunDirectory(path).load_checkpoint()["optimizer"])
    rows = raw_rows(path)
    assert rec["fitness"] == rows[-1]["global_best_fitness"] and len(params) == 3
    resumed = run(FUNCTION, path, resume=True)
    fresh = run(FUNCTION, tmp_path / "fresh")
    assert resumed.log_rows() == fresh.log_rows()  # the old lines read as the new ones
    assert raw_rows(path)[:2] == raw_rows(OLD / "run_partial")  # the old lines are left as they were
    assert "global_best_fitness" not in raw_rows(path)[2]  # what is appended is of the current format
    assert (path / "best.json").read_bytes() == (fresh.path / "best.json").read_bytes()
    a, b = resumed.summary(), fresh.summary()
    assert {k: v for k, v in a.items() if k != "wall_time_s"} == {k: v for k, v in b.items() if k != "wall_time_s"}
    pd.testing.assert_frame_equal(load_run(path)[1], load_run(fresh.path)[1])


def test_an_old_campaign_dataset_reads_in_the_current_columns(tmp_path):
    old_files = sorted((OLD / "dataset" / "iterations").rglob("*.parquet"))
    old = pd.concat([pd.read_parquet(f) for f in old_files], ignore_index=True)
    its = load_table(OLD / "dataset", "iterations")
    assert "global_best_fitness" not in its.columns
    assert its["batch_max_fitness"].tolist() == old["best_fitness"].tolist()
    assert its["best_fitness"].tolist() == old["global_best_fitness"].tolist()
    # an extended campaign mixes old and new files: both read in one set of columns
    root = tmp_path / "dataset"
    shutil.copytree(OLD / "dataset", root)
    new = its.drop(columns=["optimizer", "case"]).assign(run_id="new-run")
    target = root / "iterations" / "optimizer=hill-climber" / "case=none" / "new-run.parquet"
    new.to_parquet(target, index=False)
    mixed = load_table(root, "iterations")
    assert len(mixed) == 2 * len(its) and not mixed[["batch_max_fitness", "best_fitness"]].isna().any().any()
    runs = load_table(OLD / "dataset", "runs")
    assert runs["best_fitness"].tolist() == its.groupby("run_id")["best_fitness"].last().tolist()


@pytest.mark.parametrize("name, dead", [("hill-climber", "last_local"), ("pi2", "last_weights")])
def test_an_optimizer_pickled_with_a_removed_attribute_goes_on_as_a_new_one(name, dead):
    # a checkpoint written before the attribute was removed holds it in the optimizer's state:
    # unpickled, it asks the same candidates as an optimizer pickled without it, which holds none
    from devlearn.box import Box
    from devlearn.optimizers.base import Feedback
    from devlearn.registry import optimizers

    box = Box(np.full(3, -1.0), np.full(3, 1.0))
    opt = optimizers.get(name)(3, np.random.default_rng(0), {"batch_size": 4})
    for _ in range(2):
        x = opt.ask(box)
        opt.tell(Feedback.from_loss(x, (x ** 2).sum(axis=1)))
    assert dead not in vars(opt)
    old = pickle.loads(pickle.dumps(opt))
    old.__dict__[dead] = 0 if dead == "last_local" else np.full(4, 0.25)  # as the old code left it
    old = pickle.loads(pickle.dumps(old))
    new = pickle.loads(pickle.dumps(opt))
    np.testing.assert_array_equal(old.ask(box), new.ask(box))
