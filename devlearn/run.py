"""One run: build the components from a :class:`RunConfig`, drive the loop, keep a run directory.

A run directory holds

* ``manifest.json``    the full config, its hash, the seed and provenance (written first);
* ``log.jsonl``        one line per iteration (summary + every candidate), appended and fsynced;
* ``checkpoint.pkl``   optimizer, schedule and loop state after the last logged iteration (atomic);
* at the end: ``evaluations.parquet`` (one row per rollout), ``iterations.parquet``, ``best.json``
  (the best candidate that did not fall) and ``summary.json``, whose presence marks the run complete.

Everything is validated before the directory is created, so bad input never leaves a run
directory behind; an interrupted run resumes from its checkpoint to the same records.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from . import registry
from .errors import ConfigError
from .executors import make_executor
from .loop import Budget, DevelopmentalLoop, IterationRecord, LoopState
from .maturation import MotorSpace, check_mode, get_case
from .optimizers.base import Optimizer
from .oracles.base import Oracle
from .options import options_as_dict
from .outcome import LossPolicy
from .provenance import config_hash, provenance
from .schedules.base import Schedule
from .seeding import optimizer_rng
from .storage import JsonlLog, atomic_write_json, atomic_write_pickle, read_pickle

MANIFEST, LOG, CHECKPOINT, SUMMARY = "manifest.json", "log.jsonl", "checkpoint.pkl", "summary.json"


@dataclass(frozen=True)
class RunConfig:
    """Everything that determines a run's records (the worker count does not)."""

    oracle: str = "synthetic"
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

    def to_json(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["run_key"] = list(self.run_key)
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


@dataclass
class Components:
    oracle: Oracle
    optimizer: Optimizer
    schedule: Schedule
    motor_space: MotorSpace
    budget: Budget
    loss_policy: LossPolicy


def check_config(config: RunConfig) -> None:
    """The checks of a config that build no component (a campaign runs them on every cell)."""
    if isinstance(config.seed, bool) or not isinstance(config.seed, int) or config.seed < 0:
        raise ConfigError("seed", f"must be an integer >= 0, got {config.seed!r}")
    Budget(config.iterations, config.evaluations)
    get_case(config.case)
    check_mode(config.motor_space_mode)
    registry.oracles.get(config.oracle)
    registry.optimizers.get(config.optimizer)
    registry.schedules.get(config.schedule)
    if config.fall_penalty is not None:
        LossPolicy(config.fall_penalty)


def build(config: RunConfig) -> Components:
    """Build and validate every component of a run (raises ConfigError on bad input)."""
    check_config(config)
    case = get_case(config.case)
    oracle = registry.oracles.get(config.oracle)(config.oracle_options)
    layout = oracle.layout
    motor_space = MotorSpace(layout, case, config.motor_space_mode)  # type: ignore[arg-type]
    opt_cls = registry.optimizers.get(config.optimizer)
    optimizer = opt_cls(layout.dim, optimizer_rng(config.seed, config.run_key), config.optimizer_options)
    schedule = registry.schedules.get(config.schedule)(config.schedule_options)
    return Components(
        oracle, optimizer, schedule, motor_space,
        Budget(config.iterations, config.evaluations), LossPolicy.for_scale(config.fall_penalty, oracle.fitness_scale),
    )


def resolved_options(comps: Components) -> dict[str, Any]:
    """Every component's options, defaults included (recorded in the manifest)."""
    return {
        "oracle": options_as_dict(comps.oracle.options),
        "optimizer": options_as_dict(comps.optimizer.options),
        "schedule": options_as_dict(comps.schedule.options),
        "case": dataclasses.asdict(comps.motor_space.case),
        "loss_policy": dataclasses.asdict(comps.loss_policy),  # the fall penalty in effect (None: the oracle's)
    }


def _diff(old: dict, new: dict, prefix: str = "") -> list[str]:
    out = []
    for k in sorted(set(old) | set(new)):
        a, b = old.get(k, "<absent>"), new.get(k, "<absent>")
        if isinstance(a, dict) and isinstance(b, dict):
            out += _diff(a, b, f"{prefix}{k}.")
        elif a != b:
            out.append(f"{prefix}{k}: {a!r} -> {b!r}")
    return out


class RunDirectory:
    """The files of one run (see the module docstring)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.log = JsonlLog(self.path / LOG)

    @property
    def complete(self) -> bool:
        return (self.path / SUMMARY).exists()

    def manifest(self) -> dict:
        import json

        return json.loads((self.path / MANIFEST).read_text())

    def check_same_config(self, config: RunConfig) -> None:
        old = self.manifest()["config"]
        changes = _diff(old, config.to_json())
        if changes:
            raise ConfigError("--out", f"{self.path} holds a run with another config ({'; '.join(changes)})",
                              "the same config, or a new --out")

    def prepare(self, config: RunConfig, resume: bool, resolved: dict | None = None) -> bool:
        """Create or reopen the directory. Returns True when an existing run is resumed."""
        p = self.path
        if p.exists() and not p.is_dir():
            raise ConfigError("--out", f"{p} exists and is not a directory")
        if p.exists() and any(p.iterdir()):
            if not resume:
                raise ConfigError("--out", f"{p} exists and is not empty", "an empty or new directory, or --resume")
            if not (p / MANIFEST).exists():
                raise ConfigError("--out", f"{p} is not a devlearn run directory (no {MANIFEST})")
            self.check_same_config(config)
            return True
        p.mkdir(parents=True, exist_ok=True)
        cfg = config.to_json()
        atomic_write_json(p / MANIFEST, {
            "config": cfg, "config_hash": config_hash(cfg), "seed": config.seed, "provenance": provenance(),
            "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            # every option with its value, defaults included: a later change of a default stays visible
            "resolved_options": resolved or {},
        })
        return False

    def save_checkpoint(self, loop: DevelopmentalLoop, log_lines: int) -> None:
        atomic_write_pickle(self.path / CHECKPOINT, {
            "optimizer": loop.optimizer, "schedule": loop.schedule, "state": loop.state, "log_lines": log_lines,
        })

    def load_checkpoint(self) -> dict | None:
        if not (self.path / CHECKPOINT).exists():
            return None
        return read_pickle(self.path / CHECKPOINT)


def run(
    config: RunConfig,
    out: str | Path,
    *,
    workers: int = 1,
    resume: bool = False,
    executor=None,
    progress: bool = False,
    on_iteration: Callable[[IterationRecord], None] | None = None,
    progress_desc: str | None = None,
    progress_position: int | None = None,
    progress_leave: bool = True,
) -> RunDirectory:
    """Run ``config`` into directory ``out`` (resuming it with ``resume=True``).

    ``progress_desc``, ``progress_position`` and ``progress_leave`` place the progress bar (a
    campaign stacks one bar per concurrent run under its own); they change nothing else."""
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ConfigError("workers", f"must be an integer >= 1, got {workers!r}")
    comps = build(config)
    rd = RunDirectory(out)
    resumed = rd.prepare(config, resume, resolved_options(comps))
    if resumed and rd.complete:
        return rd
    state, log_lines = LoopState(), 0
    if resumed and (ck := rd.load_checkpoint()) is not None:
        comps.optimizer, comps.schedule, state, log_lines = ck["optimizer"], ck["schedule"], ck["state"], ck["log_lines"]
    rd.log.truncate_to(log_lines)
    own_executor = executor is None
    executor = executor or make_executor(workers)
    loop = DevelopmentalLoop(
        comps.oracle, comps.optimizer, comps.schedule, comps.motor_space, comps.budget, config.seed,
        loss_policy=comps.loss_policy, executor=executor, workers=workers, run_key=config.run_key, state=state,
    )
    bar = _progress_bar(comps.budget, state, enabled=progress, desc=progress_desc or f"{config.optimizer}/{config.case}",
                        position=progress_position, leave=progress_leave)
    t0 = time.perf_counter()
    try:
        for rec in loop.iterate():
            rd.log.append(rec.to_json())
            log_lines += 1
            now = time.perf_counter()
            loop.state.wall_time += now - t0  # checkpointed: a resumed run reports its whole time
            t0 = now
            rd.save_checkpoint(loop, log_lines)
            if bar is not None:
                bar.update(1)
                bar.set_postfix(best=f"{rec.global_best_fitness:.3f}m", psi=f"{rec.psi_next:.2f}",
                                falls=f"{rec.fall_rate:.0%}", refresh=False)
            if on_iteration is not None:
                on_iteration(rec)
    finally:
        if bar is not None:
            bar.close()
        if own_executor and workers <= 1:
            executor.shutdown()
    from .results import finalize

    finalize(rd, config, loop.state, wall_time=loop.state.wall_time)
    return rd


def _progress_bar(budget: Budget, state: LoopState, *, enabled: bool, desc: str, position: int | None = None,
                  leave: bool = True):
    if not enabled:
        return None
    from tqdm.auto import tqdm

    total = budget.iterations + 1 if budget.iterations is not None else None
    return tqdm(total=total, initial=state.next_iteration, desc=desc, unit="it", dynamic_ncols=True,
                position=position, leave=leave)


def best_of(path: str | Path) -> tuple[np.ndarray, dict]:
    """The best candidate of a run directory: ``best.json``, or the loop state checkpointed by an
    unfinished run (the loop's best is the run's only notion of best)."""
    import json

    p = Path(path)
    if (p / "best.json").exists():
        d = json.loads((p / "best.json").read_text())
        return np.array(d["params"], dtype=float), d
    ck = RunDirectory(p).load_checkpoint()
    state = None if ck is None else ck["state"]
    if state is None or state.best_params is None or state.best_record is None:
        raise ConfigError("run directory", f"{p} holds no candidate that did not fall")
    return state.best_params.copy(), {**state.best_record, "params": state.best_params.tolist()}


__all__ = ["RunConfig", "RunDirectory", "build", "check_config", "run", "best_of"]
