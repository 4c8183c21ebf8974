"""A (1+lambda) evolution strategy with the 1/5th success rule, kept inside the growing box."""

from dataclasses import dataclass
from typing import Annotated

import numpy as np

from devlearn.box import Box
from devlearn.optimizers import Feedback, Optimizer
from devlearn.options import Range


@dataclass(frozen=True)
class OnePlusOneOptions:
    batch_size: Annotated[int, Range(ge=1)] = 10
    # initial step, as a fraction of each parameter's box width
    sigma0: Annotated[float, Range(gt=0, le=1)] = 0.2


class OnePlusOne(Optimizer):
    """(1+lambda)-ES with the 1/5th success rule; steps scale with the current box width."""

    Options = OnePlusOneOptions
    name = "one-plus-one"

    def __init__(self, dim, rng, options=None):
        super().__init__(dim, rng, options)
        self.parent = None
        self.parent_loss = np.inf
        self.sigma = self.options.sigma0

    def _ask(self, box: Box) -> np.ndarray:
        n = self.options.batch_size
        if self.parent is None:
            return box.uniform(self.rng, n)
        steps = self.rng.standard_normal((n, self.dim)) * self.sigma * box.width
        return box.clip(box.clip(self.parent) + steps)

    def _tell(self, feedback: Feedback) -> None:
        k = int(np.argmin(feedback.loss))
        success = feedback.loss[k] < self.parent_loss
        if success:
            self.parent, self.parent_loss = feedback.candidates[k].copy(), float(feedback.loss[k])
        self.sigma *= np.exp((1.0 if success else -0.25) / 3.0)  # 1/5th rule, per batch
        self.sigma = float(np.clip(self.sigma, 1e-6, 1.0))
