"""The schedule contract: the maturational clock psi, which never decreases.

After every iteration the loop hands the schedule an :class:`IterationSummary`; the schedule
returns the new psi. :meth:`Schedule.update` enforces the paper's rule
``psi(step) = max(psi(step-1) + dpsi, psi(step-1))`` (IV-B) for every schedule: subclasses only
compute ``dpsi`` in :meth:`_dpsi`. Schedules are plain picklable objects (checkpoints).

A schedule that cannot follow the learner in an iteration (no rollout stood, so there is no
competence to measure) says so in :attr:`Schedule.note`, which the loop records with the
iteration, instead of silently holding psi.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, ClassVar

from ..evaluation import Status, describe_counts
from ..options import build_options


@dataclass(frozen=True)
class IterationSummary:
    """What a schedule may look at after an iteration."""

    iteration: int  # 0 is the optimizer's first batch (the hill-climber's initialisation)
    evaluations: int  # rollouts so far, this iteration included
    batch_size: int
    batch_max_fitness: float  # the highest fitness among the iteration's candidates that ended ok (NaN if none)
    # the fitness of the run's best (LoopState.best): the candidate of lowest loss that ended ok, so
    # under another objective than the distance not the furthest; NaN until one ends ok, and again
    # after a stage change, since the best restarts with the stage
    best_fitness: float
    fall_rate: float  # share of the iteration's candidates that did not end ok (fell, diverged or error)
    fitness_scale: float = math.nan  # the oracle's unit of competence (Oracle.fitness_scale); NaN: none declared
    status_counts: tuple[tuple[str, int], ...] = ()  # (word, count) of the records' words that occurred ("fell")


def _no_competence(counts: tuple[tuple[str, int], ...]) -> str:
    """Why an iteration has no competence, in the words of the statuses that occurred: a rollout
    that fell or diverged did not stand; a task that only failed (a function oracle's errors) names
    its errors, never a fall it cannot have."""
    if not counts:
        return "no candidate ended ok"
    what = describe_counts(counts)
    if any(Status(s) in (Status.FAILED, Status.DIVERGED) for s, _ in counts):
        return f"no rollout stood ({what})"
    return f"no candidate was evaluated ({what})"


class Schedule(ABC):
    """Base class of every maturational clock (see the module docstring)."""

    Options: ClassVar[type]
    name: ClassVar[str] = "schedule"
    follows_competence: ClassVar[bool] = True  # False for clocks of time alone (linear): no note when all fall

    def __init__(self, options: Any = None):
        self.options = build_options(self.Options, options, owner=f"schedule {self.name!r}")
        self.psi = 0.0
        self.note = ""  # why the last update could not follow the learner ("" when it could)
        self.held = 0  # updates in a row that had no competence signal

    def update(self, summary: IterationSummary) -> float:
        """Advance the clock after an iteration; psi never decreases."""
        if math.isfinite(summary.batch_max_fitness) or not self.follows_competence:
            self.held, self.note = 0, ""
        else:
            self.held += 1
            self.note = (f"{_no_competence(summary.status_counts)}: no competence to follow, {self.name} clock held "
                         f"({self.held} iteration{'s' if self.held > 1 else ''} in a row)")
        dpsi = float(self._dpsi(summary))
        if math.isfinite(dpsi):
            self.psi = max(self.psi + dpsi, self.psi)
        return self.psi

    @abstractmethod
    def _dpsi(self, summary: IterationSummary) -> float:
        """The proposed change of psi (may be negative or NaN: then psi stays)."""
