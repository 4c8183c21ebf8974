"""A fitness oracle for any MJCF robot plus its joint table: Bézier CPG gaits rolled out in MuJoCo.

The robot is described by data only (see ``docs/bring-your-own-robot.md``): an MJCF model and a
joint table (``joints.toml``, :mod:`devlearn.joints`) whose ``[model]`` section names the MJCF file
and, optionally, the bodies and sites the oracle measures, and whose optional ``[trolley]`` section
names the trolley's parts. ``acroban`` (:mod:`devlearn.oracles.acroban`) is one configuration.

For each candidate (paper IV): the 9 CPG parameters of every joint of the table give its target
angle at every physics step (:func:`devlearn.primitives.cpg_targets`), fed to the joint's position
actuator for ``t_end`` seconds (paper: 9 s). Fitness is the forward (x) displacement of the robot's
whole-body centre of mass (paper: "maximizing the x position of CoG"). A fall -- the CoM below
``fall_fraction`` of its initial height (paper: "wCoG altitude is under a threshold") -- ends the
rollout at that physics step with status ``fell`` and the displacement at the fall; the loop's
:class:`~devlearn.outcome.LossPolicy` then makes any fall worse than walking. A rollout that blows up
is ``diverged`` (NaN fitness), never a number: see :mod:`devlearn.oracles.rollout`.

Metrics of every rollout: ``energy`` (J, sum over servos and steps of |torque x joint velocity| dt),
``torso_oscillation`` (rad/s, RMS angular velocity at the torso site), ``head_oscillation`` (m,
RMS deviation of the head site's lateral and vertical position from their means), ``time_to_fall``
(s, NaN when it did not fall), ``lateral`` (m, sideways CoM displacement), ``com_height`` (m, at the
end), and with a trolley ``hand_force`` (N, mean over time of the sum of both hands' force norms) and
``hand_support`` (mean upward force of the handle on the hands as a fraction of the robot's weight:
how much the trolley carries it).

Choices (the paper is silent; each is an option):

* ``fall_fraction = 0.6``: a 0.7 m robot whose CoM stands at 0.38 m has fallen when it is below
  0.23 m: lower than any squat of the joint ranges, higher than a body lying on the floor or hanging
  from the handle (checked by the calibration benchmark).
* ``settle_time = 0.5`` s: the gait goes on for half a second after ``t_end``, only to see whether
  the robot was falling at ``t_end``; if it falls then, the rollout is ``fell`` (displacement and
  time at the fall). Otherwise a lunge that has not yet brought the CoM below the threshold at
  ``t_end`` would pass for walking: a 300-iteration case1 run found exactly that (0.33 m, the robot
  in the air at 8.9 s). Fitness, sim_time and metrics of a rollout that stays up are those at
  ``t_end``; 0 turns the check off.
* ``ramp_time = 0.5`` s: the targets blend from the initial posture into the CPG with a smoothstep
  over the first half second, so a gait whose first keypoint is far from the standing posture does
  not start with a jump of every servo at full torque (a real robot is started the same way).
* ``servo_rate = 100`` Hz: the servos receive a new target every 10 ms, held in between, as
  Dynamixel servos are commanded over their serial bus (tens to a hundred commands per second);
  ``None`` updates them at every physics step. Sampling the CPG at every 2 ms step instead costs
  7-10 % of the rollout time in numpy, for no visible difference in the motion.
* ``control_rate = 50`` Hz: the trolley command is updated and the bookkeeping done every
  ``1/(rate*timestep)`` physics steps; falls are found at the physics step whatever the rate.
  Every update is a synchronisation point of MuJoCo's batch threads: at 100 Hz two threads ran
  1.81x one, at 50 Hz 1.87x (``benchmarks/rollout_speed.py``, same run), and 50 Hz still samples
  the trolley's time constant (1/k = 0.5 s) 25 times.
* ``threads = 0``: all CPUs (MuJoCo's batch threads, the GIL released) in the main process, 1 in a
  worker process of the loop's pool (``--workers N`` already spreads the work over the CPUs).
  Results are bit-identical for any thread count.
* ``trolley_gain`` k = 2 /s, ``trolley_speed`` Vtarget = 0.04 m/s, ``trolley_max_speed`` 0.2 m/s
  (models with a ``[trolley]`` section only): see :mod:`devlearn.oracles.trolley`.
* ``grip_strength = 15`` N and ``support_limit = 0.15``: the hands let go of the handle, for good,
  when one of them is pulled or pushed harder than 15 N, or when the handle has borne more than
  15 % of the robot's weight on average over 0.5 s. The trolley guides, it does not carry: without
  this, a robot leaning forwards on the handle drifted 13 cm in 9 s with a fifth of its weight on
  the trolley, more than any gait that walked. ``inf`` switches either rule off.
* ``timestep``: overrides the model's (None: the MJCF's); ``max_block = 64`` candidates are stepped
  together at most (their targets, ``max_block x t_end/dt x J`` floats, are held in memory).
* the seed of each candidate is unused: the rollout is deterministic.
"""

from __future__ import annotations

from abc import abstractmethod

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from ..errors import ConfigError
from ..evaluation import Evaluation, Status
from ..joints import JointTable
from ..maturation import ParameterLayout
from ..primitives import cpg_targets
from ..registry import oracles
from .base import Oracle
from .trolley import TrolleyParams

_MODEL_KEYS = {"name", "mjcf", "root", "torso_site", "head_site", "keyframe"}
_TROLLEY_KEYS = {"actuator", "front_site", "follow_body", "grip_sites"}


@dataclass(frozen=True)
class RolloutOptions:
    """Options shared by every MuJoCo oracle (see the module docstring for the choices)."""

    t_end: float = 9.0
    fall_fraction: float = 0.6
    settle_time: float = 0.5
    ramp_time: float = 0.5
    curve: Literal["bezier", "spline"] = "bezier"
    control_rate: float = 50.0
    servo_rate: float | None = 100.0
    threads: int = 0
    timestep: float | None = None
    trolley_gain: float = 2.0
    trolley_speed: float = 0.04
    trolley_max_speed: float = 0.2
    grip_strength: float = 15.0
    support_limit: float = 0.15
    max_block: int = 64

    def __post_init__(self) -> None:
        if not (math.isfinite(self.t_end) and self.t_end > 0):
            raise ValueError(f"t_end must be finite and > 0, got {self.t_end}")
        if not (0.0 < self.fall_fraction < 1.0):
            raise ValueError(f"fall_fraction must lie in (0, 1), got {self.fall_fraction}")
        if not (math.isfinite(self.settle_time) and self.settle_time >= 0):
            raise ValueError(f"settle_time must be finite and >= 0, got {self.settle_time}")
        if not (math.isfinite(self.ramp_time) and self.ramp_time >= 0):
            raise ValueError(f"ramp_time must be finite and >= 0, got {self.ramp_time}")
        if self.servo_rate is not None and not (math.isfinite(self.servo_rate) and self.servo_rate > 0):
            raise ValueError(f"servo_rate must be finite and > 0 (None: every physics step), got {self.servo_rate}")
        if self.threads < 0:
            raise ValueError(f"threads must be >= 0 (0: all CPUs), got {self.threads}")
        if self.timestep is not None and not (math.isfinite(self.timestep) and self.timestep > 0):
            raise ValueError(f"timestep must be finite and > 0, got {self.timestep}")
        if not self.grip_strength > 0:
            raise ValueError(f"grip_strength must be > 0 (inf: the hands never let go), got {self.grip_strength}")
        if not self.support_limit > 0:
            raise ValueError(f"support_limit must be > 0 (inf: never let go), got {self.support_limit}")
        if self.max_block < 1:
            raise ValueError(f"max_block must be >= 1, got {self.max_block}")
        TrolleyParams(self.trolley_gain, self.trolley_speed, self.control_rate, self.trolley_max_speed)


@dataclass(frozen=True)
class MjcfOptions(RolloutOptions):
    """``joints``: the joint table (TOML) whose ``[model] mjcf`` names the MJCF file (required)."""

    joints: str = ""


class MujocoOracle(Oracle):
    """Base of the MuJoCo oracles: a joint table + its MJCF; subclasses say where the table is."""

    Options = RolloutOptions
    name = "mujoco"

    def __init__(self, options=None):
        super().__init__(options)
        self.table = self._load_table()
        if self.table.mjcf is None:
            raise ConfigError(f"oracle {self.name!r} joint table", f"{self.table.source} has no [model] mjcf entry")
        if not self.table.mjcf.exists():
            raise ConfigError(f"oracle {self.name!r} model", f"MJCF file not found: {self.table.mjcf}")
        model_section = dict(self.table.extra.get("model", {}))
        unknown = sorted(set(model_section) - _MODEL_KEYS)
        if unknown:
            raise ConfigError(f"{self.table.source} [model]", f"unknown keys {unknown}", sorted(_MODEL_KEYS))
        trolley = self.table.extra.get("trolley")
        if trolley is not None:
            unknown = sorted(set(trolley) - _TROLLEY_KEYS)
            missing = sorted(_TROLLEY_KEYS - set(trolley))
            if unknown or missing:
                raise ConfigError(f"{self.table.source} [trolley]",
                                  f"unknown keys {unknown}, missing keys {missing}", sorted(_TROLLEY_KEYS))
        self._layout = ParameterLayout(self.table)
        self._compiled = None  # built lazily in each process (not pickled)
        self.compiled  # noqa: B018 - compile once here so that a bad model fails at construction

    @abstractmethod
    def _load_table(self) -> JointTable:
        """The robot's joint table (each concrete oracle says where it comes from)."""

    # -- pickling: ship options only, rebuild the model in the worker -----------------------------
    def __getstate__(self):
        state = dict(self.__dict__)
        state["_compiled"] = None
        return state

    @property
    def layout(self) -> ParameterLayout:
        return self._layout

    @property
    def compiled(self):
        """The compiled robot (model, probes, actuator ids) of this process."""
        if self._compiled is None:
            from .mjcf_build import compile_robot

            self._compiled = compile_robot(self.table, self.options)
        return self._compiled

    @property
    def model(self):
        """The ``mujoco.MjModel`` this oracle simulates (sensors added, auto-reset disabled)."""
        return self.compiled.plan.model

    @property
    def fitness_scale(self) -> float:
        """The robot's standing CoM height (m): walking distances are read in body sizes."""
        from .rollout import initial_com

        return float(initial_com(self.compiled.plan)[2])

    def targets(self, params: np.ndarray) -> np.ndarray:
        """Servo targets (n, n_steps, J) of every physics step: the CPG sampled at ``servo_rate``,
        blended in by the start ramp and held between updates; computed candidate by candidate, so
        a candidate's targets never depend on the batch."""
        c = self.compiled
        x = np.atleast_2d(params)
        coarse = np.empty((len(x), len(c.times), len(self.table)))
        for i in range(len(x)):
            coarse[i] = cpg_targets(x[i], c.times, self.options.curve)
        coarse -= c.q_init
        coarse *= c.ramp[None, :, None]
        coarse += c.q_init
        return coarse[:, c.update_of_step]

    def evaluate(self, params: np.ndarray, seeds: Sequence[np.random.SeedSequence]) -> list[Evaluation]:
        from .rollout import simulate

        x = np.atleast_2d(self._layout.validate(params))
        if len(seeds) != len(x):
            raise ValueError(f"need one seed per candidate: {len(x)} candidates, {len(seeds)} seeds")
        plan = self.compiled.plan
        dt = plan.model.opt.timestep
        results: list[Evaluation | None] = [None] * len(x)
        runnable = []
        for i in range(len(x)):  # a candidate whose CPG cannot be built (period <= 0) is an error
            try:
                cpg_targets(x[i], np.zeros(1), self.options.curve)
                runnable.append(i)
            except ValueError as exc:
                results[i] = Evaluation(math.nan, Status.ERROR, 0.0, {"error": str(exc)})
        for a in range(0, len(runnable), self.options.max_block):
            rows = runnable[a:a + self.options.max_block]
            for i, oc in zip(rows, simulate(plan, self.targets(x[rows]))):
                status = Status(oc.status)
                fitness = float(oc.com[0] - oc.com0[0]) if status is not Status.DIVERGED else math.nan
                results[i] = Evaluation(fitness, status, oc.steps * dt, oc.metrics)
        return results  # type: ignore[return-value]

    def describe(self) -> dict:
        d = super().describe()
        d["joints"] = str(self.table.source)
        d["mjcf"] = str(self.table.mjcf)
        d["nv"] = int(self.model.nv)
        d["timestep"] = float(self.model.opt.timestep)
        return d


@oracles.register("mjcf")
class MjcfOracle(MujocoOracle):
    """Any MJCF robot with a joint table (option joints=PATH/joints.toml): CPG gaits in MuJoCo."""

    Options = MjcfOptions
    name = "mjcf"

    def _load_table(self) -> JointTable:
        if not self.options.joints:
            raise ConfigError("oracle 'mjcf' option 'joints'", "is required: the joint table (TOML) of the robot",
                              "joints=PATH/joints.toml")
        return JointTable.from_toml(Path(os.path.expanduser(self.options.joints)))
