"""The trolley's options, composed into the oracle's of a robot whose joint table has a ``[trolley]``.

``trolley_gain``, ``trolley_speed`` and ``trolley_max_speed`` are the one-way controller's
(:mod:`~devlearn.attachments.trolley.controller`). ``grip_strength`` (N on one hand; default
``inf``: a force limit depends on the robot, set it for yours) and ``support_limit`` (fraction of
the weight the handle may bear, smoothed over 0.5 s; default 0.15): the hands let go beyond
either, because the trolley guides, it does not carry. Taking the trolley away, so that a gait can
be learnt to walk alone (:mod:`~devlearn.attachments.trolley.hooks`): ``trolley_mode`` ``"hold"``
(default) or ``"absent"`` (the robot walks alone: grips off, wheels parked); ``withdraw``
``"none"`` (default), ``"release"`` (both hands let go) or ``"unpowered"`` (the hands hold, the
wheel motor gives no force), at the first of ``withdraw_time`` (s) and ``withdraw_distance`` (m
the CoM has moved forward), one of which must be finite; and ``trolley_pull`` in [0, 1] (default
1) scaling Vtarget, the trolley's lead, to reduce the pull continuously (0: the trolley follows,
never leads). The defaults leave every rollout as it was, bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Literal

from ...options import Range
from .controller import TrolleyParams
from .hooks import GripParams, WithdrawParams

_TROLLEY = TrolleyParams()


@dataclass(frozen=True)
class TrolleyOptions:
    """The trolley's options (see the module docstring); each hook's parameters check their own."""

    trolley_gain: Annotated[float, Range(ge=0)] = _TROLLEY.gain
    trolley_speed: Annotated[float, Range(note="m/s")] = _TROLLEY.speed
    trolley_max_speed: Annotated[float, Range(gt=0, note="m/s")] = _TROLLEY.max_speed
    grip_strength: Annotated[float, Range(gt=0, finite=False, note="N on one hand; inf: the hands never let go")] = float("inf")
    support_limit: Annotated[float, Range(gt=0, finite=False, note="inf: never let go")] = 0.15
    trolley_mode: Literal["hold", "absent"] = "hold"
    withdraw: Literal["none", "release", "unpowered"] = "none"
    withdraw_time: Annotated[float, Range(ge=0, finite=False, note="s; inf: never")] = float("inf")
    withdraw_distance: Annotated[float, Range(ge=0, finite=False, note="m; inf: never")] = float("inf")
    trolley_pull: Annotated[float, Range(ge=0, le=1, note="1: the full lead, 0: follow only")] = 1.0

    def __post_init__(self) -> None:
        self.trolley_params(_TROLLEY.rate)
        self.grip_params()
        self.withdraw_params()

    def trolley_params(self, rate: float) -> TrolleyParams:
        """The drive hook's parameters, commanded at ``rate`` (Hz, the rollout's ``control_rate``)."""
        return TrolleyParams(self.trolley_gain, self.trolley_speed, rate, self.trolley_max_speed, self.trolley_pull)

    def grip_params(self) -> GripParams:
        """The grips' release hook's parameters."""
        return GripParams(self.grip_strength, self.support_limit)

    def withdraw_params(self) -> WithdrawParams:
        """The withdrawal hook's parameters."""
        return WithdrawParams(self.trolley_mode, self.withdraw, self.withdraw_time, self.withdraw_distance)
