"""A compiled robot and its rollouts: stepping, the robot's hooks, and the task that scores them.

The pieces (dmpbbo's split of ``TaskSolver.perform_rollout`` from ``Task.evaluate_rollout``):

* :mod:`~devlearn.oracles.stepping` steps a block of MuJoCo simulations and calls hooks;
* :mod:`~devlearn.oracles.trolley_hooks` drives the trolley and lets the hands go, for a robot
  with a ``[trolley]``;
* :mod:`~devlearn.oracles.walk_forward` is the task: fall rule, settle check, fitness, metrics.

Another task (reaching, standing, turning) is another :class:`~devlearn.oracles.stepping.Task`: a
module whose monitor hook ends and scores the simulations; the stepping does not change.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ..evaluation import Evaluation
from .stepping import Hook, Stepping, Task, step_batch
from .trolley_hooks import TrolleyRig


@dataclass(frozen=True)
class CompiledRobot:
    """Everything a block of rollouts of one robot needs besides the servo targets."""

    stepping: Stepping
    servo_actuators: np.ndarray  # actuator id of each servo, joints-table order
    task: Task  # the walk-forward task (walk_forward.py) for every MuJoCo oracle today
    trolley: TrolleyRig | None
    times: np.ndarray  # (n_updates,) times of the servo target updates
    update_of_step: np.ndarray  # (n_steps,) index into ``times`` of the target each physics step holds
    q_init: np.ndarray  # (J,) initial angle of every table joint (qpos0 or the keyframe)
    ramp: np.ndarray  # (n_updates,) blend factor 0 -> 1 of the start ramp
    standing_height: float  # m, of the whole-body CoM in the initial posture

    @property
    def model(self) -> mujoco.MjModel:
        return self.stepping.model

    @property
    def n_steps(self) -> int:
        return self.stepping.n_steps

    @property
    def metric_names(self) -> tuple[str, ...]:
        """The metrics of every record: the task's, then the trolley's hooks'."""
        return tuple(self.task.metric_names) + (self.trolley.metric_names if self.trolley is not None else ())

    def rollout(self, targets: np.ndarray, record_qpos: bool = False) -> tuple[list[Evaluation], np.ndarray | None]:
        """Roll out ``targets`` (n, n_steps, J) servo angles: one record per row, and with
        ``record_qpos`` the positions after every physics step (n, n_steps, nq), the last simulated
        one repeated after a fall or a divergence."""
        n, n_servos = targets.shape[0], len(self.servo_actuators)
        if targets.shape[1:] != (self.n_steps, n_servos):
            raise ValueError(f"targets must be (n, {self.n_steps}, {n_servos}), got {targets.shape}")
        monitor = self.task.monitor(n)
        hooks: list[Hook] = [monitor, *(self.trolley.hooks(n, monitor) if self.trolley is not None else ())]
        stepped = step_batch(self.stepping, targets, self.servo_actuators, hooks, record_qpos)
        records = monitor.evaluations(stepped, self.model.opt.timestep, hooks[1:])
        return records, stepped.qpos
