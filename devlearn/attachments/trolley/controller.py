"""The motorised trolley's one-way controller (paper IV-A3), run from the rollout loop.

The paper's baby walker is driven so that its velocity follows

    Vel(t) = k * [d(t0) - d(t)] + Vtarget

with ``d(t)`` the x-distance between the front wheel point W and the centre of mass of the robot's
pelvis. When the robot keeps up, the trolley rolls at ``Vtarget`` ("pulling slightly the robot in
the right direction"); when the gait lags behind, ``d`` grows and the command drops to zero or below
("the proportional control reduce the speed until zero or even go back"). A standing robot ends up
with the trolley ``Vtarget / k`` ahead of its start, at rest.

Why not MJCF: a fixed tendon cannot span free joints, a spatial tendon measures 3-D distance, and
every actuator or tendon that measured ``d`` would also push back on the pelvis. The feedback must
be one-way, so the rollout loop reads ``d`` from sensors and writes the wheel command (the ``ctrl``
of a velocity actuator of the trolley) for every simulation of a batch at once, with numpy.

Choices, all options of the oracle:

* ``gain`` k = 2 /s and ``speed`` Vtarget = 0.04 m/s. The paper gives neither. Vtarget is a little
  above the best gait it reports (0.30 m in 9 s, 0.033 m/s), so a good gait is guided, never
  waited for; k sets the standing lead Vtarget/k = 2 cm, small against the 4 cm of slack of the
  passive arms, so the trolley does not drag a robot that stands still.
* ``rate`` = 50 Hz: the command is held between updates (a wheel motor's control loop); 50 Hz at
  the 4 ms timestep is every 5 physics steps, cheap and fast against the trolley's dynamics (its
  time constant 1/k = 0.5 s); the oracle's ``control_rate`` sets it.
* ``max_speed`` = 0.2 m/s: a clip of the command, so a robot that falls backwards does not make the
  trolley race away (the velocity actuator's own ctrlrange and force limit apply after it).
* ``pull`` = 1 (in [0, 1]): scales Vtarget, the trolley's lead, so the pull can be reduced step by
  step (a developmental withdrawal); 0 leaves ``k (d0 - d)``: the trolley follows the pelvis and
  never leads. Only Vtarget is scaled, not the whole command: the follower term is what keeps the
  handle where the passive arms reach it. ``pull * speed`` is ``speed`` exactly at 1, so the
  default command is unchanged to the bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...errors import ConfigError


@dataclass(frozen=True)
class TrolleyParams:
    """The controller's constants (see the module docstring)."""

    gain: float = 2.0
    speed: float = 0.04
    rate: float = 50.0
    max_speed: float = 0.2
    pull: float = 1.0

    def __post_init__(self) -> None:  # the others are options, with their ranges (TrolleyOptions)
        if not (math.isfinite(self.rate) and self.rate > 0):
            raise ConfigError("trolley rate", f"must be finite and > 0, got {self.rate!r}")


class TrolleyController:
    """Vectorised controller for a batch: ``command(front_x, follow_x)`` -> wheel velocities.

    ``reset(front_x, follow_x)`` records ``d(t0)`` per simulation; ``command`` then returns
    ``clip(k (d0 - d) + pull * Vtarget, -max_speed, max_speed)`` for the same simulations (rows).
    """

    def __init__(self, params: TrolleyParams):
        self.params = params
        self.d0: np.ndarray | None = None

    @staticmethod
    def distance(front_x: np.ndarray, follow_x: np.ndarray) -> np.ndarray:
        """d(t) = x(W) - x(pelvis CoM), the paper's ||T(t) CoG(t)||_x (trolley ahead: d > 0)."""
        return np.asarray(front_x, dtype=float) - np.asarray(follow_x, dtype=float)

    def reset(self, front_x: np.ndarray, follow_x: np.ndarray) -> None:
        self.d0 = self.distance(front_x, follow_x).copy()

    def command(self, front_x: np.ndarray, follow_x: np.ndarray, rows: np.ndarray | None = None) -> np.ndarray:
        """Wheel velocity command (m/s) for the simulations ``rows`` (all when None)."""
        if self.d0 is None:
            raise RuntimeError("TrolleyController.command called before reset")
        d0 = self.d0 if rows is None else self.d0[rows]
        p = self.params
        v = p.gain * (d0 - self.distance(front_x, follow_x)) + p.pull * p.speed
        return np.clip(v, -p.max_speed, p.max_speed)
