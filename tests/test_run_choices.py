"""A run chooses its task and its primitive over the joint table's, by one rule for every oracle:
a per-run option wins over the table, an unknown key is one line naming its owner, and the options
a run records say what ran. The Bézier CPG's ``curve`` is the primitive's option; a run's
``curve=`` still reaches it (campaign files and old run manifests name it there)."""

import dataclasses

import numpy as np
import pytest
from test_mjcf_oracle import TABLE, make, write_robot

from devlearn import registry
from devlearn.cli import main
from devlearn.errors import ConfigError
from devlearn.joints import models_dir
from devlearn.maturation import MotorSpace, get_case
from devlearn.options import options_as_dict
from devlearn.seeding import evaluation_seeds

SPLINE_TABLE = TABLE.replace("[model]", '[primitive]\nname = "bezier-cpg"\ncurve = "spline"\n\n[model]')
ARM = str(models_dir() / "arm" / "joints.toml")


def gaits(oracle, n=3):
    """n candidates of the whole box (the first the neutral gait), the same for equal layouts."""
    box = MotorSpace(oracle.layout, get_case("none")).box(1.0)
    x = box.low + np.random.default_rng(3).random((n, oracle.layout.dim)) * (box.up - box.low)
    x[0] = oracle.layout.neutral()
    return x


def records(oracle, x):
    return [r.to_json() for r in oracle.evaluate(x, evaluation_seeds(0, 0, len(x)))]


def test_a_runs_curve_wins_over_the_tables_and_the_options_say_what_ran(tmp_path):
    """The table's [primitive] curve once beat --oracle-opt curve: the run recorded bezier and ran spline."""
    (tmp_path / "spline").mkdir()
    (tmp_path / "plain").mkdir()
    table_spline = make(write_robot(tmp_path / "spline", table=SPLINE_TABLE), t_end=0.3)
    run_bezier = make(write_robot(tmp_path / "spline", table=SPLINE_TABLE), t_end=0.3, curve="bezier")
    plain = make(write_robot(tmp_path / "plain"), t_end=0.3)
    assert table_spline.primitive.options.curve == "spline"  # the table's, when the run says nothing
    assert run_bezier.primitive.options.curve == "bezier"
    recorded = options_as_dict(run_bezier.options)
    assert recorded["primitive"] == "bezier-cpg" and recorded["primitive_options"]["curve"] == "bezier"
    assert recorded["curve"] is None  # routed to the primitive, recorded there
    x = gaits(plain)
    assert records(run_bezier, x) == records(plain, x) != records(table_spline, x)


def test_primitive_options_per_run_reach_the_primitive_on_every_oracle():
    acroban = registry.oracles.get("acroban")({"t_end": 0.3, "threads": 1, "primitive_options": '{curve = "spline"}'})
    alias = registry.oracles.get("acroban")({"t_end": 0.3, "threads": 1, "curve": "spline"})
    assert acroban.primitive.options == alias.primitive.options and acroban.primitive.options.curve == "spline"
    x = gaits(alias, 2)
    assert records(acroban, x) == records(alias, x)
    arm = registry.oracles.get("arm")({"primitive_options": "{n_basis = 3}"})
    mjcf_arm = registry.oracles.get("mjcf")({"joints": ARM, "t_end": 0.3, "threads": 1, "primitive_options": "{n_basis = 3}"})
    assert arm.primitive.options.n_basis == mjcf_arm.primitive.options.n_basis == 3
    assert arm.layout.dim == mjcf_arm.layout.dim
    # the recorded options rebuild the oracle that ran (a curriculum stage rebuilds it from them)
    assert acroban.with_options({"t_end": 0.4}).primitive.options == acroban.primitive.options
    assert arm.with_options({"horizon": 0.7}).primitive.options == arm.primitive.options


@pytest.mark.parametrize("oracle, options, primitive", [
    ("acroban", {}, "bezier-cpg"),
    ("mjcf", {"joints": ARM}, "dmp"),
    ("arm", {}, "dmp"),
])
def test_an_unknown_primitive_option_is_one_line_naming_the_primitive(oracle, options, primitive, capsys):
    with pytest.raises(ConfigError) as exc:
        registry.oracles.get(oracle)({**options, "primitive_options": "{frequency = 2}"})
    msg = str(exc.value)
    assert "\n" not in msg and f"primitive {primitive!r} option 'frequency': unknown option" in msg, msg
    argv = ["evaluate", "--oracle", oracle, "--neutral", "--oracle-opt", "primitive_options={frequency = 2}"]
    assert main(argv + [f"--oracle-opt={k}={v}" for k, v in options.items()]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and f"primitive {primitive!r}" in err and "frequency" in err, err


def test_the_cpgs_curve_with_another_primitive_is_refused_not_ignored():
    with pytest.raises(ConfigError, match="option 'curve': is the bezier-cpg primitive's, and this run's primitive is 'dmp'"):
        registry.oracles.get("mjcf")({"joints": ARM, "curve": "spline"})
    with pytest.raises(ConfigError, match="primitive 'dmp' option 'curve'"):  # nor through the table of options
        registry.oracles.get("mjcf")({"joints": ARM, "primitive_options": '{curve = "spline"}'})


def test_a_run_names_its_primitive_over_the_tables(tmp_path):
    dmp = make(write_robot(tmp_path), t_end=0.3, primitive="dmp", primitive_options="{n_basis = 2}")
    assert dmp.primitive.name == "dmp" and dmp.primitive.options.n_basis == 2
    assert options_as_dict(dmp.options)["primitive"] == "dmp"


def test_a_run_chooses_its_task_by_name_with_that_tasks_options(tmp_path):
    path = write_robot(tmp_path)
    walk = make(path, t_end=0.3)
    named = make(path, t_end=0.3, task="walk-forward", fall_fraction=0.6)
    x = gaits(walk)
    assert records(named, x) == records(walk, x)
    assert options_as_dict(walk.options)["task"] == "walk-forward"  # the default task, recorded by name
    with pytest.raises(ConfigError, match="option 'end_effector'"):  # the walk has no such option
        make(path, end_effector="hand")
    # the reach's options exist once the run names it, and its sites are checked on this robot
    with pytest.raises(ConfigError, match="no site 'hand'") as exc:
        make(path, task="reach", end_effector="hand")
    assert "\n" not in str(exc.value)
    with pytest.raises(ConfigError, match="option 'task': unknown name 'raech'; accepted: .*reach"):
        make(path, task="raech")


def test_the_tables_task_defaults_stay_with_its_task_and_go_with_another():
    """The arm's table gives the reach its sites: a run naming the reach keeps them; a run naming the
    walk drops them (they are no option of the walk's) and meets the walk's own rule on this robot."""
    table = registry.oracles.get("mjcf")({"joints": ARM, "t_end": 0.3, "threads": 1})
    named = registry.oracles.get("mjcf")({"joints": ARM, "t_end": 0.3, "threads": 1, "task": "reach"})
    assert named.failure == table.failure == "hit a joint limit"
    x = gaits(table)
    assert records(named, x) == records(table, x)
    with pytest.raises(ConfigError, match="the walk needs the robot standing"):
        registry.oracles.get("mjcf")({"joints": ARM, "t_end": 0.3, "task": "walk-forward"})
    fields = {f.name for f in dataclasses.fields(registry.oracles.get("acroban")({"task": "walk-forward"}).options)}
    assert {"task", "primitive", "primitive_options", "curve", "fall_fraction"} <= fields


def test_an_old_run_naming_curve_among_its_options_still_builds_the_same_oracle():
    """Manifests of runs before the curve was the primitive's hold it among the oracle's options:
    they rebuild the oracle they ran."""
    old = registry.oracles.get("acroban")({"curve": "bezier", "t_end": 0.3, "threads": 1})
    new = registry.oracles.get("acroban")({"t_end": 0.3, "threads": 1})
    assert old.primitive.options == new.primitive.options
    x = gaits(new, 2)
    assert records(old, x) == records(new, x)


def test_the_older_cpg_section_is_the_cpgs_and_its_faults_name_it(tmp_path):
    """``[cpg] period_range`` reads as the CPG's option (tests/test_mjcf_oracle.py); beside another
    primitive, which has no period range, it is refused instead of ignored; a bad range is one line
    naming the section, when the table is read."""
    from devlearn.joints import JointTable

    beside = TABLE.replace("[model]", '[cpg]\nperiod_range = [0.3, 0.9]\n\n[primitive]\nname = "dmp"\n\n[model]')
    with pytest.raises(ConfigError, match=r"\[cpg\]: sets the bezier-cpg primitive's period_range, but the table's "
                       "primitive is 'dmp'"):
        JointTable.from_toml(write_robot(tmp_path, table=beside))
    bad = TABLE.replace("[model]", "[cpg]\nperiod_range = [0.9, 0.3]\n\n[model]")
    with pytest.raises(ConfigError, match=r"\[cpg\] primitive 'bezier-cpg' options: period_range must be") as exc:
        JointTable.from_toml(write_robot(tmp_path, table=bad))
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize("oracle, options, primitive, key, shown", [
    ("acroban", {}, "bezier-cpg", "phase_range", '"-0.25,0.25"'),
    ("mjcf", {"joints": ARM}, "dmp", "n_basis", "3"),
    ("arm", {}, "dmp", "n_basis", "3"),
])
def test_a_primitives_option_given_as_the_oracles_says_where_it_goes(oracle, options, primitive, key, shown):
    """``--oracle-opt n_basis=3`` was a bare "unknown option" of the oracle."""
    value = "-0.25,0.25" if key == "phase_range" else "3"
    with pytest.raises(ConfigError) as exc:
        registry.oracles.get(oracle)({**options, key: value})
    assert str(exc.value) == (f"oracle {oracle!r} option {key!r}: is an option of the primitive {primitive!r}, not of "
                              f"the oracle; accepted: primitive_options={{{key} = {shown}}}")
    with pytest.raises(ConfigError, match="option 'frequency': unknown option"):  # no one's key stays unknown
        registry.oracles.get(oracle)({**options, "frequency": "2"})
