"""Scoring a block the device stepped: its recorded sensors through the robot's own hooks.

The walk task's fall rule and metrics and the trolley's metrics (its grips', its withdrawal's and
its tow measures, read where the task reads the fitness) are the CPU oracle's code, not a port of
it: :func:`score` hands the recorded sensors to a :class:`~devlearn.oracles.stepping.Block` of the
same hooks, a window at a time, exactly as :func:`~devlearn.oracles.stepping.step_batch`
does, and stops a row where step_batch would stop stepping it. The hooks' controls are called at
every chunk from the latest recorded sensors, as step_batch calls them, into scratch arrays: the
device applied them (:mod:`.device`), but a hook also keeps state there (the trolley's withdrawal
notes when the robot was set free, and lets the hands go).
"""

from __future__ import annotations

import mujoco
import numpy as np

from ...evaluation import Evaluation
from ..hooks import DIVERGED, RAN_OUT, Hook, Stepped, TaskMonitor
from ..rollout import CompiledRobot
from ..stepping import Block, diverged
from .device import DeviceOutput


def started_block(robot: CompiledRobot, sensors0: np.ndarray) -> tuple[Block, TaskMonitor, list[Hook]]:
    """The robot's hooks (its task's monitor first) in a block started on the initial sensors
    (n, nsensordata) of a device's worlds. What the hooks write was written on the device, so
    they write into scratch arrays of the fields' shapes."""
    m, n = robot.model, sensors0.shape[0]
    monitor = robot.task.monitor(n)
    hooks: list[Hook] = [monitor, *(h for r in robot.rigs for h in r.hooks(n, monitor))]
    bound = {name: np.ones((n, m.neq)) if name == "eq_active" else np.zeros(0)
             for hook in hooks for name in hook.binds}
    bound.update({name: np.zeros((n, *getattr(m, name).shape)) for hook in hooks for name in hook.expands})
    block = Block(robot.stepping, hooks)
    block.start(sensors0.astype(float), bound)
    return block, monitor, hooks


def score(robot: CompiledRobot, out: DeviceOutput) -> list[Evaluation]:
    """One record per row of ``out``, as :meth:`CompiledRobot.rollout` makes them."""
    st, m = robot.stepping, robot.model
    n = out.sensors.shape[0]
    block, monitor, hooks = started_block(robot, out.sensors0)
    no_warnings = np.zeros((n, int(mujoco.mjtWarning.mjNWARNING)))  # MJX counts none: the device NaNs the step
    ends = np.array([RAN_OUT] * n, dtype=object)
    steps = np.zeros(n, dtype=int)
    alive = np.arange(n)
    s0 = 0
    while s0 < st.n_steps and alive.size:
        k = st.window_at(s0)
        rec = out.sensors[alive, s0:s0 + k].astype(float)
        for j in range(0, k, st.chunk):  # the controls' calls, as step_batch makes them
            c = min(st.chunk, k - j)
            block.control(alive, np.zeros((alive.size, c, m.nu)))
            block.observe(alive, rec[:, j + c - 1])
        bad = diverged(no_warnings[alive], rec)
        w = block.window(s0, alive, rec, bad)
        stop = w.ended | bad
        steps[alive] = s0 + np.where(bad, 0, w.last + 1)
        if stop.any():
            ends[alive[w.ended]] = w.reason[w.ended]
            ends[alive[bad]] = DIVERGED
            alive = alive[~stop]
        s0 += k
    if alive.size:
        block.finish(alive, out.final[alive].astype(float))
    return monitor.evaluations(Stepped(ends, steps, {}), float(m.opt.timestep), hooks[1:])
