"""Maturational clocks psi (never decreasing), one module each.

Importing this package registers the built-in schedules in :data:`devlearn.registry.schedules`.
"""

from .base import IterationSummary, Schedule
from . import competence_progress, fixed, gradient, linear  # noqa: F401  (registration)

__all__ = ["IterationSummary", "Schedule"]
