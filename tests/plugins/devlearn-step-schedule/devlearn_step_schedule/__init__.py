"""A staircase maturational clock: psi jumps by `size` every `every` iterations."""

from dataclasses import dataclass
from typing import Annotated

from devlearn.options import Range
from devlearn.schedules import IterationSummary, Schedule


@dataclass(frozen=True)
class StepOptions:
    every: Annotated[int, Range(ge=1, note="iterations")] = 50
    size: Annotated[float, Range(ge=0)] = 1.0


class StepSchedule(Schedule):
    """Staircase clock: psi += size every `every` iterations."""

    Options = StepOptions
    name = "step"

    def _dpsi(self, summary: IterationSummary) -> float:
        done = summary.iteration + 1
        return self.options.size if done % self.options.every == 0 else 0.0
