"""Uniform random search in the current box: the floor every comparison is read against."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..box import Box
from ..registry import optimizers
from .base import Feedback, Optimizer


@dataclass(frozen=True)
class RandomSearchOptions:
    batch_size: int = 30

    def __post_init__(self) -> None:
        if self.batch_size < 1:
            raise ValueError(f"batch_size must be >= 1, got {self.batch_size}")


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
