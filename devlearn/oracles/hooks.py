"""The hook contract of the stepping core: what a hook sees between chunks and windows, and how it ends a simulation.

Pure numpy, no MuJoCo: a task's monitor and an attachment's hooks are written against these, and
:mod:`~devlearn.oracles.stepping` calls them.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ..evaluation import Evaluation, Status

DIVERGED = "diverged"
RAN_OUT = "ok"  # ran every step it was given


@dataclass(eq=False)
class Window:
    """The sensors of one window of the simulations still running, handed to each hook in turn.

    ``sensors[r, j]`` holds the sensors after step ``s0 + j`` of simulation ``rows[r]``. A hook
    ends simulations with :meth:`end`; a later hook sees those ends in :attr:`valid`."""

    s0: int
    rows: np.ndarray  # simulation index of every row
    sensors: np.ndarray  # (rows, k, nsensordata)
    diverged: np.ndarray  # (rows,) bool
    dt: float
    last: np.ndarray = field(init=False)  # (rows,) index of the last step kept
    reason: np.ndarray = field(init=False)  # (rows,) why a row ended ("" while it runs)
    _valid: np.ndarray | None = field(init=False, default=None, repr=False)  # valid, until an end

    def __post_init__(self) -> None:
        k = self.sensors.shape[1]
        self.last = np.full(len(self.rows), k - 1)
        self.reason = np.full(len(self.rows), "", dtype=object)

    @property
    def k(self) -> int:
        return int(self.sensors.shape[1])

    @property
    def ended(self) -> np.ndarray:
        """Rows ended by a hook in this window (diverged rows excluded)."""
        return (self.reason != "") & ~self.diverged

    @property
    def valid(self) -> np.ndarray:
        """(rows, k) mask of the steps simulated and kept: up to each end, none of a diverged row
        (read-only: every hook of the window reads the same array, until one ends rows)."""
        if self._valid is None:
            v = np.arange(self.k)[None, :] <= self.last[:, None]
            v[self.diverged] = False
            v.flags.writeable = False
            self._valid = v
        return self._valid

    def end(self, mask: np.ndarray, last: np.ndarray, reason: str) -> None:
        """End the rows of ``mask`` after their step ``last`` (window index), for ``reason``."""
        new = mask & (self.reason == "") & ~self.diverged
        if new.any():
            self.last = np.where(new, last, self.last)
            self.reason[new] = reason
            self._valid = None


class Hook:
    """Something that acts on the simulations between steps; one instance per simulated block.

    Every method is optional. Hooks are called in their order, so a later hook sees, and may
    overwrite, the controls an earlier one wrote (a trolley being withdrawn can follow the drive).
    ``binds`` names the :class:`mujoco.batch.Batch` data fields the hook writes (bound before the
    first step, handed to :meth:`start`); ``expands`` the model fields it gives per-simulation
    values (``Batch.expand``, after the reset; handed to :meth:`start` too): the model is shared by
    the batch, so a change for some simulations only is a control, a bound state field or one of
    these. A hook that writes an expanded field sets it for every simulation in :meth:`start` (a
    lone ``MjData``'s caller may hand it the model's own array, reused across episodes)."""

    binds: tuple[str, ...] = ()
    expands: tuple[str, ...] = ()

    def start(self, sensors: np.ndarray, bound: dict[str, np.ndarray]) -> None:
        """Called once with the sensors at t = 0 of every simulation, (n, nsensordata)."""

    def control(self, rows: np.ndarray, ctrl: np.ndarray, sensors: np.ndarray) -> None:
        """Write the controls ``ctrl`` (rows, chunk, nu) of the next chunk from the latest ``sensors``."""

    def window(self, w: Window) -> None:
        """See the sensors of a window; may end simulations (:meth:`Window.end`)."""

    def finish(self, rows: np.ndarray, sensors: np.ndarray) -> None:
        """Called with the sensors of the final state of the simulations that ran out of steps."""

    def metrics(self, scored_steps: np.ndarray) -> dict[str, np.ndarray]:
        """Metrics of its own per simulation, given each one's number of scored steps."""
        return {}


@dataclass
class Stepped:
    """What stepping a block produced, per simulation."""

    ends: np.ndarray  # (n,) "ok" (ran every step), "diverged", or the reason a hook ended it
    steps: np.ndarray  # (n,) physics steps simulated and kept
    errors: dict[int, str]  # message of each simulation MuJoCo raised in
    qpos: np.ndarray | None = None  # (n, n_steps, nq) when recorded; repeats the last step after an end


@dataclass(frozen=True)
class Scored:
    """What a task reads of one simulation: its fitness, its simulated time (s) and its own metrics."""

    fitness: float
    sim_time: float
    metrics: dict[str, float | str]


class TaskMonitor(Hook, ABC):
    """The hook of a task: it watches a block and turns what was stepped into one record each.

    What every task's records share is done here, once, by :meth:`evaluations`: each end reason
    becomes a status (:meth:`statuses`: ran out is ``ok``, the task's ``failure`` word a failure,
    a divergence ``diverged``; any other reason is refused, since it would be recorded as nothing
    the task knows); the task scores each simulation (:meth:`scores`); every other hook's metrics
    are merged, all given the same scored steps (:meth:`scored_steps`); and the message of each
    simulation MuJoCo raised in is kept as the ``error`` metric (a diverged simulation's fitness is
    NaN whatever :meth:`scores` says: :class:`~devlearn.evaluation.Evaluation` sees to it). A task
    sets :attr:`end_step` and writes :meth:`scores` and the hook methods that watch the block,
    nothing else (``docs/tasks.md`` has one: the task in ten lines, its monitor in fifteen)."""

    failure: ClassVar[str] = "failed"  # the task's failure word: the reason its monitor ends a simulation for
    end_step: int  # the physics step of t_end, set by the monitor: the scored rollout is steps [0, end_step)

    def statuses(self) -> dict[str, Status]:
        """The status of each end reason this task's records may hold."""
        return {RAN_OUT: Status.OK, self.failure: Status.FAILED, DIVERGED: Status.DIVERGED}

    def scored_steps(self, stepped: Stepped) -> np.ndarray:
        """(n,) the physics steps each simulation is scored over: those it ran before ``t_end`` (a
        task's steps after ``t_end``, a settle check, are not scored), at least 1, so that a metric
        averaged over them never divides by zero."""
        return np.maximum(np.minimum(stepped.steps, self.end_step), 1)

    @abstractmethod
    def scores(self, stepped: Stepped, dt: float, statuses: Sequence[Status]) -> list[Scored]:
        """The fitness, time and the task's own metrics of every simulation of the block. Called
        before the other hooks' metrics, so that a monitor saying where it scored (a
        :class:`~devlearn.tasks.base.ScoredPosition`) has said it when an attachment reads it."""

    def evaluations(self, stepped: Stepped, dt: float, hooks: Sequence[Hook] = ()) -> list[Evaluation]:
        """One record per simulation; ``hooks`` (the others) add their metrics after the task's."""
        table = self.statuses()
        unknown = {str(e) for e in stepped.ends} - set(table)
        if unknown:
            raise ValueError(f"{type(self).__name__} cannot score simulations ended for {sorted(unknown)}")
        statuses = [table[str(e)] for e in stepped.ends]
        scores = self.scores(stepped, dt, statuses)
        scored = self.scored_steps(stepped)
        extra = [h.metrics(scored) for h in hooks]
        out = []
        for i, (status, s) in enumerate(zip(statuses, scores, strict=True)):
            metrics = dict(s.metrics)
            for m in extra:
                metrics.update({k: float(v[i]) for k, v in m.items()})
            if i in stepped.errors:
                metrics["error"] = stepped.errors[i]
            out.append(Evaluation(s.fitness, status, s.sim_time, metrics,
                                  failure=self.failure if status is Status.FAILED else ""))
        return out
