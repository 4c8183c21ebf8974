"""A clock that grows linearly with learning time (paper IV-A2: "We can set this maturation as a
linear function, depending on the time spent in learning").

``psi = rate * t`` with ``t`` the number of completed learning iterations (``per="iteration"``,
iteration 0 -- the initialisation -- not counted) or of rollouts (``per="evaluation"``), capped at
``psi_max``. Default ``rate = 4/300`` per iteration: the paper's case 1 reached psi = 4 after 300
iterations (V-B), so a linear clock with this rate releases the motor space at the same average
pace, isolating *when* psi grows from *how much*.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Annotated, Literal

from ..options import Range
from ..registry import schedules
from .base import IterationSummary, Schedule


@dataclass(frozen=True)
class LinearOptions:
    rate: Annotated[float, Range(ge=0)] = 4.0 / 300.0
    per: Literal["iteration", "evaluation"] = "iteration"
    psi_max: Annotated[float, Range(ge=0, finite=False, note="inf: no cap")] = math.inf


@schedules.register("linear")
class LinearSchedule(Schedule):
    """psi grows linearly with iterations (or rollouts): rate * t, capped at psi_max."""

    Options = LinearOptions
    name = "linear"
    follows_competence = False

    def _dpsi(self, summary: IterationSummary) -> float:
        t = summary.iteration if self.options.per == "iteration" else summary.evaluations
        return min(self.options.rate * t, self.options.psi_max) - self.psi
