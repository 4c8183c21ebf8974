"""The guiding trolley as stepping hooks: its wheel drive, the grips that let go, and its withdrawal.

They exist only for a robot whose joint table has a ``[trolley]`` section. :class:`TrolleyRig` is
what compiling such a robot finds (actuator, sensor addresses, the equalities holding each hand);
:meth:`TrolleyRig.hooks` makes the three per-block hooks, in this order:

* :class:`TrolleyDrive` writes the wheel command of :class:`~devlearn.attachments.trolley.controller.TrolleyController`
  (the paper's one-way P-controller) before every chunk;
* :class:`GripRelease` switches a hand's equalities off, for good, when the hand is pulled or pushed
  harder than ``grip_strength``, or when the handle has borne more than ``support_limit`` of the
  robot's weight on average over ``support_tau``: the trolley guides the robot, it does not carry
  it. It reports ``hand_force`` (N, mean over time of the sum of the hands' force norms),
  ``grip_released`` (s, NaN when no hand let go) and ``hand_support`` (mean upward force of the
  handle on the hands, as a fraction of the robot's weight).

* :class:`TrolleyWithdrawal` takes the trolley away (:class:`WithdrawParams`), so that a gait
  learnt with the trolley can be made to walk alone. ``mode="absent"``: the robot walks alone from
  step 0, the grips' equalities off and the wheels parked (command 0); this is the robot without a
  trolley as long as the model has no contact pair between robot and trolley (Acroban's has none),
  because nothing else couples the two kinematic trees. ``withdraw`` takes the trolley away during
  the scored steps, at the first control update at which ``withdraw_time`` has passed or the CoM
  has moved ``withdraw_distance`` forward: ``"release"`` lets both hands go for good;
  ``"unpowered"`` keeps the hands on the handle and sets the drive's gain and bias to 0 for that
  simulation (per-simulation values through ``Batch.expand``), so the velocity servo gives exactly
  0 N, its implicit damping included -- writing ``ctrl = v`` instead would still drag the trolley.
  It reports ``trolley_free_at`` (s from which no hand holds the handle or the drive is off; 0
  when absent, NaN when guided to the end of the scored rollout or the fall) and
  ``free_distance`` (m of forward CoM displacement from ``trolley_free_at`` to where the fitness
  is read; the fitness when absent, 0 when never free, NaN when the rollout diverged).

How much of a walk is the trolley's (``TOW_METRICS``; ``hand_support`` is vertical and does not
measure a tow). The fitness (the CoM's forward displacement) and both distances below are read at
the same sensor record, the one the walk task reads the fitness from
(:class:`~devlearn.tasks.base.ScoredRecord`): ``t_end`` when the robot stays up, the fall's record
when it fell (which may lie in the settle time); ``t`` is that record's time (a fallen record's
``sim_time`` is one physics step later: it counts the step that fell). NaN when the rollout diverged
or the task's monitor does not say where it reads.

* ``trolley_travel`` (m): the front wheel point W's forward (x) displacement from t = 0 to ``t``,
  the trolley's own travel whether or not a hand still holds it. Why: a tow moves the trolley as
  far as the robot; a guide stops ``Vtarget / k`` ahead of a robot that stands.
* ``beyond_lead`` (m): the fitness minus the lead ``pull * Vtarget * min(t, t_free)``, with the
  rollout's own ``TrolleyParams.pull`` and ``.speed`` and ``t_free`` the time from which no hand
  holds the handle or the drive is off (``trolley_free_at``; 0 when absent, so the lead is 0 and
  ``beyond_lead`` is the fitness). Why: the trolley leads 0.36 m in 9 s, the size of the learned
  distances; a robot towed at the lead's speed scores about 0, one that stands about minus the
  lead, and once the trolley lets the robot go (withdrawn, hands released, or unpowered) it leads
  no further, so what the robot walks from then is its own.
* ``hand_pull`` (N, with grips): the mean over the scored steps (those of ``hand_support``) of the
  handle's forward force on the hands, summed over the grips; positive when the trolley pulls the
  robot forward, negative when the robot pushes or holds it back. It is the x of each grip's force
  sensor, whose frame is the grip site's: the trolley's forward axis, which turns with the
  trolley's free yaw (0.17 rad at most for the example gait; its mean differs from the world x by
  0.004 N there, under 1 %). Why a mean force and not the impulse: it compares across rollouts of any length
  (a fall shortens the impulse, not the pull) and sits beside ``hand_force`` and ``hand_support``,
  also means; the impulse is ``hand_pull`` times the scored time.

With ``mode="absent"`` the hands never hold: ``hand_force``, ``hand_support`` and ``hand_pull``
are 0, ``grip_released`` 0 and ``trolley_travel`` about 0 (the wheels are parked). A released
hand's force sensor in the other modes still reads the grip body's own weight, and their metrics
keep counting it, so that records stay comparable across versions.
Why these are exact, measured: ``benchmarks/results/trolley_stage.md``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np

from ...oracles.hooks import Hook, Window
from ...tasks.base import ScoredPosition, ScoredRecord
from .controller import TrolleyController, TrolleyParams

_NEVER = np.iinfo(np.int64).max  # free step of a robot guided to the end
_DRIVE_PRM = ("actuator_gainprm", "actuator_biasprm")


@dataclass(frozen=True)
class GripParams:
    """When the hands let go of the handle (see the module docstring); ``inf`` turns a rule off."""

    strength: float = float("inf")  # N on one hand
    support_limit: float = float("inf")  # fraction of the weight the handle may bear, smoothed
    support_tau: float = 0.5  # s, time constant of that smoothing

    def __post_init__(self) -> None:  # strength and support_limit are options, with their ranges
        if not (math.isfinite(self.support_tau) and self.support_tau > 0):
            raise ValueError(f"support_tau must be finite and > 0, got {self.support_tau}")


@dataclass(frozen=True)
class WithdrawParams:
    """Whether the trolley is there, and when and how it is taken away (see the module docstring)."""

    mode: Literal["hold", "absent"] = "hold"
    withdraw: Literal["none", "release", "unpowered"] = "none"
    time: float = float("inf")  # s into the rollout
    distance: float = float("inf")  # m the whole-body CoM has moved forward

    def __post_init__(self) -> None:  # time and distance are options, with their ranges
        timed = math.isfinite(self.time) or math.isfinite(self.distance)
        if self.mode == "absent" and self.withdraw != "none":
            raise ValueError(f"withdraw={self.withdraw!r} needs trolley_mode='hold': an absent trolley "
                             "cannot be withdrawn")
        if self.withdraw != "none" and not timed:
            raise ValueError(f"withdraw={self.withdraw!r} needs a finite withdraw_time or withdraw_distance")
        if self.withdraw == "none" and timed:
            raise ValueError("withdraw_time and withdraw_distance need withdraw='release' or 'unpowered'")

    def time_step(self, dt: float) -> int | float:
        """The first physics step at or after ``time`` (inf: never)."""
        return math.ceil(self.time / dt - 1e-9) if math.isfinite(self.time) else math.inf


GRIP_METRICS = ("hand_force", "grip_released", "hand_support", "hand_pull")  # GripRelease.metrics, with grips
WITHDRAWAL_METRICS = ("trolley_free_at", "free_distance", "trolley_travel", "beyond_lead")  # TrolleyWithdrawal's
TOW_METRICS = ("trolley_travel", "beyond_lead", "hand_pull")  # how much of a walk is the trolley's (the docstring)


@dataclass(frozen=True)
class TrolleyRig:
    """The trolley of a compiled model: its parts and the parameters of its hooks."""

    name: ClassVar[str] = "trolley"

    actuator: int  # velocity actuator of the wheels
    front: int  # sensordata address of the front wheel point W (framepos, 3)
    follow: int  # sensordata address of the CoM of the body the trolley follows (framepos, 3)
    grips: tuple[int, ...]  # sensordata address of each grip's force sensor (3 each)
    grip_equalities: tuple[tuple[int, ...], ...]  # per grip, the equalities holding a hand to it
    drive: TrolleyParams
    release: GripParams
    robot_weight: float  # N
    last_step: int  # the grips act on the scored steps only (before t_end)
    com: int  # sensordata address of the robot's whole-body CoM (subtreecom, 3)
    timestep: float  # s
    withdrawal: WithdrawParams
    drive_prm: tuple[tuple[float, ...], tuple[float, ...]]  # the drive's gainprm and biasprm

    def observation_bounds(self, extent: float, t_end: float) -> tuple[np.ndarray, np.ndarray]:
        """(low, high) of the trolley's part of a Gymnasium observation (:mod:`.observation`)."""
        from .observation import observation_bounds

        return observation_bounds(self, extent, t_end)

    def observe(self, hooks: Sequence[Hook], sensors: np.ndarray, ctrl: np.ndarray) -> np.ndarray:
        """The trolley's part of a Gymnasium observation (:mod:`.observation`)."""
        from .observation import observe

        return observe(self, hooks, sensors, ctrl)

    def info(self, hooks: Sequence[Hook]) -> dict[str, float | None]:
        """The trolley's part of a Gymnasium step's info: ``grip_released``, the first time a hand
        let go (None while every hand holds: not NaN, so equal infos compare equal)."""
        from .observation import released_at

        released = released_at(hooks)
        return {"grip_released": float(np.nanmin(released)) if np.isfinite(released).any() else None}

    @property
    def metric_names(self) -> tuple[str, ...]:
        """The metrics the hooks add to every record: the grips' when there are grips, the withdrawal's."""
        return (GRIP_METRICS if self.grips else ()) + WITHDRAWAL_METRICS

    def hooks(self, n: int, monitor: Hook | None = None) -> tuple[TrolleyDrive, GripRelease, TrolleyWithdrawal]:
        """The block's hooks, in their order. ``monitor``, the task's, gives ``free_distance`` its end
        point when it is a :class:`~devlearn.tasks.base.ScoredPosition` (the walk task's: the CoM
        the fitness is read at); without it ``free_distance`` is NaN."""
        grips = GripRelease(self, n)
        return TrolleyDrive(self), grips, TrolleyWithdrawal(self, n, grips, monitor)


class TrolleyDrive(Hook):
    """Drives the wheels: ``clip(k (d0 - d) + Vtarget)`` from the latest sensors, every chunk."""

    def __init__(self, rig: TrolleyRig):
        self.rig = rig
        self.controller = TrolleyController(rig.drive)

    def start(self, sensors: np.ndarray, bound: dict[str, np.ndarray]) -> None:
        self.controller.reset(sensors[:, self.rig.front], sensors[:, self.rig.follow])

    def control(self, rows: np.ndarray, ctrl: np.ndarray, sensors: np.ndarray) -> None:
        r = self.rig
        if r.withdrawal.mode == "absent":  # parked
            ctrl[:, :, r.actuator] = 0.0
            return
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
        self.pull = np.zeros(n)  # sum over scored steps of the hands' forward force (grip frame x)
        self.eq_active: np.ndarray | None = None

    def start(self, sensors: np.ndarray, bound: dict[str, np.ndarray]) -> None:
        self.eq_active = bound.get("eq_active")
        if self.rig.withdrawal.mode == "absent":  # the hands never hold
            self.let_go(np.arange(len(self.released_at)), 0.0)

    def let_go(self, sims: np.ndarray, t: float, hands: range | tuple[int, ...] | None = None) -> None:
        """Hands ``hands`` (all when None) of simulations ``sims`` let go at ``t``, for good; a hand
        already free keeps its time."""
        for g in range(len(self.rig.grips)) if hands is None else hands:
            new = sims[np.isnan(self.released_at[sims, g])]
            self.released_at[new, g] = t
            if self.eq_active is not None and g < len(self.rig.grip_equalities):
                for e in self.rig.grip_equalities[g]:
                    self.eq_active[new, e] = 0.0

    def window(self, w: Window) -> None:
        r, rec, rows = self.rig, w.sensors, w.rows
        if r.withdrawal.mode == "absent":
            return
        valid = w.valid & ((w.s0 + np.arange(w.k))[None, :] < r.last_step)
        wt = valid.astype(float)
        forces = [np.linalg.norm(rec[:, :, a:a + 3], axis=2) for a in r.grips]  # (n, k) per hand
        for a, force in zip(r.grips, forces):
            self.force[rows] += (wt * force).sum(axis=1)
            self.up[rows] += (wt * rec[:, :, a + 2]).sum(axis=1)
            self.pull[rows] += (wt * rec[:, :, a]).sum(axis=1)
        if self.eq_active is None or not r.grip_equalities:
            return
        up = sum(rec[:, :, a + 2] for a in r.grips) / r.robot_weight  # (n, k)
        mean_up = (wt * up).sum(axis=1) / np.maximum(wt.sum(axis=1), 1.0)
        alpha = 1.0 - np.exp(-w.k * w.dt / r.release.support_tau)
        self.support[rows] += alpha * (mean_up - self.support[rows])
        carried = self.support[rows] > r.release.support_limit
        t = (w.s0 + w.k) * w.dt
        for g, force in enumerate(forces):
            over = (np.any((force > r.release.strength) & valid, axis=1) | carried) & np.isnan(self.released_at[rows, g])
            if over.any():
                self.let_go(rows[over], t, (g,))

    def metrics(self, scored_steps: np.ndarray) -> dict[str, np.ndarray]:
        if not self.rig.grips:
            return {}
        return {
            "hand_force": self.force / scored_steps,
            "grip_released": np.fmin.reduce(self.released_at, axis=1),
            "hand_support": self.up / scored_steps / self.rig.robot_weight,
            "hand_pull": self.pull / scored_steps,
        }


class TrolleyWithdrawal(Hook):
    """Takes the trolley away at a time or a distance (see the module docstring) and reports when
    the robot was last guided and how far it walked alone from then."""

    def __init__(self, rig: TrolleyRig, n: int, grips: GripRelease, monitor: Hook | None = None):
        self.rig, self.grips, self.monitor = rig, grips, monitor
        p = rig.withdrawal
        self.expands = _DRIVE_PRM if p.withdraw == "unpowered" else ()
        self.due_step = p.time_step(rig.timestep)
        self.step = 0  # physics steps before the next chunk (the same for every running simulation)
        self.withdrawn = np.zeros(n, dtype=bool)
        self.free_step = np.full(n, _NEVER, dtype=np.int64)  # first step not guided
        self.x0 = np.zeros(n)
        self.x_free = np.full(n, np.nan)  # CoM x at that step
        self.front0 = np.zeros(n)  # x of the front wheel point W at t = 0
        self.prm: tuple[np.ndarray, ...] = ()

    def start(self, sensors: np.ndarray, bound: dict[str, np.ndarray]) -> None:
        self.x0 = sensors[:, self.rig.com].copy()
        self.front0 = sensors[:, self.rig.front].copy()
        if self.expands:
            self.prm = tuple(bound[name] for name in self.expands)
            for field, value in zip(self.prm, self.rig.drive_prm):
                field[:, self.rig.actuator] = value  # powered until withdrawn
        if self.rig.withdrawal.mode == "absent":
            self.free_step[:] = 0
            self.x_free = self.x0.copy()

    def control(self, rows: np.ndarray, ctrl: np.ndarray, sensors: np.ndarray) -> None:
        s = self.step
        self.step += ctrl.shape[1]
        r, p = self.rig, self.rig.withdrawal
        if p.withdraw == "none" or s >= r.last_step:
            return
        x = sensors[:, r.com]
        due = ~self.withdrawn[rows] & ((s >= self.due_step) | (x - self.x0[rows] >= p.distance))
        if not due.any():
            return
        sims = rows[due]
        self.withdrawn[sims] = True
        if p.withdraw == "release":
            self.grips.let_go(sims, s * r.timestep)
        else:
            for field in self.prm:
                field[sims, r.actuator] = 0.0  # kv (ctrl - v) with kv = 0: no force, no implicit damping
        self._free(rows[due], s, x[due])

    def window(self, w: Window) -> None:
        if not self.rig.grips:
            return
        held = np.isnan(self.grips.released_at[w.rows]).any(axis=1)
        new = ~held & (self.free_step[w.rows] == _NEVER)  # both hands let go in this window
        self._free(w.rows[new], w.s0 + w.k, w.sensors[new, -1, self.rig.com])

    def _free(self, sims: np.ndarray, step: int, x: np.ndarray) -> None:
        new = self.free_step[sims] == _NEVER
        self.free_step[sims[new]] = step
        self.x_free[sims[new]] = x[new]

    def metrics(self, scored_steps: np.ndarray) -> dict[str, np.ndarray]:
        free = self.free_step < scored_steps  # a step of the scored rollout was not guided
        scored = self.monitor.scored_position if isinstance(self.monitor, ScoredPosition) else None
        end = scored[:, 0] if scored is not None else np.full(len(free), np.nan)
        return {
            "trolley_free_at": np.where(free, self.free_step * self.rig.timestep, np.nan),
            "free_distance": np.where(free, end - self.x_free, 0.0),
            **self.tow(end),
        }

    def tow(self, end: np.ndarray) -> dict[str, np.ndarray]:
        """``trolley_travel`` and ``beyond_lead`` (the module docstring), ``end`` the CoM x the
        fitness is read at; NaN without a monitor that says when (:class:`~devlearn.tasks.base.ScoredRecord`)."""
        r = self.rig
        if not isinstance(self.monitor, ScoredRecord):
            return {"trolley_travel": np.full(len(end), np.nan), "beyond_lead": np.full(len(end), np.nan)}
        t = self.monitor.scored_time
        towed = np.minimum(t, self.free_step * r.timestep)  # the lead stops when the trolley lets the robot go
        return {
            "trolley_travel": self.monitor.scored_sensors[:, r.front] - self.front0,
            "beyond_lead": (end - self.x0) - r.drive.pull * r.drive.speed * towed,
        }
