"""The guiding trolley as stepping hooks: its wheel drive and the grips that let go.

Both exist only for a robot whose joint table has a ``[trolley]`` section. :class:`TrolleyRig` is
what compiling such a robot finds (actuator, sensor addresses, the equalities holding each hand);
:meth:`TrolleyRig.hooks` makes the two per-block hooks:

* :class:`TrolleyDrive` writes the wheel command of :class:`~devlearn.oracles.trolley.TrolleyController`
  (the paper's one-way P-controller) before every chunk;
* :class:`GripRelease` switches a hand's equalities off, for good, when the hand is pulled or pushed
  harder than ``grip_strength``, or when the handle has borne more than ``support_limit`` of the
  robot's weight on average over ``support_tau``: the trolley guides the robot, it does not carry
  it. It reports ``hand_force`` (N, mean over time of the sum of the hands' force norms),
  ``grip_released`` (s, NaN when no hand let go) and ``hand_support`` (mean upward force of the
  handle on the hands, as a fraction of the robot's weight).

A later hook (withdrawing the trolley, say) is one more :class:`~devlearn.oracles.stepping.Hook`
that writes the same actuator or switches the same equalities.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .stepping import Hook, Window
from .trolley import TrolleyController, TrolleyParams


@dataclass(frozen=True)
class GripParams:
    """When the hands let go of the handle (see the module docstring); ``inf`` turns a rule off."""

    strength: float = float("inf")  # N on one hand
    support_limit: float = float("inf")  # fraction of the weight the handle may bear, smoothed
    support_tau: float = 0.5  # s, time constant of that smoothing

    def __post_init__(self) -> None:
        if not self.strength > 0:
            raise ValueError(f"grip_strength must be > 0 (inf: the hands never let go), got {self.strength}")
        if not self.support_limit > 0:
            raise ValueError(f"support_limit must be > 0 (inf: never let go), got {self.support_limit}")
        if not (math.isfinite(self.support_tau) and self.support_tau > 0):
            raise ValueError(f"support_tau must be finite and > 0, got {self.support_tau}")


@dataclass(frozen=True)
class TrolleyRig:
    """The trolley of a compiled model: its parts and the parameters of its two hooks."""

    actuator: int  # velocity actuator of the wheels
    front: int  # sensordata address of the front wheel point W (framepos, 3)
    follow: int  # sensordata address of the CoM of the body the trolley follows (framepos, 3)
    grips: tuple[int, ...]  # sensordata address of each grip's force sensor (3 each)
    grip_equalities: tuple[tuple[int, ...], ...]  # per grip, the equalities holding a hand to it
    drive: TrolleyParams
    release: GripParams
    robot_weight: float  # N
    last_step: int  # the grips act on the scored steps only (before t_end)

    def hooks(self, n: int) -> tuple[TrolleyDrive, GripRelease]:
        return TrolleyDrive(self), GripRelease(self, n)


class TrolleyDrive(Hook):
    """Drives the wheels: ``clip(k (d0 - d) + Vtarget)`` from the latest sensors, every chunk."""

    def __init__(self, rig: TrolleyRig):
        self.rig = rig
        self.controller = TrolleyController(rig.drive)

    def start(self, sensors: np.ndarray, bound: dict[str, np.ndarray]) -> None:
        self.controller.reset(sensors[:, self.rig.front], sensors[:, self.rig.follow])

    def control(self, rows: np.ndarray, ctrl: np.ndarray, sensors: np.ndarray) -> None:
        r = self.rig
        ctrl[:, :, r.actuator] = self.controller.command(sensors[:, r.front], sensors[:, r.follow], rows)[:, None]


class GripRelease(Hook):
    """Lets go of the handle when a hand is overloaded or the handle carries the robot."""

    def __init__(self, rig: TrolleyRig, n: int):
        self.rig = rig
        self.binds = ("eq_active",) if rig.grip_equalities else ()
        self.released_at = np.full((n, len(rig.grips)), np.nan)  # time each hand let go
        self.support = np.zeros(n)  # smoothed upward force of the handle, fraction of the weight
        self.force = np.zeros(n)  # sum over scored steps of the hands' force norms
        self.up = np.zeros(n)  # sum over scored steps of the hands' upward force
        self.eq_active: np.ndarray | None = None

    def start(self, sensors: np.ndarray, bound: dict[str, np.ndarray]) -> None:
        self.eq_active = bound.get("eq_active")

    def window(self, w: Window) -> None:
        r, rec, rows = self.rig, w.sensors, w.rows
        valid = w.valid & ((w.s0 + np.arange(w.k))[None, :] < r.last_step)
        wt = valid.astype(float)
        for a in r.grips:
            fg = rec[:, :, a:a + 3]
            self.force[rows] += (wt * np.linalg.norm(fg, axis=2)).sum(axis=1)
            self.up[rows] += (wt * fg[:, :, 2]).sum(axis=1)
        if self.eq_active is None or not r.grip_equalities:
            return
        up = sum(rec[:, :, a + 2] for a in r.grips) / r.robot_weight  # (n, k)
        mean_up = (wt * up).sum(axis=1) / np.maximum(wt.sum(axis=1), 1.0)
        alpha = 1.0 - np.exp(-w.k * w.dt / r.release.support_tau)
        self.support[rows] += alpha * (mean_up - self.support[rows])
        carried = self.support[rows] > r.release.support_limit
        t = (w.s0 + w.k) * w.dt
        for g, a in enumerate(r.grips):
            force = np.linalg.norm(rec[:, :, a:a + 3], axis=2)
            over = (np.any((force > r.release.strength) & valid, axis=1) | carried) & np.isnan(self.released_at[rows, g])
            if over.any():
                sims = rows[over]
                self.released_at[sims, g] = t
                for e in r.grip_equalities[g]:
                    self.eq_active[sims, e] = 0.0

    def metrics(self, scored_steps: np.ndarray) -> dict[str, np.ndarray]:
        if not self.rig.grips:
            return {}
        return {
            "hand_force": self.force / scored_steps,
            "grip_released": np.fmin.reduce(self.released_at, axis=1),
            "hand_support": self.up / scored_steps / self.rig.robot_weight,
        }
