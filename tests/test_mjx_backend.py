"""The MJX backend (oracle option ``backend="mjx"``): its errors, its host scoring, and its records
against the CPU oracle's on short rollouts.

The comparison compiles the device program for JAX's CPU backend, which takes 1-2 minutes on a
2-core machine: it is marked slow. Without JAX and MJX installed it is skipped, with the reason.
"""

from __future__ import annotations

import dataclasses
import math
import sys

import mujoco
import numpy as np
import pytest

from devlearn.attachments.trolley.controller import TrolleyParams
from devlearn.attachments.trolley.hooks import GripParams, WithdrawParams
from devlearn.errors import ConfigError
from devlearn.evaluation import Status
from devlearn.maturation import MotorSpace, get_case
from devlearn.oracles.acroban import AcrobanOracle
from devlearn.oracles.hooks import Hook
from devlearn.oracles.mjx.backend import program, run_padded
from devlearn.oracles.mjx.device import DeviceOutput, _fall, _trolley, bucket
from devlearn.oracles.mjx.replay import score
from devlearn.oracles.mjx.scoring import records
from devlearn.oracles.mjx.targets import device_curve
from devlearn.oracles.stepping import step_batch

T_END = 0.5  # s: long enough for the trolley's drive and the hands' forces to act, short to compile and run


def _mjx_installed() -> None:
    pytest.importorskip("jax", reason="the MJX backend needs jax (pip install 'devlearn[mjx]')")
    pytest.importorskip("mujoco.mjx", reason="the MJX backend needs mujoco-mjx (pip install 'devlearn[mjx]')")


def test_asking_for_mjx_without_jax_is_one_config_error_line(monkeypatch):
    monkeypatch.setitem(sys.modules, "jax", None)  # import jax now raises ImportError
    with pytest.raises(ConfigError) as err:
        AcrobanOracle({"t_end": 0.1, "backend": "mjx"})
    message = str(err.value)
    assert "\n" not in message and "backend='mjx'" in message and "pip install 'devlearn[mjx]'" in message


def test_a_backend_outside_the_choices_is_refused():
    with pytest.raises(ConfigError, match="backend"):
        AcrobanOracle({"t_end": 0.1, "backend": "warp"})


def test_blocks_are_padded_to_a_ladder_of_powers_of_two_and_the_sizes_between():
    sizes = [bucket(n) for n in (1, 8, 9, 12, 13, 30, 64, 65, 97, 1500, 10_000)]
    assert sizes == [8, 8, 12, 12, 16, 32, 64, 96, 128, 1536, 12288]
    assert all(bucket(n) < 1.5 * n for n in range(9, 5000))  # never more than a third of padding


def test_the_largest_block_is_a_size_of_the_ladder_and_a_block_of_it_is_not_padded():
    # a campaign whose blocks are max_block rows (10,000, say) compiles that size and pads nothing
    assert [bucket(n, largest=10_000) for n in (10_000, 9_000, 5_000, 3, 1808)] == [10_000, 10_000, 6144, 8, 2048]
    assert bucket(3, largest=4) == 4
    with pytest.raises(ValueError, match="larger than the largest"):
        bucket(65, largest=64)


def _standing_output(robot, n: int) -> DeviceOutput:
    """Every row standing still in its initial state, as a device would record it."""
    data = mujoco.MjData(robot.model)
    mujoco.mj_forward(robot.model, data)
    s0 = np.array(data.sensordata, dtype=np.float32)
    sensors = np.repeat(s0[None, None], n, axis=0).repeat(robot.n_steps, axis=1)
    return DeviceOutput(np.repeat(s0[None], n, axis=0), sensors, np.repeat(s0[None], n, axis=0),
                        np.full((n, 2), -1))


def test_host_scoring_applies_the_task_rules_to_recorded_sensors():
    robot = AcrobanOracle({"t_end": 0.2}).compiled
    out = _standing_output(robot, 3)
    com_z = robot.task.probes.com + 2
    out.sensors[1, 20:] = np.nan  # diverged at step 20
    out.sensors[2, 30:, com_z] = 0.1 * out.sensors0[2, com_z]  # fell at step 30
    ok, bad, fell = score(robot, out)
    assert ok.status is Status.OK and ok.fitness == 0.0 and ok.sim_time == pytest.approx(0.2)
    assert bad.status is Status.DIVERGED and math.isnan(bad.fitness)
    dt = robot.model.opt.timestep
    assert fell.outcome == "fell" and fell.sim_time == pytest.approx(31 * dt)
    assert fell.metrics["time_to_fall"] == pytest.approx(31 * dt)
    assert set(ok.metrics) == set(robot.metric_names)


class _Recorder(Hook):
    """Every sensor record of a CPU block, as the device returns them (frozen after a row's end)."""

    def __init__(self, n: int, n_steps: int, nsd: int):
        self.sensors = np.full((n, n_steps, nsd), np.nan)
        self.final = np.full((n, nsd), np.nan)

    def start(self, sensors, bound):
        self.sensors0 = sensors.copy()

    def window(self, w):
        self.sensors[w.rows, w.s0:w.s0 + w.k] = w.sensors
        for r, last in zip(w.rows, w.s0 + w.last):
            self.sensors[r, last + 1:] = self.sensors[r, last]

    def finish(self, rows, sensors):
        self.final[rows] = sensors


@pytest.mark.parametrize("options", [{}, {"withdraw": "release", "withdraw_time": 0.2}, {"trolley_pull": 0.5}])
def test_host_scoring_gives_the_cpu_records_with_the_tow_measures(options):
    # the MJX backend scores the device's sensors with the robot's own hooks (replay.score): given
    # the CPU's own sensor records it must give the CPU's records, the trolley's tow measures included
    oracle = AcrobanOracle({"t_end": 2.0, "threads": 1, **options})
    robot = oracle.compiled
    rng = np.random.default_rng(2024)
    falls = np.vstack([MotorSpace(oracle.layout, get_case(c)).box(p).uniform(rng, 6)
                       for c, p in (("case2", 0.0), ("case3", 3.0), ("case4", 2.0))])[[0, 13]]
    x = np.vstack([oracle.layout.neutral(), falls])  # standing; falls when a grip lets go; falls held
    targets = oracle.targets(x)
    cpu, _ = robot.rollout(targets)
    n = len(x)
    rec = _Recorder(n, robot.n_steps, robot.model.nsensordata)
    monitor = robot.task.monitor(n)
    step_batch(robot.stepping, targets, robot.servo_actuators,
               [monitor, *(h for r in robot.rigs for h in r.hooks(n, monitor)), rec])
    host = score(robot, DeviceOutput(rec.sensors0, rec.sensors, rec.final, np.full((n, 2), -1)))
    assert "fell" in [r.outcome for r in cpu]  # a fall is measured too
    for a, b in zip(cpu, host):
        assert b.outcome == a.outcome and b.fitness == a.fitness and b.sim_time == a.sim_time
        for name in ("trolley_travel", "beyond_lead", "hand_pull"):
            assert b.metrics[name] == a.metrics[name], name


# Every parameter of the CPU's trolley and fall rules, and what the device program holds it as. The
# device re-implements those rules in JAX (its second home, docs/architecture.md): a parameter added
# to a rule fails the test below until the device reads it too.
DEVICE_READS = {
    TrolleyParams: {"gain": "gain", "speed": "speed (pull * speed)", "pull": "speed (pull * speed)",
                    "max_speed": "max_speed", "rate": "the stepping's chunk, the CPU's too"},
    GripParams: {"strength": "strength", "support_limit": "support_limit", "support_tau": "support_tau"},
    WithdrawParams: {"mode": "absent", "withdraw": "withdraw", "time": "due_step", "distance": "distance"},
}
CHANGED = {"trolley_gain": 3.0, "trolley_speed": 0.05, "trolley_max_speed": 0.1, "trolley_pull": 0.5,
           "grip_strength": 40.0, "support_limit": 0.2, "withdraw": "unpowered", "withdraw_time": 0.3,
           "withdraw_distance": 0.05}


def test_the_device_knows_every_parameter_of_the_cpu_rules():
    for cls, read in DEVICE_READS.items():
        assert {f.name for f in dataclasses.fields(cls)} == set(read), cls.__name__


@pytest.mark.parametrize("options", [{}, CHANGED, {"trolley_mode": "absent"}, {"withdraw": "release",
                                                                               "withdraw_distance": 0.01}])
def test_the_device_constants_are_those_the_cpu_hooks_run_on(options):
    # jax-free: the constants the device program reads (_trolley, _fall) against the CPU hooks' own,
    # and the drive's and the fall's rules written with them against the hooks' results
    robot = AcrobanOracle({"t_end": 1.0, **options}).compiled
    rig, tr, fall = robot.attachment("trolley"), _trolley(robot), _fall(robot)
    monitor = robot.task.monitor(2)
    drive, grips, withdrawal = rig.hooks(2, monitor)
    p = drive.controller.params
    assert (tr.gain, tr.speed, tr.max_speed) == (p.gain, p.pull * p.speed, p.max_speed)
    assert robot.stepping.chunk * rig.timestep == pytest.approx(1.0 / p.rate)  # a command per chunk on both
    assert (tr.strength, tr.support_limit, tr.support_tau) == (grips.rig.release.strength,
                                                               grips.rig.release.support_limit,
                                                               grips.rig.release.support_tau)
    assert (tr.grips, tr.grip_equalities, tr.robot_weight, tr.last_step) == (
        rig.grips, rig.grip_equalities, rig.robot_weight, rig.last_step)
    w = rig.withdrawal
    assert (tr.absent, tr.withdraw, tr.distance) == (w.mode == "absent", w.withdraw, w.distance)
    due = withdrawal.due_step
    assert tr.due_step == (due if math.isfinite(due) else rig.last_step + 1)  # beyond the scored steps: never
    # the drive: the device's clip(k (d0 - d) + pull Vtarget) against the CPU controller's command
    front0, follow0 = np.array([0.30, 0.31]), np.array([0.0, 0.01])
    drive.controller.reset(front0, follow0)
    front, follow = np.array([0.25, 0.60]), np.array([0.05, -0.02])
    d0, d = front0 - follow0, front - follow
    device = np.clip(tr.gain * (d0 - d) + tr.speed, -tr.max_speed, tr.max_speed)
    np.testing.assert_array_equal(device, drive.controller.command(front, follow))
    # the fall: the device's CoM z below fraction * its initial z against the walk monitor's rule
    com, fraction = fall
    assert com == robot.task.probes.com and fraction == robot.task.fall_fraction
    s0 = np.zeros((2, robot.model.nsensordata))
    s0[:, com + 2] = [0.38, 0.40]
    monitor.start(s0, {})
    sensors = np.repeat(s0[:, None], 3, axis=1)
    sensors[:, :, com + 2] = [[0.30, 0.228, 0.22], [0.25, 0.239, 0.241]]
    device_fell = sensors[:, :, com + 2] < fraction * s0[:, None, com + 2]
    np.testing.assert_array_equal(device_fell, monitor.below(np.arange(2), sensors))
    assert device_fell.any() and not device_fell.all()


def _program_of(oracle):
    """The device program the oracle's blocks run on: its robot's, with its solver settings."""
    from devlearn.oracles.rollout_options import RolloutOptions

    return program(oracle.compiled, oracle.options.part(RolloutOptions).mjx_solver)


@pytest.fixture(scope="module")
def paired():
    """The same gaits (the neutral one, and random case-3 gaits at psi 2) through both backends."""
    _mjx_installed()
    cpu = AcrobanOracle({"t_end": T_END, "threads": 1})
    mjx = AcrobanOracle({"t_end": T_END, "backend": "mjx"})
    box = MotorSpace(cpu.layout, get_case("case3")).box(2.0)
    x = np.random.default_rng(0).uniform(box.low, box.up, size=(4, cpu.layout.dim))
    x[0] = box.neutral
    seeds = [np.random.SeedSequence(i) for i in range(len(x))]
    return cpu.evaluate(x, seeds), mjx.evaluate(x, seeds), cpu, mjx, x


@pytest.mark.slow
def test_mjx_records_match_the_cpu_oracle(paired):
    cpu, mjx, oracle, _, _ = paired
    assert len(mjx) == len(cpu)
    for a, b in zip(cpu, mjx):
        assert b.status is a.status and b.sim_time == pytest.approx(a.sim_time)
        assert set(b.metrics) == set(oracle.metric_names)
        # float32 and MJX's solver: 0.5 s rollouts agree to well under a millimetre
        assert b.fitness == pytest.approx(a.fitness, abs=5e-4)
        assert b.metrics["energy"] == pytest.approx(a.metrics["energy"], rel=0.02, abs=1e-3)
        assert b.metrics["hand_support"] == pytest.approx(a.metrics["hand_support"], abs=2e-3)
        assert b.metrics["hand_force"] == pytest.approx(a.metrics["hand_force"], rel=0.05)
        assert math.isnan(b.metrics["grip_released"]) == math.isnan(a.metrics["grip_released"])
        assert b.metrics["trolley_travel"] == pytest.approx(a.metrics["trolley_travel"], abs=5e-4)
        assert b.metrics["beyond_lead"] == pytest.approx(a.metrics["beyond_lead"], abs=5e-4)
        assert b.metrics["hand_pull"] == pytest.approx(a.metrics["hand_pull"], abs=0.05)


@pytest.mark.slow
def test_a_warm_program_compiles_nothing_more_for_blocks_of_its_size(paired):
    # the CPG's targets are computed on the device: the 4 gaits went as parameters, one program
    # for their block of 8; blocks of 3 and 7 rows pad to 8 and reuse it, and give the same records
    _, records, _, mjx, x = paired
    prog = _program_of(mjx)
    assert prog.compilations == 1
    seeds = [np.random.SeedSequence(i) for i in range(len(x))]
    again = mjx.evaluate(x[:3], seeds[:3]) + mjx.evaluate(np.vstack([x, x[:3]]), seeds + seeds[:3])[:4]
    assert prog.compilations == 1
    for a, b in zip(records[:3] + records, again):
        assert b.status is a.status and b.fitness == pytest.approx(a.fitness, abs=1e-6)


@pytest.mark.slow
def test_dense_targets_from_the_host_give_the_records_of_the_device_curve(paired):
    # a primitive without a device port ships its targets dense: the same gaits that way (one more
    # compilation) give the records the device's own CPG gave, to float32 round-off
    _, records, _, mjx, x = paired
    dense = score(mjx.compiled, run_padded(_program_of(mjx), mjx.targets(x), mjx.options.max_block))
    for a, b in zip(records, dense):
        assert b.status is a.status and b.fitness == pytest.approx(a.fitness, abs=5e-5)


@pytest.mark.slow
@pytest.mark.parametrize("withdraw", [{"withdraw": "release", "withdraw_time": 0.2},
                                      {"withdraw": "unpowered", "withdraw_time": 0.2},
                                      {"withdraw": "release", "withdraw_distance": 0.002}])
def test_the_trolley_is_withdrawn_on_mjx_as_on_the_cpu(withdraw):
    # the withdrawal's time or distance, its release or its unpowered drive: the same rollouts, the
    # same free time, and the walk alone from there
    _mjx_installed()
    options = {"t_end": T_END, **withdraw}
    cpu = AcrobanOracle({**options, "threads": 1})
    mjx = AcrobanOracle({**options, "backend": "mjx"})
    box = MotorSpace(cpu.layout, get_case("case3")).box(1.0)
    x = np.random.default_rng(1).uniform(box.low, box.up, size=(3, cpu.layout.dim))
    x[0] = box.neutral
    seeds = [np.random.SeedSequence(i) for i in range(len(x))]
    for a, b in zip(cpu.evaluate(x, seeds), mjx.evaluate(x, seeds)):
        assert b.status is a.status and b.fitness == pytest.approx(a.fitness, abs=5e-4)
        for name in ("trolley_free_at", "grip_released"):
            assert math.isnan(b.metrics[name]) == math.isnan(a.metrics[name]), name
            if not math.isnan(a.metrics[name]):
                assert b.metrics[name] == pytest.approx(a.metrics[name]), name
        assert b.metrics["free_distance"] == pytest.approx(a.metrics["free_distance"], abs=5e-4)
        assert b.metrics["beyond_lead"] == pytest.approx(a.metrics["beyond_lead"], abs=5e-4)
        assert b.metrics["trolley_travel"] == pytest.approx(a.metrics["trolley_travel"], abs=5e-4)
        assert b.metrics["hand_force"] == pytest.approx(a.metrics["hand_force"], rel=0.05, abs=0.05)
    assert not math.isnan(a.metrics["trolley_free_at"])  # the withdrawal happened in these rollouts


@pytest.mark.slow
@pytest.mark.parametrize("options", [{}, {"withdraw": "release", "withdraw_time": 0.5}])
def test_the_device_scores_a_block_as_the_hosts_hooks_score_its_trace(options):
    # mjx_scoring "device" (the default where the robot has the port) against "trace": the same
    # gaits on the same device, reduced in the program or scored on the host from every step's
    # sensors; standing, a fall, a hand that lets go, the trolley withdrawn
    _mjx_installed()
    oracle = AcrobanOracle({"t_end": 2.0, "backend": "mjx", **options})
    robot = oracle.compiled
    rng = np.random.default_rng(2024)
    falls = np.vstack([MotorSpace(oracle.layout, get_case(c)).box(p).uniform(rng, 6)
                       for c, p in (("case2", 0.0), ("case3", 3.0), ("case4", 2.0))])[[0, 13]]
    x = np.vstack([oracle.layout.neutral(), falls])
    n = len(x)
    prog, curve = _program_of(oracle), device_curve(oracle.primitive)
    block = np.vstack([x, np.repeat(x[:1], bucket(n) - n, axis=0)])
    trace = score(robot, prog.run_params(block, curve, scored=False))[:n]
    device = records(robot, prog.run_params(block, curve, scored=True).rows(n))
    assert "fell" in [r.outcome for r in trace]
    for a, b in zip(trace, device):
        assert b.outcome == a.outcome and b.sim_time == a.sim_time
        assert b.fitness == pytest.approx(a.fitness, abs=1e-6)
        assert set(b.metrics) == set(a.metrics)
        for name, value in a.metrics.items():  # float32 sums on the device, float64 on the host
            if isinstance(value, float) and math.isnan(value):
                assert math.isnan(b.metrics[name]), name
            else:
                assert b.metrics[name] == pytest.approx(value, rel=1e-4, abs=1e-6), name


def test_device_scoring_for_a_robot_without_the_port_is_one_config_error_line():
    # jax-free: the reaching arm's task has no device scoring; "auto" would score its trace on the
    # host, an explicit "device" is refused where the oracle is built, before JAX is looked for
    from devlearn import registry
    from devlearn.joints import models_dir

    arm = str(models_dir() / "arm" / "joints.toml")
    with pytest.raises(ConfigError) as err:
        registry.oracles.get("mjcf")({"joints": arm, "t_end": 0.3, "task": "reach", "backend": "mjx",
                                      "mjx_scoring": "device"})
    message = str(err.value)
    assert "\n" not in message and "mjx_scoring='device'" in message and "the task Reach has no device scoring" in message


def test_the_walk_with_its_trolley_is_scored_on_the_device():
    from devlearn.oracles.mjx.scoring import supported

    assert supported(AcrobanOracle({"t_end": 0.2}).compiled) is None


def test_mjx_solver_settings_are_refused_on_the_cpu_backend_and_collected_for_mjx():
    from devlearn.oracles.rollout_options import MJX_SOLVER, RolloutOptions

    with pytest.raises(ConfigError) as err:
        AcrobanOracle({"t_end": 0.1, "mjx_ls_iterations": 4})
    assert "\n" not in str(err.value) and "mjx_ls_iterations" in str(err.value) and "backend='mjx'" in str(err.value)
    options = RolloutOptions(backend="mjx", mjx_iterations=6, mjx_tolerance=1e-6)
    assert options.mjx_solver == {"iterations": 6, "ls_iterations": MJX_SOLVER["ls_iterations"], "tolerance": 1e-6}
    assert RolloutOptions(backend="mjx").mjx_solver == MJX_SOLVER  # the default benchmarks/mjx_solver.py chose
    assert RolloutOptions().mjx_solver == {}
    model = RolloutOptions(backend="mjx", mjx_iterations=50, mjx_ls_iterations=20, mjx_tolerance=1e-8)
    assert model.mjx_solver == {"iterations": 50, "ls_iterations": 20, "tolerance": 1e-8}  # the CPU's own, asked for


def test_mjx_contact_slots_are_refused_on_the_cpu_backend_and_collected_for_mjx():
    from devlearn.oracles.rollout_options import RolloutOptions

    for name in ("mjx_max_contacts", "mjx_max_geom_pairs"):
        with pytest.raises(ConfigError) as err:
            AcrobanOracle({"t_end": 0.1, name: 16})
        message = str(err.value)
        assert "\n" not in message and name in message and "contact slots" in message and "backend='mjx'" in message
    assert RolloutOptions(backend="mjx", mjx_max_contacts=16).mjx_contacts == {"max_contact_points": 16}
    assert RolloutOptions(backend="mjx", mjx_max_geom_pairs=3).mjx_contacts == {"max_geom_pairs": 3}
    assert RolloutOptions(backend="mjx").mjx_contacts == {}  # MJX's every candidate, or the model's own numerics
    assert RolloutOptions().mjx_contacts == {}


def test_the_contact_numerics_are_added_or_replace_the_models_own():
    from devlearn.oracles.mjcf_build import set_numerics

    spec = mujoco.MjSpec.from_file(str(AcrobanOracle({"t_end": 0.1}).table.mjcf))
    spec.add_numeric(name="max_geom_pairs", data=[7.0, 8.0], size=2)  # a model's own, of another size
    set_numerics(spec, {"max_contact_points": 16, "max_geom_pairs": 5})
    model = spec.compile()
    read = {model.numeric(i).name: model.numeric_data[model.numeric_adr[i]:model.numeric_adr[i] + model.numeric_size[i]]
            for i in range(model.nnumeric)}
    assert {k: v.tolist() for k, v in read.items()} == {"max_geom_pairs": [5.0], "max_contact_points": [16.0]}


def test_acrobans_contact_slots_are_its_mjcfs_and_the_option_overrides_them():
    _mjx_installed()
    from mujoco.mjx._src.collision_driver import make_condim

    def slots(**options):
        return len(make_condim(AcrobanOracle({"t_end": 0.1, "backend": "mjx", **options}).compiled.model))

    assert slots() == 16  # the MJCF's max_contact_points (models/acroban/acroban.xml)
    assert slots(mjx_max_contacts=12) == 12
    assert slots(mjx_max_contacts=1000) == 49  # every candidate: 16 box, 22 capsule, 7 sphere, 4 box-box


def test_the_contact_numeric_leaves_the_cpu_records_alone(tmp_path):
    # MuJoCo's own stepping ignores numerics: Acroban without its MJCF's cap gives the same records
    from devlearn.maturation import MotorSpace, get_case

    source = AcrobanOracle({"t_end": 1.0}).table
    (tmp_path / "acroban.xml").write_text(source.mjcf.read_text().replace(
        '<numeric name="max_contact_points" data="16"/>', ""))
    (tmp_path / "joints.toml").write_text(source.source.read_text())
    from devlearn.oracles.mujoco_oracle import MjcfOracle

    with_cap = MjcfOracle({"t_end": 1.0, "joints": str(source.source)})
    without = MjcfOracle({"t_end": 1.0, "joints": str(tmp_path / "joints.toml")})
    assert with_cap.compiled.model.nnumeric == 1 and without.compiled.model.nnumeric == 0
    box = MotorSpace(with_cap.layout, get_case("none")).box(2.0)
    x = np.random.default_rng(0).uniform(box.low, box.up, size=(4, with_cap.layout.dim))
    seeds = [np.random.SeedSequence(i) for i in range(4)]
    a, b = with_cap.evaluate(x, seeds), without.evaluate(x, seeds)
    assert [repr((r.fitness, r.sim_time, r.status, sorted(r.metrics.items()))) for r in a] == [
        repr((r.fitness, r.sim_time, r.status, sorted(r.metrics.items()))) for r in b]  # repr: NaN equals NaN


@pytest.mark.slow
def test_a_program_with_its_own_solver_settings_leaves_the_robots_model_alone():
    _mjx_installed()
    robot = AcrobanOracle({"t_end": 0.2, "backend": "mjx"}).compiled
    light = program(robot, {"iterations": 4, "ls_iterations": 6, "tolerance": 1e-6})
    assert (light.solver["iterations"], light.solver["ls_iterations"], light.solver["tolerance"]) == (4, 6, 1e-6)
    assert (robot.model.opt.iterations, robot.model.opt.ls_iterations) == (50, 20)
    assert program(robot) is not light and program(robot).solver["iterations"] == 50
    with pytest.raises(ConfigError, match="unknown option 'iteration'"):
        program(robot, {"iteration": 4})
