"""The developmental loop: ask the optimizer inside the current box, evaluate, tell, advance psi.

One iteration (paper IV-B, generalised to any optimizer)::

    box   <- MotorSpace.box(psi)                 # [Gamma_low, Gamma_up] at the current clock
    X     <- optimizer.ask(box)                  # every candidate inside the box
    evals <- oracle(stage).evaluate(X, seeds(it, i))  # through an Executor, gathered in ask order
    optimizer.tell(Feedback(X, fitness, status, Goal.scalar(evals), ...))  # the run's objectives
    psi   <- schedule.update(summary)            # never decreases
    stage <- curriculum.update(summary)          # the objective schedule (default: one stage)

The goal (:mod:`devlearn.objectives`) turns records into losses; by default the distance alone,
through the loss policy. A curriculum (:mod:`devlearn.curricula`) may change the oracle's options
(the trolley withdrawn) or the objectives between iterations: the optimizer is told
(``objectives_changed``) and the run's best restarts with the new stage.

The run's best is :attr:`LoopState.best` and nothing else (pycma's ``es.result`` is the model): the
candidate of lowest loss among those that ended ok in the current stage. A record names the batch's
own figure ``batch_max_fitness`` (the furthest rollout that stood), never a best, since it is neither
the run's nor, for another objective than the distance, the batch's best.

:class:`DevelopmentalLoop` holds no file logic: it yields one :class:`IterationRecord` per
iteration and exposes its complete state (:meth:`state` / :meth:`from_state`) for checkpoints.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from concurrent.futures import Executor
from dataclasses import dataclass
from typing import Any

import numpy as np

from .curricula.base import Curriculum, Stage, StageSummary
from .errors import ConfigError, DevlearnError, FirstBatchFailed
from .evaluation import Evaluation, Status, describe_counts, status_counts
from .executors import SerialExecutor
from .maturation import MotorSpace
from .objectives import Goal, ObjectiveOptions, check_metrics
from .optimizers.base import Feedback, Optimizer
from .optimizers.exploration import JointExploration, joint_exploration
from .oracles.base import Oracle
from .outcome import LossPolicy
from .schedules.base import IterationSummary, Schedule
from .seeding import evaluation_seeds


class EvaluationFailed(DevlearnError):
    """A batch chunk could not be evaluated even after retries."""


@dataclass(frozen=True)
class Budget:
    """Stop after ``iterations`` learning iterations (plus iteration 0, the optimizer's first batch)
    or once ``evaluations`` rollouts are spent, whichever comes first. The paper's budget is
    ``iterations=300``: 200 initial rollouts + 300 x 30 = 9,200."""

    iterations: int | None = None
    evaluations: int | None = None

    def __post_init__(self) -> None:
        for name in ("iterations", "evaluations"):
            v = getattr(self, name)
            if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v <= 0):
                raise ConfigError(name, f"must be an integer > 0, got {v!r}")
        if self.iterations is None and self.evaluations is None:
            raise ConfigError("budget", "needs iterations or evaluations")

    def exhausted(self, next_iteration: int, evaluations: int) -> bool:
        if self.iterations is not None and next_iteration > self.iterations:
            return True
        return self.evaluations is not None and evaluations >= self.evaluations


@dataclass
class IterationRecord:
    """Everything that happened in one iteration (what the run log stores)."""

    iteration: int
    psi: float  # the clock the batch was drawn under
    psi_next: float  # the clock after the schedule's update
    n_released: int  # joints with a non-zero motor space at psi
    evaluations: int  # rollouts so far, this batch included
    candidates: np.ndarray
    results: list[Evaluation]
    loss: np.ndarray
    batch_max_fitness: float  # the highest fitness among the batch's candidates that ended ok (NaN: none)
    best_fitness: float  # the fitness of the run's best so far (LoopState.best; NaN: none yet in this stage)
    fall_rate: float
    clock_note: str = ""  # the schedule's word when it could not follow the learner
    stage: dict[str, Any] | None = None  # the curriculum's stage the batch was drawn under (None: one fixed task)
    stage_note: str = ""  # the curriculum's word when it moved on after this iteration
    exploration: JointExploration | None = None  # the search distribution per joint after the tell (None: not reported)

    def to_json(self) -> dict[str, Any]:
        first = self.evaluations - len(self.results)
        note: dict[str, Any] = {"clock_note": self.clock_note} if self.clock_note else {}
        if self.stage is not None:
            note["stage"] = self.stage
        if self.stage_note:
            note["stage_note"] = self.stage_note
        if self.exploration is not None:
            note["exploration"] = self.exploration.to_json()
        return {
            "iteration": self.iteration,
            "psi": self.psi,
            "psi_next": self.psi_next,
            "n_released": self.n_released,
            "evaluations": self.evaluations,
            "batch_max_fitness": self.batch_max_fitness,
            "best_fitness": self.best_fitness,
            "fall_rate": self.fall_rate,
            **note,
            "candidates": [
                {"index": i, "evaluation": first + i, "loss": float(self.loss[i]), **ev.to_json(),
                 "params": self.candidates[i].tolist()}
                for i, ev in enumerate(self.results)
            ],
        }


def _evaluate_chunk(oracle: Oracle, params: np.ndarray, seeds: list) -> list[Evaluation]:
    return oracle.evaluate(params, seeds)


def _prepare(oracle: Oracle) -> None:
    oracle.prepare()


def prepare_workers(oracle: Oracle, executor: Executor, workers: int) -> None:
    """Ask each of ``workers`` processes to build the oracle (:meth:`Oracle.prepare`) now, without
    waiting: the first batch then finds its model compiled. Nothing is awaited, so a failure shows
    where it would have anyway, at the first batch."""
    for _ in range(workers if workers > 1 else 0):
        executor.submit(_prepare, oracle)


def evaluate_batch(
    oracle: Oracle, params: np.ndarray, seeds: list, executor: Executor, chunks: int, retries: int = 2
) -> list[Evaluation]:
    """Split ``params`` into ``chunks`` contiguous chunks, evaluate them on ``executor`` and gather
    the records in submission order. A chunk whose future fails (a killed worker) is resubmitted up
    to ``retries`` times."""
    n = len(params)
    bounds = np.linspace(0, n, min(max(chunks, 1), n) + 1).astype(int)
    parts = [(params[a:b], seeds[a:b]) for a, b in zip(bounds[:-1], bounds[1:])]
    futures = [executor.submit(_evaluate_chunk, oracle, p, s) for p, s in parts]
    out: list[Evaluation] = []
    for k, fut in enumerate(futures):
        for attempt in range(retries + 1):
            try:
                res = fut.result()
                break
            except Exception as exc:  # noqa: BLE001 - retried, then re-raised with context
                if attempt == retries:
                    raise EvaluationFailed(f"chunk {k} of {len(parts)} failed {retries + 1} times: {exc!r}") from exc
                fut = executor.submit(_evaluate_chunk, oracle, *parts[k])
        if len(res) != len(parts[k][0]):
            raise EvaluationFailed(f"oracle returned {len(res)} records for {len(parts[k][0])} candidates")
        out.extend(res)
    return out


def check_first_batch(results: list[Evaluation]) -> None:
    """Raise :class:`~devlearn.errors.FirstBatchFailed` when no candidate of the first batch was
    evaluated: every record ``error`` or ``diverged``, one at least ``error``. The rest of the
    budget would record the same error (a function that always raises or returns NaN, a missing
    simulator), so the run stops at once, quoting the first error. A batch that only diverged runs
    on: a divergence is the simulation's answer, recorded as such."""
    if any(r.status in (Status.OK, Status.FAILED) for r in results):
        return
    errors = [k for k, r in enumerate(results) if r.status is Status.ERROR]
    if not errors:
        return
    k = errors[0]
    message = str(results[k].metrics.get("error", "")) or "no message"
    counts = describe_counts(status_counts(r.outcome for r in results))
    raise FirstBatchFailed(f"no candidate of the first batch (iteration 0) was evaluated ({counts}); candidate {k}: "
                           f"{message}; fix the task (the function, the oracle's options) and run again")


@dataclass
class Best:
    """A candidate the run ranks first, as pycma's ``es.result`` keeps ``xbest`` and ``fbest``: its
    point, the goal's loss (its stage's), its fitness, and its record (``iteration``, ``index``, the
    evaluation's JSON and, under a named curriculum, the ``stage``, which a replay needs)."""

    params: np.ndarray
    loss: float
    fitness: float
    record: dict[str, Any]

    def to_json(self) -> dict[str, Any]:
        """The record with its loss and point: what ``best.json`` holds."""
        return {**self.record, "loss": self.loss, "params": self.params.tolist()}


def lowest_loss(current: Best | None, mask: np.ndarray, x: np.ndarray, loss: np.ndarray, fitness: np.ndarray,
                results: list[Evaluation], iteration: int, stage: dict[str, Any] | None) -> Best | None:
    """``current``, or the candidate of ``mask`` with the lowest finite loss when it is lower still:
    a tie keeps the earlier candidate, so a best changes only for a strictly better one."""
    finite = mask & np.isfinite(loss)
    if not finite.any():
        return current
    k = int(np.flatnonzero(finite)[np.argmin(loss[finite])])
    if current is not None and not loss[k] < current.loss:
        return current
    record = {"iteration": iteration, "index": k, **results[k].to_json()}
    if stage is not None:
        record["stage"] = stage
    return Best(x[k].copy(), float(loss[k]), float(fitness[k]), record)


@dataclass
class LoopState:
    """The loop's counters and the run's one best; with the optimizer and schedule objects it is a
    complete checkpoint.

    ``best`` is the candidate of lowest loss among those that ended ok, in the current stage (a
    stage's losses are not comparable with another's). ``fallen_best`` is the fallen candidate of
    lowest loss, kept apart because it is only the answer of a run where nothing stood: a fall is
    never the best of a run where something stood."""

    next_iteration: int = 0
    evaluations: int = 0
    best: Best | None = None
    fallen_best: Best | None = None
    wall_time: float = 0.0  # seconds spent in iterations, over every session of a resumed run

    @property
    def best_fitness(self) -> float:
        """The fitness of :attr:`best` (NaN while there is none)."""
        return math.nan if self.best is None else self.best.fitness


class DevelopmentalLoop:
    """Runs (oracle, optimizer, schedule, motor space) for a budget; see the module docstring."""

    def __init__(
        self,
        oracle: Oracle,
        optimizer: Optimizer,
        schedule: Schedule,
        motor_space: MotorSpace,
        budget: Budget,
        seed: int,
        *,
        loss_policy: LossPolicy | None = None,
        executor: Executor | None = None,
        workers: int = 1,
        run_key: tuple[int, ...] = (),
        state: LoopState | None = None,
        goal: Goal | None = None,
        curriculum: Curriculum | None = None,
    ):
        if optimizer.dim != oracle.layout.dim or motor_space.layout.dim != oracle.layout.dim:
            raise ValueError("oracle, optimizer and motor space disagree on the dimension")
        self.oracle = oracle
        self.optimizer = optimizer
        self.schedule = schedule
        self.motor_space = motor_space
        self.budget = budget
        self.seed = int(seed)
        self.loss_policy = loss_policy or LossPolicy.for_scale(None, oracle.fitness_scale)
        self.executor = executor or SerialExecutor()
        self.workers = max(1, int(workers))
        self.run_key = tuple(run_key)
        self.state = state or LoopState()
        self.fitness_scale = float(oracle.fitness_scale)
        self.goal = goal or Goal(ObjectiveOptions(), self.loss_policy)
        self.curriculum = curriculum
        self._oracles: dict[str, Oracle] = {}

    def stage_oracle(self, stage: Stage | None) -> Oracle:
        """The oracle of a stage: the run's, with the stage's option overrides (built once)."""
        if stage is None or not stage.oracle_options:
            return self.oracle
        key = repr(sorted(stage.oracle_options.items()))
        if key not in self._oracles:
            self._oracles[key] = self.oracle.with_options(stage.oracle_options)
        return self._oracles[key]

    def stage_goal(self, stage: Stage | None) -> Goal:
        if stage is None or stage.objectives is None:
            return self.goal
        from .options import build_options

        return Goal(build_options(ObjectiveOptions, dict(stage.objectives), owner=f"stage {stage.name!r} objectives"),
                    self.loss_policy)

    @property
    def recorded_stage(self) -> bool:
        """Whether iteration records name their stage: for every curriculum but the one fixed task."""
        return self.curriculum is not None and self.curriculum.name != "fixed"

    @property
    def done(self) -> bool:
        return self.budget.exhausted(self.state.next_iteration, self.state.evaluations)

    def step(self) -> IterationRecord:
        """Run one iteration and return its record."""
        st = self.state
        it = st.next_iteration
        psi = self.schedule.psi
        box = self.motor_space.box(psi)
        stage = self.curriculum.stage if self.curriculum is not None else None
        goal = self.stage_goal(stage)
        x = self.optimizer.ask(box)  # inside the box: Optimizer.ask raises OutOfBox, then clips round-off
        seeds = evaluation_seeds(self.seed, it, len(x), self.run_key)
        results = evaluate_batch(self.stage_oracle(stage), x, seeds, self.executor, self.workers)
        if it == 0:
            check_first_batch(results)
            if self.oracle.metric_names is None:  # undeclared: the objectives are checked against the records
                self._check_reported_metrics(results)
        loss = goal.scalar(results)
        fitness = np.array([r.fitness for r in results])
        status = tuple(r.status for r in results)
        if goal.pareto or len(goal.names) > 1:
            feedback = Feedback(x, fitness, status, loss, goal.losses(results) if goal.pareto else None,
                                goal.violation(results))
        else:
            feedback = Feedback(x, fitness, status, loss)
        self.optimizer.tell(feedback)

        ok = np.array([s is Status.OK for s in status])
        fell = np.array([s is Status.FAILED for s in status])
        batch_max = float(np.max(fitness[ok])) if ok.any() else math.nan
        named = stage.to_json() if stage is not None and self.recorded_stage else None
        st.best = lowest_loss(st.best, ok, x, loss, fitness, results, it, named)
        st.fallen_best = lowest_loss(st.fallen_best, fell, x, loss, fitness, results, it, named)
        st.evaluations += len(x)
        fall_rate = float(np.mean([s is not Status.OK for s in status]))
        summary = IterationSummary(it, st.evaluations, len(x), batch_max, st.best_fitness, fall_rate,
                                   self.fitness_scale, status_counts(r.outcome for r in results))  # the task's words
        psi_next = self.schedule.update(summary)
        st.next_iteration = it + 1
        rec = IterationRecord(
            it, psi, psi_next, int(self.motor_space.released(psi).sum()), st.evaluations, x, results, loss,
            batch_max, st.best_fitness, fall_rate, self.schedule.note, named,
            exploration=joint_exploration(self.optimizer, self.oracle.layout),
        )
        if self.curriculum is not None and self.curriculum.update(
                StageSummary(it, st.evaluations, tuple(results), self.fitness_scale, batch_max)):
            rec.stage_note = self.curriculum.note
            self.optimizer.objectives_changed()
            st.best = st.fallen_best = None
        return rec

    def _check_reported_metrics(self, results: list[Evaluation]) -> None:
        """Every objective of the run (every stage's) reads a metric the first batch reported: an
        oracle that does not declare :attr:`Oracle.metric_names` is checked here, once."""
        reported = list(dict.fromkeys(k for r in results if r.status is not Status.ERROR for k in r.metrics))
        reported = [k for k in reported if k != "error"]
        stages = self.curriculum.stages() if self.curriculum is not None else [None]
        for stage in stages:
            check_metrics(self.stage_goal(stage).objectives, reported, f"the first batch of oracle {self.oracle.name!r}")

    def iterate(self) -> Iterator[IterationRecord]:
        while not self.done:
            yield self.step()

    def run(self, callback: Callable[[IterationRecord], None] | None = None) -> LoopState:
        for rec in self.iterate():
            if callback is not None:
                callback(rec)
        return self.state
