"""The command line end to end on the synthetic oracle, and every bad input the CLI must reject with a message."""

import json

import numpy as np
import pytest

from devlearn.cli import main


def _run(args, capsys):
    code = main(args)
    out, err = capsys.readouterr()
    return code, out, err


def test_list_shows_every_kind(capsys):
    code, out, _ = _run(["list"], capsys)
    assert code == 0
    for word in ("optimizers:", "hill-climber", "schedules:", "gradient", "competence-progress", "oracles:",
                 "synthetic", "cases:", "case1", "alpha=0.5, beta=0.17, D=2", "none"):
        assert word in out


def test_run_end_to_end_and_resume_of_a_complete_run(tmp_path, capsys):
    out_dir = tmp_path / "run"
    args = ["run", "--oracle", "synthetic", "--optimizer", "hill-climber", "--schedule", "gradient", "--case", "case1",
            "--iterations", "5", "--seed", "1", "--optimizer-opt", "initial_samples=20", "--optimizer-opt",
            "batch_size=10", "--out", str(out_dir), "--no-progress"]
    code, out, err = _run(args, capsys)
    assert code == 0, err
    summary = json.loads(out)
    assert summary["complete"] and summary["evaluations"] == 70 and summary["iterations"] == 5
    for name in ("manifest.json", "log.jsonl", "evaluations.parquet", "iterations.parquet", "best.json"):
        assert (out_dir / name).exists()
    code, _, err = _run(args, capsys)  # same command again without --resume: refused
    assert code == 2 and "--out" in err and "--resume" in err
    code, out2, _ = _run(args + ["--resume"], capsys)  # complete run: nothing to redo
    assert code == 0 and json.loads(out2)["evaluations"] == 70


def test_resume_with_a_changed_config_is_refused(tmp_path, capsys):
    base = ["run", "--oracle", "synthetic", "--iterations", "3", "--optimizer-opt", "initial_samples=10",
            "--out", str(tmp_path / "r"), "--no-progress"]
    assert _run(base, capsys)[0] == 0
    code, _, err = _run(base[:4] + ["4"] + base[5:] + ["--resume"], capsys)
    assert code == 2 and "iterations: 3 -> 4" in err


def test_evaluate_neutral_and_saved_params(tmp_path, capsys):
    code, out, _ = _run(["evaluate", "--oracle", "synthetic", "--neutral"], capsys)
    rec = json.loads(out)
    assert code == 0 and rec["status"] == "ok" and rec["fitness"] == 0.0 and rec["sim_time"] == 9.0
    _run(["run", "--oracle", "synthetic", "--iterations", "2", "--optimizer-opt", "initial_samples=10",
          "--out", str(tmp_path / "r"), "--no-progress"], capsys)
    code, out, _ = _run(["evaluate", "--oracle", "synthetic", "--params", str(tmp_path / "r")], capsys)
    best = json.loads((tmp_path / "r" / "best.json").read_text())
    assert code == 0 and json.loads(out)["fitness"] == best["fitness"]
    code, out, _ = _run(["evaluate", "--oracle", "synthetic", "--params", str(tmp_path / "r" / "best.json")], capsys)
    assert code == 0 and json.loads(out)["fitness"] == best["fitness"]


def _bad(args, capsys, *words):
    code, out, err = _run(args, capsys)
    assert code == 2, (out, err)
    line = err.strip()
    assert "\n" not in line, line
    for w in words:
        assert w in line, line
    return line


@pytest.mark.parametrize("args,words", [
    (["--optimizer", "hill-climbr"], ["optimizer", "hill-climbr", "hill-climber", "random-search"]),
    (["--schedule", "gradiant"], ["schedule", "gradient", "linear"]),
    (["--oracle", "acrobat"], ["oracle", "synthetic"]),
    (["--case", "case7"], ["case", "case1", "none"]),
    (["--case", "alpha=1.7,beta=0.1,D=2"], ["alpha", "(0, pi/2)"]),
    (["--case", "alpha=0.5,beta=0,D=2"], ["beta", "(0, pi/2)"]),
    (["--case", "alpha=0.5,beta=0.2,D=-1"], ["D", ">= 0"]),
    (["--iterations", "0"], ["iterations", "> 0"]),
    (["--iterations", "-3"], ["iterations"]),
    (["--optimizer-opt", "batchsize=3"], ["batchsize", "accepted", "batch_size"]),
    (["--optimizer-opt", "batch_size=many"], ["batch_size", "integer"]),
    (["--schedule-opt", "gain=-1"], ["gain"]),
    (["--oracle-opt", "t_end=0"], ["t_end"]),
    (["--workers", "0"], ["--workers"]),
])
def test_bad_run_input_is_one_line_exit_2_and_leaves_no_run_directory(args, words, tmp_path, capsys):
    out_dir = tmp_path / "never"
    _bad(["run", "--oracle", "synthetic", *args, "--out", str(out_dir), "--no-progress"], capsys, *words)
    assert not out_dir.exists()


def test_existing_non_empty_out_without_resume(tmp_path, capsys):
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "something").write_text("x")
    _bad(["run", "--out", str(tmp_path / "full")], capsys, "--out", "not empty", "--resume")
    assert sorted(p.name for p in (tmp_path / "full").iterdir()) == ["something"]


def test_bad_parameter_vectors(tmp_path, capsys):
    short = tmp_path / "short.json"
    short.write_text(json.dumps(list(range(10))))
    _bad(["evaluate", "--oracle", "synthetic", "--params", str(short)], capsys, "--params", "shape", "(153,)")
    nan = tmp_path / "nan.json"
    x = [1.0] * 153
    nan.write_text(json.dumps({"params": x}).replace("1.0", "NaN", 1))
    _bad(["evaluate", "--oracle", "synthetic", "--params", str(nan)], capsys, "--params", "NaN")
    _bad(["evaluate", "--oracle", "synthetic", "--params", str(tmp_path / "missing.json")], capsys, "--params", "not found")


def test_oracle_rejects_bad_batches():
    from devlearn import ConfigError
    from devlearn.oracles.synthetic import SyntheticOracle

    oracle = SyntheticOracle()
    with pytest.raises(ConfigError, match="shape"):
        oracle.evaluate(np.zeros((2, 150)), [None, None])
    bad = np.tile(oracle.layout.neutral(), (2, 1))
    bad[1, 0] = np.inf
    with pytest.raises(ConfigError, match="NaN or infinity"):
        oracle.evaluate(bad, [None, None])


def test_list_into_a_closed_pipe_is_quiet():
    import subprocess
    import sys

    proc = subprocess.run(f"'{sys.executable}' -m devlearn list --all | head -1", shell=True, capture_output=True,
                          text=True)
    assert proc.stdout.startswith("optimizers:")
    assert "BrokenPipeError" not in proc.stderr


def test_run_uses_the_oracles_own_clock_when_none_is_named(tmp_path, capsys):
    """``--schedule`` left out: the arm runs the linear clock it declares (the gradient clock reads a
    slope in body sizes, which the arm's cost has not), recorded in the manifest like a named one;
    a named clock still wins."""
    def schedule(extra, name):
        code, _, err = _run(["run", "--oracle", "arm", "--iterations", "2", "--workers", "1", "--no-progress",
                             "--out", str(tmp_path / name), *extra], capsys)
        assert code == 0, err
        return json.loads((tmp_path / name / "manifest.json").read_text())["config"]["schedule"]

    assert schedule([], "default") == "linear"
    assert schedule(["--schedule", "gradient"], "named") == "gradient"


def test_run_help_names_every_builtin_oracles_own_clock(capsys):
    """The help's default stays true to what the oracles declare."""
    from devlearn import registry

    with pytest.raises(SystemExit):
        main(["run", "--help"])
    help_text = " ".join(capsys.readouterr().out.split())
    assert "default: the oracle's own, gradient" in help_text
    for entry in registry.oracles.entries():
        if entry.origin == "builtin" and entry.obj.default_schedule != "gradient":
            assert f"{entry.obj.default_schedule} for {entry.name}" in help_text


def test_the_evaluate_example_states_what_the_example_gait_walks(capsys):
    """``devlearn evaluate --help``'s example says how far walk.json goes; it must be what it goes."""
    import re

    from devlearn.cli.evaluate_cmd import EXAMPLE
    from devlearn.joints import models_dir

    claimed = float(re.search(r"walk\.json .*: ([0-9.]+) m", EXAMPLE).group(1))
    code, out, err = _run(["evaluate", "--params", str(models_dir() / "acroban" / "gaits" / "walk.json")], capsys)
    assert code == 0, err
    assert round(json.loads(out)["fitness"], 2) == claimed
