"""Scoring on the device: the walk's and the trolley's reductions inside the program, so that a
block returns a few numbers per world instead of every step's sensors.

The host's scoring (:mod:`.replay`) reads every step's sensors: 0.52 MB per Acroban rollout, 8.6 GB
for a block of 16,384, and 2-4 ms of host numpy per rollout. Here the program keeps, per world,
only what the hooks' records are made of -- the walk monitor's integrals (energy, the torso's
squared angular velocity, the head's position moments), its records at the fall and at ``t_end``,
the grips' force sums, the withdrawal's free step and position -- and the host puts them into the
robot's own hooks and asks them for their records (:func:`records`): the fitness, the statuses
and every metric's formula stay the CPU's code, the accumulation alone is ported.

The rules of the port, each the CPU hooks' (``devlearn/tasks/walk_forward.py``,
``devlearn/attachments/trolley/hooks.py``):

* a window's sums count only if no step of it diverged (the CPU's :attr:`Window.valid` drops a
  diverged row's whole window), so they are summed per window and committed at its end;
* the walk's integrals count the steps up to and with the fall, before ``t_end``; the grips' sums
  the same steps before the trolley's ``last_step``;
* the fall is the first step of a window whose CoM is below the fall height, recorded with its
  sensors; ``t_end``'s record is kept when the robot had not fallen before it;
* the robot is free of the trolley at the first chunk of its withdrawal (the CoM's x then), or at
  the end of the window in which its last hand let go (the CoM's x at that window's last step).

:func:`supported` says when a robot can be scored here: the walk task, with the trolley or no
attachment; any other task or hook is scored on the host from the full trace. The trace stays the
reference and a debug option (``mjx_scoring = "trace"``); ``tests/test_mjx_backend.py`` compares
the two on the same device runs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ...attachments.trolley.hooks import _NEVER, GripRelease, TrolleyDrive, TrolleyWithdrawal
from ...evaluation import Evaluation
from ...tasks.walk_forward import FELL, WalkForward, WalkMonitor
from ..hooks import DIVERGED, RAN_OUT, Stepped
from ..rollout import CompiledRobot

ACC = ("energy", "gyro2", "hy", "hz", "hy2", "hz2")  # the walk monitor's integrals, its acc keys
# the head's moments are summed on the device about its initial position: raw float32 sums of
# squares of 0.3 m lose its millimetre oscillation (a variance of 1e-8 m^2 under 0.1 m^2) entirely
_SHIFTED = ("hy", "hz", "hy2", "hz2")
GRIP_SUMS = ("force", "up", "pull")  # GripRelease's sums over scored steps
RAN, FELL_CODE, DIVERGED_CODE = 0, 1, 2  # a world's end, as the device writes it


def supported(robot: CompiledRobot) -> str | None:
    """None when the device can score ``robot`` (the walk, with the trolley or nothing), else why not."""
    if not isinstance(robot.task, WalkForward):
        return f"the task {type(robot.task).__name__} has no device scoring (the walk has)"
    other = [r.name for r in robot.rigs if r.name != "trolley"]
    if other:
        return f"the attachments {other} have no device scoring (the trolley has)"
    return None


@dataclass(frozen=True)
class DeviceScore:
    """What a block scored on the device returns, per world, on the host as numpy arrays."""

    sensors0: np.ndarray  # (n, nsd) at t = 0
    final: np.ndarray  # (n, nsd) of the final state, for the worlds that ran out
    end: np.ndarray  # (n,) RAN, FELL_CODE or DIVERGED_CODE
    steps: np.ndarray  # (n,) physics steps simulated and kept (the CPU's Stepped.steps)
    acc: np.ndarray  # (n, 7) the walk's integrals, ACC order (the head's about head0), and the steps counted
    head0: np.ndarray  # (n, 2) the head's initial lateral and vertical position
    at_fall: np.ndarray  # (n, nsd) the record of the fall (sensors0 when it did not fall)
    fall_step: np.ndarray  # (n,) its step
    at_end: np.ndarray  # (n, nsd) the record at t_end (NaN when fallen before it)
    grip_sums: np.ndarray  # (n, 3) GRIP_SUMS
    support: np.ndarray  # (n,) the grips' smoothed support
    released_step: np.ndarray  # (n, n_grips) step after which each hand let go (-1: never)
    free_step: np.ndarray  # (n,) first step not guided (-1: never)
    x_free: np.ndarray  # (n,) the CoM's x then
    withdrawn: np.ndarray  # (n,) the withdrawal happened

    def rows(self, n: int) -> DeviceScore:
        """The first ``n`` worlds (a padded block's own)."""
        return DeviceScore(**{f: getattr(self, f)[:n] for f in self.__dataclass_fields__})


class Reductions:
    """The device's side (jnp, traced in the world program of :mod:`.device`): a carry of its own
    and the updates the program calls at each step, window end and withdrawal."""

    def __init__(self, robot: CompiledRobot, dtype: Any):
        task = robot.task
        assert isinstance(task, WalkForward)
        self.pr, self.end_step = task.probes, task.end_step
        self.dt = float(robot.model.opt.timestep)
        self.dtype = dtype
        self.n_steps = robot.n_steps

    def init(self, s_init: Any) -> dict:
        import jax.numpy as jnp

        z = jnp.zeros((), self.dtype)
        n_acc = len(ACC) + 1  # and the steps counted
        return {"acc": jnp.zeros(n_acc, self.dtype), "w_acc": jnp.zeros(n_acc, self.dtype),
                "head0": (s_init[self.pr.head_pos + 1:self.pr.head_pos + 3] if self.pr.head_pos is not None
                          else jnp.zeros(2, self.dtype)),
                "grip": jnp.zeros(len(GRIP_SUMS), self.dtype), "w_grip": jnp.zeros(len(GRIP_SUMS), self.dtype),
                "at_fall": s_init, "fall_step": jnp.array(0), "w_fall": s_init, "w_fall_step": jnp.array(-1),
                "at_end": jnp.full_like(s_init, jnp.nan), "w_end": jnp.full_like(s_init, jnp.nan),
                "w_end_set": jnp.array(False), "end": jnp.array(RAN), "steps": jnp.array(self.n_steps),
                "free_step": jnp.array(-1), "x_free": z + jnp.nan}

    def step(self, sc: dict, s: Any, sens: Any, valid: Any, first_below: Any, up_at_end: Any,
             grips: tuple[int, ...], grip_scored: Any) -> dict:
        """One physics step: ``valid`` the steps the walk counts (up to and with the fall),
        ``first_below`` the window's first step below the fall height, ``up_at_end`` this step is
        ``t_end``'s and the robot had not fallen before it, ``grip_scored`` the steps the grips count."""
        import jax.numpy as jnp

        pr = self.pr
        m = valid & (s < self.end_step)
        f = sens[pr.servo_force:pr.servo_force + pr.n_servos]
        v = sens[pr.servo_velocity:pr.servo_velocity + pr.n_servos]
        parts = [jnp.sum(jnp.abs(f * v)) * self.dt]
        if pr.torso_gyro is not None:
            g = sens[pr.torso_gyro:pr.torso_gyro + 3]
            parts.append(jnp.sum(g * g))
        else:
            parts.append(jnp.zeros((), self.dtype))
        if pr.head_pos is not None:
            hy, hz = sens[pr.head_pos + 1] - sc["head0"][0], sens[pr.head_pos + 2] - sc["head0"][1]
            parts += [hy, hz, hy * hy, hz * hz]
        else:
            parts += [jnp.zeros((), self.dtype)] * 4
        parts.append(jnp.ones((), self.dtype))
        sc = dict(sc, w_acc=sc["w_acc"] + jnp.where(m, jnp.stack(parts), 0.0))
        sc["w_fall"] = jnp.where(first_below, sens, sc["w_fall"])
        sc["w_fall_step"] = jnp.where(first_below, s, sc["w_fall_step"])
        sc["w_end"] = jnp.where(up_at_end, sens, sc["w_end"])
        sc["w_end_set"] = sc["w_end_set"] | up_at_end
        if grips:
            force = sum(jnp.linalg.norm(sens[a:a + 3]) for a in grips)
            up = sum(sens[a + 2] for a in grips)
            pull = sum(sens[a] for a in grips)
            sc["w_grip"] = sc["w_grip"] + jnp.where(grip_scored, jnp.stack([force, up, pull]), 0.0)
        return sc

    def window(self, sc: dict, ran: Any, bad: Any, s0: Any) -> dict:
        """The window ending now, of a world that ran in it (``ran``): its sums and records count
        unless it diverged (``bad``), and the world's end and steps are the CPU's."""
        import jax.numpy as jnp

        keep = ran & ~bad
        fell = keep & (sc["w_fall_step"] >= 0)
        sc = dict(sc, acc=sc["acc"] + jnp.where(keep, sc["w_acc"], 0.0),
                  grip=sc["grip"] + jnp.where(keep, sc["w_grip"], 0.0))
        sc["at_fall"] = jnp.where(fell, sc["w_fall"], sc["at_fall"])
        sc["fall_step"] = jnp.where(fell, sc["w_fall_step"], sc["fall_step"])
        sc["at_end"] = jnp.where(keep & sc["w_end_set"], sc["w_end"], sc["at_end"])
        sc["end"] = jnp.where(ran & bad, DIVERGED_CODE, jnp.where(fell, FELL_CODE, sc["end"]))
        sc["steps"] = jnp.where(ran & bad, s0, jnp.where(fell, sc["w_fall_step"] + 1, sc["steps"]))
        zero = jnp.zeros_like
        return dict(sc, w_acc=zero(sc["w_acc"]), w_grip=zero(sc["w_grip"]), w_fall_step=jnp.array(-1),
                    w_end_set=jnp.array(False))

    @staticmethod
    def free(sc: dict, now: Any, step: Any, x: Any) -> dict:
        """The robot free of the trolley from ``step`` where ``now`` and not free before, at CoM x ``x``."""
        import jax.numpy as jnp

        new = now & (sc["free_step"] < 0)
        return dict(sc, free_step=jnp.where(new, step, sc["free_step"]), x_free=jnp.where(new, x, sc["x_free"]))

    @staticmethod
    def output(sc: dict) -> dict:
        return {k: sc[k] for k in ("end", "steps", "acc", "head0", "at_fall", "fall_step", "at_end", "grip",
                                   "free_step", "x_free")}


def records(robot: CompiledRobot, out: DeviceScore) -> list[Evaluation]:
    """One record per world of ``out``: the robot's own hooks, started on the initial sensors and
    given the device's sums, make them (their formulas, not a copy of them)."""
    from .replay import started_block

    n = out.sensors0.shape[0]
    dt = float(robot.model.opt.timestep)
    block, monitor, hooks = started_block(robot, out.sensors0)
    assert isinstance(monitor, WalkMonitor)
    acc = {key: out.acc[:, i].astype(float) for i, key in enumerate(ACC)}
    count, (y0, z0) = out.acc[:, len(ACC)].astype(float), out.head0.astype(float).T
    for raw, sq, h0 in (("hy", "hy2", y0), ("hz", "hz2", z0)):  # the sums about h0 as the raw sums, in float64
        acc[sq] = acc[sq] + 2 * h0 * acc[raw] + count * h0 * h0
        acc[raw] = acc[raw] + count * h0
    monitor.acc.update(acc)
    monitor.at_fall = out.at_fall.astype(float)
    monitor.fall_step = out.fall_step.astype(np.int64)
    monitor.at_end = out.at_end.astype(float)
    ends = np.array([RAN_OUT] * n, dtype=object)
    ends[out.end == FELL_CODE] = FELL
    ends[out.end == DIVERGED_CODE] = DIVERGED
    ran = np.flatnonzero(out.end == RAN)
    if ran.size:
        block.finish(ran, out.final[ran].astype(float))
    for hook in hooks[1:]:
        if isinstance(hook, GripRelease):
            for i, key in enumerate(GRIP_SUMS):
                setattr(hook, key, out.grip_sums[:, i].astype(float))
            hook.support = out.support.astype(float)
            hook.released_at = np.where(out.released_step >= 0, out.released_step * dt, np.nan)
        elif isinstance(hook, TrolleyWithdrawal):
            hook.withdrawn = out.withdrawn.astype(bool)
            hook.free_step = np.where(out.free_step >= 0, out.free_step.astype(np.int64), _NEVER)
            hook.x_free = np.where(out.free_step >= 0, out.x_free.astype(float), np.nan)
        elif not isinstance(hook, TrolleyDrive):  # supported() admits only these
            raise TypeError(f"no device scoring for the hook {type(hook).__name__}")
    return monitor.evaluations(Stepped(ends, out.steps.astype(int), {}), dt, hooks[1:])
