"""The attachment contract: a robot's helper (the paper's trolley) as one pluggable piece.

A joint table section named after a registered attachment (``[trolley]``) gives a robot that
helper. The attachment owns everything about it: the section's keys (checked, an unknown or a
missing one is one line), its options (a frozen dataclass composed into the oracle's, so they stay
``key=value`` options of the run), the sensors it adds, what it finds in the compiled model (its
*rig*), the stepping hooks each block of rollouts gets, the metrics those hooks add, and how a
report and a run's outcome lines show them. Generic
code holds a tuple of rigs and asks each for hooks; it never names a helper.

Attachments are found by section name in :data:`devlearn.registry.attachments` (entry-point group
``devlearn.attachments``).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, ClassVar, Protocol

import numpy as np

from ..errors import ConfigError
from ..oracles.hooks import Hook
from ..tasks.base import ModelBuild, ModelFacts, TaskScorer


class Rig(Protocol):
    """An attachment bound to one compiled robot."""

    @property
    def name(self) -> str: ...

    @property
    def metric_names(self) -> tuple[str, ...]: ...

    def hooks(self, n: int, monitor: Hook | None = None) -> Sequence[Hook]: ...

    # its part of a Gymnasium env's observation and info (:mod:`devlearn.gym.env`), for a block of one
    def observation_bounds(self, extent: float, t_end: float) -> tuple[np.ndarray, np.ndarray]: ...

    def observe(self, hooks: Sequence[Hook], sensors: np.ndarray, ctrl: np.ndarray) -> np.ndarray: ...

    def info(self, hooks: Sequence[Hook]) -> dict[str, Any]: ...


class Attachment(ABC):
    """A robot's helper named by a joint-table section (see the module docstring)."""

    name: ClassVar[str]  # the joint table's section, and the registry's name
    keys: ClassVar[tuple[str, ...]]  # the section's keys, every one required
    Options: ClassVar[type]  # its options (composed into the oracle's)

    def __init__(self, section: Mapping[str, Any], source: str):
        where = f"{source} [{self.name}]"
        unknown = sorted(set(section) - set(self.keys))
        missing = sorted(set(self.keys) - set(section))
        if unknown or missing:
            raise ConfigError(where, f"unknown keys {unknown}, missing keys {missing}", sorted(self.keys))
        self.section = dict(section)
        self.where = where

    @classmethod
    def report_section(cls, doc: Any, data: Any, figdir: Path) -> dict[str, Path]:
        """Add this attachment's section to a campaign report (a
        :class:`~devlearn.report.document.Document` of :class:`~devlearn.report.data.CampaignData`)
        when the dataset holds its metrics; the files written. None by default."""
        return {}

    @classmethod
    def outcome_lines(cls, metrics: Mapping[str, Any]) -> list[str]:
        """Lines ``devlearn run`` prints after its outcome about this attachment, from the metrics of
        the run's best record (the helper's share of the best, in words); none by default or when
        the record holds none of this attachment's metrics."""
        return []

    @abstractmethod
    def add_sensors(self, build: ModelBuild) -> None:
        """Check the names the section gives and add the sensors the hooks read."""

    @abstractmethod
    def bind(self, facts: ModelFacts, options: Any, task: TaskScorer) -> Rig:
        """The rig of this attachment on one compiled robot, under its ``options``."""


def table_attachments(extra: Mapping[str, Any], source: str) -> tuple[Attachment, ...]:
    """The attachments a joint table's sections name, in the table's order."""
    from ..registry import attachments

    names = set(attachments.names())
    return tuple(attachments.get(k)(v, source) for k, v in extra.items() if k in names)
