"""Running a campaign: every run of the grid into one directory, resumable, on a local pool or Dask.

A campaign directory holds::

    campaign.json        the resolved campaign (grid, profile, source text), provenance (written first)
    runs/<run_id>/       one run directory per run (see :mod:`devlearn.run`)
    dataset/             the Parquet dataset, partitioned by optimizer and case (:mod:`.dataset`)
    verified/<run_id>.json  size and SHA-256 of a finished run's files and dataset files
    damaged/<run_id>.<k>/   a run directory found damaged beyond repair, set aside and rerun
    status.json          runs complete / failed, rewritten after every run (informational)

(:mod:`.directory` owns these files.)

Rerunning the same campaign into the same directory checks every finished run's files against
its ``verified`` record: a damaged dataset file is consolidated again, a damaged result file is
rewritten by resuming the run, and a run whose log, checkpoint or manifest is damaged is set
aside under ``damaged/`` and rerun (records are deterministic, so the rerun restores them).
Every other run resumes from its last checkpoint: after ``kill -9`` at any moment the records
end up identical to those of an uninterrupted campaign. A directory holding another grid is
refused, with the differences.

Execution (never changes a record): each batch is split into ``chunks`` contiguous chunks
evaluated on one shared executor -- in this process (``local``, 1 worker), loky's reusable
process pool (``local``, more workers; a killed worker's chunk is retried on a fresh pool) or
Dask distributed (``dask``) -- and ``parallel_runs`` runs are driven at once, in threads of this
process, sharing that executor. Results are gathered in ask order. ``gather`` evaluates the batches
of the parallel runs that wait at the same time as one oracle call, in this process, one chunk per
batch (:mod:`.lockstep`: what fills a batched backend such as ``backend="mjx"``).
"""

from __future__ import annotations

import queue
import sys
import threading
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Executor, ThreadPoolExecutor, wait
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator

from ..errors import DamagedError, DevlearnError, InUseError, stopped
from ..executors import DaskExecutor, cap_workers, make_executor
from ..run import run
from ..rundir import BEST, CHECKPOINT, LOG, MANIFEST, SUMMARY, RunDirectory
from ..storage import atomic_write_json
from ..track import Tracker
from .analysis import Reevaluation, analysis_from_record
from .dataset import consolidate
from .directory import CAMPAIGN_FILE, LOCK_FILE, STATUS_FILE, CampaignDirectory, NotReproducedError, campaign_lock, diff
from .lockstep import GatheringExecutor
from .reevaluate import check_conditions
from .reevaluations import reevaluate_campaign
from .spec import MAX_RUNS, Campaign, Execution, RunSpec


class CampaignInterrupted(DevlearnError):
    """The campaign was stopped (Ctrl-C, or SIGTERM) after checkpointing its running runs;
    ``exit_status`` is the CLI's: 130 for Ctrl-C, 143 for SIGTERM (:func:`devlearn.errors.stopped`)."""

    def __init__(self, message: str, exit_status: int = 130):
        super().__init__(message)
        self.exit_status = exit_status


class _Stop(Exception):
    """Raised inside a run's iteration callback to stop it at a checkpoint."""


@dataclass
class CampaignResult:
    """What a campaign invocation did."""

    path: Path
    total: int
    skipped: list[str] = field(default_factory=list)  # complete before this invocation
    completed: list[str] = field(default_factory=list)  # finished by this invocation
    repaired: list[str] = field(default_factory=list)  # finished runs whose damaged files were restored
    regenerated: list[str] = field(default_factory=list)  # runs of a study's kept copy, rerun to their rollouts
    failed: dict[str, str] = field(default_factory=dict)  # run_id -> error
    wall_time_s: float = 0.0
    reevaluation: dict[str, Any] | None = None  # what the declared re-evaluation did (None: none declared)

    @property
    def complete(self) -> bool:
        return not self.failed and len(self.skipped) + len(self.completed) == self.total

    def to_json(self) -> dict[str, Any]:
        return {"out": str(self.path), "total": self.total, "skipped": len(self.skipped),
                "completed": len(self.completed), "repaired": sorted(self.repaired),
                **({"regenerated": sorted(self.regenerated)} if self.regenerated else {}), "failed": self.failed,
                "complete": self.complete, "wall_time_s": self.wall_time_s,
                **({"reevaluation": self.reevaluation} if self.reevaluation is not None else {})}


@contextmanager
def open_executor(execution: Execution) -> Iterator[tuple[Executor, int]]:
    """The executor a campaign shares between its runs, and the chunks per batch."""
    ex: Executor
    if execution.executor == "gather":
        ex = GatheringExecutor()
        chunks = 1  # one call per batch: the executor concatenates the runs' calls itself
    elif execution.executor == "dask":
        workers = execution.workers if execution.scheduler else cap_workers(execution.workers)
        ex = DaskExecutor(execution.scheduler or None, workers)
        chunks = execution.chunks or ex.nthreads
    else:
        workers = cap_workers(execution.workers)
        ex = make_executor(workers)
        chunks = execution.chunks or workers
    try:
        yield ex, chunks
    finally:
        ex.shutdown()


def run_campaign(
    campaign: Campaign,
    out: str | Path,
    *,
    execution: Execution | None = None,
    progress: bool = False,
    source_text: str | None = None,
    on_run: Callable[[RunSpec, str], None] | None = None,
    max_runs: int | None = MAX_RUNS,
    track: Tracker | None = None,
) -> CampaignResult:
    """Run (or resume) every run of ``campaign`` into directory ``out``.

    ``execution`` replaces the campaign's own; ``on_run(spec, outcome)`` is called from the
    driving threads with outcome ``"skipped"``, ``"completed"`` or ``"failed"``. A grid of more
    than ``max_runs`` runs is refused before anything is built or written
    (:meth:`~.spec.Campaign.check_size`; None: no limit). ``track`` follows each run it drives in a
    tracker (:mod:`devlearn.track`; a run found complete is not followed again).
    """
    execution = execution or campaign.execution
    campaign.check_size(max_runs)
    campaign.validate()
    if campaign.analysis is not None and campaign.analysis.reevaluation is not None:  # a typo fails now, not after the runs
        check_conditions([spec.config for spec in campaign.cells()], campaign.analysis.reevaluation)
    cd = CampaignDirectory(out)
    # the executor first: an unreachable scheduler leaves no directory behind
    with open_executor(execution) as (executor, chunks):
        if (cd.path / CAMPAIGN_FILE).is_file():  # an existing campaign: checked (and extended) under its lock
            with campaign_lock(cd.path):
                cd.prepare(campaign, source_text)
                _say_added(cd)
                return _run_locked(campaign, cd, execution, progress, on_run, executor, chunks, track)
        cd.prepare(campaign, source_text)
        with campaign_lock(cd.path):
            return _run_locked(campaign, cd, execution, progress, on_run, executor, chunks, track)


def _say_added(cd: CampaignDirectory) -> None:
    if cd.added:
        print(f"devlearn: {cd.path}: the grid is extended by {', '.join(cd.added)}; finished runs are kept",
              file=sys.stderr)


def _check_finished(cd: CampaignDirectory, spec: RunSpec) -> str:
    """``"ok"``, ``"repaired"`` (its dataset files rewritten), ``"rerun"`` (reopened or set aside: run it)
    or ``"regenerate"`` (a study's kept copy of the run, whole: set aside under ``kept/``, run it).

    Holds the run's lock: a ``devlearn run --resume`` on the run directory meanwhile is refused."""
    with RunDirectory(cd.run_dir(spec)).lock():
        return _check_finished_locked(cd, spec)


def _check_finished_locked(cd: CampaignDirectory, spec: RunSpec) -> str:
    rd = cd.run_dir(spec)
    damaged = cd.damaged_files(spec)
    entry = cd.kept_entry(spec) if damaged is None else None
    if entry is not None:  # a study's kept copy: regenerated, unless its kept files changed
        if cd.kept_damage(spec, entry):
            cd.set_aside(spec)
            return "rerun"
        cd.set_kept_aside(spec)
        return "regenerate"
    if damaged is None and cd.archived(spec):
        cd.seal(spec)
        return "ok"
    if not (rd / LOG).exists():  # nothing to rebuild its records from: run it again (records are deterministic)
        cd.set_aside(spec)
        return "rerun"
    if damaged is None or (damaged and not any(f.is_relative_to(rd) for f in damaged)):
        try:  # no campaign seal yet (killed just after the run finished), or only dataset files damaged
            if damaged is None:  # the run's own seal, before the campaign seals it
                if RunDirectory(rd).check_finished():
                    raise DamagedError(rd, "holds damaged result files", "rewritten by resuming")
                if (rd / BEST).exists():
                    RunDirectory(rd).best()  # consolidation does not read it: check it before sealing it
            consolidate(cd.dataset, spec, rd)
        except DamagedError:
            cd.reopen(spec)
            return "rerun"
        if (kept := cd.kept_files(spec.run_id)) is not None:  # a kept run regenerated, not yet checked
            cd.check_regenerated(spec, kept)  # NotReproducedError: failed, never sealed as the kept run
        cd.seal(spec)
        return "ok" if damaged is None else "repaired"
    if any(f.parent == rd and f.name in (MANIFEST, LOG, CHECKPOINT) for f in damaged):
        cd.set_aside(spec)  # it cannot be resumed: run it again from the start
        return "rerun"
    if damaged:
        cd.reopen(spec)  # its log and checkpoint are whole: resuming rewrites its results
        return "rerun"
    return "ok"


def _run_locked(campaign: Campaign, cd: CampaignDirectory, execution: Execution, progress: bool,
                on_run: Callable[[RunSpec, str], None] | None, executor: Executor, chunks: int,
                track: Tracker | None = None) -> CampaignResult:
    """The grid's runs, then, when the record declares ``[analysis.reevaluation]``, the re-evaluation
    of every finished run (:mod:`.reevaluations`): after the grid rather than as each run
    finishes, so that it never competes with the runs for the workers, and one call that resumes
    covers every run. A run that failed is skipped, named, and re-evaluated by the rerun that
    finishes it."""
    result = _run_grid(campaign, cd, execution, progress, on_run, executor, chunks, track)
    analysis = analysis_from_record(cd.record())
    if analysis is not None and analysis.reevaluation is not None:
        result.reevaluation = _reevaluate(cd, analysis.reevaluation, executor, chunks, progress)
    return result


def _reevaluate(cd: CampaignDirectory, reevaluation: Reevaluation, executor: Executor, chunks: int,
                progress: bool) -> dict[str, Any]:
    """The declared re-evaluation into ``DIR/reevaluation``; its summary, or the error that stopped it."""
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(cd.record().get("runs", [])), desc="reevaluate", unit="run", dynamic_ncols=True)
    try:
        done = reevaluate_campaign(cd.path, reevaluation, executor=executor, chunks=chunks,
                                   on_run=None if bar is None else lambda _run, _outcome: bar.update(1))
        return done.to_json()
    except KeyboardInterrupt as exc:
        word, code = stopped(exc)
        raise CampaignInterrupted(f"campaign {word} while re-evaluating its runs; rerun the same command to "
                                  "resume", code) from None
    except InUseError as exc:
        return {"error": str(exc)}
    finally:
        if bar is not None:
            bar.close()


def _run_grid(campaign: Campaign, cd: CampaignDirectory, execution: Execution, progress: bool,
              on_run: Callable[[RunSpec, str], None] | None, executor: Executor, chunks: int,
              track: Tracker | None = None) -> CampaignResult:
    specs = campaign.runs()
    result = CampaignResult(cd.path, len(specs))
    t0 = time.perf_counter()
    todo = []
    for spec in specs:
        if cd.run_dir(spec).joinpath(SUMMARY).exists():
            try:
                outcome = _check_finished(cd, spec)
            except (InUseError, NotReproducedError) as exc:  # held by another process; or not the kept records
                result.failed[spec.run_id] = f"{type(exc).__name__}: {exc}"
                continue
            if outcome in ("rerun", "regenerate"):
                (result.repaired if outcome == "rerun" else result.regenerated).append(spec.run_id)
                todo.append(spec)
                continue
            if outcome == "repaired":
                result.repaired.append(spec.run_id)
            result.skipped.append(spec.run_id)
            if on_run:
                on_run(spec, "skipped")
        else:
            if cd.kept_without_run_dir(spec):  # copies kept before trimmed run directories were
                cd.set_kept_aside(spec)
                result.regenerated.append(spec.run_id)
            todo.append(spec)
    lock = threading.Lock()
    _write_status(cd, result, lock)
    if not todo:
        result.wall_time_s = time.perf_counter() - t0
        return result

    stop = threading.Event()
    slots: queue.Queue[int] = queue.Queue()
    for k in range(min(execution.parallel_runs, len(todo))):
        slots.put(k + 1)
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(specs), initial=len(result.skipped), desc=campaign.name, unit="run", position=0,
                   dynamic_ncols=True)

    def check_stop(_rec) -> None:
        if stop.is_set():
            raise _Stop

    def one(spec: RunSpec) -> None:
        if stop.is_set():
            return
        rd = cd.run_dir(spec)
        slot = slots.get()
        sink = None if track is None else track.sink(spec.run_id, spec.config.to_json(), rd,
                                                     {"devlearn.campaign": campaign.name})

        def on_iteration(rec) -> None:
            if sink is not None:  # logged first: the iteration is checkpointed, a stop keeps it
                sink.on_iteration(rec)
            check_stop(rec)

        def go() -> None:
            run(spec.config, rd, workers=chunks, resume=True, executor=executor, progress=progress,
                on_iteration=on_iteration, progress_desc=f"{spec.optimizer}/{spec.case}/s{spec.seed}",
                progress_position=slot, progress_leave=False)

        member = executor.taking_part() if isinstance(executor, GatheringExecutor) else nullcontext()
        try:
            with member, RunDirectory(rd).lock():  # held from the run to its seal; run() takes it again
                try:
                    go()
                except DamagedError:  # kept under damaged/, then rerun: records are deterministic
                    cd.set_aside(spec)  # its lock goes with it; the rerun locks the new directory
                    with lock:
                        if spec.run_id not in result.repaired:
                            result.repaired.append(spec.run_id)
                    go()
                consolidate(cd.dataset, spec, rd)
                if (entry := cd.kept_files(spec.run_id)) is not None:  # a kept run, regenerated
                    cd.check_regenerated(spec, entry)
                cd.seal(spec)
        except _Stop:
            if sink is not None:
                sink.finish("KILLED")
            return
        except Exception as exc:  # noqa: BLE001 - one failed run must not stop the others
            if sink is not None:
                sink.finish("FAILED")
            with lock:
                result.failed[spec.run_id] = f"{type(exc).__name__}: {exc}"
            _write_status(cd, result, lock)
            if on_run:
                on_run(spec, "failed")
            return
        finally:
            slots.put(slot)
        if sink is not None:
            sink.finish("FINISHED")
        with lock:
            result.completed.append(spec.run_id)
            if bar is not None:
                bar.update(1)
        _write_status(cd, result, lock)
        if on_run:
            on_run(spec, "completed")

    pool = ThreadPoolExecutor(max_workers=min(execution.parallel_runs, len(todo)), thread_name_prefix="devlearn-run")
    futures = [pool.submit(one, spec) for spec in todo]
    try:
        pending = set(futures)
        while pending:
            done, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
            for f in done:
                f.result()
    except KeyboardInterrupt as exc:
        stop.set()
        pool.shutdown(wait=True, cancel_futures=True)
        if bar is not None:
            bar.close()
        word, code = stopped(exc)
        raise CampaignInterrupted(
            f"campaign {word} after {len(result.completed)} new runs; rerun the same command to resume", code
        ) from None
    except BaseException:  # a run's thread died of something no run catches: stop the others at a checkpoint
        stop.set()
        pool.shutdown(wait=True, cancel_futures=True)
        if bar is not None:
            bar.close()
        raise
    pool.shutdown(wait=True)
    if bar is not None:
        bar.close()
    result.wall_time_s = time.perf_counter() - t0
    _write_status(cd, result, lock)
    return result


def _write_status(cd: CampaignDirectory, result: CampaignResult, lock: threading.Lock) -> None:
    with lock:
        data = {"total": result.total, "complete": len(result.skipped) + len(result.completed),
                "failed": dict(result.failed), "updated": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
        atomic_write_json(cd.path / STATUS_FILE, data)


__all__ = ["CAMPAIGN_FILE", "LOCK_FILE", "CampaignDirectory", "campaign_lock", "CampaignInterrupted", "CampaignResult",
           "diff", "open_executor", "run_campaign"]
