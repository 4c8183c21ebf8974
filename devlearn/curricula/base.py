"""The objective-schedule contract: which task the learner faces now, and when it moves on.

The paper's section VI: "The robot could choose which function it decides to optimize in priority
in function of a maturational evolution. For example, trying to go forward and when it succeeds,
it tries to go forward without holding the trolley." A :class:`Curriculum` holds the current
:class:`Stage` -- overrides of the oracle's options (the trolley withdrawn, its pull reduced) and
optionally other objectives -- and after every iteration looks at a :class:`StageSummary` to decide
whether to move on. Like the maturational clock it only moves forward, and it is a plain picklable
object (a checkpoint holds it, so a resumed run continues in the same stage).

When the stage changes the loop tells the optimizer (:meth:`~devlearn.optimizers.base.Optimizer.objectives_changed`):
losses of the new task are not comparable with the old. The run's best gait is the best of its
current stage (:class:`~devlearn.loop.LoopState`), so a run that withdrew the trolley reports the
best gait without it.

What *succeeds* means is :class:`Success`: the iteration's furthest rollout that stood walked at least
``success_distance`` (default one fitness scale, the robot's standing CoM height: far beyond what
a robot standing in the trolley drifts, and only reachable by stepping, since a lunge that far
falls and a fall never counts), in ``patience`` (3) iterations in a row, so that
one lucky rollout does not end a stage. ``max_stage_iterations`` (default None: never) also ends a
stage after that many iterations in it, success or not: a caregiver who lets go at a set age, for a
budget split between stages fixed in advance.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Annotated, Any, ClassVar

import numpy as np

from ..errors import ConfigError
from ..evaluation import Evaluation
from ..options import Range, build_options


@dataclass(frozen=True)
class Stage:
    """One task of a curriculum: its name, the oracle options it overrides, its objectives
    (a mapping of :class:`~devlearn.objectives.ObjectiveOptions` fields; None: the run's own), and
    its level (the share of the guidance withdrawn, 0 to 1, for reports)."""

    name: str
    oracle_options: Mapping[str, Any] = field(default_factory=dict)
    objectives: Mapping[str, Any] | None = None
    level: float = 0.0

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"name": self.name, "level": self.level}
        if self.oracle_options:
            out["oracle_options"] = dict(self.oracle_options)
        if self.objectives is not None:
            out["objectives"] = dict(self.objectives)
        return out


@dataclass(frozen=True)
class StageSummary:
    """What a curriculum may look at after an iteration: its records, the oracle's scale and the
    batch's highest fitness among the rollouts that stood (NaN when none stood), the loop's own
    figure (``IterationSummary.batch_max_fitness``), so that curricula and clocks read one number."""

    iteration: int
    evaluations: int  # rollouts so far, this iteration included
    results: tuple[Evaluation, ...]
    fitness_scale: float
    batch_max_fitness: float


@dataclass(frozen=True)
class NoOptions:
    """This curriculum takes no options."""


@dataclass(frozen=True)
class SuccessOptions:
    """When a stage succeeds (see the module docstring); ``success_distance`` None: one fitness scale."""

    success_distance: Annotated[float, Range(gt=0, note="m")] | None = None
    patience: Annotated[int, Range(ge=1, note="iterations")] = 3
    # a stage ends after this many iterations at the latest
    max_stage_iterations: Annotated[int, Range(ge=1, note="iterations, or none")] | None = None


class Success:
    """Counts the iterations in a row whose furthest standing rollout walked ``success_distance``, and
    the iterations of the stage (for ``max_stage_iterations``)."""

    def __init__(self, options: SuccessOptions):
        self.options = options
        self.streak = 0
        self.in_stage = 0

    def threshold(self, fitness_scale: float) -> float:
        d = self.options.success_distance
        if d is not None:
            return d
        if not (math.isfinite(fitness_scale) and fitness_scale > 0):
            raise ConfigError("curriculum success_distance",
                              "is needed: the oracle declares no fitness scale to default to")
        return float(fitness_scale)

    def update(self, summary: StageSummary) -> bool:
        """True once ``patience`` successful iterations in a row are reached, or the stage has run
        ``max_stage_iterations`` (both counts restart)."""
        furthest = summary.batch_max_fitness
        self.streak = (self.streak + 1 if np.isfinite(furthest) and furthest >= self.threshold(summary.fitness_scale)
                       else 0)
        self.in_stage += 1
        limit = self.options.max_stage_iterations
        if self.streak >= self.options.patience or (limit is not None and self.in_stage >= limit):
            self.streak = self.in_stage = 0
            return True
        return False


class Curriculum(ABC):
    """Base class of every objective schedule (see the module docstring)."""

    Options: ClassVar[type]
    name: ClassVar[str] = "curriculum"

    def __init__(self, options: Any = None):
        self.options = build_options(self.Options, options, owner=f"curriculum {self.name!r}")
        self.index = 0  # stages passed
        self.note = ""  # what the last update did ("" when nothing changed)

    @property
    @abstractmethod
    def stage(self) -> Stage:
        """The task of the next iteration."""

    def stages(self) -> tuple[Stage, ...]:
        """Every stage this curriculum can reach, in order (checked against the oracle before a run)."""
        return (self.stage,)

    def update(self, summary: StageSummary) -> bool:
        """Look at an iteration; True when the stage changed (then :attr:`note` says why)."""
        before = self.stage
        self._update(summary)
        changed = self.stage != before
        self.note = f"stage {before.name!r} -> {self.stage.name!r} after iteration {summary.iteration}" if changed else ""
        return changed

    def _update(self, summary: StageSummary) -> None:  # noqa: B027 - optional hook, empty by design
        """Move on when the summary says so; a curriculum of one stage never does."""


class OneStage(Curriculum):
    """A curriculum of one stage, the class's ``STAGE``, for the whole run."""

    Options = NoOptions
    STAGE: ClassVar[Stage]

    @property
    def stage(self) -> Stage:
        return self.STAGE


class Staged(Curriculum):
    """A curriculum that moves on when its :class:`Success` rule holds (options: SuccessOptions)."""

    def __init__(self, options: Any = None):
        super().__init__(options)
        self.success = Success(self.options)
