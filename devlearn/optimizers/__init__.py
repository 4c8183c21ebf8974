"""Interchangeable optimizers behind one ask/tell contract (:mod:`devlearn.optimizers.base`).

Importing this package registers the built-in optimizers in :data:`devlearn.registry.optimizers`.
"""

from . import (  # noqa: F401  (registration)
    cma_es,  # noqa: F401
    hill_climber,
    nevergrad_adapter,  # noqa: F401
    nsga2,  # noqa: F401
    pgpe,  # noqa: F401
    pi_bb,  # noqa: F401
    random_search,
)
from .base import Feedback, NoOptions, Optimizer

__all__ = ["Feedback", "NoOptions", "Optimizer"]
