"""The reach task: bring the end effector to a target, and stay off the joints' stops.

The same cost as the kinematic arm's (:mod:`devlearn.oracles.reach_cost`, Stulp & Oudeyer's),
read from the simulation, so that a study can put the kinematic arm and its dynamic twin side by
side::

    cost = distance_weight * (d / L)^2 + acceleration_weight * A

``d`` is the distance (m) from the ``end_effector`` site to the ``target`` site at ``t_end`` (or at
the failure), ``L`` the arm's length -- the chain of bodies from the first joint of the table to
the end effector, in the initial posture -- so distances are in arm lengths, and ``A`` the
acceleration term: ``sum_t sum_j v_j 0.5 qdd_j(t)^2`` over the table joints' angles sampled every
``sample_time`` (the kinematic arm's 20 ms), second differences with the end samples repeating
their neighbour's, ``v_j`` heavier at the shoulder (:func:`~devlearn.oracles.reach_cost.proximal_weights`).
Fitness is minus the cost (higher is better, as every oracle's; 0 is the target reached by a
still arm); its scale is 1 (a squared arm length). The target is a site of the model, so it is part
of the scene a render shows.

Failure, ``"hit a joint limit"``: a joint of the table whose MJCF range is limited pressing on its
stop (its ``jointlimitfrc`` sensor non-zero) ends the rollout at that step, scored there. The
table's ranges lie inside the limits, so only an overshoot of the servos reaches them.
``limit_rule="ignore"`` turns the rule off.

Metrics, over the scored steps: ``cost``, ``distance`` (arm lengths, at the end), ``min_distance``
(arm lengths, the closest the end effector came), ``acceleration`` (A), ``energy`` (J, sum over
servos and steps of |torque x joint velocity| dt) and ``limit_time`` (s, NaN when no stop was hit).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Annotated, ClassVar, Literal

import numpy as np

from ..evaluation import Status
from ..options import Range
from ..oracles.hooks import Scored, Stepped, TaskMonitor, Window
from ..oracles.reach_cost import proximal_weights
from ..registry import tasks
from ..score import ScoreReading
from .base import ModelBuild, ModelFacts, Task, need

HIT_LIMIT = "hit a joint limit"
METRICS = ("cost", "distance", "min_distance", "acceleration", "energy", "limit_time")


@dataclass(frozen=True)
class ReachOptions:
    """``end_effector`` and ``target``: the sites the distance is measured between; the cost's
    ``distance_weight`` (100) and ``acceleration_weight`` (1e-5), the kinematic arm's;
    ``sample_time`` (s, 0.02) between the angle samples of the acceleration term; ``limit_rule``
    ``"fail"`` (default) or ``"ignore"``."""

    end_effector: str = "end_effector"
    target: str = "target"
    distance_weight: Annotated[float, Range(ge=0)] = 100.0
    acceleration_weight: Annotated[float, Range(ge=0)] = 1e-5
    sample_time: Annotated[float, Range(gt=0, note="s")] = 0.02
    limit_rule: Literal["fail", "ignore"] = "fail"



@dataclass(frozen=True)
class ReachProbes:
    """Addresses in ``sensordata`` of what the reach reads."""

    end_effector: int  # framepos (3)
    target: int  # framepos (3)
    angles: int  # jointpos of each table joint (J, contiguous)
    servo_force: int  # actuatorfrc of each servo (J)
    servo_velocity: int  # actuatorvel of each servo (J)
    n_servos: int
    limits: tuple[int, ...]  # jointlimitfrc of each limited table joint (1 each)


def _contiguous(addresses: list[int], facts: ModelFacts, what: str) -> int:
    need(addresses == list(range(addresses[0], addresses[0] + len(addresses))), facts.where,
         f"has {what} sensors that are not one per table joint")
    return addresses[0]


@tasks.register("reach")
class ReachTask(Task):
    """Bring the end effector to the target site by t_end, off the joints' stops (a reaching arm)."""

    name = "reach"
    Options = ReachOptions
    score_name = "minus the reach cost"
    unit = ""  # a squared distance in arm lengths plus an acceleration term
    failure = HIT_LIMIT
    reading = ScoreReading("reach cost", negated=True)  # lines print the cost itself, lower being better
    metric_names = METRICS
    options: ReachOptions

    def add_sensors(self, build: ModelBuild) -> None:
        from mujoco import mjtObj as _O
        from mujoco import mjtSensor as _S

        # a table's [task] or a run's option: the option is named, whichever gave it
        ee = build.site(self.options.end_effector, "task 'reach' option 'end_effector'")
        target = build.site(self.options.target, "task 'reach' option 'target'")
        joints = build.table.names
        self._names: dict[str, object] = {
            "ee": build.sensor("end_effector", _S.mjSENS_FRAMEPOS, _O.mjOBJ_SITE, ee),
            "target": build.sensor("target", _S.mjSENS_FRAMEPOS, _O.mjOBJ_SITE, target),
            "angles": [build.sensor(f"q_{j}", _S.mjSENS_JOINTPOS, _O.mjOBJ_JOINT, j) for j in joints],
            "force": [build.sensor(f"frc_{a}", _S.mjSENS_ACTUATORFRC, _O.mjOBJ_ACTUATOR, a) for a in build.servo_names],
            "vel": [build.sensor(f"vel_{a}", _S.mjSENS_ACTUATORVEL, _O.mjOBJ_ACTUATOR, a) for a in build.servo_names],
        }
        table_joints = set(joints)
        limited = [j.name for j in build.spec.joints if j.name in table_joints
                   and (j.limited == 1 or (j.limited == 2 and j.range[0] < j.range[1]))]
        self._names["limits"] = ([build.sensor(f"limit_{n}", _S.mjSENS_JOINTLIMITFRC, _O.mjOBJ_JOINT, n)
                                  for n in limited] if self.options.limit_rule == "fail" else [])

    def bind(self, facts: ModelFacts) -> Reach:
        names = self._names
        adr = lambda key: [facts.adr(n) for n in names[key]]  # type: ignore[attr-defined]  # noqa: E731
        probes = ReachProbes(
            facts.adr(str(names["ee"])), facts.adr(str(names["target"])),
            _contiguous(adr("angles"), facts, "joint angle"), _contiguous(adr("force"), facts, "servo force"),
            _contiguous(adr("vel"), facts, "servo velocity"), len(facts.table), tuple(adr("limits")))
        t_end = facts.end_step * facts.timestep
        need(self.options.sample_time < t_end, facts.where, f"sample_time = {self.options.sample_time:g} s is not "
             f"shorter than the rollout ({t_end:g} s): the acceleration term would have no samples to compare",
             f"a sample_time below t_end = {t_end:g} s (the kinematic arm's: 0.02 s)")
        every = max(1, int(round(self.options.sample_time / facts.timestep)))
        return Reach(probes, facts.end_step, self.options, every, arm_length(facts, self.options.end_effector))


def arm_length(facts: ModelFacts, end_effector: str) -> float:
    """The length of the chain from the first table joint's body to the end effector (m), in the
    initial posture: the sum of the distances between consecutive body origins, then to the site."""
    m, d = facts.model, facts.initial
    first = int(m.jnt_bodyid[m.joint(facts.table.names[0]).id])
    site = m.site(end_effector).id
    body = int(m.site_bodyid[site])
    length = float(np.linalg.norm(d.site_xpos[site] - d.xpos[body]))
    while body != first and body != 0:
        parent = int(m.body_parentid[body])
        length += float(np.linalg.norm(d.xpos[body] - d.xpos[parent]))
        body = parent
    need(body == first and length > 0, facts.where,
         f"site {end_effector!r} is not on the chain of joint {facts.table.names[0]!r}")
    return length


@dataclass(frozen=True)
class Reach:
    """The reach bound to one model (see the module docstring)."""

    probes: ReachProbes
    end_step: int
    options: ReachOptions
    sample_every: int  # physics steps between two angle samples
    arm_length: float  # m
    metric_names: ClassVar[tuple[str, ...]] = METRICS
    failure: ClassVar[str] = HIT_LIMIT
    fitness_scale: ClassVar[float] = 1.0  # a squared arm length

    @property
    def n_steps(self) -> int:
        return self.end_step

    def monitor(self, n: int) -> ReachMonitor:
        return ReachMonitor(self, n)


class ReachMonitor(TaskMonitor):
    """Ends a simulation at the first step a joint presses on its stop; keeps the distance at the
    end and the closest one; sums the acceleration term and the energy."""

    failure = HIT_LIMIT

    def __init__(self, task: Reach, n: int):
        self.task = task
        self.end_step = task.end_step
        self.weights = proximal_weights(task.probes.n_servos)
        self.final = np.full(n, np.nan)
        self.closest = np.full(n, np.inf)
        self.energy = np.zeros(n)
        J = task.probes.n_servos
        self.q1 = np.zeros((n, J))  # the last angle sample
        self.q2 = np.zeros((n, J))  # the one before
        self.samples = np.zeros(n, dtype=int)
        self.accel = np.zeros(n)  # sum of the interior samples' terms
        self.first_term = np.zeros(n)  # the first interior term (the first sample repeats it)
        self.last_term = np.zeros(n)  # the latest interior term (the last sample repeats it)

    def distance(self, sensors: np.ndarray) -> np.ndarray:
        """End effector to target, in arm lengths, from sensors (..., nsensordata)."""
        p = self.task.probes
        gap = sensors[..., p.end_effector:p.end_effector + 3] - sensors[..., p.target:p.target + 3]
        return np.linalg.norm(gap, axis=-1) / self.task.arm_length

    def pressing(self, sensors: np.ndarray) -> np.ndarray:
        """(...) True where a table joint presses on its stop."""
        lim = list(self.task.probes.limits)
        if not lim:
            return np.zeros(sensors.shape[:-1], dtype=bool)
        return (np.abs(sensors[..., lim]) > 0).any(axis=-1)

    def _sample(self, rows: np.ndarray, q: np.ndarray) -> None:
        """Add one angle sample (rows, J) of the simulations ``rows``."""
        h = self.task.options.sample_time
        third = self.samples[rows] >= 2
        qdd = (q - 2.0 * self.q1[rows] + self.q2[rows]) / (h * h)
        term = np.where(third, 0.5 * (qdd * qdd) @ self.weights, 0.0)
        first = third & (self.samples[rows] == 2)
        self.first_term[rows[first]] = term[first]
        self.accel[rows] += term
        self.last_term[rows[third]] = term[third]
        self.q2[rows], self.q1[rows] = self.q1[rows], q
        self.samples[rows] += 1

    def start(self, sensors: np.ndarray, bound: dict[str, np.ndarray]) -> None:
        self.closest = self.distance(sensors).copy()
        p = self.task.probes
        self._sample(np.arange(len(sensors)), sensors[:, p.angles:p.angles + p.n_servos])

    def window(self, w: Window) -> None:
        press = self.pressing(w.sensors) & ~w.diverged[:, None]
        hit = press.any(axis=1)
        j = np.where(hit, np.argmax(press, axis=1), w.k - 1)
        w.end(hit, j, HIT_LIMIT)
        valid = w.valid
        dist = self.distance(w.sensors)
        self.closest[w.rows] = np.minimum(self.closest[w.rows], np.where(valid, dist, np.inf).min(axis=1))
        self.final[w.rows[hit]] = dist[hit, j[hit]]
        p = self.task.probes
        f = w.sensors[:, :, p.servo_force:p.servo_force + p.n_servos]
        v = w.sensors[:, :, p.servo_velocity:p.servo_velocity + p.n_servos]
        self.energy[w.rows] += np.einsum("nk,nk->n", valid.astype(float), np.abs(f * v).sum(axis=2)) * w.dt
        every = self.task.sample_every
        for i in range(w.k):  # record i holds the state at time (s0 + i) dt
            if (w.s0 + i) % every == 0 and w.s0 + i > 0:
                live = valid[:, i]
                if live.any():
                    self._sample(w.rows[live], w.sensors[live, i, p.angles:p.angles + p.n_servos])

    def finish(self, rows: np.ndarray, sensors: np.ndarray) -> None:
        """The final state, after the last step: the distance is read there, and it is the last
        angle sample when the rollout's length is a whole number of samples."""
        self.final[rows] = self.distance(sensors)
        if self.task.end_step % self.task.sample_every == 0:
            p = self.task.probes
            self._sample(rows, sensors[:, p.angles:p.angles + p.n_servos])

    def acceleration(self) -> np.ndarray:
        """The acceleration term A of every simulation: its interior samples' terms plus the first
        and the last repeated (the end samples take their neighbour's second difference)."""
        return self.accel + np.where(self.samples >= 3, self.first_term + self.last_term, 0.0)

    # -- one step at a time, for a Gymnasium episode (EpisodeMonitor) ------------------------------
    def fails(self, sensors: np.ndarray) -> bool:
        return bool(self.pressing(sensors))

    def score(self, sensors: np.ndarray) -> float:
        return -self.task.options.distance_weight * float(self.distance(sensors)) ** 2

    def failed_score(self) -> float:
        return -self.task.options.distance_weight * float(self.final[0]) ** 2

    def scores(self, stepped: Stepped, dt: float, statuses: Sequence[Status]) -> list[Scored]:
        """Minus the cost, the time and the metrics of every simulation (NaN for a diverged one)."""
        o = self.task.options
        accel = self.acceleration()
        out = []
        for i, status in enumerate(statuses):
            ok = status is not Status.DIVERGED
            final = float(self.final[i])
            cost = o.distance_weight * final * final + o.acceleration_weight * float(accel[i])
            metrics: dict[str, float | str] = {
                "cost": cost if ok else math.nan,
                "distance": final if ok else math.nan,
                "min_distance": float(self.closest[i]) if ok else math.nan,
                "acceleration": float(accel[i]) if ok else math.nan,
                "energy": float(self.energy[i]),
                "limit_time": float(stepped.steps[i] * dt) if status is Status.FAILED else math.nan,
            }
            out.append(Scored(-cost if ok else math.nan, float(stepped.steps[i]) * dt, metrics))
        return out
