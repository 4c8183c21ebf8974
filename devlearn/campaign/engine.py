"""Running a campaign: every run of the grid into one directory, resumable, on a local pool or Dask.

A campaign directory holds::

    campaign.json        the resolved campaign (grid, profile, source text), provenance (written first)
    runs/<run_id>/       one run directory per run (see :mod:`devlearn.run`)
    dataset/             the Parquet dataset, partitioned by optimizer and case (:mod:`.dataset`)
    status.json          runs complete / failed, rewritten after every run (informational)

Rerunning the same campaign into the same directory skips the runs that are complete and
consolidated, consolidates the complete ones that are not, and resumes every other run from its
last checkpoint: after ``kill -9`` at any moment the records end up identical to those of an
uninterrupted campaign. A directory holding another grid is refused, with the differences.

Execution (never changes a record): each batch is split into ``chunks`` contiguous chunks
evaluated on one shared executor -- in this process (``local``, 1 worker), loky's reusable
process pool (``local``, more workers; a killed worker's chunk is retried on a fresh pool) or
Dask distributed (``dask``) -- and ``parallel_runs`` runs are driven at once, in threads of this
process, sharing that executor. Results are gathered in ask order.
"""

from __future__ import annotations

import json
import queue
import threading
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Executor, ThreadPoolExecutor, wait
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator

from ..errors import ConfigError, DevlearnError
from ..executors import DaskExecutor, make_executor
from ..provenance import config_hash, provenance
from ..run import run
from ..storage import atomic_write_json
from .dataset import consolidate, is_consolidated
from .spec import Campaign, Execution, RunSpec

CAMPAIGN_FILE, STATUS_FILE = "campaign.json", "status.json"


class CampaignInterrupted(DevlearnError):
    """The campaign was stopped (Ctrl-C) after checkpointing its running runs."""


class _Stop(Exception):
    """Raised inside a run's iteration callback to stop it at a checkpoint."""


def diff(old: Any, new: Any, prefix: str = "") -> list[str]:
    """``key: old -> new`` for every leaf that differs between two JSON-like values."""
    if isinstance(old, dict) and isinstance(new, dict):
        out = []
        for k in list(old) + [k for k in new if k not in old]:
            out += diff(old.get(k, "<absent>"), new.get(k, "<absent>"), f"{prefix}{k}.")
        return out
    return [] if old == new else [f"{prefix.rstrip('.')}: {old!r} -> {new!r}"]


@dataclass
class CampaignResult:
    """What a campaign invocation did."""

    path: Path
    total: int
    skipped: list[str] = field(default_factory=list)  # complete before this invocation
    completed: list[str] = field(default_factory=list)  # finished by this invocation
    failed: dict[str, str] = field(default_factory=dict)  # run_id -> error
    wall_time_s: float = 0.0

    @property
    def complete(self) -> bool:
        return not self.failed and len(self.skipped) + len(self.completed) == self.total

    def to_json(self) -> dict[str, Any]:
        return {"out": str(self.path), "total": self.total, "skipped": len(self.skipped),
                "completed": len(self.completed), "failed": self.failed, "complete": self.complete,
                "wall_time_s": self.wall_time_s}


class CampaignDirectory:
    """The files of one campaign (see the module docstring)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.runs = self.path / "runs"
        self.dataset = self.path / "dataset"

    def run_dir(self, spec: RunSpec) -> Path:
        return self.runs / spec.run_id

    def record(self) -> dict:
        return json.loads((self.path / CAMPAIGN_FILE).read_text())

    def prepare(self, campaign: Campaign, source_text: str | None) -> bool:
        """Create the directory or check that it holds this grid. True when it already existed."""
        p = self.path
        if p.exists() and not p.is_dir():
            raise ConfigError("--out", f"{p} exists and is not a directory")
        if p.is_dir() and not (p / CAMPAIGN_FILE).exists():
            _clear_torn_start(p, CAMPAIGN_FILE)  # killed while writing campaign.json: start afresh
        if p.exists() and any(p.iterdir()):
            if not (p / CAMPAIGN_FILE).exists():
                raise ConfigError("--out", f"{p} is not empty and holds no {CAMPAIGN_FILE}",
                                  "an empty or new directory, or a campaign directory")
            old = self.record()
            changes = diff(old["grid"], campaign.grid())
            if changes:
                raise ConfigError(
                    "--out", f"{p} holds campaign {old.get('name')!r} (profile {old.get('profile')!r}) with another grid: "
                    + "; ".join(changes), "the same campaign file and profile, or a new --out")
            return True
        p.mkdir(parents=True, exist_ok=True)
        grid = campaign.grid()
        atomic_write_json(p / CAMPAIGN_FILE, {
            **campaign.to_json(), "grid_hash": config_hash(grid), "runs": [r.run_id for r in campaign.runs()],
            # JSON objects are written with sorted keys: keep the file's order for reports
            "order": {"optimizers": [c.label for c in campaign.optimizers],
                      "schedules": [c.label for c in campaign.schedules]},
            "source_text": source_text, "provenance": provenance(),
            "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        })
        return False


LOCK_FILE = ".campaign.lock"


@contextmanager
def campaign_lock(path: Path) -> Iterator[None]:
    """Hold an exclusive lock on a campaign directory: a second ``devlearn campaign`` on the same
    directory would resume the same runs twice. The OS drops the lock when the holder dies, even
    by ``kill -9``."""
    import fcntl
    import os

    fd = os.open(path / LOCK_FILE, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 64, 0).decode(errors="replace").strip() or "?"
            raise ConfigError("--out", f"{path} is in use by another devlearn campaign (pid {holder})",
                              "wait for it to finish, or another --out") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield
    finally:
        os.close(fd)  # releases the lock


def _clear_torn_start(directory: Path, first_file: str = "manifest.json") -> None:
    """A process killed while atomically writing a directory's first file leaves only the temp file
    (``.<name>.*.tmp``): remove it so the directory starts afresh."""
    if directory.is_dir() and not (directory / first_file).exists():
        for f in directory.iterdir():
            if f.is_file() and f.name.startswith(f".{first_file}.") and f.name.endswith(".tmp"):
                f.unlink()


@contextmanager
def open_executor(execution: Execution) -> Iterator[tuple[Executor, int]]:
    """The executor a campaign shares between its runs, and the chunks per batch."""
    if execution.executor == "dask":
        ex: Executor = DaskExecutor(execution.scheduler or None, execution.workers)
        chunks = execution.chunks or ex.nthreads  # type: ignore[attr-defined]
    else:
        ex = make_executor(execution.workers)
        chunks = execution.chunks or execution.workers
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
) -> CampaignResult:
    """Run (or resume) every run of ``campaign`` into directory ``out``.

    ``execution`` replaces the campaign's own; ``on_run(spec, outcome)`` is called from the
    driving threads with outcome ``"skipped"``, ``"completed"`` or ``"failed"``.
    """
    execution = execution or campaign.execution
    campaign.validate()
    cd = CampaignDirectory(out)
    cd.prepare(campaign, source_text)
    with campaign_lock(cd.path):
        return _run_locked(campaign, cd, execution, progress, on_run)


def _run_locked(campaign: Campaign, cd: CampaignDirectory, execution: Execution, progress: bool,
                on_run: Callable[[RunSpec, str], None] | None) -> CampaignResult:
    specs = campaign.runs()
    result = CampaignResult(cd.path, len(specs))
    t0 = time.perf_counter()
    todo = []
    for spec in specs:
        rd = cd.run_dir(spec)
        if (rd / "summary.json").exists():
            if not is_consolidated(cd.dataset, spec):
                consolidate(cd.dataset, spec, rd)
            result.skipped.append(spec.run_id)
            if on_run:
                on_run(spec, "skipped")
        else:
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

    with open_executor(execution) as (executor, chunks):
        def one(spec: RunSpec) -> None:
            if stop.is_set():
                return
            rd = cd.run_dir(spec)
            _clear_torn_start(rd)
            slot = slots.get()
            try:
                run(spec.config, rd, workers=chunks, resume=True, executor=executor, progress=progress,
                    on_iteration=check_stop, progress_desc=f"{spec.optimizer}/{spec.case}/s{spec.seed}",
                    progress_position=slot, progress_leave=False)
                consolidate(cd.dataset, spec, rd)
            except _Stop:
                return
            except Exception as exc:  # noqa: BLE001 - one failed run must not stop the others
                with lock:
                    result.failed[spec.run_id] = f"{type(exc).__name__}: {exc}"
                _write_status(cd, result, lock)
                if on_run:
                    on_run(spec, "failed")
                return
            finally:
                slots.put(slot)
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
        except KeyboardInterrupt:
            stop.set()
            pool.shutdown(wait=True, cancel_futures=True)
            if bar is not None:
                bar.close()
            raise CampaignInterrupted(
                f"campaign interrupted after {len(result.completed)} new runs; rerun the same command to resume"
            ) from None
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
