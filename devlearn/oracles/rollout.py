"""A compiled robot and its rollouts: stepping, the robot's attachments, and the task that scores them.

The pieces (dmpbbo's split of ``TaskSolver.perform_rollout`` from ``Task.evaluate_rollout``):

* :mod:`~devlearn.oracles.stepping` steps a block of MuJoCo simulations and calls hooks;
* each attachment's rig (:mod:`devlearn.attachments`: the trolley's drive and grips) gives hooks;
* the task's scorer (:mod:`devlearn.tasks`: walk-forward) gives the monitor hook that ends and
  scores the simulations;
* the rollout noise (:mod:`~devlearn.oracles.noise`), drawn from each row's seed, perturbs the
  servo targets and each simulation's start.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from ..attachments.base import Rig
from ..evaluation import Evaluation
from ..tasks.base import TaskScorer
from .hooks import Hook
from .noise import RolloutNoise
from .stepping import Stepping, step_batch


@dataclass(frozen=True)
class CompiledRobot:
    """Everything a block of rollouts of one robot needs besides the servo targets."""

    stepping: Stepping
    servo_actuators: np.ndarray  # actuator id of each servo, joints-table order
    task: TaskScorer  # the table's task, bound to this model
    rigs: tuple[Rig, ...]  # the table's attachments, bound to this model
    times: np.ndarray  # (n_updates,) times of the servo target updates
    update_of_step: np.ndarray  # (n_steps,) index into ``times`` of the target each physics step holds
    q_init: np.ndarray  # (J,) initial angle of every table joint (qpos0 or the keyframe)
    ramp: np.ndarray  # (n_updates,) blend factor 0 -> 1 of the start ramp
    standing_height: float  # m, of the whole-body CoM in the initial posture (what a camera frames)
    noise: RolloutNoise  # the rollout noise of the options (off by default)

    @property
    def model(self) -> mujoco.MjModel:
        return self.stepping.model

    @property
    def n_steps(self) -> int:
        return self.stepping.n_steps

    @property
    def metric_names(self) -> tuple[str, ...]:
        """The metrics of every record: the task's, then each attachment's."""
        return tuple(self.task.metric_names) + tuple(m for r in self.rigs for m in r.metric_names)

    def attachment(self, name: str) -> Rig | None:
        """The rig of the attachment ``name`` (``"trolley"``), None when the robot has none."""
        return next((r for r in self.rigs if r.name == name), None)

    def rollout(self, targets: np.ndarray, record_qpos: bool = False,
                seeds: Sequence[np.random.SeedSequence] | None = None) -> tuple[list[Evaluation], np.ndarray | None]:
        """Roll out ``targets`` (n, n_steps, J) servo angles: one record per row, and with
        ``record_qpos`` the positions after every physics step (n, n_steps, nq), the last simulated
        one repeated after a failure or a divergence. With noise on, row ``i`` is perturbed by the
        draws of ``seeds[i]`` only (never read when the noise is off)."""
        n, n_servos = targets.shape[0], len(self.servo_actuators)
        if targets.shape[1:] != (self.n_steps, n_servos):
            raise ValueError(f"targets must be (n, {self.n_steps}, {n_servos}), got {targets.shape}")
        start = None
        if self.noise.on:
            if seeds is None or len(seeds) != n or any(s is None for s in seeds):
                raise ValueError(f"the rollout noise is on: it needs one SeedSequence per row ({n})")
            noise = self.noise.targets(seeds, len(self.times))
            if noise is not None:
                targets = targets + noise[:, self.update_of_step]
            start = self.noise.start(seeds)
        monitor = self.task.monitor(n)
        hooks: list[Hook] = [monitor, *(h for r in self.rigs for h in r.hooks(n, monitor))]
        stepped = step_batch(self.stepping, targets, self.servo_actuators, hooks, record_qpos, start)
        records = monitor.evaluations(stepped, self.model.opt.timestep, hooks[1:])
        return records, stepped.qpos
