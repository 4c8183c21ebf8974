"""Uniform random search in the current box: the floor every comparison is read against."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated

import numpy as np

from ..box import Box
from ..options import Range
from ..registry import optimizers
from .base import Feedback, Optimizer


@dataclass(frozen=True)
class RandomSearchOptions:
    batch_size: Annotated[int, Range(ge=1)] = 30



@optimizers.register("random-search")
class RandomSearch(Optimizer):
    """Uniform sampling in the current box; the baseline every optimizer must beat."""

    Options = RandomSearchOptions
    name = "random-search"

    def _ask(self, box: Box, n: int | None = None) -> np.ndarray:
        return box.uniform(self.rng, self.options.batch_size if n is None else n)

    def next_batch_size(self) -> int | None:
        return self.options.batch_size

    def _tell(self, feedback: Feedback) -> None:
        """Random search keeps no state of its own (the loop keeps the best)."""
