"""The task contract: what a MuJoCo robot's rollout is scored on.

dmpbbo keeps the solver that runs a system apart from the task that turns a trajectory into a cost;
here the stepping core (:mod:`devlearn.oracles.stepping`) runs a block of simulations and a
:class:`Task` owns the rest. A task owns four things:

* **the sensors it adds** to the robot's model (:meth:`Task.add_sensors`, through a
  :class:`ModelBuild`), so that a user's MJCF needs no devlearn-specific element;
* **its score and the score's unit**: ``score_name`` and ``unit`` say what the fitness is (higher
  is better, as every oracle's), and the bound task's ``fitness_scale`` is one characteristic
  amount of it, the unit the clock and the default failure penalty read fitness in;
  Lines print it as its :class:`~devlearn.score.ScoreReading` (``reading``: a reach prints its cost);
* **its failure rule and the failure's word** (``failure``): a walk "fell", a reach "left its
  range"; a failed evaluation is recorded with that word (:class:`~devlearn.evaluation.Status`);
* **its metrics** (``metric_names``), declared so an objective naming another is refused before a run.

A joint table names its task in a ``[task]`` table (``name`` and the task's option defaults); a
table without one is a walking robot, as every table was before tasks were named. Tasks are found
by name in :data:`devlearn.registry.tasks` (entry-point group ``devlearn.tasks``).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar, Protocol, runtime_checkable

import numpy as np

from ..errors import ConfigError
from ..score import ScoreReading

if TYPE_CHECKING:
    import mujoco

    from ..joints import JointTable
    from ..oracles.hooks import TaskMonitor


def need(cond: bool, where: str, problem: str, accepted: Any = None) -> None:
    """A model check: ``where`` names the file or section, ``problem`` what is wrong (one line)."""
    if not cond:
        raise ConfigError(where, problem, accepted)


@dataclass
class ModelBuild:
    """A robot's MJCF being prepared for the oracle: the spec, the joint table and what it names.

    Tasks and attachments add their sensors through :meth:`sensor` (named ``devlearn_<name>``; the
    same quantity asked twice is one sensor) and check the names their tables give with
    :meth:`site`, :meth:`body` and :meth:`actuator`."""

    spec: mujoco.MjSpec
    table: JointTable
    root: str  # the robot's root body: its subtree is the robot
    servo_names: list[str]  # actuator of each joint of the table, in its order
    where: str  # "model PATH", for messages
    _sensors: dict[tuple, str] = field(default_factory=dict)

    @property
    def model_section(self) -> dict[str, Any]:
        return dict(self.table.extra.get("model", {}))

    def sensor(self, name: str, stype: Any, otype: Any, oname: str) -> str:
        """Add a sensor (or find the one already measuring the same) and return its name."""
        key = (int(stype), int(otype), oname)
        if key not in self._sensors:
            self.spec.add_sensor(name=f"devlearn_{name}", type=stype, objtype=otype, objname=oname)
            self._sensors[key] = f"devlearn_{name}"
        return self._sensors[key]

    def _check(self, kind: str, names: set[str], name: str, section: str) -> str:
        need(name in names, section, f"no {kind} {name!r} in the model {self.table.mjcf}",
             sorted(n for n in names if n))
        return name

    def site(self, name: str, section: str) -> str:
        return self._check("site", {s.name for s in self.spec.sites}, name, section)

    def body(self, name: str, section: str) -> str:
        return self._check("body", {b.name for b in self.spec.bodies}, name, section)

    def actuator(self, name: str, section: str) -> str:
        return self._check("actuator", {a.name for a in self.spec.actuators}, name, section)


@dataclass(frozen=True)
class ModelFacts:
    """What a compiled robot offers the task and attachments that bind to it."""

    model: mujoco.MjModel
    table: JointTable
    root: str
    end_step: int  # physics step of t_end: the scored rollout is steps [0, end_step)
    n_steps: int  # steps simulated in all (the task's extra steps after t_end included)
    initial: mujoco.MjData  # the initial posture, forwarded (sensors read)
    control_rate: float  # Hz at which hooks update their commands (the rollout's option)
    where: str

    @property
    def timestep(self) -> float:
        return float(self.model.opt.timestep)

    def adr(self, sensor: str) -> int:
        """The start index in ``sensordata`` of a sensor added through :class:`ModelBuild`."""
        return int(self.model.sensor_adr[self.model.sensor(sensor).id])

    @property
    def robot_weight(self) -> float:
        """m g of the robot (N): the root body's subtree, without what it holds or is attached to."""
        return float(self.model.body_subtreemass[self.model.body(self.root).id] * np.linalg.norm(self.model.opt.gravity))


class TaskScorer(Protocol):
    """A task bound to one compiled robot: how long a rollout runs, the monitor that ends and
    scores each block, its metrics, its failure word and its fitness scale."""

    @property
    def n_steps(self) -> int: ...

    @property
    def end_step(self) -> int: ...

    @property
    def metric_names(self) -> tuple[str, ...]: ...

    @property
    def fitness_scale(self) -> float: ...

    def monitor(self, n: int) -> TaskMonitor: ...


@dataclass(frozen=True)
class Bound:
    """A task bound to one model when its scorer needs nothing of its own: the steps the model's
    facts say, the task's metrics and failure word, a fitness scale (1 unless said) and
    ``make_monitor(n)`` for each block. A task whose scale or steps are its own writes a scorer
    (:class:`~devlearn.tasks.walk_forward.WalkForward` reads its scale from the standing height)."""

    facts: ModelFacts
    task: Task
    make_monitor: Callable[[int], TaskMonitor]
    fitness_scale: float = 1.0

    @property
    def n_steps(self) -> int:
        return self.facts.n_steps

    @property
    def end_step(self) -> int:
        return self.facts.end_step

    @property
    def metric_names(self) -> tuple[str, ...]:
        return tuple(self.task.metric_names)

    @property
    def failure(self) -> str:
        return self.task.failure

    def monitor(self, n: int) -> TaskMonitor:
        return self.make_monitor(n)


@runtime_checkable
class EpisodeMonitor(Protocol):
    """What a Gymnasium episode (:mod:`devlearn.gym.env`) asks of a task's monitor of a block of
    one, step by step, so that an episode's return is the task's score: the failure rule at one
    step's sensors, the score if the rollout ended in a state, and the score at the failure."""

    def fails(self, sensors: np.ndarray) -> bool: ...

    def score(self, sensors: np.ndarray) -> float: ...

    def failed_score(self) -> float: ...


@runtime_checkable
class ScoredPosition(Protocol):
    """A task monitor that says where each simulation's fitness was read, (n, 3), NaN for a
    diverged one: an attachment measuring from there (the trolley's ``free_distance``) needs it."""

    @property
    def scored_position(self) -> np.ndarray: ...


@runtime_checkable
class ScoredRecord(Protocol):
    """A task monitor that says which sensor record each simulation's fitness was read from: its
    sensors, (n, nsensordata), and its time, (n,) s, both NaN for a diverged one. An attachment
    reading its own sensors at that instant (the trolley's travel and lead) needs it, so that its
    measure and the fitness describe the same moment: t_end, or the fall."""

    @property
    def scored_sensors(self) -> np.ndarray: ...

    @property
    def scored_time(self) -> np.ndarray: ...


class Task(ABC):
    """A motor task for MuJoCo robots (see the module docstring); ``options`` is its ``Options``."""

    name: ClassVar[str] = "task"
    Options: ClassVar[type]
    score_name: ClassVar[str]  # what the fitness measures, in words: "distance walked"
    unit: ClassVar[str]  # the fitness's unit ("m")
    failure: ClassVar[str]  # the status word of an evaluation the failure rule ended ("fell")
    reading: ClassVar[ScoreReading | None] = None  # how lines print the score; None: score_name in unit
    metric_names: ClassVar[tuple[str, ...]]

    def __init__(self, options: Any):
        self.options = options

    @classmethod
    def score_reading(cls) -> ScoreReading:
        """How progress and outcome lines print this task's score: its ``reading`` when it declares
        one (a cost: minus the fitness), else ``score_name`` in ``unit``."""
        return cls.reading if cls.reading is not None else ScoreReading(cls.score_name, cls.unit)

    def extra_steps(self, timestep: float) -> int:
        """Physics steps simulated after ``t_end``, not scored (a settle check); none by default."""
        return 0

    @abstractmethod
    def add_sensors(self, build: ModelBuild) -> None:
        """Add the sensors this task reads and check the names its table gives."""

    @abstractmethod
    def bind(self, facts: ModelFacts) -> TaskScorer:
        """This task on one compiled robot."""
