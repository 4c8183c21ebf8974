"""A point that hangs is an ``error`` record after the function oracle's ``timeout``, and Ctrl-C ends
a run's worker processes with it, even while they evaluate (docs/faults.md)."""

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from devlearn.errors import ConfigError
from devlearn.oracles.function import FunctionOracle, call_with_timeout
from devlearn.run import RunConfig, run

SLOW = '''
import os, pathlib, time
import numpy as np

def spin(x):  # hangs in Python for the points with x[0] > 0.3
    if x[0] > 0.3:
        while True:
            pass
    return float(np.sum(np.asarray(x) ** 2))

def sleep(x):  # sleeps in C for them, after saying which process it is
    if x[0] > 0.3:
        pathlib.Path(os.environ["SLOW_MARK"]).write_text(str(os.getpid()))
        time.sleep(600)
    return float(np.sum(np.asarray(x) ** 2))
'''


@pytest.fixture
def slow_module(tmp_path, monkeypatch):
    (tmp_path / "slow_points.py").write_text(SLOW)
    monkeypatch.syspath_prepend(str(tmp_path))
    return tmp_path


def options(function: str, **kw) -> dict:
    return {"function": function, "low": "-1", "up": "1", "dim": "2", **kw}


def test_a_point_past_the_timeout_is_an_error_and_the_others_are_evaluated(slow_module, tmp_path):
    cfg = RunConfig(oracle="function", case="none", oracle_options=options("slow_points:spin", timeout="0.5"),
                    optimizer_options={"initial_samples": "6", "batch_size": "3"}, iterations=1, seed=0)
    run(cfg, tmp_path / "r")
    ev = pd.read_parquet(tmp_path / "r" / "evaluations.parquet")
    hung = np.array([p[0] > 0.3 for p in ev["params"]])
    assert hung.any() and (~hung).any()
    assert (ev.loc[hung, "status"] == "error").all()
    assert (ev.loc[hung, "metric.error"] == "timed out after 0.5 s (option timeout)").all()
    assert (ev.loc[~hung, "status"] == "ok").all()


def test_the_timeout_holds_outside_the_main_thread(slow_module):
    import slow_points

    out = {}

    def evaluate():
        try:
            call_with_timeout(slow_points.sleep, np.array([0.0, 0.0]), 0.2)
            out["fast"] = True
            os.environ["SLOW_MARK"] = str(slow_module / "mark")
            call_with_timeout(slow_points.sleep, np.array([0.5, 0.0]), 0.2)
        except BaseException as exc:  # noqa: BLE001
            out["error"] = exc

    t0 = time.perf_counter()
    worker = threading.Thread(target=evaluate)
    worker.start()
    worker.join(10)
    assert out.get("fast") and "timed out after 0.2 s" in str(out.get("error")) and time.perf_counter() - t0 < 5


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf"])
def test_a_timeout_that_is_not_a_positive_time_is_refused(value):
    with pytest.raises(ConfigError, match=r"option .timeout.: must be finite and > 0 \(s per call"):
        FunctionOracle({"timeout": value})


def test_ctrl_c_ends_the_workers_of_a_run(slow_module, tmp_path):
    mark = tmp_path / "mark"
    env = {**os.environ, "SLOW_MARK": str(mark),
           "PYTHONPATH": os.pathsep.join([str(slow_module), str(Path(__file__).resolve().parent.parent),
                                          os.environ.get("PYTHONPATH", "")])}
    args = [sys.executable, "-m", "devlearn", "run", "--oracle", "function", "--case", "none", "--workers", "2",
            "--optimizer-opt", "initial_samples=6", "--optimizer-opt", "batch_size=3", "--iterations", "2",
            "--out", str(tmp_path / "r"), "--no-progress"]
    for k, v in options("slow_points:sleep").items():
        args += ["--oracle-opt", f"{k}={v}"]
    p = subprocess.Popen(args, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        t0 = time.time()
        while not mark.exists() and time.time() - t0 < 120 and p.poll() is None:
            time.sleep(0.1)
        assert mark.exists(), p.stderr.read() if p.poll() is not None else "no worker reached the slow point"
        worker = int(mark.read_text())
        time.sleep(0.5)
        p.send_signal(signal.SIGINT)
        assert p.wait(timeout=30) == 130  # it lived on for minutes, its worker still sleeping
        assert "interrupted" in p.stderr.read()
        time.sleep(1)
        with pytest.raises(ProcessLookupError):
            os.kill(worker, 0)
    finally:
        if p.poll() is None:
            p.kill()


# -- a value too large for a float -------------------------------------------------------------------
HUGE = '''
def huge(x):
    return 10**400 if x[0] > 0.3 else float(x[0] ** 2 + x[1] ** 2)
'''


def test_a_point_returning_a_huge_integer_is_an_error_and_the_others_are_evaluated(tmp_path, monkeypatch):
    (tmp_path / "huge_points.py").write_text(HUGE)
    monkeypatch.syspath_prepend(str(tmp_path))
    cfg = RunConfig(oracle="function", case="none", oracle_options=options("huge_points:huge"),
                    optimizer_options={"initial_samples": "6", "batch_size": "3"}, iterations=1, seed=0)
    run(cfg, tmp_path / "r")
    ev = pd.read_parquet(tmp_path / "r" / "evaluations.parquet")
    big = np.array([p[0] > 0.3 for p in ev["params"]])
    assert big.any() and (~big).any() and (ev.loc[~big, "status"] == "ok").all()
    assert ev.loc[big, "metric.error"].str.contains("an integer too large for a float").all()


def test_minimize_names_the_point_of_a_huge_integer():
    import devlearn

    with pytest.raises(ValueError, match=r"an integer too large for a float \(1000.*\) \(at x = \[-?[0-9]"):
        devlearn.minimize(lambda x: 10**400, bounds=[(-1, 1)], x0=[0.5], optimizer="hill-climber", budget=10)
