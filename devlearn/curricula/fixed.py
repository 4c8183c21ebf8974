"""Curricula of one stage: the trolley always there (the paper's), or never."""

from __future__ import annotations

from ..registry import curricula
from .base import Curriculum, NoOptions, Stage, StageSummary


@curricula.register("fixed")
class Fixed(Curriculum):
    """One task for the whole run: the run's objectives and oracle options (the paper's)."""

    Options = NoOptions
    name = "fixed"

    @property
    def stage(self) -> Stage:
        return Stage("fixed")

    def _update(self, summary: StageSummary) -> None:
        pass


@curricula.register("no-trolley")
class NoTrolley(Curriculum):
    """No trolley from the start: the robot walks alone (oracle trolley_mode = "absent")."""

    Options = NoOptions
    name = "no-trolley"

    @property
    def stage(self) -> Stage:
        return Stage("no-trolley", {"trolley_mode": "absent"}, level=1.0)

    def _update(self, summary: StageSummary) -> None:
        pass
