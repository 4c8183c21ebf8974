"""One run: build the components from a :class:`RunConfig`, drive the loop, keep a run directory.

The directory's files and their checks belong to :class:`devlearn.rundir.RunDirectory`.
Everything is validated before the directory is created, so bad input never leaves a run
directory behind; an interrupted run resumes from its checkpoint to the same records.
"""

from __future__ import annotations

import copy
import dataclasses
import pickle
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from . import registry
from .curricula.base import Curriculum
from .errors import ConfigError
from .executors import cap_workers, make_executor
from .loop import Budget, DevelopmentalLoop, IterationRecord, LoopState, prepare_workers
from .maturation import MotorSpace, check_mode, get_case
from .memory import check_batches
from .objectives import Goal, ObjectiveOptions, check_metrics
from .optimizers.base import BudgetNeeded, Optimizer
from .options import build_options, options_as_dict
from .oracles.base import Oracle
from .outcome import FALL_PENALTY_SCALES, LossPolicy
from .progress import Mode, Progress, auto_mode
from .rundir import RunDirectory, robot_files
from .schedules.base import Schedule
from .seeding import check_seed, optimizer_rng


@dataclass(frozen=True)
class RunConfig:
    """Everything that determines a run's records (the worker count does not)."""

    oracle: str = "acroban"
    optimizer: str = "hill-climber"
    schedule: str = "gradient"
    case: str = "case1"
    iterations: int | None = 300
    evaluations: int | None = None
    seed: int = 0
    oracle_options: dict[str, Any] = field(default_factory=dict)
    optimizer_options: dict[str, Any] = field(default_factory=dict)
    schedule_options: dict[str, Any] = field(default_factory=dict)
    fall_penalty: float | None = None  # None: the oracle's fitness_scale
    motor_space_mode: str = "scaled"
    run_key: tuple[int, ...] = ()
    objectives: dict[str, Any] = field(default_factory=dict)  # ObjectiveOptions; {}: the distance alone
    curriculum: str = "fixed"  # the objective schedule (devlearn.curricula)
    curriculum_options: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict; the objective keys only when not their defaults, so the records and
        hashes of runs that optimise the distance alone are those of every earlier version."""
        d = dataclasses.asdict(self)
        d["run_key"] = list(self.run_key)
        for key, default in _OBJECTIVE_DEFAULTS.items():
            if d[key] == default:
                del d[key]
        return d

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> "RunConfig":
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ConfigError("run config", f"unknown keys {unknown}", sorted(known))
        d = dict(d)
        d["run_key"] = tuple(d.get("run_key", ()))
        return cls(**d)


_OBJECTIVE_DEFAULTS: dict[str, Any] = {"objectives": {}, "curriculum": "fixed", "curriculum_options": {}}


@dataclass
class Components:
    oracle: Oracle
    optimizer: Optimizer
    schedule: Schedule
    motor_space: MotorSpace
    budget: Budget
    loss_policy: LossPolicy
    goal: Goal
    curriculum: Curriculum


def check_config(config: RunConfig) -> None:
    """The checks of a config that build no component (a campaign runs them on every cell)."""
    check_seed(config.seed, "seed")
    Budget(config.iterations, config.evaluations)
    get_case(config.case)
    check_mode(config.motor_space_mode)
    registry.oracles.get(config.oracle)
    registry.optimizers.get(config.optimizer)
    registry.schedules.get(config.schedule)
    if config.fall_penalty is not None:
        LossPolicy(config.fall_penalty)
    objective_options(config)
    registry.curricula.get(config.curriculum)


def objective_options(config: RunConfig) -> ObjectiveOptions:
    """The run's :class:`~devlearn.objectives.ObjectiveOptions`, checked."""
    return build_options(ObjectiveOptions, config.objectives, owner="objectives")


def build(config: RunConfig) -> Components:
    """Build and validate every component of a run (raises ConfigError on bad input)."""
    check_config(config)
    case = get_case(config.case)
    oracle = registry.oracles.get(config.oracle)(config.oracle_options)
    layout = oracle.layout
    motor_space = MotorSpace(layout, case, config.motor_space_mode)  # type: ignore[arg-type]
    opt_cls = registry.optimizers.get(config.optimizer)
    optimizer = opt_cls(layout.dim, optimizer_rng(config.seed, config.run_key), config.optimizer_options)
    check_batches(optimizer, oracle.bytes_per_candidate)  # before the first ask below allocates a batch
    schedule = registry.schedules.get(config.schedule)(config.schedule_options)
    policy = LossPolicy.for_scale(config.fall_penalty, oracle.fitness_scale)
    goal = Goal(objective_options(config), policy)
    if goal.pareto and not getattr(optimizer, "multi_objective", False):
        multi = [e.name for e in registry.optimizers.entries() if getattr(e.obj, "multi_objective", False)]
        raise ConfigError("objectives combine", f"'pareto' needs a multi-objective optimizer, not {config.optimizer!r}",
                          multi or "weighted or lexicographic, which every optimizer can use")
    check_oracle_metrics(oracle, goal.objectives)  # first: an objective the oracle cannot score says so
    check_penalty_units(config, oracle)
    curriculum = registry.curricula.get(config.curriculum)(config.curriculum_options)
    for stage in curriculum.stages():  # every stage's oracle options and objectives, before the run
        try:
            stage_oracle = oracle.with_options(stage.oracle_options)
            objectives = goal.objectives
            if stage.objectives is not None:
                objectives = build_options(ObjectiveOptions, dict(stage.objectives), owner="objectives").objectives
            check_oracle_metrics(stage_oracle, objectives)
        except ConfigError as exc:
            raise ConfigError(f"curriculum {config.curriculum!r} stage {stage.name!r}", str(exc)) from None
    probe = copy.deepcopy(optimizer)  # its first ask, on a copy: the run's optimizer and generator are untouched
    try:
        first = len(probe.ask(motor_space.box(schedule.psi)))
    except BudgetNeeded:  # it chooses by its budget: the run's is known, announce it (as devlearn.minimize does)
        if config.evaluations is None:
            raise
        optimizer = opt_cls(layout.dim, optimizer_rng(config.seed, config.run_key),
                            {**config.optimizer_options, "budget": config.evaluations})
        probe = copy.deepcopy(optimizer)
        first = len(probe.ask(motor_space.box(schedule.psi)))
    check_checkpointable(probe)
    if config.evaluations is not None:
        if config.evaluations < first:
            raise ConfigError("evaluations", f"{config.evaluations} is below the optimizer's first batch of {first} "
                              "rollouts, which is always evaluated whole", f"an integer >= {first}")
    return Components(
        oracle, optimizer, schedule, motor_space, Budget(config.iterations, config.evaluations), policy, goal, curriculum,
    )


def check_penalty_units(config: RunConfig, oracle: Oracle) -> None:
    """A primary objective other than the oracle's own score needs a ``fall_penalty`` in its units:
    the default is :data:`~devlearn.outcome.FALL_PENALTY_SCALES` of the oracle's fitness scale, in
    the unit of its score, and a record that failed or ended in error is told that penalty on top
    of the objective (an error the worst of all: the penalty + 10)."""
    objectives = objective_options(config)
    if objectives.objectives[0].is_distance or config.fall_penalty is not None:
        return
    unit = f"in {oracle.fitness_unit}" if oracle.fitness_unit else "in its units"
    raise ConfigError("fall_penalty", f"is needed when the primary objective is {objectives.names[0]!r}: the default "
                      f"penalty is {FALL_PENALTY_SCALES:g} x oracle {oracle.name!r}'s fitness scale ({unit}, for "
                      f"{oracle.score_name}), and a record that {oracle.failure} or ended in error is told it on top "
                      "of the objective", "--fall-penalty: a number in the primary objective's units, larger than "
                      "its worst value")


def check_checkpointable(optimizer: Optimizer) -> None:
    """A run checkpoints its optimizer after every iteration, so an optimizer that does not pickle
    after its first ask (nevergrad's methods that run in a thread of their own: ``Cobyla``, ``SQP``,
    ``NelderMead``, ``CmaFmin2``, and ``NGOpt`` when it chooses one) is refused before the run
    directory exists, instead of failing at the first checkpoint after writing the manifest."""
    try:
        pickle.dumps(optimizer)
    except Exception as exc:  # noqa: BLE001 - whatever a third-party __getstate__ raises
        raise ConfigError(f"optimizer {optimizer.name!r}", f"cannot be checkpointed ({optimizer.unpicklable_reason(exc)}), "
                          "so a run could not save or resume it", "an optimizer that pickles (cma, ng:CMA, "
                          "ng:TwoPointsDE, ng:OnePlusOne, ...); devlearn.minimize, which keeps no checkpoint, runs this one"
                          ) from None


def check_oracle_metrics(oracle: Oracle, objectives) -> None:
    """The objectives read metrics ``oracle`` declares (:attr:`Oracle.metric_names`); an oracle that
    declares none is checked at its first batch instead (:mod:`devlearn.loop`)."""
    if oracle.metric_names is not None:
        check_metrics(objectives, oracle.metric_names, f"oracle {oracle.name!r}")


def resolved_options(comps: Components) -> dict[str, Any]:
    """Every component's options, defaults included (recorded in the manifest)."""
    return {
        "oracle": options_as_dict(comps.oracle.options),
        "optimizer": options_as_dict(comps.optimizer.options),
        "schedule": options_as_dict(comps.schedule.options),
        "case": dataclasses.asdict(comps.motor_space.case),
        "loss_policy": dataclasses.asdict(comps.loss_policy),  # the fall penalty in effect (None: the oracle's)
        # what the fitness is, in the task's words: a report's axes and notes say it
        "score": {"name": comps.oracle.score_name, "unit": comps.oracle.fitness_unit,
                  "failure": comps.oracle.failure},
        **({} if comps.goal.is_default and comps.curriculum.name == "fixed" else {
            "objectives": options_as_dict(comps.goal.options),
            "curriculum": {"name": comps.curriculum.name, **options_as_dict(comps.curriculum.options)},
        }),
    }


def run(
    config: RunConfig,
    out: str | Path,
    *,
    workers: int = 1,
    resume: bool = False,
    executor=None,
    progress: bool | str = False,
    on_iteration: Callable[[IterationRecord], None] | None = None,
    progress_desc: str | None = None,
    progress_position: int | None = None,
    progress_leave: bool = True,
) -> RunDirectory:
    """Run ``config`` into directory ``out`` (resuming it with ``resume=True``).

    ``progress``: False for none, ``"bar"``, ``"lines"`` (a plain line every 30 s, for a log or a
    pipe: :mod:`devlearn.progress`), or True for a bar on a terminal and lines elsewhere.

    The run holds the directory's lock (:meth:`RunDirectory.lock`) from before its first write to
    its last: a second process on the same directory is refused, naming the holder's pid. A
    finished run is checked against its seal before it is reported complete.
    ``progress_desc``, ``progress_position`` and ``progress_leave`` place the progress bar (a
    campaign stacks one bar per concurrent run under its own); they change nothing else."""
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ConfigError("workers", f"must be an integer >= 1, got {workers!r}")
    if progress not in (False, True, "bar", "lines"):
        raise ConfigError("progress", f"unknown progress mode {progress!r}", "False, True, 'bar', 'lines'")
    own_executor = executor is None
    if own_executor:  # first: the pool's processes start while the run is built
        workers = cap_workers(workers)
        executor = make_executor(workers)
    try:
        comps = build(config)
        rd = RunDirectory(out)
        rd.check_openable(resume)  # before the directory or its lock file is created
        with rd.lock():
            return _run_locked(config, comps, rd, resume, executor, workers, progress, on_iteration,
                               progress_desc, progress_position, progress_leave)
    except KeyboardInterrupt:
        if own_executor:  # end the workers now: one busy with a long evaluation would outlive the run
            executor.shutdown(wait=False, cancel_futures=True)
        raise
    finally:
        if own_executor and workers <= 1:
            executor.shutdown()


def _run_locked(config: RunConfig, comps: Components, rd: RunDirectory, resume: bool, executor, workers: int,
                progress: bool | str, on_iteration: Callable[[IterationRecord], None] | None, progress_desc: str | None,
                progress_position: int | None, progress_leave: bool) -> RunDirectory:
    """:func:`run`, once it holds the run directory's lock."""
    resumed = rd.prepare(config.to_json(), resume, resolved_options(comps), robot_files(comps.oracle))
    if resumed and rd.complete:
        rd.rewritten = rd.check_finished()  # damage it cannot rewrite is a DamagedError
        if not rd.rewritten:
            rd.was_complete = True
            return rd
        rd.reopen()  # the checkpoint is at the end: resuming only rewrites the results
    state = LoopState()
    ck = rd.load_checkpoint() if resumed else None
    if ck is not None:
        comps.optimizer, comps.schedule, state = ck["optimizer"], ck["schedule"], ck["state"]
        comps.curriculum = ck.get("curriculum", comps.curriculum)
    cursor = rd.restore_log(ck)
    prepare_workers(comps.oracle, executor, workers)
    loop = DevelopmentalLoop(
        comps.oracle, comps.optimizer, comps.schedule, comps.motor_space, comps.budget, config.seed,
        loss_policy=comps.loss_policy, executor=executor, workers=workers, run_key=config.run_key, state=state,
        goal=comps.goal, curriculum=comps.curriculum,
    )
    bar = _progress(comps, state, progress, desc=progress_desc or f"{config.optimizer}/{config.case}",
                    position=progress_position, leave=progress_leave)
    if resumed and not rd.rewritten:
        _warn(bar, f"devlearn: {rd.path}: {resumed_at(ck is not None, state, comps.budget)}")
    t0 = time.perf_counter()
    try:
        for rec in loop.iterate():
            cursor.add(rd.log.append(rec.to_json()))
            now = time.perf_counter()
            loop.state.wall_time += now - t0  # checkpointed: a resumed run reports its whole time
            t0 = now
            rd.save_checkpoint({"optimizer": loop.optimizer, "schedule": loop.schedule, "state": loop.state,
                                "curriculum": loop.curriculum}, cursor)
            if bar is not None:
                bar.update(rec.iteration, best=rec.best_fitness, psi=rec.psi_next, falls=rec.fall_rate)
            held = loop.schedule.held  # say it when the clock stalls, then every 50 stalled iterations
            if rec.clock_note and (held in (1, 10) or held % 50 == 0):
                _warn(bar, f"devlearn: iteration {rec.iteration}: {rec.clock_note}")
            if rec.stage_note:
                _warn(bar, f"devlearn: {rec.stage_note}")
            if on_iteration is not None:
                on_iteration(rec)
    finally:
        if bar is not None:
            bar.close()
    from .results import finalize

    finalize(rd, config, loop.state, wall_time=loop.state.wall_time)
    return rd


def resumed_at(checkpointed: bool, state: LoopState, budget: Budget) -> str:
    """Where a resumed run goes on, in the progress line's numbering: ``resumed at iteration 7/30,
    after 380 evaluations`` (``380 of 2,020`` under a rollout budget): a person who resumes sees
    that the work done is kept; a run stopped before its first checkpoint starts again at iteration 0."""
    if not checkpointed:
        return "resumed with no checkpoint yet (stopped during iteration 0): starting again at iteration 0"
    of = f"/{budget.iterations}" if budget.iterations is not None else ""
    spent = f"{state.evaluations:,}" + (f" of {budget.evaluations:,}" if budget.evaluations is not None else "")
    return f"resumed at iteration {state.next_iteration}{of}, after {spent} evaluations"


def _warn(bar, message: str) -> None:
    """One line on stderr, above the progress bar when there is one."""
    if bar is not None:
        bar.write(message)
    else:
        print(message, file=sys.stderr)


def _progress(comps, state: LoopState, progress: bool | str, *, desc: str, position: int | None = None,
              leave: bool = True) -> Progress | None:
    if progress is False:
        return None
    mode: Mode = auto_mode() if progress is True else "bar" if progress == "bar" else "lines"  # run() checked it
    budget: Budget = comps.budget
    total = budget.iterations + 1 if budget.iterations is not None else None
    return Progress(total, state.next_iteration, mode=mode, desc=desc, reading=comps.oracle.reading,
                    failure=comps.oracle.failure, position=position, leave=leave)


__all__ = ["RunConfig", "RunDirectory", "build", "check_config", "run"]
