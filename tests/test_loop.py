import json
import pickle

import numpy as np
import pytest

from devlearn import CASES, MotorSpace
from devlearn.loop import Budget, DevelopmentalLoop, evaluate_batch
from devlearn.optimizers.hill_climber import HillClimber
from devlearn.oracles.synthetic import SyntheticOracle
from devlearn.registry import schedules
from devlearn.run import RunConfig, run
from devlearn.seeding import evaluation_seeds, optimizer_rng

SMALL = {"initial_samples": 20, "batch_size": 10}


def _log_bytes(path):
    return (path / "log.jsonl").read_bytes()


def _loop(seed=0, iterations=5, case="case1"):
    oracle = SyntheticOracle()
    opt = HillClimber(oracle.layout.dim, optimizer_rng(seed), SMALL)
    return DevelopmentalLoop(oracle, opt, schedules.get("gradient")(), MotorSpace(oracle.layout, CASES[case]),
                             Budget(iterations), seed)


def test_a_candidate_outside_the_box_stops_the_loop_before_any_rollout(monkeypatch):
    # the loop relies on Optimizer.ask alone for the box (OutOfBox beyond round-off, round-off clipped)
    from devlearn.optimizers.base import OutOfBox

    class Sloppy(HillClimber):
        def _ask(self, box, n=None):
            return box.up + 1e-3 + 0 * super()._ask(box, n)

    oracle = SyntheticOracle()
    loop = DevelopmentalLoop(oracle, Sloppy(oracle.layout.dim, optimizer_rng(0), SMALL), schedules.get("gradient")(),
                             MotorSpace(oracle.layout, CASES["case1"]), Budget(2), 0)
    monkeypatch.setattr("devlearn.loop.evaluate_batch", lambda *a, **k: pytest.fail("evaluated"))
    with pytest.raises(OutOfBox, match="outside the box"):
        loop.step()


def test_budget_counts_iteration_zero_plus_learning_iterations():
    state = _loop(iterations=5).run()
    assert state.next_iteration == 6
    assert state.evaluations == 20 + 5 * 10


def test_evaluation_budget_stops_once_spent():
    oracle = SyntheticOracle()
    loop = DevelopmentalLoop(oracle, HillClimber(153, optimizer_rng(0), SMALL), schedules.get("linear")(),
                             MotorSpace(oracle.layout, CASES["none"]), Budget(evaluations=45), 0)
    assert loop.run().evaluations == 50  # 20 + 10 + 10 + 10: stops at the first batch reaching 45


def test_records_carry_psi_and_released_joints():
    loop = _loop(iterations=30, case="case4")
    recs = list(loop.iterate())
    assert recs[0].psi == 0.0
    assert recs[0].n_released == 11  # case4 at psi 0: groups 1..5, the 5 trunk joints and the 3 hip pairs
    assert all(b.psi >= a.psi for a, b in zip(recs, recs[1:]))
    assert all(r.psi_next == n.psi for r, n in zip(recs, recs[1:]))


def test_same_seed_same_records_with_1_and_2_workers(tmp_path):
    cfg = RunConfig(oracle="synthetic", iterations=6, seed=3, optimizer_options=SMALL, case="case2")
    a = run(cfg, tmp_path / "w1", workers=1)
    b = run(cfg, tmp_path / "w2", workers=2)
    assert _log_bytes(a.path) == _log_bytes(b.path)
    assert (a.path / "best.json").read_bytes() == (b.path / "best.json").read_bytes()
    c = run(RunConfig(oracle="synthetic", iterations=6, seed=4, optimizer_options=SMALL, case="case2"), tmp_path / "other")
    assert _log_bytes(a.path) != _log_bytes(c.path)


def test_chunking_does_not_change_records():
    oracle = SyntheticOracle({"noise": 0.01})
    x = MotorSpace(oracle.layout, CASES["none"]).box(0).uniform(np.random.default_rng(0), 13)
    seeds = evaluation_seeds(0, 4, 13)
    from devlearn.executors import SerialExecutor

    ref = evaluate_batch(oracle, x, seeds, SerialExecutor(), 1)
    for chunks in (2, 5, 13, 40):
        assert evaluate_batch(oracle, x, seeds, SerialExecutor(), chunks) == ref


def test_failed_chunk_is_retried_then_reported():
    from concurrent.futures import Future

    from devlearn.loop import EvaluationFailed

    class Flaky:
        def __init__(self, failures):
            self.failures = failures

        def submit(self, fn, *args):
            fut = Future()
            if self.failures > 0:
                self.failures -= 1
                fut.set_exception(RuntimeError("worker killed"))
            else:
                fut.set_result(fn(*args))
            return fut

    oracle = SyntheticOracle()
    x = np.tile(oracle.layout.neutral(), (4, 1))
    assert len(evaluate_batch(oracle, x, evaluation_seeds(0, 0, 4), Flaky(2), 2)) == 4
    with pytest.raises(EvaluationFailed, match="worker killed"):
        evaluate_batch(oracle, x, evaluation_seeds(0, 0, 4), Flaky(10), 1, retries=2)


def test_prepare_workers_asks_each_worker_to_build_the_oracle_without_waiting():
    from devlearn.loop import prepare_workers

    class Recorder:
        def __init__(self):
            self.calls = []

        def submit(self, fn, *args):
            self.calls.append(args)  # never run: nothing may wait on these

    class Prepared(SyntheticOracle):
        def prepare(self):
            raise AssertionError("prepared in the caller's process")

    oracle, pool = Prepared(), Recorder()
    prepare_workers(oracle, pool, 2)
    assert pool.calls == [(oracle,), (oracle,)]
    serial = Recorder()
    prepare_workers(oracle, serial, 1)  # one worker is this process: it builds at its first batch
    assert serial.calls == []


def test_a_mujoco_oracle_prepares_its_compiled_robot():
    from devlearn import registry

    oracle = pickle.loads(pickle.dumps(registry.oracles.get("acroban")()))  # as a worker receives it
    assert oracle._compiled is None
    oracle.prepare()
    assert oracle._compiled is not None and oracle.compiled.n_steps > 0


def test_the_git_commit_is_read_once_per_process(monkeypatch):
    import subprocess

    from devlearn import provenance

    provenance.git_commit.cache_clear()
    first = provenance.git_commit()
    calls = []
    monkeypatch.setattr(subprocess, "run", lambda *a, **k: calls.append(a) or subprocess.CompletedProcess(a, 0, "f" * 40, ""))
    assert provenance.git_commit() == first and calls == []  # a commit made after the first manifest is not read
    provenance.git_commit.cache_clear()


def test_interrupted_run_resumes_to_identical_records(run_interrupted, tmp_path):
    cfg = RunConfig(oracle="synthetic", iterations=12, seed=5, optimizer_options=SMALL)
    ref = run(cfg, tmp_path / "ref")

    run_interrupted(cfg, tmp_path / "cut", at=5)
    # simulate a kill mid-append: a torn line after the checkpoint
    with open(tmp_path / "cut" / "log.jsonl", "a") as f:
        f.write('{"iteration": 6, "trunc')
    assert not (tmp_path / "cut" / "summary.json").exists()
    run(cfg, tmp_path / "cut", resume=True)
    assert _log_bytes(ref.path) == _log_bytes(tmp_path / "cut")
    summary = json.loads((tmp_path / "cut" / "summary.json").read_text())
    assert summary["wall_time_s"] > 0 and summary["iterations"] == 12 and summary["batches"] == 13
    assert (ref.path / "best.json").read_bytes() == (tmp_path / "cut" / "best.json").read_bytes()


def test_checkpoint_restores_the_identical_next_ask(tmp_path):
    loop = _loop(iterations=3)
    loop.run()
    clone = pickle.loads(pickle.dumps((loop.optimizer, loop.schedule)))
    box = loop.motor_space.box(loop.schedule.psi)
    assert np.array_equal(loop.optimizer.ask(box), clone[0].ask(box))


def test_run_directory_contents(tmp_path):
    import pandas as pd

    rd = run(RunConfig(oracle="synthetic", iterations=4, optimizer_options=SMALL, case="none"), tmp_path / "r")
    manifest = json.loads((rd.path / "manifest.json").read_text())
    assert manifest["config"]["optimizer"] == "hill-climber" and manifest["seed"] == 0
    assert manifest["provenance"]["libraries"]["numpy"] == np.__version__
    assert manifest["resolved_options"]["schedule"]["gain"] == 5.3  # defaults are recorded too
    assert manifest["resolved_options"]["optimizer"]["batch_size"] == 10
    assert manifest["config"]["fall_penalty"] is None  # the oracle's, and the manifest says which:
    assert manifest["resolved_options"]["loss_policy"]["fall_penalty"] == pytest.approx(5 * 0.381)
    ev = pd.read_parquet(rd.path / "evaluations.parquet")
    assert len(ev) == 20 + 4 * 10 and len(ev["params"].iloc[0]) == 153
    assert set(ev["status"]) <= {"ok", "fell", "diverged", "error"}  # the walk names its failure "fell"
    its = pd.read_parquet(rd.path / "iterations.parquet")
    assert list(its["iteration"]) == list(range(5))
    best = json.loads((rd.path / "best.json").read_text())
    assert best["status"] == "ok" and best["fitness"] == ev.loc[ev.status == "ok", "fitness"].max()
    summary = json.loads((rd.path / "summary.json").read_text())
    assert summary["fall_rate"] == pytest.approx((ev.status != "ok").mean())


def test_a_run_where_every_rollout_falls_says_the_clock_is_held(tmp_path, capsys):
    cfg = RunConfig(oracle="synthetic", iterations=3, seed=0, optimizer_options=SMALL, case="none",
                    oracle_options={"fall_threshold": 1e-6})
    rd = run(cfg, tmp_path / "fell")
    rows = [json.loads(line) for line in (rd.path / "log.jsonl").read_text().splitlines()]
    assert all(r["fall_rate"] == 1.0 for r in rows)
    assert all("no rollout stood" in r["clock_note"] for r in rows)
    assert rows[-1]["psi_next"] == 0.0
    assert "no rollout stood" in capsys.readouterr().err


def test_the_loop_hands_the_oracles_fitness_scale_to_the_schedule():
    loop = _loop(iterations=1)
    seen = []
    loop.schedule._dpsi = lambda summary: seen.append(summary.fitness_scale) or 0.0
    loop.run()
    assert seen and all(v == SyntheticOracle().fitness_scale for v in seen)


def test_an_unfinished_run_reports_the_loops_best(tmp_path, run_interrupted):
    from devlearn.rundir import RunDirectory

    config = RunConfig(oracle="synthetic", case="case1", iterations=4, seed=5,
                       optimizer_options={"initial_samples": 10, "batch_size": 5})
    run_interrupted(config, tmp_path / "cut", at=2)
    params, rec = RunDirectory(tmp_path / "cut").best()
    done = run(config, tmp_path / "cut", resume=True)
    logged = [c for row in done.log.read() if row["iteration"] <= 2 for c in row["candidates"] if c["status"] == "ok"]
    top = max(logged, key=lambda c: c["fitness"])
    assert rec["fitness"] == top["fitness"] and np.array_equal(params, np.array(top["params"]))


def test_the_runs_best_is_the_lowest_loss_and_the_batchs_figure_is_its_furthest(tmp_path):
    # under another objective than the distance the two differ: the record names each for what it is
    cfg = RunConfig(oracle="synthetic", iterations=4, seed=1, optimizer_options=SMALL, case="case1",
                    objectives={"names": ["energy"]}, fall_penalty=500.0)
    rd = run(cfg, tmp_path / "r")
    best, differs = None, False
    for row in rd.log_rows():
        ok = [c for c in row["candidates"] if c["status"] == "ok"]
        assert ok  # case1 opens little at first: something stands in every batch
        assert row["batch_max_fitness"] == max(c["fitness"] for c in ok)
        low = min(ok, key=lambda c: c["loss"])
        if best is None or low["loss"] < best["loss"]:
            best = low
        assert row["best_fitness"] == best["fitness"] and "global_best_fitness" not in row
        differs |= row["best_fitness"] != row["batch_max_fitness"]
    assert differs
    saved = json.loads((rd.path / "best.json").read_text())
    assert saved["params"] == best["params"] and saved["loss"] == best["loss"]
    assert rd.summary()["best_fitness"] == best["fitness"] and rd.summary()["fallen_best_fitness"] is None


def test_a_held_clock_names_the_tasks_failure_word(monkeypatch):
    """The clock's note counts the iteration's records in their own words ("5 fell"), as the
    outcome lines do, never the status class ("5 failed") a walk's reader does not say."""
    from devlearn.evaluation import Evaluation, Status

    loop = _loop(iterations=2)
    monkeypatch.setattr(loop.oracle, "evaluate", lambda x, seeds: [
        Evaluation(0.01, Status.FAILED, 1.0, {}, failure="fell") for _ in range(len(x))])
    rec = loop.step()
    assert rec.clock_note.startswith(f"no rollout stood ({len(rec.results)} fell)"), rec.clock_note
