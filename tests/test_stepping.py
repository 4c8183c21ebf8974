"""The stepping layer on its own: hooks write controls, see windows and end simulations."""

from __future__ import annotations

import numpy as np
from test_mjcf_oracle import write_robot

from devlearn import registry
from devlearn.oracles.hooks import Hook, Window
from devlearn.oracles.stepping import step_batch


class Hold(Hook):
    """Holds actuator ``a`` at ``angle`` whatever the targets (written after them, so it wins)."""

    def __init__(self, a: int, angle: float):
        self.a, self.angle = a, angle

    def control(self, rows, ctrl, sensors):
        ctrl[:, :, self.a] = self.angle


class StopAt(Hook):
    """Ends every simulation at step ``step`` with reason ``"stopped"``."""

    def __init__(self, step: int):
        self.step = step

    def window(self, w: Window) -> None:
        j = self.step - w.s0
        if 0 <= j < w.k:
            w.end(np.ones(len(w.rows), dtype=bool), np.full(len(w.rows), j), "stopped")


def test_hooks_write_controls_and_end_simulations(tmp_path):
    oracle = registry.oracles.get("mjcf")({"joints": str(write_robot(tmp_path)), "t_end": 0.5, "threads": 1})
    robot = oracle.compiled
    targets = oracle.targets(np.stack([oracle.layout.neutral()] * 2))
    knee = int(robot.servo_actuators[2])
    stepped = step_batch(robot.stepping, targets, robot.servo_actuators, [Hold(knee, 0.4), StopAt(120)],
                         record_qpos=True)
    assert list(stepped.ends) == ["stopped", "stopped"] and list(stepped.steps) == [121, 121]
    assert stepped.qpos is not None
    qknee = stepped.qpos[:, :, robot.model.jnt_qposadr[robot.model.actuator_trnid[knee, 0]]]
    assert np.all(np.abs(qknee[:, 120] - 0.4) < 0.1)  # the held knee went to 0.4 rad, not the neutral 0
    assert np.all(qknee[:, 121:] == qknee[:, 120:121])  # after the end the last simulated step repeats
    free = step_batch(robot.stepping, targets, robot.servo_actuators, [])
    assert list(free.ends) == ["ok", "ok"] and list(free.steps) == [robot.n_steps] * 2


def test_window_valid_is_shared_read_only_and_follows_ends():
    w = Window(0, np.arange(3), np.zeros((3, 4, 2)), np.array([False, False, True]), 0.004)
    v = w.valid
    assert v is w.valid and not v.flags.writeable  # one array for every hook of the window
    assert v.tolist() == [[True] * 4, [True] * 4, [False] * 4]
    w.end(np.array([True, False, True]), np.array([1, 1, 1]), "stopped")  # a diverged row is not ended
    assert w.valid.tolist() == [[True, True, False, False], [True] * 4, [False] * 4]
    assert w.reason.tolist() == ["stopped", "", ""]


class Counts(Hook):
    """Counts the calls of the one method it overrides."""

    calls = 0

    def window(self, w: Window) -> None:
        Counts.calls += 1


def test_a_hook_is_called_for_what_it_overrides(tmp_path):
    oracle = registry.oracles.get("mjcf")({"joints": str(write_robot(tmp_path)), "t_end": 0.2, "threads": 1})
    robot = oracle.compiled
    targets = oracle.targets(oracle.layout.neutral()[None])
    Counts.calls = 0
    step_batch(robot.stepping, targets, robot.servo_actuators, [Counts()])
    assert Counts.calls == -(-robot.n_steps // robot.stepping.window)  # one call per window


def test_a_lone_block_steps_one_simulation_as_step_batch_steps_a_row(tmp_path):
    """LoneBlock (the Gymnasium env's stepping) is step_batch for one row, a physics step at a time:
    the same hooks' controls (a hook's write to a servo actuator wins over the target), the same
    windows, the same end at the step a hook's rule names, the same state, to the bit."""
    import mujoco

    from devlearn.oracles.stepping import LoneBlock

    oracle = registry.oracles.get("mjcf")({"joints": str(write_robot(tmp_path)), "t_end": 0.5, "threads": 1})
    robot = oracle.compiled
    targets = oracle.targets(oracle.layout.neutral()[None])
    knee = int(robot.servo_actuators[2])
    stepped = step_batch(robot.stepping, targets, robot.servo_actuators, [Hold(knee, 0.4), StopAt(120)],
                         record_qpos=True)
    d = mujoco.MjData(robot.model)
    mujoco.mj_forward(robot.model, d)
    sim = LoneBlock(robot.stepping, d, robot.servo_actuators, [Hold(knee, 0.4), StopAt(120)], {})
    while sim.step(targets[0, sim.steps], stop=lambda sensors: sim.steps == 121) == "ok":
        pass
    assert stepped.qpos is not None
    assert (sim.end, sim.steps) == (stepped.ends[0], stepped.steps[0]) == ("stopped", 121)
    assert d.qpos.tobytes() == stepped.qpos[0, 120].tobytes()


def test_a_start_departs_each_row_from_the_model_as_start_data_departs_a_lone_mjdata(tmp_path):
    """Per-row model values (masses, so the derived constants too; friction) and initial state: row 1
    of step_batch is a lone MjData started by start_data from the same row, to the bit; row 0 is
    another rollout."""
    import copy

    import mujoco

    from devlearn.oracles.stepping import LoneBlock, Start, start_data

    oracle = registry.oracles.get("mjcf")({"joints": str(write_robot(tmp_path)), "t_end": 0.5, "threads": 1})
    robot = oracle.compiled
    m = robot.model
    targets = oracle.targets(np.stack([oracle.layout.neutral()] * 2))
    qpos = np.repeat(m.qpos0[None], 2, axis=0)
    qpos[:, 7:] += [[0.05, -0.05, 0.1, 0.1], [-0.05, 0.05, 0.2, 0.0]]
    qvel = np.zeros((2, m.nv))
    qvel[1, 6] = 0.3
    start = Start({"body_mass": m.body_mass[None] * [[1.0], [1.2]], "geom_friction": m.geom_friction[None] * [[[1.0]], [[0.8]]]},
                  qpos, qvel)
    assert start.set_const
    stepped = step_batch(robot.stepping, targets, robot.servo_actuators, [], record_qpos=True, start=start)
    model = copy.deepcopy(m)
    d = mujoco.MjData(model)
    start_data(model, d, robot.stepping.keyframe, start, row=1)
    sim = LoneBlock(robot.stepping, d, robot.servo_actuators, [], {}, model=model)
    while sim.steps < robot.n_steps and sim.step(targets[1, sim.steps]) == "ok":
        pass
    assert stepped.qpos is not None and d.qpos.tobytes() == stepped.qpos[1, -1].tobytes()
    assert not np.array_equal(stepped.qpos[0, -1], stepped.qpos[1, -1])
    plain = step_batch(robot.stepping, targets, robot.servo_actuators, [], record_qpos=True)
    assert plain.qpos is not None and not np.array_equal(plain.qpos[1, -1], stepped.qpos[1, -1])


def test_a_start_and_a_hook_cannot_both_set_a_model_field(tmp_path):
    import pytest

    from devlearn.oracles.stepping import Start

    class Expands(Hook):
        expands = ("geom_friction",)

    oracle = registry.oracles.get("mjcf")({"joints": str(write_robot(tmp_path)), "t_end": 0.1, "threads": 1})
    robot = oracle.compiled
    start = Start({"geom_friction": robot.model.geom_friction[None].copy()})
    with pytest.raises(ValueError, match="geom_friction"):
        step_batch(robot.stepping, oracle.targets(oracle.layout.neutral()[None]), robot.servo_actuators, [Expands()],
                   start=start)
