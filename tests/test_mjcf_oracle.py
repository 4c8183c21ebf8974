"""The generic MJCF oracle on a second, small robot written here, following
docs/bring-your-own-robot.md step by step."""

from __future__ import annotations

import math
import textwrap

import numpy as np
import pytest

from devlearn import registry
from devlearn.errors import ConfigError
from devlearn.evaluation import Status
from devlearn.seeding import evaluation_seeds

STICKBOT = """
<mujoco model="stickbot">
  <compiler angle="radian"/>
  <option timestep="{dt}" integrator="{integrator}" solver="Newton"/>
  <default>
    <joint damping="0.5" armature="0.01"/>
    <position kp="{kp}" forcerange="-{frc} {frc}"/>
    <geom friction="1 0.02 0.001"/>
  </default>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 0.05"/>
    <body name="torso" pos="0 0 0.32">
      <freejoint/>
      <geom type="box" size="0.04 0.08 0.06" mass="1.0"/>
      <site name="torso"/>
      <site name="head" pos="0 0 0.08"/>
      <body name="l_thigh" pos="0 0.05 -0.06">
        <joint name="l_hip" axis="0 1 0" range="-1 1"/>
        <geom type="capsule" fromto="0 0 0 0 0 -0.11" size="0.015" mass="0.2"/>
        <body name="l_shin" pos="0 0 -0.12">
          <joint name="l_knee" axis="0 1 0" range="0 1.5"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.1" size="0.012" mass="0.15"/>
          <geom type="box" pos="0.02 0 -0.12" size="0.06 0.03 0.01" mass="0.1"/>
        </body>
      </body>
      <body name="r_thigh" pos="0 -0.05 -0.06">
        <joint name="r_hip" axis="0 1 0" range="-1 1"/>
        <geom type="capsule" fromto="0 0 0 0 0 -0.11" size="0.015" mass="0.2"/>
        <body name="r_shin" pos="0 0 -0.12">
          <joint name="r_knee" axis="0 1 0" range="0 1.5"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.1" size="0.012" mass="0.15"/>
          <geom type="box" pos="0.02 0 -0.12" size="0.06 0.03 0.01" mass="0.1"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position joint="l_hip"/> <position joint="r_hip"/>
    <position joint="l_knee"/> <position joint="r_knee"/>
  </actuator>
</mujoco>
"""

TABLE = """
[model]
name = "stickbot"
mjcf = "stickbot.xml"
root = "torso"
torso_site = "torso"
head_site = "head"

[[joint]]
name = "l_hip"
group = 1
neutral = 0.0
range = [-0.5, 0.5]

[[joint]]
name = "r_hip"
group = 1
neutral = 0.0
range = [-0.5, 0.5]

[[joint]]
name = "l_knee"
group = 2
neutral = 0.0
range = [0.0, 1.2]

[[joint]]
name = "r_knee"
group = 2
neutral = 0.0
range = [0.0, 1.2]
"""


def write_robot(tmp_path, dt=0.002, integrator="implicitfast", kp=8.0, frc=3.0, table=TABLE):
    """Step 1 and 2 of the how-to: the MJCF and its joint table, side by side."""
    (tmp_path / "stickbot.xml").write_text(STICKBOT.format(dt=dt, integrator=integrator, kp=kp, frc=frc))
    (tmp_path / "joints.toml").write_text(textwrap.dedent(table))
    return tmp_path / "joints.toml"


def make(path, **opts):
    return registry.oracles.get("mjcf")({"joints": str(path), "t_end": 1.0, "threads": 1, **opts})


def test_second_robot_runs_through_the_generic_oracle(tmp_path):
    oracle = make(write_robot(tmp_path))
    assert oracle.layout.dim == 9 * 4
    assert oracle.model.nu == 4
    neutral = oracle.layout.neutral()
    folded = oracle.layout.reshape(neutral.copy())
    folded[2:, 1:8] = 1.2  # both knees folded: the robot sits down
    recs = oracle.evaluate(np.stack([neutral, folded.reshape(-1)]), evaluation_seeds(0, 0, 2))
    stand, fall = recs
    assert stand.status is Status.OK and stand.sim_time == pytest.approx(1.0)
    assert abs(stand.fitness) < 0.02
    assert math.isnan(stand.metrics["time_to_fall"]) and "hand_force" not in stand.metrics
    assert stand.metrics["torso_oscillation"] >= 0 and stand.metrics["energy"] >= 0
    assert fall.status is Status.FAILED and fall.sim_time < 1.0
    assert fall.metrics["time_to_fall"] == pytest.approx(fall.sim_time)


def test_unstable_second_robot_is_diverged_not_a_number(tmp_path):
    # explicit Euler with stiff servos at a coarse step blows up; auto-reset would hide it
    oracle = make(write_robot(tmp_path, dt=0.02, integrator="Euler", kp=1e6, frc=1e6), t_end=2.0)
    x = oracle.layout.reshape(oracle.layout.neutral().copy())
    x[:, 1:8] = np.array([0.5, -0.5, 0.5, -0.5, 0.5, -0.5, 0.5])[None, :].clip(-0.5, 0.5)
    x[2:, 1:8] = np.abs(x[2:, 1:8])
    rec = oracle.evaluate(x.reshape(1, -1), evaluation_seeds(0, 0, 1))[0]
    assert rec.status is Status.DIVERGED
    assert math.isnan(rec.fitness)


def test_cli_evaluate_follows_the_how_to(tmp_path, capsys):
    import json

    from devlearn.cli import main

    path = write_robot(tmp_path)
    assert main(["evaluate", "--oracle", "mjcf", "--oracle-opt", f"joints={path}",
                 "--oracle-opt", "t_end=0.5", "--neutral"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "ok" and out["sim_time"] == pytest.approx(0.5)


def test_bad_tables_are_config_errors_naming_the_problem(tmp_path):
    with pytest.raises(ConfigError, match="joints"):
        registry.oracles.get("mjcf")({})
    bad_range = TABLE.replace("range = [0.0, 1.2]", "range = [0.0, 2.0]", 1)
    with pytest.raises(ConfigError, match="exceeds the model's limits"):
        make(write_robot(tmp_path, table=bad_range))
    bad_key = TABLE.replace('root = "torso"', 'root = "torso"\ncolour = "red"')
    with pytest.raises(ConfigError, match="colour"):
        make(write_robot(tmp_path, table=bad_key))
    no_joint = TABLE.replace('name = "l_hip"', 'name = "l_ankle"')
    with pytest.raises(ConfigError, match="l_ankle"):
        make(write_robot(tmp_path, table=no_joint))
    with pytest.raises(ConfigError, match="t_end_s"):
        make(write_robot(tmp_path), t_end_s=3)


@pytest.mark.parametrize("broken", [
    lambda xml: xml.replace("<freejoint/>", "<freejoint/><joint name='spare' type='hinge'/>"),  # 7 dofs: compile
    lambda xml: xml[:xml.index("<body name=\"l_thigh\"")],  # truncated: parse
])
def test_mujocos_multi_line_messages_are_one_line_naming_the_file(broken, tmp_path, capsys):
    from devlearn.cli import main

    path = write_robot(tmp_path)
    xml = tmp_path / "stickbot.xml"
    xml.write_text(broken(xml.read_text()))
    assert main(["evaluate", "--oracle", "mjcf", "--oracle-opt", f"joints={path}", "--neutral"]) == 2
    line = capsys.readouterr().err.strip()
    assert "\n" not in line and str(xml) in line and "MuJoCo could not" in line, line
    with pytest.raises(ConfigError) as exc:  # the Python API's message is the same one line
        make(path)
    assert "\n" not in str(exc.value)


def test_a_candidate_that_cannot_be_built_is_an_error_not_a_crash(tmp_path):
    oracle = make(write_robot(tmp_path), t_end=0.2)
    good = oracle.layout.neutral()
    bad = good.copy()
    bad[0] = -1.0  # a negative period
    recs = oracle.evaluate(np.stack([good, bad, good]), evaluation_seeds(0, 0, 3))
    assert [r.status for r in recs] == [Status.OK, Status.ERROR, Status.OK]
    assert math.isnan(recs[1].fitness) and "period" in recs[1].metrics["error"]
    assert recs[0].fitness == recs[2].fitness


def test_defaults_follow_the_robot_not_acroban(tmp_path):
    from devlearn.outcome import FALL_PENALTY_SCALES
    from devlearn.render import camera_distance
    from devlearn.run import RunConfig, build

    path = write_robot(tmp_path)
    oracle = make(path)
    assert oracle.fitness_scale == oracle.compiled.standing_height  # one body size
    assert 0.1 < oracle.fitness_scale < 0.4  # a 0.3 m robot: its own unit, not Acroban's 0.38 m
    comps = build(RunConfig(oracle="mjcf", oracle_options={"joints": str(path), "t_end": 0.2, "threads": 1},
                            iterations=1, case="case3"))
    assert comps.loss_policy.fall_penalty == pytest.approx(FALL_PENALTY_SCALES * comps.oracle.fitness_scale)
    assert camera_distance(oracle.model) < 1.0  # Acroban's 1.5 m would show a speck
    periods = TABLE.replace("[model]", "[cpg]\nperiod_range = [0.3, 0.9]\n\n[model]")
    short = make(write_robot(tmp_path, table=periods))
    box = short.layout.reshape(whole_box(short).up)
    assert short.primitive.periods == (0.3, 0.9) and np.all(box[:, 0] == 0.9)
    assert np.all(short.layout.reshape(short.layout.neutral())[:, 0] == 0.9)
    # the CPG's own options are where the period range lives now; the older [cpg] reads the same
    owned = TABLE.replace("[model]", "[primitive]\nperiod_range = [0.3, 0.9]\n\n[model]")
    (tmp_path / "owned").mkdir()
    assert make(write_robot(tmp_path / "owned", table=owned)).primitive.options == short.primitive.options


def whole_box(oracle):
    """The box of the ungated case: every joint's whole range."""
    from devlearn.maturation import CASES, MotorSpace

    return MotorSpace(oracle.layout, CASES["none"]).box(0.0)


def test_trolley_options_exist_only_for_a_robot_with_a_trolley(tmp_path):
    with pytest.raises(ConfigError) as exc:
        make(write_robot(tmp_path), trolley_speed=0.1)
    msg = str(exc.value)
    assert "trolley_speed" in msg and "unknown option" in msg and "t_end" in msg and "\n" not in msg
    assert "trolley_speed" in registry.oracles.get("acroban").Options.__dataclass_fields__


def _rewrite(path, old, new):
    xml = path.parent / "stickbot.xml"
    text = xml.read_text()
    assert old in text
    xml.write_text(text.replace(old, new))


def test_actuators_that_are_not_position_servos_are_refused(tmp_path):
    path = write_robot(tmp_path)
    _rewrite(path, '<position joint="l_hip"/>', '<motor joint="l_hip"/>')
    with pytest.raises(ConfigError) as exc:
        make(path)
    msg = str(exc.value)
    assert "l_hip" in msg and "not a position servo" in msg and "\n" not in msg


def test_a_ctrlrange_that_would_clip_the_range_is_refused(tmp_path):
    path = write_robot(tmp_path)
    _rewrite(path, '<position joint="l_knee"/>', '<position joint="l_knee" ctrlrange="0 0.4"/>')
    with pytest.raises(ConfigError, match=r"ctrlrange \[0.0, 0.4\] would clip joint 'l_knee'"):
        make(path)
    path = write_robot(tmp_path)
    _rewrite(path, '<position joint="l_knee"/>', '<position joint="l_knee" ctrlrange="-0.1 1.3"/>')
    assert make(path).model.nu == 4  # a ctrlrange covering the joint's range is fine


def test_a_degree_based_mjcf_works(tmp_path):
    (tmp_path / "rad").mkdir()
    radian = make(write_robot(tmp_path / "rad"))
    path = write_robot(tmp_path)
    _rewrite(path, '<compiler angle="radian"/>', '<compiler angle="degree"/>')
    for rad in ("-1 1", "0 1.5"):
        deg = " ".join(f"{math.degrees(float(v)):.12g}" for v in rad.split())
        _rewrite(path, f'range="{rad}"', f'range="{deg}"')
    degree = make(path)
    assert np.allclose(degree.model.jnt_range, radian.model.jnt_range)
    x = np.stack([radian.layout.neutral(), whole_box(radian).uniform(np.random.default_rng(1), 1)[0]])
    a, b = (o.evaluate(x, evaluation_seeds(0, 0, 2)) for o in (radian, degree))
    assert [r.status for r in a] == [r.status for r in b]
    assert np.allclose([r.fitness for r in a], [r.fitness for r in b], atol=1e-9)


def test_the_synthetic_oracle_takes_another_joint_table(tmp_path):
    path = write_robot(tmp_path)
    oracle = registry.oracles.get("synthetic")({"joints": str(path)})
    assert oracle.layout.dim == 9 * 4
    rec = oracle.evaluate(oracle.layout.neutral()[None], evaluation_seeds(0, 0, 1))[0]
    assert rec.status is Status.OK and rec.fitness == pytest.approx(0.0, abs=1e-12)
    wide = whole_box(oracle).uniform(np.random.default_rng(0), 50)
    recs = oracle.evaluate(wide, evaluation_seeds(0, 0, 50))
    assert any(r.status is Status.FAILED for r in recs) and all(math.isfinite(r.fitness) for r in recs)


def test_importing_devlearn_does_not_import_mujoco():
    import subprocess
    import sys

    code = "import sys, devlearn.registry as r; r.oracles.names(); r.optimizers.names(); print('mujoco' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip() == "False"
