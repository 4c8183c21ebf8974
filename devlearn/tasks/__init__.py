"""Tasks a MuJoCo robot is scored on, found by name (see :mod:`devlearn.tasks.base`)."""

from . import reach, walk_forward  # noqa: F401  (registration)
from .base import Bound, ModelBuild, ModelFacts, ScoredPosition, ScoredRecord, Task, TaskScorer

__all__ = ["Bound", "ModelBuild", "ModelFacts", "ScoredPosition", "ScoredRecord", "Task", "TaskScorer"]
