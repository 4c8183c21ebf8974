"""The developmental loop: ask the optimizer inside the current box, evaluate, tell, advance psi.

One iteration (paper IV-B, generalised to any optimizer)::

    box   <- MotorSpace.box(psi)                 # [Gamma_low, Gamma_up] at the current clock
    X     <- optimizer.ask(box)                  # every candidate inside the box
    evals <- oracle.evaluate(X, seeds(it, i))    # through an Executor, gathered in ask order
    optimizer.tell(Feedback(X, fitness, status, LossPolicy.losses(evals)))
    psi   <- schedule.update(summary)            # never decreases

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

from .errors import ConfigError, DevlearnError
from .evaluation import Evaluation, Status
from .executors import SerialExecutor
from .maturation import MotorSpace
from .optimizers.base import Feedback, Optimizer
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
    best_fitness: float
    global_best_fitness: float
    fall_rate: float
    clock_note: str = ""  # the schedule's word when it could not follow the learner

    def to_json(self) -> dict[str, Any]:
        first = self.evaluations - len(self.results)
        note = {"clock_note": self.clock_note} if self.clock_note else {}
        return {
            "iteration": self.iteration,
            "psi": self.psi,
            "psi_next": self.psi_next,
            "n_released": self.n_released,
            "evaluations": self.evaluations,
            "best_fitness": self.best_fitness,
            "global_best_fitness": self.global_best_fitness,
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


@dataclass
class LoopState:
    """The loop's counters and the run's best candidate that did not fall (its one notion of best);
    with the optimizer and schedule objects it is a complete checkpoint."""

    next_iteration: int = 0
    evaluations: int = 0
    global_best_fitness: float = math.nan
    best_params: np.ndarray | None = None
    best_record: dict | None = None
    wall_time: float = 0.0  # seconds spent in iterations, over every session of a resumed run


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

    @property
    def done(self) -> bool:
        return self.budget.exhausted(self.state.next_iteration, self.state.evaluations)

    def step(self) -> IterationRecord:
        """Run one iteration and return its record."""
        st = self.state
        it = st.next_iteration
        psi = self.schedule.psi
        box = self.motor_space.box(psi)
        x = self.optimizer.ask(box)
        if not box.contains(x):
            raise RuntimeError(f"optimizer {self.optimizer.name!r} asked outside the box")
        seeds = evaluation_seeds(self.seed, it, len(x), self.run_key)
        results = evaluate_batch(self.oracle, x, seeds, self.executor, self.workers)
        loss = self.loss_policy.losses(results)
        fitness = np.array([r.fitness for r in results])
        status = tuple(r.status for r in results)
        self.optimizer.tell(Feedback(x, fitness, status, loss))

        ok = np.array([s is Status.OK for s in status])
        best = float(np.max(fitness[ok])) if ok.any() else math.nan
        if ok.any() and not (best <= st.global_best_fitness):  # also true when global is NaN
            k = int(np.flatnonzero(ok)[np.argmax(fitness[ok])])
            st.global_best_fitness = best
            st.best_params = x[k].copy()
            st.best_record = {"iteration": it, "index": k, **results[k].to_json()}
        st.evaluations += len(x)
        fall_rate = float(np.mean([s is not Status.OK for s in status]))
        summary = IterationSummary(it, st.evaluations, len(x), best, st.global_best_fitness, fall_rate,
                                   self.fitness_scale)
        psi_next = self.schedule.update(summary)
        st.next_iteration = it + 1
        rec = IterationRecord(
            it, psi, psi_next, int(self.motor_space.released(psi).sum()), st.evaluations, x, results, loss,
            best, st.global_best_fitness, fall_rate, self.schedule.note,
        )
        return rec

    def iterate(self) -> Iterator[IterationRecord]:
        while not self.done:
            yield self.step()

    def run(self, callback: Callable[[IterationRecord], None] | None = None) -> LoopState:
        for rec in self.iterate():
            if callback is not None:
                callback(rec)
        return self.state
