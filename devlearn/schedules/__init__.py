"""Maturational clocks psi (never decreasing), one module each.

Importing this package registers the built-in schedules in :data:`devlearn.registry.schedules`.
"""

from . import competence_progress, fixed, gradient, linear  # noqa: F401  (registration)
from .base import IterationSummary, Schedule

__all__ = ["IterationSummary", "Schedule"]
