"""A smoke campaign on a Dask LocalCluster of 2 worker processes gives records byte for byte those
of the serial run (floats included)."""

import json
import logging
import os
from pathlib import Path

import pytest

from devlearn.campaign import Execution, load_campaign, run_campaign
from devlearn.cli import main
from devlearn.executors import DaskExecutor

pytestmark = pytest.mark.slow  # a Dask cluster per test: seconds each

FIG7 = Path(__file__).resolve().parent.parent / "benchmarks" / "paper_fig7.toml"


@pytest.fixture(scope="module")
def dask_scheduler():
    """Our own 2-process LocalCluster (not distributed.utils_test: slow, leaks threads)."""
    from distributed import LocalCluster

    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                           silence_logs=logging.ERROR)
    try:
        yield cluster.scheduler_address
    finally:
        cluster.close()


def _records(root: Path) -> dict[str, bytes]:
    keep = ("log.jsonl", "evaluations.parquet", "iterations.parquet", "best.json")
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file() and (p.name in keep or "dataset" in p.parts)}


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    out = tmp_path_factory.mktemp("serial") / "c"
    run_campaign(load_campaign(FIG7, profile="smoke"), out, execution=Execution())
    return out


def test_dask_cluster_records_equal_serial_byte_for_byte(dask_scheduler, serial, tmp_path):
    campaign = load_campaign(FIG7, profile="smoke")
    out = tmp_path / "dask"
    res = run_campaign(campaign, out, execution=Execution(executor="dask", scheduler=dask_scheduler, parallel_runs=2))
    assert res.complete and len(res.completed) == 10  # five cases x two seeds
    got, want = _records(out), _records(serial)
    assert len(want) == 10 * 4 + 10 * 3 and set(got) == set(want)
    for name in want:
        assert got[name] == want[name], name


def test_dask_executor_submits_impure_calls(dask_scheduler):
    """pure=False: two identical calls are two tasks (with pure=True Dask would merge them)."""
    with DaskExecutor(dask_scheduler) as ex:
        assert ex.nthreads == 2
        results = [f.result() for f in [ex.submit(_pid_and_token) for _ in range(3)]]
        assert len({token for _, token in results}) == 3  # three tasks, not one deduplicated call
        assert all(pid != os.getpid() for pid, _ in results)  # evaluated in the worker processes


def _pid_and_token():
    import uuid

    return os.getpid(), uuid.uuid4().hex


def test_cli_dask_with_its_own_local_cluster(serial, tmp_path, capsys):
    out = tmp_path / "cli"
    code = main(["campaign", str(FIG7), "--profile", "smoke", "--out", str(out), "--executor", "dask",
                 "--workers", "2", "--no-progress"])
    assert code == 0, capsys.readouterr().err
    assert json.loads(capsys.readouterr().out)["completed"] == 10
    assert _records(out) == _records(serial)


def test_a_killed_dask_worker_is_replaced_and_the_records_do_not_change(dask_scheduler, tmp_path):
    """A worker process dies mid-chunk (SIGKILL): Dask reschedules its task; the batch is unchanged."""
    import numpy as np

    from devlearn.loop import evaluate_batch
    from devlearn.maturation import MotorSpace, get_case
    from devlearn.oracles.synthetic import SyntheticOracle
    from devlearn.seeding import evaluation_seeds

    oracle = _KillOnce(str(tmp_path / "killed"), os.getpid())
    box = MotorSpace(oracle.layout, get_case("case2")).box(0.0)
    x = box.uniform(np.random.default_rng(4), 10)
    with DaskExecutor(dask_scheduler) as ex:
        got = evaluate_batch(oracle, x, evaluation_seeds(1, 0, 10), ex, chunks=2, retries=0)
    assert (tmp_path / "killed").exists()
    want = SyntheticOracle().evaluate(x, evaluation_seeds(1, 0, 10))
    assert [g.to_json() for g in got] == [w.to_json() for w in want]


class _KillOnce:
    """Wraps the synthetic oracle; the first worker process to evaluate kills itself (once)."""

    def __init__(self, flag: str, parent: int):
        from devlearn.oracles.synthetic import SyntheticOracle

        self.inner, self.flag, self.parent = SyntheticOracle(), flag, parent

    @property
    def layout(self):
        return self.inner.layout

    def evaluate(self, params, seeds):
        import signal

        if os.getpid() != self.parent:
            try:
                fd = os.open(self.flag, os.O_CREAT | os.O_EXCL)
            except FileExistsError:
                pass
            else:
                os.close(fd)
                os.kill(os.getpid(), signal.SIGKILL)
        return self.inner.evaluate(params, seeds)
