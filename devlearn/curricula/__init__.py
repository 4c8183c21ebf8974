"""Objective schedules: the maturational choice of what to optimise, one module each.

Importing this package registers the built-in curricula in :data:`devlearn.registry.curricula`.
"""

from . import fixed, trolley  # noqa: F401  (registration)
from .base import Curriculum, Stage, StageSummary

__all__ = ["Curriculum", "Stage", "StageSummary"]
