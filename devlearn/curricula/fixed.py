"""Curricula of one stage: the trolley always there (the paper's), or never."""

from __future__ import annotations

from ..registry import curricula
from .base import OneStage, Stage


@curricula.register("fixed")
class Fixed(OneStage):
    """One task for the whole run: the run's objectives and oracle options (the paper's)."""

    name = "fixed"
    STAGE = Stage("fixed")


@curricula.register("no-trolley")
class NoTrolley(OneStage):
    """No trolley from the start: the robot walks alone (oracle trolley_mode = "absent")."""

    name = "no-trolley"
    STAGE = Stage("no-trolley", {"trolley_mode": "absent"}, level=1.0)
