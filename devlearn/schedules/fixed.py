"""A clock that does not move: psi is given and held for the whole run.

It fixes the motor space, so an optimizer's reach can be measured at a chosen box size with the
clock out of the way (the amplitude-threshold curves of ``benchmarks/threshold.py``). Not a
maturational schedule in the paper's sense (IV-A2): nothing matures.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated

from ..options import Range
from ..registry import schedules
from .base import IterationSummary, Schedule


@dataclass(frozen=True)
class FixedOptions:
    psi: Annotated[float, Range(ge=0)] = 0.0


@schedules.register("fixed")
class FixedSchedule(Schedule):
    """psi = the ``psi`` option from iteration 0 on, never updated."""

    Options = FixedOptions
    name = "fixed"
    follows_competence = False

    def __init__(self, options=None):
        super().__init__(options)
        self.psi = float(self.options.psi)

    def _dpsi(self, summary: IterationSummary) -> float:
        return 0.0
