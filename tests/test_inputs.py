"""Bad input of every command is one line with exit 2; defaults are visible and the same for every
command; budgets and resources are honoured; a run records its robot and its best even when all fell."""

import json
import math
import shutil
from dataclasses import dataclass

import pytest

from devlearn import registry
from devlearn.cli import main, parser
from devlearn.errors import ConfigError
from devlearn.evaluation import Evaluation, Status
from devlearn.joints import JointTable, models_dir
from devlearn.narrative import OUTCOME_PREFIX
from devlearn.oracles.synthetic import SyntheticOptions, SyntheticOracle
from devlearn.run import RunConfig, run

SMALL = ["--optimizer-opt", "initial_samples=6", "--optimizer-opt", "batch_size=3"]
ACROBAN_TABLE = models_dir() / "acroban" / "joints.toml"


def cli(args, capsys):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def bad(args, capsys, *words):
    code, out, err = cli(args, capsys)
    line = err.strip()
    assert code == 2 and line and "\n" not in line and "Traceback" not in line, (code, out, err)
    for w in words:
        assert w in line, line
    return line


# -- joint tables ----------------------------------------------------------------------------------
ROW = 'name = "j"\ngroup = 1\nneutral = 0.0\nrange = [-0.5, 0.5]\n'


@pytest.mark.parametrize("row,words", [
    (ROW + "gain = 3\n", ["joint #1", "unknown keys ['gain']", "name, group, neutral, range"]),
    (ROW.replace("range = [-0.5, 0.5]", 'range = "wide"'), ["(j) range", "two numbers", "'wide'"]),
    (ROW.replace("range = [-0.5, 0.5]", "range = [0.5]"), ["(j) range", "two numbers"]),
    (ROW.replace("range = [-0.5, 0.5]", 'range = [-0.5, "x"]'), ["(j) range", "finite number"]),
    (ROW.replace("group = 1", 'group = "one"'), ["(j) group", "integer", "'one'"]),
    (ROW.replace("group = 1", "group = 2.9"), ["(j) group", "integer", "2.9"]),
    (ROW.replace("group = 1", "group = true"), ["(j) group", "integer"]),
    (ROW.replace("neutral = 0.0", 'neutral = "zero"'), ["(j) neutral", "finite number"]),
    (ROW.replace('name = "j"', "name = 3"), ["name", "non-empty string"]),
    (ROW.replace("neutral = 0.0\n", ""), ["missing keys ['neutral']"]),
])
def test_a_bad_joint_row_is_one_line_naming_file_row_and_key(row, words, tmp_path):
    f = tmp_path / "joints.toml"
    f.write_text("[[joint]]\n" + row)
    with pytest.raises(ConfigError) as exc:
        JointTable.from_toml(f)
    line = str(exc.value)
    assert "\n" not in line and str(f) in line
    for w in words:
        assert w in line, line


def test_a_joint_table_that_is_binary_or_a_directory_is_one_line(tmp_path):
    (tmp_path / "b.toml").write_bytes(b"\xff\xfe\x00")
    for f in (tmp_path / "b.toml", tmp_path):
        with pytest.raises(ConfigError, match="cannot be read"):
            JointTable.from_toml(f)


def test_a_bad_joint_table_through_the_cli(tmp_path, capsys):
    f = tmp_path / "joints.toml"
    f.write_text(ACROBAN_TABLE.read_text().replace("group = 2", "group = 2.9", 1))
    bad(["evaluate", "--oracle", "mjcf", "--oracle-opt", f"joints={f}", "--neutral"], capsys, "group", "2.9")


# -- commands ----------------------------------------------------------------------------------------
def test_every_command_defaults_to_acroban_and_shows_defaults_and_an_example(capsys):
    p = parser()
    assert p.parse_args(["run", "--out", "x"]).oracle == "acroban"
    assert p.parse_args(["evaluate", "--neutral"]).oracle == "acroban"
    assert p.parse_args(["render", "--neutral", "--out", "x.png"]).oracle == "acroban"
    assert RunConfig().oracle == "acroban"
    for command in ("list", "run", "evaluate", "campaign", "reevaluate", "report", "export", "plan", "render"):
        with pytest.raises(SystemExit):
            main([command, "--help"])
        text = capsys.readouterr().out
        assert "example:" in text and f"devlearn {command}" in text.split("example:")[1], command
        if command != "list":
            assert "(default: " in text, command
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    text = "".join(capsys.readouterr().out.split())  # argparse wraps lines, even inside a default
    assert "(default:acroban)" in text and "(default:hill-climber)" in text and "5fitnessscales" in text


def test_evaluate_rejects_a_negative_seed(capsys):
    bad(["evaluate", "--oracle", "synthetic", "--neutral", "--seed", "-1"], capsys, "--seed", "from 0 to 2**64 - 1")


@pytest.mark.parametrize("oracle", ["synthetic", "acroban"])
def test_evaluate_refuses_params_outside_the_motor_space_naming_them(oracle, tmp_path, capsys):
    layout = registry.oracles.get(oracle)().layout
    names = layout.parameter_names()
    x = layout.neutral()
    x[0] = 0.0  # the first joint's period, below the period range
    x[1] = 5.0  # its first keypoint, beyond its joint's range
    f = tmp_path / "p.json"
    f.write_text(json.dumps(x.tolist()))
    lo, hi = layout.motor_primitive.periods
    line = bad(["evaluate", "--oracle", oracle, "--params", f], capsys, "--params", "2 parameters",
               f"{names[0]} = 0 not in [{lo:g}, {hi:g}]", f"{names[1]} = 5 not in [")
    assert "Warning" not in line


def test_evaluate_params_that_is_a_directory_but_not_a_run(tmp_path, capsys):
    bad(["evaluate", "--oracle", "synthetic", "--params", tmp_path], capsys, "--params", "not a devlearn run")


@pytest.mark.parametrize("args,words", [
    (["--width", "100000"], ["--width", "16 to 4096"]),
    (["--height", "8"], ["--height", "16 to 4096"]),
    (["--fps", "0"], ["--fps"]),
    (["--time", "-5"], ["--time", ">= 0"]),
    (["--out", "x.mp4", "--time", "2"], ["--time", ".png"]),
])
def test_render_arguments_are_checked_before_rendering(args, words, tmp_path, capsys):
    out = ["--out", tmp_path / "x.png"] if "--out" not in args else []
    bad(["render", "--neutral", *out, *args], capsys, *words)


@pytest.mark.parametrize("backend,words", [("nonsense", ["MUJOCO_GL", "unknown backend", "egl, osmesa"]),
                                           ("osmesa", ["MUJOCO_GL", "OSMesa library", "libosmesa6"])])
def test_render_backend_is_checked(backend, words, tmp_path, capsys, monkeypatch):
    import ctypes.util

    monkeypatch.setenv("MUJOCO_GL", backend)
    monkeypatch.setattr(ctypes.util, "find_library", lambda name: None)
    bad(["render", "--neutral", "--out", tmp_path / "x.png"], capsys, *words)


def test_render_time_after_the_rollout_is_refused(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "egl")
    bad(["render", "--oracle-opt", "t_end=0.2", "--neutral", "--out", tmp_path / "x.png", "--time", "1000"], capsys,
        "--time", "after the rollout's end", "accepted: 0 to ")
    assert not (tmp_path / "x.png").exists()


def test_evaluations_below_the_first_batch_is_an_error(tmp_path, capsys):
    bad(["run", "--oracle", "synthetic", *SMALL, "--evaluations", "5", "--out", tmp_path / "r"], capsys,
        "evaluations", "first batch of 6", ">= 6")
    assert not (tmp_path / "r").exists()
    code, out, err = cli(["run", "--oracle", "synthetic", *SMALL, "--evaluations", "6", "--out", tmp_path / "r",
                          "--no-progress"], capsys)
    assert code == 0 and json.loads(out)["evaluations"] == 6, err


def test_workers_above_the_cpu_count_are_capped_with_a_warning(tmp_path, capsys, monkeypatch):
    import devlearn.executors as executors

    monkeypatch.setattr(executors, "available_cpus", lambda: 1)
    code, _, err = cli(["run", "--oracle", "synthetic", *SMALL, "--iterations", "1", "--workers", "1000",
                        "--out", tmp_path / "r", "--no-progress"], capsys)
    warnings = [ln for ln in err.splitlines() if not ln.startswith(OUTCOME_PREFIX)]
    assert code == 0 and warnings == ["devlearn: warning: --workers 1000 is more than the 1 CPUs available; using 1"]


# -- the robot and the best ------------------------------------------------------------------------
@dataclass(frozen=True)
class RobotOptions(SyntheticOptions):
    joints: str = ""
    status: str = ""  # "fell" or "diverged": every rollout ends so


class RobotOracle(SyntheticOracle):
    """The synthetic oracle with a joint table and MJCF file on disk (as a MuJoCo oracle has), and an
    option to make every rollout fall or diverge."""

    Options = RobotOptions
    name = "test-robot"

    def __init__(self, options=None):
        super().__init__(options)
        if self.options.joints:
            self.table = JointTable.from_toml(self.options.joints)

    def evaluate(self, params, seeds):
        out = super().evaluate(params, seeds)
        if self.options.status == "fell":
            return [Evaluation(e.fitness - 1.0, Status.FAILED, 1.0, e.metrics, failure="fell") for e in out]
        if self.options.status == "diverged":
            return [Evaluation(math.nan, Status.DIVERGED, 0.5, e.metrics) for e in out]
        return out


@pytest.fixture
def robot(tmp_path):
    registry.oracles.add("test-robot", RobotOracle)
    d = tmp_path / "robot"
    d.mkdir()
    shutil.copy(ACROBAN_TABLE, d / "joints.toml")
    text = (d / "joints.toml").read_text()
    (d / "joints.toml").write_text(text.replace('mjcf = "acroban.xml"', 'mjcf = "robot.xml"'))
    (d / "robot.xml").write_text("<mujoco model='robot'/>\n")
    try:
        yield d
    finally:
        registry.oracles._entries.pop("test-robot", None)


def _robot_config(robot, **options):
    return RunConfig(oracle="test-robot", oracle_options={"joints": str(robot / "joints.toml"), **options},
                     optimizer_options={"initial_samples": 6, "batch_size": 3}, iterations=2)


@pytest.mark.parametrize("changed", ["robot.xml", "joints.toml"])
def test_resume_refuses_a_changed_robot(robot, changed, tmp_path, run_interrupted):
    cfg = _robot_config(robot)
    run_interrupted(cfg, tmp_path / "r", at=0)
    manifest = json.loads((tmp_path / "r" / "manifest.json").read_text())
    assert set(manifest["robot"]) == {"joints", "mjcf"} and len(manifest["robot"]["mjcf"]["sha256"]) == 64
    with open(robot / changed, "a") as f:
        f.write("\n<!-- kp changed -->\n" if changed == "robot.xml" else "\n# edited\n")
    with pytest.raises(ConfigError, match=f"robot of .* changed since the run started: .*{changed}"):
        run(cfg, tmp_path / "r", resume=True)


def test_a_run_where_every_rollout_fell_still_writes_its_best(robot, tmp_path):
    rd = run(_robot_config(robot, status="fell"), tmp_path / "r")
    best = json.loads((rd.path / "best.json").read_text())
    losses = [c["loss"] for row in rd.log_rows() for c in row["candidates"]]
    assert best["fallen"] is True and best["status"] == "fell" and best["loss"] == min(losses)
    assert "every rollout fell" in rd.summary()["best_note"]
    assert rd.summary()["best_fitness"] is None and rd.summary()["fallen_best_fitness"] == best["fitness"]


def test_a_run_where_every_rollout_diverged_says_why_it_has_no_best(robot, tmp_path, capsys):
    rd = run(_robot_config(robot, status="diverged"), tmp_path / "r")
    assert not (rd.path / "best.json").exists() and "diverged" in rd.summary()["best_note"]
    assert "no rollout stood" in capsys.readouterr().err  # the run said its clock was held
    bad(["evaluate", "--oracle", "synthetic", "--params", rd.path], capsys, "no best.json", "diverged")


def test_render_into_an_unwritable_place_is_one_line_exit_1(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "egl")
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code, _, err = cli(["render", "--oracle-opt", "t_end=0.2", "--neutral", "--out", blocker / "x.png"], capsys)
    line = err.strip()
    assert code == 1 and "\n" not in line and "File exists; a file is in the way" in line, repr(err)
