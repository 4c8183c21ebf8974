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
from typing import Literal

from ..registry import schedules
from .base import IterationSummary, Schedule


@dataclass(frozen=True)
class LinearOptions:
    rate: float = 4.0 / 300.0
    per: Literal["iteration", "evaluation"] = "iteration"
    psi_max: float = math.inf

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rate) and self.rate >= 0):
            raise ValueError(f"rate must be finite and >= 0, got {self.rate}")
        if not self.psi_max >= 0:
            raise ValueError(f"psi_max must be >= 0, got {self.psi_max}")


@schedules.register("linear")
class LinearSchedule(Schedule):
    """psi grows linearly with iterations (or rollouts): rate * t, capped at psi_max."""

    Options = LinearOptions
    name = "linear"
    follows_competence = False

    def _dpsi(self, summary: IterationSummary) -> float:
        t = summary.iteration if self.options.per == "iteration" else summary.evaluations
        return min(self.options.rate * t, self.options.psi_max) - self.psi
