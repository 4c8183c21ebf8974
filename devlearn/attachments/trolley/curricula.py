"""Withdrawing the trolley as competence grows (paper VI): never there, staged, or continuous.

* ``no-trolley`` -- no trolley from the start: the robot walks alone (``trolley_mode = "absent"``).
* ``trolley-withdrawal`` -- the paper's example: go forward with the trolley; when that succeeds
  (:class:`~devlearn.curricula.base.Success`), go forward without it. ``without`` says what
  "without" is: ``"absent"`` (the default: the robot walks alone from the start of each rollout,
  the task the paper names), ``"release"`` (held for the first ``withdraw_time`` seconds of each
  rollout, then the hands let go: a caregiver who starts the walk and lets go) or ``"unpowered"``
  (the hands keep holding, but after ``withdraw_time`` the wheels stop pulling: the robot pushes a
  free trolley, a walker frame).
* ``trolley-fading`` -- continuous withdrawal: a level ``w`` (0 to 1) rises by ``step`` each time
  the current level succeeds; at ``w`` the trolley's pull (its lead speed) is ``1 - w`` of the
  calibrated one and the support the handle may bear before the hands let go is ``(1 - w)`` of
  ``support_limit``; at ``w = 1`` the trolley is gone (``"absent"``). Default ``step = 0.25``: four
  levels between the paper's trolley and none, each one a quarter less guidance.

Their stages set the trolley's options (:mod:`.options`): a robot without a ``[trolley]`` cannot
run them, and says so before the run starts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Annotated, Literal

from ...curricula.base import OneStage, Stage, Staged, StageSummary, SuccessOptions
from ...options import Range
from ...registry import curricula


@curricula.register("no-trolley")
class NoTrolley(OneStage):
    """No trolley from the start: the robot walks alone (oracle trolley_mode = "absent")."""

    name = "no-trolley"
    STAGE = Stage("no-trolley", {"trolley_mode": "absent"}, level=1.0)


@dataclass(frozen=True)
class WithdrawalOptions(SuccessOptions):
    without: Literal["absent", "release", "unpowered"] = "absent"
    withdraw_time: Annotated[float, Range(ge=0, note="s into each rollout")] = 1.0  # for "release" and "unpowered"


@curricula.register("trolley-withdrawal")
class TrolleyWithdrawal(Staged):
    """Go forward with the trolley; once that succeeds, go forward without it (paper VI)."""

    Options = WithdrawalOptions
    name = "trolley-withdrawal"
    options: WithdrawalOptions

    @property
    def stage(self) -> Stage:
        return self.stages()[min(self.index, 1)]

    def stages(self) -> tuple[Stage, ...]:
        o = self.options
        without = ({"trolley_mode": "absent"} if o.without == "absent"
                   else {"withdraw": o.without, "withdraw_time": o.withdraw_time})
        return Stage("with-trolley"), Stage("without-trolley", without, level=1.0)

    def _update(self, summary: StageSummary) -> None:
        if self.index == 0 and self.success.update(summary):
            self.index = 1


@dataclass(frozen=True)
class FadingOptions(SuccessOptions):
    step: Annotated[float, Range(gt=0, le=1)] = 0.25
    # the oracle's default: the handle's share of the weight at w = 0
    support_limit: Annotated[float, Range(gt=0)] = 0.15


@curricula.register("trolley-fading")
class TrolleyFading(Staged):
    """The trolley's pull and the support it may give fade by steps as each level succeeds."""

    Options = FadingOptions
    name = "trolley-fading"
    options: FadingOptions

    @property
    def levels(self) -> int:
        return math.ceil(round(1.0 / self.options.step, 9))

    def level(self, k: int) -> float:
        return min(1.0, k * self.options.step)

    def _stage(self, k: int) -> Stage:
        w = self.level(k)
        if w >= 1.0:
            return Stage("without-trolley", {"trolley_mode": "absent"}, level=1.0)
        if k == 0:
            return Stage("with-trolley")
        return Stage(f"pull-{1 - w:.2f}", {"trolley_pull": 1.0 - w, "support_limit": self.options.support_limit * (1 - w)},
                     level=w)

    @property
    def stage(self) -> Stage:
        return self._stage(min(self.index, self.levels))

    def stages(self) -> tuple[Stage, ...]:
        return tuple(self._stage(k) for k in range(self.levels + 1))

    def _update(self, summary: StageSummary) -> None:
        if self.index < self.levels and self.success.update(summary):
            self.index += 1
