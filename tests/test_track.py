"""--track mlflow: a run and a campaign followed in a real local MLflow store, read back with
MlflowClient; the records are byte for byte those of an untracked run; a missing mlflow is one line."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import pytest

from devlearn.campaign import load_table
from devlearn.cli import main as cli_main
from devlearn.results import read_parquet

ROOT = Path(__file__).resolve().parent.parent
RUN = ["run", "--oracle", "synthetic", "--iterations", "3", "--optimizer-opt", "initial_samples=6",
       "--optimizer-opt", "batch_size=4", "--no-progress", "--workers", "1"]


@pytest.fixture
def store(tmp_path, monkeypatch):
    """An empty MLflow file store in tmp_path, named by MLFLOW_TRACKING_URI."""
    pytest.importorskip("mlflow")
    monkeypatch.setenv("MLFLOW_TRACKING_URI", (tmp_path / "mlruns").as_uri())
    monkeypatch.setenv("MLFLOW_ALLOW_FILE_STORE", "true")
    monkeypatch.delenv("MLFLOW_EXPERIMENT_NAME", raising=False)
    return (tmp_path / "mlruns").as_uri()


def _client(uri: str):
    from mlflow.tracking import MlflowClient

    return MlflowClient(tracking_uri=uri)


def _runs(uri: str, experiment: str):
    c = _client(uri)
    return c.search_runs([c.get_experiment_by_name(experiment).experiment_id])


def test_a_tracked_run_logs_its_config_iterations_and_results(store, tmp_path):
    assert cli_main([*RUN, "--out", str(tmp_path / "r"), "--track", "mlflow"]) == 0
    (run,) = _runs(store, "devlearn")
    assert run.info.status == "FINISHED" and run.info.run_name == "r"
    params = run.data.params
    assert params["oracle"] == "synthetic" and params["optimizer_options.batch_size"] == "4" and params["seed"] == "0"
    its = read_parquet(tmp_path / "r" / "iterations.parquet")
    c = _client(store)
    for name in ("best_fitness", "psi", "fall_rate", "batch_max_fitness", "n_released"):
        history = sorted((m.step, m.value) for m in c.get_metric_history(run.info.run_id, name))
        want = [(int(i), float(v)) for i, v in zip(its["iteration"], its[name]) if v == v]  # NaN: no figure
        assert history == want, name
    sizes = [len(json.loads(line)["candidates"]) for line in (tmp_path / "r" / "log.jsonl").read_text().splitlines()]
    assert [m.value for m in sorted(c.get_metric_history(run.info.run_id, "batch_size"), key=lambda m: m.step)] == sizes
    arts = {a.path for a in c.list_artifacts(run.info.run_id)}
    assert arts == {"summary.json", "best.json"}
    local = Path(c.download_artifacts(run.info.run_id, "summary.json", str(tmp_path / "dl")))
    assert local.read_bytes() == (tmp_path / "r" / "summary.json").read_bytes()


def test_tracking_never_changes_a_record(store, tmp_path, monkeypatch):
    # the wall clock is the only thing two runs of one config write differently: stop it
    monkeypatch.setattr(time, "perf_counter", lambda: 0.0)
    monkeypatch.setattr(time, "strftime", lambda *a: "2026-01-01T00:00:00+0000")
    assert cli_main([*RUN, "--out", str(tmp_path / "plain")]) == 0
    assert cli_main([*RUN, "--out", str(tmp_path / "tracked"), "--track", "mlflow"]) == 0
    files = {p.relative_to(tmp_path / "plain") for p in (tmp_path / "plain").rglob("*") if p.is_file()}
    assert files == {p.relative_to(tmp_path / "tracked") for p in (tmp_path / "tracked").rglob("*") if p.is_file()}
    assert len(files) >= 8
    for f in files:
        assert (tmp_path / "plain" / f).read_bytes() == (tmp_path / "tracked" / f).read_bytes(), f


def test_a_tracked_campaign_is_one_experiment_with_one_mlflow_run_per_run(store, tmp_path):
    out = tmp_path / "c"
    assert cli_main(["campaign", str(ROOT / "benchmarks" / "paper_fig7.toml"), "--profile", "smoke", "--out", str(out),
                     "--track", "mlflow", "--no-progress"]) == 0
    runs = _runs(store, "paper_fig7")
    its = load_table(out / "dataset", "iterations")
    assert sorted(r.info.run_name for r in runs) == sorted(its["run_id"].unique())
    assert {r.info.status for r in runs} == {"FINISHED"} and {r.data.tags["devlearn.campaign"] for r in runs} == {"paper_fig7"}
    c = _client(store)
    for r in runs[:2]:
        mine = its[its["run_id"] == r.info.run_name].sort_values("iteration")
        got = [m.value for m in sorted(c.get_metric_history(r.info.run_id, "psi"), key=lambda m: m.step)]
        assert got == list(mine["psi"])
    # rerun: every run is complete, nothing is run and no MLflow run is added
    assert cli_main(["campaign", str(ROOT / "benchmarks" / "paper_fig7.toml"), "--profile", "smoke", "--out", str(out),
                     "--track", "mlflow", "--no-progress"]) == 0
    assert len(_runs(store, "paper_fig7")) == len(runs)


def test_a_missing_mlflow_is_one_line_naming_the_extra(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "mlflow", None)  # import mlflow now raises ImportError
    monkeypatch.setitem(sys.modules, "mlflow.tracking", None)
    assert cli_main([*RUN, "--out", str(tmp_path / "r"), "--track", "mlflow"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and 'pip install "devlearn[track]"' in err
    assert not (tmp_path / "r").exists()  # refused before the run started


def test_mlflow_is_imported_only_when_asked_for(tmp_path):
    import subprocess

    code = ("import sys; from devlearn.cli import main; "
            f"main({[*RUN, '--out', str(tmp_path / 'r')]!r}); print('mlflow' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip().splitlines()[-1] == "False"


def test_a_resumed_run_continues_its_mlflow_run(store, tmp_path):
    from devlearn.run import RunConfig, run
    from devlearn.track import make_tracker

    config = RunConfig(oracle="synthetic", iterations=3, optimizer_options={"initial_samples": 6, "batch_size": 4})
    out = tmp_path / "r"

    class Stop(Exception):
        pass

    sink = make_tracker("mlflow").sink("r", config.to_json(), out)

    def stop_after_1(rec):
        sink.on_iteration(rec)
        if rec.iteration == 1:
            raise Stop

    with pytest.raises(Stop):
        run(config, out, on_iteration=stop_after_1)
    sink.finish("KILLED")
    again = make_tracker("mlflow").sink("r", config.to_json(), out)  # as a new process would
    run(config, out, resume=True, on_iteration=again.on_iteration)
    again.finish("FINISHED")
    (tracked,) = _runs(store, "devlearn")
    assert tracked.info.status == "FINISHED"
    steps = sorted(m.step for m in _client(store).get_metric_history(tracked.info.run_id, "best_fitness"))
    assert steps == [0, 1, 2, 3]


def test_a_store_that_stops_answering_is_one_warning_and_the_run_goes_on(store, tmp_path, monkeypatch, capsys):
    from mlflow.tracking import MlflowClient

    calls = []

    def failing(self, run_id, metrics=(), params=(), tags=()):
        calls.append(1)
        raise OSError("the store went away")

    monkeypatch.setattr(MlflowClient, "log_batch", failing)
    assert cli_main([*RUN, "--out", str(tmp_path / "r"), "--track", "mlflow"]) == 0
    err = capsys.readouterr().err
    assert err.count("mlflow: logging the config failed for run r (OSError: the store went away)") == 1
    assert len(calls) == 1  # tracked no further
    assert (tmp_path / "r" / "summary.json").is_file()
