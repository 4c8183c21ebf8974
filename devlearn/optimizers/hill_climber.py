"""The paper's optimizer (IV-B), exactly: a hill-climber around the global best.

1. *Initialisation* (IV-B1): ``initial_samples`` (200) parameter sets drawn uniformly in the box at
   psi = 0; the best that did not fall becomes the global best.
2. *Learning loop* (IV-B2): every iteration, ``batch_size`` (30) new sets: ``local_fraction``
   (60 %) close to the global best -- each value moved uniformly within +/- ``step_fraction``
   (15 %) of its *current* box width, then clipped to the box -- and the rest (40 %) uniform in the
   current box. Fallen candidates are discarded from selection; the best remaining candidate of the
   iteration (the paper's fitBest(step), recorded by the loop for the maturational clock) replaces
   the global best when it travelled further -- when its loss is lower, which for the paper's
   distance alone is the same (loss = -distance), and for several objectives is their combination.

Choices where the paper is silent (options): the local count is ``round(local_fraction *
batch_size)`` (18 of 30); if no initial candidate stands (all fell), the best by loss is kept as the
starting point so the run can proceed (``fallback_to_fallen=True``) -- the paper's 200 samples at
psi = 0 hardly ever all fall.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated

import numpy as np

from ..box import Box
from ..options import Range
from ..registry import optimizers
from .base import Feedback, Optimizer


@dataclass(frozen=True)
class HillClimberOptions:
    initial_samples: Annotated[int, Range(ge=1)] = 200
    batch_size: Annotated[int, Range(ge=1)] = 30
    local_fraction: Annotated[float, Range(ge=0, le=1)] = 0.6
    step_fraction: Annotated[float, Range(gt=0, le=1)] = 0.15
    fallback_to_fallen: bool = True



def hill_climber_batch(
    best: np.ndarray, box: Box, rng: np.random.Generator, n: int, local_fraction: float, step_fraction: float
) -> tuple[np.ndarray, int]:
    """One iteration's candidates (pure function): the first ``n_local`` local, the rest uniform."""
    n_local = int(round(local_fraction * n))
    step = step_fraction * box.width
    local = box.clip(best + rng.uniform(-1.0, 1.0, (n_local, box.dim)) * step)
    uniform = box.uniform(rng, n - n_local)
    return np.vstack([local, uniform]), n_local


@optimizers.register("hill-climber")
class HillClimber(Optimizer):
    """The paper's hill-climber (IV-B): 200 random inits, then 60 % local (+/-15 %) / 40 % uniform."""

    Options = HillClimberOptions
    name = "hill-climber"

    def __init__(self, dim, rng, options=None):
        super().__init__(dim, rng, options)
        self.x_best: np.ndarray | None = None  # the search centre: the paper's global best set (did not fall)
        self.fit_best = -np.inf  # -loss of the global best

    def _ask(self, box: Box, n: int | None = None) -> np.ndarray:
        """The initial samples until a global best exists, then one learning batch; ``n`` overrides
        ``initial_samples`` or ``batch_size`` for this ask."""
        o = self.options
        if self.x_best is None:
            return box.uniform(self.rng, o.initial_samples if n is None else n)
        batch, _ = hill_climber_batch(
            box.clip(self.x_best), box, self.rng, o.batch_size if n is None else n, o.local_fraction, o.step_fraction
        )
        return batch

    def next_batch_size(self) -> int | None:
        return self.options.initial_samples if self.x_best is None else self.options.batch_size

    def largest_batch(self) -> tuple[int, str | None]:
        """The initial sample or a later batch, whichever is larger."""
        o = self.options
        return max((o.batch_size, "batch_size"), (o.initial_samples, "initial_samples"), key=lambda b: b[0])

    def objectives_changed(self) -> None:
        """The global best keeps its place as the search centre, but its loss is of the old task:
        the next batch's best standing candidate replaces it whatever its loss."""
        self.fit_best = -np.inf

    def _tell(self, feedback: Feedback) -> None:
        ok = feedback.feasible
        if ok.any():
            fit = np.where(ok, -np.asarray(feedback.loss, dtype=float), -np.inf)
            m = int(np.argmax(fit))
            if fit[m] > self.fit_best:
                self.fit_best = float(fit[m])
                self.x_best = feedback.candidates[m].copy()
        elif self.x_best is None and self.options.fallback_to_fallen:
            m = int(np.argmin(feedback.loss))
            self.x_best = feedback.candidates[m].copy()
