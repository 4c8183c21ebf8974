"""The options of the MuJoCo oracles: the rollout's, and the trolley's for a robot that has one.

Rules, each with its reason (measurements behind the numbers: ``benchmarks/results/rollout_options.md``):

* ``t_end = 9`` s: the paper's rollout.
* ``fall_fraction = 0.6``: fallen when the CoM is below 60 % of its initial height -- lower than a
  squat, higher than a body on the floor or hanging from a handle; relative, so any size of robot.
* ``settle_time = 0.5`` s: the gait goes on after ``t_end`` only to see whether the robot was
  falling then, so a lunge at ``t_end`` does not pass for walking; 0 turns the check off.
* ``ramp_time = 0.5`` s: targets blend from the initial posture into the CPG with a smoothstep, so
  no servo starts with a jump at full torque.
* ``servo_rate = 100`` Hz: servo targets held between updates, as serial-bus servos are commanded;
  ``None`` updates them every physics step.
* ``control_rate = 50`` Hz: how often hooks (the trolley) update their commands; every update is a
  synchronisation point of MuJoCo's batch threads. Falls are found at the physics step whatever it is.
* ``threads = 0``: all CPUs in the main process, 1 in a worker of the loop's pool; results are
  bit-identical for any thread count.
* ``timestep``: overrides the MJCF's (None: the model's own); ``max_block = 64`` candidates are
  stepped together at most (their targets are held in memory).

With a ``[trolley]`` (:class:`TrolleyRolloutOptions`): ``trolley_gain``, ``trolley_speed`` and
``trolley_max_speed`` of the one-way controller (:mod:`devlearn.oracles.trolley`);
``grip_strength`` (N on one hand; default ``inf``: a force limit depends on the robot, set it for
yours) and ``support_limit`` (fraction of the weight the handle may bear, smoothed over 0.5 s;
default 0.15): the hands let go beyond either, because the trolley guides, it does not carry.
Taking the trolley away, so that a gait can be learnt to walk alone (:mod:`devlearn.oracles.trolley_hooks`): ``trolley_mode``
``"hold"`` (default) or ``"absent"`` (the robot walks alone: grips off, wheels parked);
``withdraw`` ``"none"`` (default), ``"release"`` (both hands let go) or ``"unpowered"`` (the hands
hold, the wheel motor gives no force), at the first of ``withdraw_time`` (s) and
``withdraw_distance`` (m the CoM has moved forward), one of which must be finite; and
``trolley_pull`` in [0, 1] (default 1) scaling Vtarget, the trolley's lead, to reduce the pull
continuously (0: the trolley follows, never leads). The defaults leave every rollout as it was, bit
for bit. Acroban's own defaults are :class:`AcrobanOptions`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

from .trolley import TrolleyParams

if TYPE_CHECKING:
    from .trolley_hooks import GripParams, WithdrawParams

_TROLLEY = TrolleyParams()


def _positive(name: str, value: float, hint: str = "") -> None:
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be finite and > 0{hint}, got {value}")


@dataclass(frozen=True)
class RolloutOptions:
    """Options of every MuJoCo oracle (see the module docstring)."""

    t_end: float = 9.0
    fall_fraction: float = 0.6
    settle_time: float = 0.5
    ramp_time: float = 0.5
    curve: Literal["bezier", "spline"] = "bezier"
    control_rate: float = 50.0
    servo_rate: float | None = 100.0
    threads: int = 0
    timestep: float | None = None
    max_block: int = 64

    def __post_init__(self) -> None:
        _positive("t_end", self.t_end)
        if not (0.0 < self.fall_fraction < 1.0):
            raise ValueError(f"fall_fraction must lie in (0, 1), got {self.fall_fraction}")
        if not (math.isfinite(self.settle_time) and self.settle_time >= 0):
            raise ValueError(f"settle_time must be finite and >= 0, got {self.settle_time}")
        if not (math.isfinite(self.ramp_time) and self.ramp_time >= 0):
            raise ValueError(f"ramp_time must be finite and >= 0, got {self.ramp_time}")
        _positive("control_rate", self.control_rate)
        if self.servo_rate is not None:
            _positive("servo_rate", self.servo_rate, " (None: every physics step)")
        if self.threads < 0:
            raise ValueError(f"threads must be >= 0 (0: all CPUs), got {self.threads}")
        if self.timestep is not None:
            _positive("timestep", self.timestep)
        if self.max_block < 1:
            raise ValueError(f"max_block must be >= 1, got {self.max_block}")

    def control_steps(self, timestep: float) -> int:
        """Physics steps between two updates of the hooks' commands (at least 1)."""
        return max(1, int(round(1.0 / (self.control_rate * timestep))))


@dataclass(frozen=True)
class TrolleyRolloutOptions(RolloutOptions):
    """The rollout's options plus the trolley's, for a robot whose table has a ``[trolley]``."""

    trolley_gain: float = _TROLLEY.gain
    trolley_speed: float = _TROLLEY.speed
    trolley_max_speed: float = _TROLLEY.max_speed
    grip_strength: float = float("inf")
    support_limit: float = 0.15
    trolley_mode: Literal["hold", "absent"] = "hold"
    withdraw: Literal["none", "release", "unpowered"] = "none"
    withdraw_time: float = float("inf")
    withdraw_distance: float = float("inf")
    trolley_pull: float = 1.0

    def __post_init__(self) -> None:
        super().__post_init__()
        self.trolley_params()  # each hook checks its own options
        self.grip_params()
        self.withdraw_params()

    def trolley_params(self) -> TrolleyParams:
        """The options of the trolley's drive hook."""
        return TrolleyParams(self.trolley_gain, self.trolley_speed, self.control_rate, self.trolley_max_speed,
                             self.trolley_pull)

    def grip_params(self) -> GripParams:
        """The options of the grips' release hook."""
        from .trolley_hooks import GripParams  # with the hooks, which need mujoco

        return GripParams(self.grip_strength, self.support_limit)

    def withdraw_params(self) -> WithdrawParams:
        """The options of the withdrawal hook."""
        from .trolley_hooks import WithdrawParams

        return WithdrawParams(self.trolley_mode, self.withdraw, self.withdraw_time, self.withdraw_distance)


@dataclass(frozen=True)
class AcrobanOptions(TrolleyRolloutOptions):
    """Acroban's: its trolley calibration, a hand lets go beyond 15 N (see the results file), and
    the release order of its joint table (``"paper"``, ``"eleven-groups"`` or ``"tip-first"``, the
    paper's order reversed: the control that separates the order of release from the clock)."""

    grip_strength: float = 15.0
    release_order: Literal["paper", "eleven-groups", "tip-first"] = "paper"


@dataclass(frozen=True)
class MjcfOptions(RolloutOptions):
    """``joints``: the joint table (TOML) whose ``[model] mjcf`` names the MJCF file (required)."""

    joints: str = ""


@dataclass(frozen=True)
class MjcfTrolleyOptions(TrolleyRolloutOptions):
    """:class:`MjcfOptions` for a robot whose joint table has a ``[trolley]``."""

    joints: str = ""
