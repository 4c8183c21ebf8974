"""The walk-forward task: fitness, fall rule, settle check and metrics of a gait rollout.

Fitness is the forward (x) displacement of the robot's whole-body centre of mass (paper: "maximizing
the x position of CoG"). A fall -- the CoM below ``fall_fraction`` of its initial height (paper:
"wCoG altitude is under a threshold") -- ends the rollout at that physics step with status ``fell``
and the displacement at the fall. The simulation goes on for a settle time after ``t_end`` only to
see whether the robot was falling then (a lunge that has not yet reached the floor at ``t_end`` is
a fall); fitness, ``sim_time`` and metrics of a rollout that stays up are those at ``t_end``.

Metrics, integrated over the physics steps up to the fall or ``t_end``: ``energy`` (J, sum over
servos and steps of |torque x joint velocity| dt), ``torso_oscillation`` (rad/s, RMS angular
velocity at the torso site), ``head_oscillation`` (m, RMS deviation of the head site's lateral and
vertical position from their means), ``time_to_fall`` (s, NaN when it did not fall), ``lateral``
(m, sideways CoM displacement), ``com_height`` (m, at the end) and ``cost_of_transport``
(dimensionless: ``energy / (m g max(fitness, d_floor))``, ``m`` the robot's mass -- the root
body's subtree, without a trolley -- ``g = |gravity|`` and ``d_floor`` a tenth of the standing CoM
height, so a gait that goes nowhere or backwards gets a large but finite cost instead of a division
by ~0 or a negative one; NaN when the rollout diverged); the hooks add their own.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Annotated, ClassVar

import numpy as np

from ..errors import ConfigError
from ..evaluation import Status
from ..options import Range
from ..oracles.hooks import DIVERGED, RAN_OUT, Scored, Stepped, TaskMonitor, Window
from ..registry import tasks
from .base import ModelBuild, ModelFacts, Task, need

FELL = "fell"
_FIRST = np.zeros(1, dtype=int)  # simulation 0: an episode's block of one, checked at every physics step

# the metrics of every record of the task (NaN where a probe is missing), in the order they are written
METRICS = ("energy", "torso_oscillation", "head_oscillation", "time_to_fall", "lateral", "com_height",
           "cost_of_transport")


@dataclass(frozen=True)
class WalkForwardOptions:
    """The walk's options: ``fall_fraction = 0.6``, fallen when the CoM is below 60 % of its initial
    height -- lower than a squat, higher than a body on the floor or hanging from a handle; relative,
    so any size of robot. ``settle_time = 0.5`` s: the gait goes on after ``t_end`` only to see
    whether the robot was falling then, so a lunge at ``t_end`` does not pass for walking; 0 turns
    the check off."""

    fall_fraction: Annotated[float, Range(gt=0, lt=1)] = 0.6
    settle_time: Annotated[float, Range(ge=0, note="s; 0: no check")] = 0.5



@tasks.register("walk-forward")
class WalkForwardTask(Task):
    """Walk as far forward (+x) as possible in t_end without falling (the paper's task).

    Its sensors: the root body's subtree CoM, each servo's force and velocity, and the gyro and
    position of the ``[model]`` table's ``torso_site`` and ``head_site`` when it names them. Its
    fitness scale is the standing CoM height: distances are read in body sizes."""

    name = "walk-forward"
    Options = WalkForwardOptions
    score_name = "distance walked"
    unit = "m"
    failure = FELL
    metric_names = METRICS
    options: WalkForwardOptions

    def extra_steps(self, timestep: float) -> int:
        return int(round(self.options.settle_time / timestep))

    def add_sensors(self, build: ModelBuild) -> None:
        from mujoco import mjtObj as _O
        from mujoco import mjtSensor as _S

        self._names: dict[str, object] = {"com": build.sensor("com", _S.mjSENS_SUBTREECOM, _O.mjOBJ_BODY, build.root)}
        self._names["force"] = [build.sensor(f"frc_{a}", _S.mjSENS_ACTUATORFRC, _O.mjOBJ_ACTUATOR, a)
                                for a in build.servo_names]
        self._names["vel"] = [build.sensor(f"vel_{a}", _S.mjSENS_ACTUATORVEL, _O.mjOBJ_ACTUATOR, a)
                              for a in build.servo_names]
        msec = build.model_section
        for key, stype in (("torso_site", _S.mjSENS_GYRO), ("head_site", _S.mjSENS_FRAMEPOS)):
            if key in msec:
                build.site(msec[key], f"{build.where} ([model] {key})")
                self._names[key] = build.sensor(key, stype, _O.mjOBJ_SITE, msec[key])

    def bind(self, facts: ModelFacts) -> WalkForward:
        names = self._names
        force = [facts.adr(n) for n in names["force"]]  # type: ignore[attr-defined]
        vel = [facts.adr(n) for n in names["vel"]]  # type: ignore[attr-defined]
        # the per-servo sensors were added in order, so they are contiguous
        need(force == list(range(force[0], force[0] + len(force)))
             and vel == list(range(vel[0], vel[0] + len(vel))), facts.where,
             "has a servo driving two table joints (its force sensors are not one per joint)")
        probes = WalkProbes(
            com=facts.adr(str(names["com"])), servo_force=force[0], servo_velocity=vel[0],
            n_servos=len(facts.table),
            torso_gyro=facts.adr(str(names["torso_site"])) if "torso_site" in names else None,
            head_pos=facts.adr(str(names["head_site"])) if "head_site" in names else None,
        )
        height = float(facts.initial.sensordata[probes.com + 2])
        if not (math.isfinite(height) and height > 0):  # a walk's falls and scale are read in its standing height
            from ..registry import tasks

            if "task" not in facts.table.extra:
                raise ConfigError(f"joint table {facts.table.source}", "has no [task], so the robot runs the default "
                                  f"task 'walk-forward', which needs it standing, but its CoM starts at height {height:g} m",
                                  f"a [task] section naming its task: name = one of {', '.join(tasks.names())}")
            need(False, facts.where, f"the walk needs the robot standing, but its CoM starts at height {height:g} m",
                 "a model whose root body stands above the floor, or another [task]")
        # the cost of transport divides by at least a tenth of the standing height
        return WalkForward(probes, self.options.fall_fraction, facts.end_step, facts.n_steps - facts.end_step,
                           facts.robot_weight, 0.1 * height, height)


@dataclass(frozen=True)
class WalkProbes:
    """Addresses (start index in ``sensordata``) of the sensors the task reads."""

    com: int  # subtreecom of the robot's root body (3)
    servo_force: int  # actuatorfrc of each servo (J)
    servo_velocity: int  # actuatorvel of each servo (J)
    n_servos: int
    torso_gyro: int | None = None  # gyro (3)
    head_pos: int | None = None  # framepos (3)


@dataclass(frozen=True)
class WalkForward:
    """Walk as far forward as possible in ``end_step`` physics steps without falling."""

    probes: WalkProbes
    fall_fraction: float
    end_step: int  # physics step of t_end
    settle_steps: int  # steps simulated after t_end, only to find falls
    robot_weight: float = math.nan  # N: m g of the robot, for the cost of transport
    distance_floor: float = math.nan  # m: the least distance the cost of transport divides by
    fitness_scale: float = math.nan  # m: the standing CoM height, one body size
    metric_names: ClassVar[tuple[str, ...]] = METRICS  # what every record's metrics hold (besides "error")
    failure: ClassVar[str] = FELL

    @property
    def n_steps(self) -> int:
        return self.end_step + self.settle_steps

    def monitor(self, n: int) -> WalkMonitor:
        """The per-block hook that applies the fall rule and integrates the metrics."""
        return WalkMonitor(self, n)


class WalkMonitor(TaskMonitor):
    """Ends a simulation at the first step its CoM is below the fall height; integrates the metrics
    over the steps up to the fall or ``t_end``; keeps the sensors at ``t_end`` and at the fall, and
    offers where and when the fitness was read (:attr:`scored_position`, :attr:`scored_sensors`,
    :attr:`scored_time`) to the hooks that need it.

    Time base: the sensor record of physics step ``s`` describes the state that step began from,
    at ``s dt`` (MuJoCo computes sensors before it integrates). The fitness is read from record
    ``end_step`` (t_end) when the robot stays up, else from the first record below the fall height
    (possibly in the settle time); a fallen record's ``sim_time`` counts that step too, one ``dt``
    later than the state it was read from."""

    failure = FELL

    def __init__(self, task: WalkForward, n: int):
        self.task = task
        self.end_step = task.end_step
        self.acc = {k: np.zeros(n) for k in ("energy", "gyro2", "hy", "hz", "hy2", "hz2")}
        self.com0 = np.zeros((n, 3))
        self.at_fall = np.zeros((n, 0))  # sensors at the fall (those at t = 0 until then); sized by start
        self.fall_step = np.zeros(n, dtype=np.int64)  # the record the fall was read from
        self.at_end = np.zeros((n, 0))  # sensors at t_end, for the rollouts still up then (NaN otherwise)
        self.z_fall = np.zeros(n)
        self.com_scored = np.full((n, 3), np.nan)  # the CoM the fitness is read at (NaN: diverged)
        self.sensors_scored = np.zeros((n, 0))  # the sensors it is read from (NaN: diverged)
        self.time_scored = np.full(n, np.nan)  # s, the time of that record (NaN: diverged)

    # -- one step at a time, for a Gymnasium episode (EpisodeMonitor) --------------------------
    def fails(self, sensors: np.ndarray) -> bool:
        """The fall rule at one step's sensors (nsensordata,) of simulation 0."""
        return bool(self.below(_FIRST, sensors[None, None])[0, 0])

    def score(self, sensors: np.ndarray) -> float:
        """The distance walked so far by simulation 0, from a state's sensors."""
        return float(sensors[self.task.probes.com]) - float(self.com0[0, 0])

    def failed_score(self) -> float:
        """The distance at simulation 0's fall, as its record has it."""
        return float(self.at_fall[0, self.task.probes.com]) - float(self.com0[0, 0])

    @property
    def scored_position(self) -> np.ndarray:
        """(n, 3): the CoM each simulation's fitness is read at (NaN for a diverged one)."""
        return self.com_scored

    @property
    def scored_sensors(self) -> np.ndarray:
        """(n, nsensordata): the sensor record each simulation's fitness is read from (NaN for a
        diverged one), set by :meth:`evaluations` before the hooks' metrics."""
        return self.sensors_scored

    @property
    def scored_time(self) -> np.ndarray:
        """(n,) s: the time of that record, ``t_end`` or the fall's (NaN for a diverged one)."""
        return self.time_scored

    def start(self, sensors: np.ndarray, bound: dict[str, np.ndarray]) -> None:
        c = self.task.probes.com
        self.com0 = sensors[:, c:c + 3].copy()
        self.at_fall = np.array(sensors, dtype=float)
        self.at_end = np.full_like(self.at_fall, np.nan)
        self.z_fall = self.task.fall_fraction * self.com0[:, 2]

    def below(self, rows: np.ndarray, sensors: np.ndarray) -> np.ndarray:
        """The fall rule: (rows, k) True at the steps whose CoM is below the fall height of each
        simulation ``rows``, from their sensors (rows, k, nsensordata)."""
        return sensors[:, :, self.task.probes.com + 2] < self.z_fall[rows, None]

    def window(self, w: Window) -> None:
        end_step, rec, s0, k = self.task.end_step, w.sensors, w.s0, w.k
        below = self.below(w.rows, rec)
        fell = below.any(axis=1) & ~w.diverged
        j_fall = np.where(fell, np.argmax(below, axis=1), k - 1)
        w.end(fell, j_fall, FELL)
        if s0 <= end_step < s0 + k:  # record end_step - s0 holds the sensors at t_end
            up = ~(w.diverged | (fell & (j_fall < end_step - s0)))
            self.at_end[w.rows[up]] = rec[up, end_step - s0]
        valid = w.valid & ((s0 + np.arange(k))[None, :] < end_step)  # metrics describe the t_end rollout
        self._accumulate(w.rows, rec, valid, w.dt)
        self.at_fall[w.rows[fell]] = rec[fell, j_fall[fell]]
        self.fall_step[w.rows[fell]] = s0 + j_fall[fell]

    def finish(self, rows: np.ndarray, sensors: np.ndarray) -> None:
        if self.task.settle_steps == 0:  # no settle time: the sensors of the state after the last step
            self.at_end[rows] = sensors

    def scores(self, stepped: Stepped, dt: float, statuses: Sequence[Status]) -> list[Scored]:
        """Fitness, time and metrics of every simulation, at the fall or t_end; sets the scored
        position, sensors and time the attachments read."""
        pr, end_step, acc = self.task.probes, self.task.end_step, self.acc
        ran_out = stepped.ends == RAN_OUT
        steps = np.where(ran_out, end_step, stepped.steps)  # up to t_end: the settle time is not scored
        read = self.at_fall.copy()  # the sensors the fitness is read from
        read[ran_out] = self.at_end[ran_out]
        com_end = read[:, pr.com:pr.com + 3]
        scored = self.scored_steps(stepped)
        div = stepped.ends == DIVERGED
        self.com_scored = np.where(div[:, None], np.nan, com_end)
        self.sensors_scored = np.where(div[:, None], np.nan, read)
        self.time_scored = np.where(div, np.nan, np.where(ran_out, end_step, self.fall_step) * dt)
        out = []
        for i, status in enumerate(statuses):
            ns = int(scored[i])
            metrics: dict[str, float | str] = {
                "energy": float(acc["energy"][i]),
                "torso_oscillation": float(np.sqrt(acc["gyro2"][i] / ns)) if pr.torso_gyro is not None
                else float("nan"),
                "head_oscillation": float(np.sqrt(max(acc["hy2"][i] / ns - (acc["hy"][i] / ns) ** 2, 0.0)
                                                  + max(acc["hz2"][i] / ns - (acc["hz"][i] / ns) ** 2, 0.0)))
                if pr.head_pos is not None else float("nan"),
                "time_to_fall": float(steps[i] * dt) if status is Status.FAILED else float("nan"),
                "lateral": float(com_end[i, 1] - self.com0[i, 1]),
                "com_height": float(com_end[i, 2]),
            }
            fitness = float(com_end[i, 0] - self.com0[i, 0]) if status is not Status.DIVERGED else math.nan
            metrics["cost_of_transport"] = (
                float(acc["energy"][i] / (self.task.robot_weight * max(fitness, self.task.distance_floor)))
                if status is not Status.DIVERGED else math.nan)
            out.append(Scored(fitness, int(steps[i]) * dt, metrics))
        return out

    def _accumulate(self, rows: np.ndarray, rec: np.ndarray, valid: np.ndarray, dt: float) -> None:
        acc, pr = self.acc, self.task.probes
        w = valid.astype(float)
        f = rec[:, :, pr.servo_force:pr.servo_force + pr.n_servos]
        v = rec[:, :, pr.servo_velocity:pr.servo_velocity + pr.n_servos]
        acc["energy"][rows] += np.einsum("nk,nk->n", w, np.abs(f * v).sum(axis=2)) * dt
        if pr.torso_gyro is not None:
            g = rec[:, :, pr.torso_gyro:pr.torso_gyro + 3]
            acc["gyro2"][rows] += np.einsum("nk,nk->n", w, (g * g).sum(axis=2))
        if pr.head_pos is not None:
            hy, hz = rec[:, :, pr.head_pos + 1], rec[:, :, pr.head_pos + 2]
            acc["hy"][rows] += (w * hy).sum(axis=1)
            acc["hz"][rows] += (w * hz).sum(axis=1)
            acc["hy2"][rows] += (w * hy * hy).sum(axis=1)
            acc["hz2"][rows] += (w * hz * hz).sum(axis=1)
