"""Runs in lockstep (executor "gather"): the parallel runs' batches go to the oracle as one call,
and the records are those of runs evaluated one batch at a time."""

import threading

import numpy as np

from devlearn.campaign import Execution, engine, parse_campaign, run_campaign
from devlearn.campaign.lockstep import GatheringExecutor


def _rows(oracle, params, seeds):
    """A row-wise call: one record per row, in order."""
    return [(oracle, float(p[0]), s) for p, s in zip(params, seeds)]


def test_the_members_calls_become_one_call_and_each_gets_its_rows():
    ex = GatheringExecutor(linger=5.0)
    got: dict[int, list] = {}
    ready = threading.Barrier(3)

    def member(k: int) -> None:
        with ex.taking_part():
            ready.wait()  # all three take part before any submits
            fut = ex.submit(_rows, "o", np.full((k + 1, 1), float(k)), [f"s{k}"] * (k + 1))
            got[k] = fut.result(timeout=10)

    threads = [threading.Thread(target=member, args=(k,)) for k in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    ex.shutdown()
    assert ex.blocks == [6]  # 1 + 2 + 3 rows, one call
    assert got == {k: [("o", float(k), f"s{k}")] * (k + 1) for k in range(3)}


def test_a_lone_call_waits_no_longer_than_the_linger_and_other_calls_run_at_once():
    ex = GatheringExecutor(linger=0.05)
    with ex.taking_part(), ex.taking_part():  # two members, one of which never submits
        assert ex.submit(_rows, "o", np.zeros((2, 1)), ["a", "b"]).result(timeout=5) == [("o", 0.0, "a"), ("o", 0.0, "b")]
    assert ex.submit(lambda v: v + 1, 1).result() == 2  # not row-wise: run in the caller's thread
    ex.shutdown()


def test_a_gathered_campaign_keeps_the_records_of_a_serial_one(tmp_path, monkeypatch):
    made: list[GatheringExecutor] = []

    class Recorded(GatheringExecutor):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            made.append(self)

    monkeypatch.setattr(engine, "GatheringExecutor", Recorded)
    grid = {"grid": {"oracle": "synthetic", "cases": ["case1", "case2", "none"], "seeds": 1, "iterations": 3,
                     "optimizers": [{"name": "hill-climber", "options": {"initial_samples": 8, "batch_size": 4}}]}}
    gathered = run_campaign(parse_campaign(grid), tmp_path / "gather",
                            execution=Execution(executor="gather", parallel_runs=3))
    assert gathered.complete
    assert max(made[0].blocks) > 8  # the runs' batches did meet: more rows than one run's first batch
    run_campaign(parse_campaign(grid), tmp_path / "serial", execution=Execution(workers=1))
    runs = sorted((tmp_path / "serial" / "runs").iterdir())
    assert len(runs) == 3
    for run in runs:
        assert (tmp_path / "gather" / "runs" / run.name / "log.jsonl").read_bytes() == (run / "log.jsonl").read_bytes()


def test_a_member_that_submits_a_second_late_still_joins_the_block():
    # the default linger is a safety timeout: a run busy with its optimizer or its checkpoint for a
    # moment must not leave the others to go alone as a stray small block (a new MJX compilation)
    ex = GatheringExecutor()
    ready = threading.Barrier(2)
    got: dict[int, list] = {}

    def member(k: int, delay: float) -> None:
        with ex.taking_part():
            ready.wait()
            threading.Event().wait(delay)
            got[k] = ex.submit(_rows, "o", np.full((2, 1), float(k)), [f"s{k}"] * 2).result(timeout=20)

    threads = [threading.Thread(target=member, args=(0, 0.0)), threading.Thread(target=member, args=(1, 1.0))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    ex.shutdown()
    assert ex.blocks == [4]
    assert got[1] == [("o", 1.0, "s1")] * 2


def test_a_member_that_ends_does_not_keep_the_others_waiting():
    ex = GatheringExecutor()  # the default, long linger
    joined, leaving = threading.Event(), threading.Event()

    def leaver() -> None:
        with ex.taking_part():
            joined.set()
            leaving.wait(5)

    t = threading.Thread(target=leaver)
    with ex.taking_part():
        t.start()
        assert joined.wait(5)
        fut = ex.submit(_rows, "o", np.zeros((1, 1)), ["a"])
        leaving.set()  # it ends without a call: the queued call goes at once, not after the linger
        assert fut.result(timeout=5) == [("o", 0.0, "a")]
    t.join()
    ex.shutdown()
