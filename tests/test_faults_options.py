"""Options that make a rollout meaningless, or that would exhaust memory, are refused in one line
naming the option the user set, exit 2, before anything is allocated or written (docs/faults.md)."""

from pathlib import Path

import pytest

import devlearn.memory as memory
from devlearn.cli import main
from devlearn.joints import models_dir
from devlearn.narrative import OUTCOME_PREFIX


def one_line(err: str) -> str:
    line = "\n".join(ln for ln in err.splitlines() if not ln.startswith(OUTCOME_PREFIX)).strip()
    assert line and "\n" not in line and "Traceback" not in line, err
    return line


def refused(capsys, oracle: str, *options: str, tmp_path: Path | None = None) -> str:
    args = ["evaluate", "--oracle", oracle, "--neutral"]
    if tmp_path is not None:  # a run: nothing may be written
        args = ["run", "--oracle", oracle, "--iterations", "1", "--no-progress", "--out", str(tmp_path / "r")]
    for o in options:
        args += ["--oracle-opt", o]
    code = main(args)
    line = one_line(capsys.readouterr().err)
    assert code == 2, line
    if tmp_path is not None:
        assert not (tmp_path / "r").exists()
    return line


@pytest.fixture
def memory_of_8_gb(monkeypatch):
    monkeypatch.setattr(memory, "available_memory", lambda: 8_000_000_000)


# -- a step or a sample time longer than the rollout ------------------------------------------------
def test_an_arm_step_longer_than_its_horizon_is_refused(capsys, tmp_path):
    line = refused(capsys, "arm", "dt=1", tmp_path=tmp_path)
    assert "dt must be shorter than the horizon (0.6 s), got dt = 1 s" in line


def test_a_reach_sample_time_longer_than_the_rollout_is_refused(capsys):
    arm = models_dir() / "arm" / "joints.toml"
    line = refused(capsys, "mjcf", f"joints={arm}", "t_end=0.6", "ramp_time=0", "sample_time=100")
    assert "sample_time = 100 s is not shorter than the rollout (0.6 s)" in line


def test_a_physics_step_longer_than_the_rollout_is_refused(capsys):
    line = refused(capsys, "acroban", "timestep=1", "t_end=0.3")
    assert "option 'timestep': the physics step (1 s) is not shorter than the rollout (t_end = 0.3 s)" in line


# -- numbers that overflow, and the field the user set ----------------------------------------------
@pytest.mark.parametrize("option, expect", [
    ("link_lengths=" + ",".join(["1e308"] * 10), "option 'link_lengths': the link lengths it gives overflow"),
    ("link_ratio=1e308", "option 'link_ratio': the link lengths it gives overflow"),
    ("target=nan,0.5", "target must be two finite numbers (x, y), got (nan, 0.5)"),
    ("link_lengths=1,inf,1,1,1,1,1,1,1,1", "option 'link_lengths': must be finite and > 0"),
    ("distance_weight=inf", "option 'distance_weight': must be finite and >= 0, got inf"),
    ("acceleration_weight=nan", "option 'acceleration_weight': must be finite and >= 0, got nan"),
])
def test_a_non_finite_arm_option_is_blamed_on_itself(capsys, option, expect, tmp_path):
    line = refused(capsys, "arm", option, tmp_path=tmp_path)
    assert expect in line and "fall_penalty" not in line


# -- memory: each oracle's and primitive's own arrays -------------------------------------------------
@pytest.mark.parametrize("oracle, options, expect", [
    ("function", ["dim=1000000000"], "oracle 'function' option 'dim': dim = 1,000,000,000 asks"),
    ("arm", ["dt=1e-9"], "oracle 'arm' options 'horizon' and 'dt': horizon = 0.6 s at dt = 1e-09 s asks 600,000,001"),
    ("arm", ["horizon=1e9"], "oracle 'arm' options 'horizon' and 'dt'"),
    ("arm", ["primitive_options={n_basis = 100000000}"], "primitive 'dmp' option 'n_basis': n_basis = 100,000,000"),
    ("arm", ["primitive_options={dt = 1e-12}"], "primitive 'dmp' options 'dt' and 'n_basis': dt = 1e-12 s"),
])
def test_arrays_too_large_for_memory_are_refused_before_they_exist(capsys, memory_of_8_gb, tmp_path, oracle, options,
                                                                    expect):
    line = refused(capsys, oracle, *options, tmp_path=tmp_path)
    assert expect in line and "more than half of the 8 GB available" in line


def test_the_batch_rule_counts_the_oracle_s_arrays(capsys, tmp_path, monkeypatch):
    """A movement of 30,001 samples fits alone, not 30 at once: the batch rule adds its arrays."""
    monkeypatch.setattr(memory, "available_memory", lambda: 2_000_000_000)
    code = main(["run", "--oracle", "arm", "--oracle-opt", "dt=2e-5", "--optimizer-opt", "batch_size=100000",
                 "--iterations", "1", "--no-progress", "--out", str(tmp_path / "r")])
    line = one_line(capsys.readouterr().err)
    assert code == 2 and "of the oracle's arrays, per candidate" in line and not (tmp_path / "r").exists()


# -- mapping-valued options from the command line --------------------------------------------------
def test_a_mapping_option_reads_a_toml_inline_table(capsys):
    line = refused(capsys, "arm", "primitive_options={K=3}")
    assert "primitive 'dmp' option 'K': unknown option" in line
    line = refused(capsys, "arm", "primitive_options=3")
    assert "option 'primitive_options': expected a table, got '3'" in line and "TOML inline table" in line
    assert main(["evaluate", "--oracle", "arm", "--neutral", "--oracle-opt", "primitive_options={n_basis = 3}"]) == 0
    capsys.readouterr()


# -- a robot without its [task] ------------------------------------------------------------------------
def test_a_table_without_its_task_is_refused_before_anything_is_written(tmp_path, capsys):
    arm = models_dir() / "arm" / "joints.toml"
    text = arm.read_text()
    start, end = text.index("\n[task]"), text.index("# The papers'")
    table = tmp_path / "joints.toml"
    table.write_text((text[:start] + "\n" + text[end:]).replace('mjcf = "arm.xml"', f'mjcf = "{arm.parent / "arm.xml"}"'))
    line = refused(capsys, "mjcf", f"joints={table}", "t_end=0.6", tmp_path=tmp_path)
    assert f"joint table {table}: has no [task]" in line and "name = one of reach, walk-forward" in line


# -- an objective: its metric first, then the penalty in the oracle's words ---------------------------
def test_an_objective_the_oracle_does_not_report_is_named_before_any_penalty(capsys, tmp_path):
    code = main(["run", "--oracle", "arm", "--objective", "min:value", "--out", str(tmp_path / "r"), "--iterations", "1"])
    line = one_line(capsys.readouterr().err)
    assert code == 2 and "reads the metric 'value', which oracle 'arm' does not report" in line
    assert "fall_penalty" not in line and "metres" not in line
    code = main(["run", "--oracle", "function", "--objective", "min:value", "--out", str(tmp_path / "r"),
                 "--iterations", "1"])
    line = one_line(capsys.readouterr().err)
    assert code == 2 and "fall_penalty: is needed" in line and "oracle 'function'" in line and "metres" not in line
    assert not (tmp_path / "r").exists()


# -- --backend on an oracle without MuJoCo rollouts ---------------------------------------------------
@pytest.mark.parametrize("oracle", ["synthetic", "arm", "function"])
def test_backend_cpu_is_the_default_and_gpu_is_refused_for_what_it_is(oracle, tmp_path, capsys):
    code = main(["run", "--oracle", oracle, "--backend", "cpu", "--iterations", "1", "--no-progress",
                 "--optimizer-opt", "initial_samples=3", "--optimizer-opt", "batch_size=2",
                 "--out", str(tmp_path / "cpu")])
    assert code == 0, capsys.readouterr().err
    capsys.readouterr()
    for backend in ("gpu", "mjx"):
        code = main(["run", "--oracle", oracle, "--backend", backend, "--iterations", "1", "--no-progress",
                     "--out", str(tmp_path / backend)])
        line = one_line(capsys.readouterr().err)
        assert code == 2 and f"oracle '{oracle}' computes in numpy on the CPU" in line, line
        assert "JAX" not in line and "install" not in line and not (tmp_path / backend).exists()


def test_a_campaign_s_backend_reads_the_file_s_oracle(tmp_path, capsys):
    f = tmp_path / "c.toml"
    f.write_text('[campaign]\nname = "c"\n[grid]\noracle = "function"\ncases = ["none"]\nseeds = 1\niterations = 1\n'
                 '[[grid.optimizers]]\nname = "hill-climber"\n[[grid.schedules]]\nname = "gradient"\n')
    code = main(["campaign", str(f), "--out", str(tmp_path / "c"), "--backend", "gpu", "--no-progress"])
    line = one_line(capsys.readouterr().err)
    assert code == 2 and "oracle 'function' computes in numpy on the CPU" in line and not (tmp_path / "c").exists()
