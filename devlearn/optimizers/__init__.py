"""Interchangeable optimizers behind one ask/tell contract (:mod:`devlearn.optimizers.base`).

Importing this package registers the built-in optimizers in :data:`devlearn.registry.optimizers`.
"""

from .base import Feedback, NoOptions, Optimizer
from . import hill_climber, random_search  # noqa: F401  (registration)
from . import cma_es  # noqa: F401
from . import nevergrad_adapter  # noqa: F401
from . import pi_bb  # noqa: F401
from . import pgpe  # noqa: F401
from . import nsga2  # noqa: F401

__all__ = ["Feedback", "NoOptions", "Optimizer"]
