"""The run directory: its file names, writers and readers, and the checks that keep it whole.

A run directory holds

* ``manifest.json``    the full config, its hash, the seed, provenance, the hashes of the robot's
  files and of the checkpoint this directory wrote (written first, updated per checkpoint);
* ``log.jsonl``        one line per iteration (summary + every candidate), appended and fsynced;
* ``checkpoint.pkl``   optimizer, schedule and loop state after the last logged iteration (atomic),
  with the size and hash of the log it belongs to;
* at the end: ``evaluations.parquet`` (one row per rollout), ``iterations.parquet``, ``best.json``,
  ``seal.json`` (size and SHA-256 of every file above, the summary included) and ``summary.json``,
  whose presence marks the run complete;
* ``.run.lock``        the lock a process writing the directory holds (:mod:`devlearn.locks`).

A checkpoint is a pickle, and unpickling runs code: **a run directory is code**, to be opened
only when it comes from someone you trust. A checkpoint is loaded only when its SHA-256 is one
this directory's manifest recorded, so a damaged checkpoint or one copied from elsewhere is
refused before it is unpickled. Resume checks the log against the checkpoint: lines after the
checkpoint (a torn or corrupt tail) are cut off, a change inside the checkpointed part is refused,
naming its line (the checkpoint keeps a short hash of every line). A finished run is checked
against its seal before anything reads or resumes it; one finished before seals existed is checked
as far as its manifest, checkpoint and log allow.

Records written by older versions are read in the current names, here and only here (see
"Records of older versions" below): the readers convert, the writers write the current names only.
"""

from __future__ import annotations

import hashlib
import json
import pickle
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from itertools import islice
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ConfigError, DamagedError, with_article
from .locks import directory_lock
from .provenance import config_hash, provenance
from .storage import JsonlLog, atomic_write_bytes, atomic_write_json

MANIFEST = "manifest.json"
LOG = "log.jsonl"
CHECKPOINT = "checkpoint.pkl"
EVALUATIONS = "evaluations.parquet"
ITERATIONS = "iterations.parquet"
BEST = "best.json"
SUMMARY = "summary.json"
SEAL = "seal.json"
RUN_LOCK = ".run.lock"
RESULT_FILES = (EVALUATIONS, ITERATIONS, BEST, SUMMARY)  # written by finalize, summary last
SEALED_FILES = (MANIFEST, LOG, CHECKPOINT, EVALUATIONS, ITERATIONS, BEST, SUMMARY)
_CORE_FILES = (MANIFEST, CHECKPOINT, LOG)  # what a resume starts from; damage there cannot be rewritten
_OWN_FILES = (MANIFEST, LOG, CHECKPOINT, SEAL, *RESULT_FILES)
# 3: finished runs sealed, checkpoints with a hash per log line; 2: checkpoint and robot hashes;
# older manifests (no "layout") are read without hashes
LAYOUT = 3
SEALING_LAYOUT = 3  # the first layout that seals every finished run: a missing seal there is damage
_DIGEST = 8  # bytes of a log line's SHA-256 that a checkpoint keeps: enough to name the line that changed

_NEW_OUT = "start a new --out (this directory is left as it is)"


# -- records of older versions -------------------------------------------------------------------
# Before the run's best had one name, an iteration's record called the batch's furthest rollout
# "best_fitness" and the run's best "global_best_fitness", a summary had no "fallen_best_fitness",
# and the loop state held its best in four fields. The old names are told apart by
# "global_best_fitness", which no current record holds; a resumed old run appends current lines.
OLD_ITERATION_NAMES = {"best_fitness": "batch_max_fitness", "global_best_fitness": "best_fitness"}


def upgrade_log_row(row: dict) -> dict:
    """An iteration's log record in the current names: an old one renamed, a current one as it is."""
    if "global_best_fitness" not in row:
        return row
    return {OLD_ITERATION_NAMES.get(k, k): v for k, v in row.items()}


def upgrade_iterations(df: Any) -> Any:
    """An iterations table (a run's ``iterations.parquet``, a campaign dataset's file) in the current
    column names; the same renaming as :func:`upgrade_log_row`, so both readers agree."""
    if "global_best_fitness" not in df.columns:
        return df
    return df.rename(columns=OLD_ITERATION_NAMES)


def upgrade_summary(summary: dict, best: dict | None) -> dict:
    """A summary in the current fields. An old one gets ``fallen_best_fitness`` from its ``best.json``
    (``best``): the candidate's fitness when it is marked fallen, else null, as a current run writes."""
    if "fallen_best_fitness" in summary:
        return summary
    fallen = best is not None and best.get("fallen") is True
    return {**summary, "fallen_best_fitness": best["fitness"] if fallen and best is not None else None}


def fallen_in_rows(rows: list[dict]) -> Any:
    """The fallen candidate of lowest finite loss in log ``rows`` since the last stage change, as the
    loop keeps it (:attr:`~devlearn.loop.LoopState.fallen_best`); None when none fell."""
    from .loop import Best

    since = max((k + 1 for k, r in enumerate(rows) if r.get("stage_note")), default=0)
    best: Best | None = None
    for r in rows[since:]:
        for c in r["candidates"]:
            loss = c.get("loss")
            if c["status"] != "fell" or loss is None or not np.isfinite(loss) or (best is not None and loss >= best.loss):
                continue
            record = {"iteration": r["iteration"], "index": c["index"],
                      **{k: c[k] for k in ("fitness", "status", "sim_time", "metrics")}}
            if "stage" in r:
                record["stage"] = r["stage"]
            fitness = np.nan if c["fitness"] is None else float(c["fitness"])
            best = Best(np.array(c["params"], dtype=float), float(loss), fitness, record)
    return best


def upgrade_state(state: Any, rows: Callable[[], list[dict]]) -> Any:
    """A checkpoint's loop state in the current fields. An old state (its best in ``best_params``,
    ``best_record``, ``best_loss`` and ``global_best_fitness``) becomes a :class:`~devlearn.loop.LoopState`
    with :class:`~devlearn.loop.Best`; it kept no fallen best, so when it has no best the fallen
    best is found in the log lines it covers (``rows``, a callable: read only then)."""
    from .loop import Best, LoopState

    old = vars(state)
    if "best_loss" not in old:
        return state
    best = None
    if old.get("best_params") is not None and old.get("best_record") is not None:
        best = Best(np.array(old["best_params"], dtype=float), float(old["best_loss"]),
                    float(old["global_best_fitness"]), dict(old["best_record"]))
    fallen = fallen_in_rows(rows()) if best is None else None
    return LoopState(int(old["next_iteration"]), int(old["evaluations"]), best, fallen,
                     float(old.get("wall_time", 0.0)))


def sha256_file(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def file_seal(path: str | Path) -> dict[str, Any]:
    """Size and SHA-256 of a file, as a seal records them."""
    return {"size": Path(path).stat().st_size, "sha256": sha256_file(path)}


def seal_damage(base: Path, files: dict[str, Any]) -> list[Path]:
    """The files of a seal (``{relative path: {"size", "sha256"}}`` under ``base``) that are missing
    or differ from it, in the seal's order. The size is compared first: it is free."""
    bad = []
    for rel, want in files.items():
        f = base / rel
        if not f.is_file() or f.stat().st_size != want["size"] or sha256_file(f) != want["sha256"]:
            bad.append(f)
    return bad


def _complete_lines(data: bytes) -> list[bytes]:
    """The log's lines that end with a newline (a last line without one is torn), split on ``\\n``
    alone: JSON escapes every other line break."""
    parts = data.split(b"\n")
    return [p + b"\n" for p in parts[:-1]]


def _line_digest(line: bytes) -> bytes:
    return hashlib.sha256(line).digest()[:_DIGEST]


def read_json_object(path: Path, remedy: str) -> dict:
    """A JSON object from ``path``; a missing, unreadable or non-object file is a :class:`DamagedError`."""
    try:
        data = json.loads(path.read_bytes())
    except FileNotFoundError:
        raise DamagedError(path, "is missing", remedy) from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise DamagedError(path, f"is not valid JSON ({type(exc).__name__}: {exc})".split("\n")[0], remedy) from None
    if not isinstance(data, dict):
        raise DamagedError(path, f"holds a JSON {type(data).__name__}, not an object", remedy)
    return data


def check_layout(path: Path, manifest: dict) -> None:
    """Refuse a manifest of a newer layout than this version writes: its files may mean something
    else, and resuming would mix two layouts in one directory."""
    layout = manifest.get("layout")
    if layout is None or (isinstance(layout, int) and not isinstance(layout, bool) and 0 < layout <= LAYOUT):
        return
    from . import __version__

    if not isinstance(layout, int) or isinstance(layout, bool) or layout < 1:
        raise DamagedError(path, f"holds layout {layout!r}, not a run directory layout",
                           f"restore it from a backup, or {_NEW_OUT}")
    by = manifest.get("provenance", {}).get("devlearn") if isinstance(manifest.get("provenance"), dict) else None
    raise DamagedError(path, f"was written by {'devlearn ' + str(by) if by else 'a newer devlearn'} in run directory "
                       f"layout {layout}, newer than this devlearn {__version__} reads (up to layout {LAYOUT})",
                       f"open it with that version or a newer one, or {_NEW_OUT}")


def robot_files(oracle: Any) -> dict[str, dict[str, str]]:
    """Path and SHA-256 of the oracle's joint table and MJCF file (none for oracles without them).

    Recorded in the manifest so that resuming with a changed robot is refused."""
    table = getattr(oracle, "table", None)
    out: dict[str, dict[str, str]] = {}
    for role in ("source", "mjcf"):
        path = getattr(table, role, None) if table is not None else None
        if path is not None and Path(path).is_file():
            out["joints" if role == "source" else "mjcf"] = {"path": str(path), "sha256": sha256_file(path)}
    return out


def _diff(old: dict, new: dict, prefix: str = "") -> list[str]:
    out = []
    for k in sorted(set(old) | set(new)):
        a, b = old.get(k, "<absent>"), new.get(k, "<absent>")
        if isinstance(a, dict) and isinstance(b, dict):
            out += _diff(a, b, f"{prefix}{k}.")
        elif a != b:
            out.append(f"{prefix}{k}: {a!r} -> {b!r}")
    return out


class LogCursor:
    """Size and running SHA-256 of the log's lines so far, and a short hash of each line (a
    checkpoint records all three: the running hash checks the log at once, the line hashes name the
    line that changed)."""

    def __init__(self, lines: int = 0, size: int = 0, digest: "hashlib._Hash | None" = None,
                 line_digests: bytes = b""):
        self.lines, self.size = lines, size
        self._hash = digest or hashlib.sha256()
        self.line_digests = bytearray(line_digests)

    def add(self, line: bytes) -> None:
        self.lines += 1
        self.size += len(line)
        self._hash.update(line)
        self.line_digests += _line_digest(line)

    @property
    def sha256(self) -> str:
        return self._hash.hexdigest()


class RunDirectory:
    """The files of one run (see the module docstring)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.log = JsonlLog(self.path / LOG)
        self.was_complete = False  # set by devlearn.run.run when it found the run already complete
        self.rewritten: list[str] = []  # set by devlearn.run.run: result files it found damaged and rewrote
        self.unsealed = False  # set by check_finished: a finished run without a seal, checked as far as it can be
        self._on_disk: str | None = None  # SHA-256 of the checkpoint file this process knows is on disk

    def file(self, name: str) -> Path:
        return self.path / name

    # -- the lock --------------------------------------------------------------------------------
    @contextmanager
    def lock(self) -> Iterator[None]:
        """Hold the run's lock (``.run.lock``) while the block writes the directory, created if need
        be: two processes appending to one log would interleave their records. A second holder is
        refused with :class:`~devlearn.errors.InUseError` naming the pid that holds it. Reentrant in
        the holding thread, so that a campaign holding it can drive the run (:mod:`devlearn.locks`)."""
        self.path.mkdir(parents=True, exist_ok=True)
        with directory_lock(self.path, RUN_LOCK, "run", reentrant=True):
            yield

    # -- readers ---------------------------------------------------------------------------------
    @property
    def complete(self) -> bool:
        return (self.path / SUMMARY).exists()

    def manifest(self) -> dict:
        """The manifest; one of a newer layout than this version reads is refused (:func:`check_layout`)."""
        m = read_json_object(self.path / MANIFEST, f"restore it from a backup, or {_NEW_OUT}")
        check_layout(self.path / MANIFEST, m)
        return m

    def summary(self) -> dict:
        """The summary, in the current fields (:func:`upgrade_summary`)."""
        d = read_json_object(self.path / SUMMARY, "rerun with --resume to rewrite it")
        if "fallen_best_fitness" in d:
            return d
        best = read_json_object(self.path / BEST, "rerun with --resume to rewrite it") if (self.path / BEST).exists() \
            else None
        return upgrade_summary(d, best)

    def require_run(self, field: str) -> None:
        """Refuse a directory without ``manifest.json``: bad input (:class:`ConfigError`) when it holds
        none of a run's files, a damaged run (:class:`DamagedError`) when it holds some, since then
        the manifest was lost, not never written."""
        if (self.path / MANIFEST).exists():
            return
        found = [n for n in _OWN_FILES if n != MANIFEST and (self.path / n).exists()]
        if found:
            raise DamagedError(self.path / MANIFEST, f"is missing, but the directory holds a run's {', '.join(found)}",
                               f"restore it from a backup, or {_NEW_OUT}")
        raise ConfigError(field, f"{self.path} is a directory but not a devlearn run directory (no {MANIFEST})")

    def best(self) -> tuple[np.ndarray, dict]:
        """The best candidate: ``best.json`` of a finished run, else the best of the loop state its
        checkpoint holds (the loop's best is the run's one notion of best). :meth:`check_whole`
        checks the directory first."""
        if (self.path / BEST).exists():
            d = read_json_object(self.path / BEST, "rerun with --resume to rewrite it")
            if not isinstance(d.get("params"), list):
                raise DamagedError(self.path / BEST, "holds no 'params' list", "rerun with --resume to rewrite it")
            return np.array(d["params"], dtype=float), d
        if self.complete:
            reason = self.summary().get("best_note", "it records no best")
            raise ConfigError("run directory", f"{self.path} has no {BEST}: {reason}")
        ck = self.load_checkpoint()
        state = None if ck is None else ck.get("state")
        if state is None or state.best is None:
            raise ConfigError("run directory", f"{self.path} holds no best candidate yet (none ended ok)")
        return state.best.params.copy(), state.best.to_json()

    def check_whole(self, field: str = "--params") -> None:
        """Check the directory before a result is read from it (``devlearn evaluate --params RUN``): a
        finished run against its seal (:meth:`check_finished`), an unfinished one's checkpoint against
        the manifest and its log against the checkpoint (a torn tail after it is a kill, not damage).
        Changes nothing; damage is a :class:`DamagedError`, since a best read from a damaged run is
        not the run's best."""
        self.require_run(field)
        if not self.complete:
            self.check_log(self.load_checkpoint(), finished=False)
            return
        bad = self.check_finished()
        if bad:
            problem = "does not read back" if self.unsealed else f"is not the file the run finished with (see {SEAL})"
            raise DamagedError(self.path / bad[0], problem, "rerun devlearn run with --resume to rewrite it")

    def unreadable_results(self) -> list[str]:
        """The result files of a finished run that do not read back whole (resuming rewrites them)."""
        import pandas as pd

        bad = []
        for name in (SUMMARY, BEST):
            try:
                if name == SUMMARY or (self.path / name).exists():
                    read_json_object(self.path / name, "")
            except DamagedError:
                bad.append(name)
        for name in (EVALUATIONS, ITERATIONS):
            try:
                pd.read_parquet(self.path / name)
            except Exception:  # noqa: BLE001 - pyarrow raises several types for a damaged file
                bad.append(name)
        return bad

    def reopen(self) -> None:
        """Make a finished run unfinished again (its summary first, then its seal), so that resuming
        it rewrites its results from its checkpoint."""
        for name in (SUMMARY, SEAL, EVALUATIONS, ITERATIONS, BEST):
            (self.path / name).unlink(missing_ok=True)

    def log_rows(self) -> list[dict]:
        """The log's complete lines, in the current names (:func:`upgrade_log_row`); a line that is
        not JSON is a :class:`DamagedError`."""
        return [upgrade_log_row(self._parse_line(line, k)) for k, line in enumerate(self._log_lines())]

    def _covered_rows(self, lines: int) -> list[dict]:
        """The first ``lines`` rows of the log, for an old checkpoint's fallen best; damage reads as no
        rows here, since the log's own check names it (:meth:`check_log`)."""
        try:
            return [upgrade_log_row(self._parse_line(line, k)) for k, line in enumerate(islice(self._log_lines(), lines))]
        except DamagedError:
            return []

    def _log_lines(self) -> Iterator[bytes]:
        if not self.log.path.exists():
            return
        with open(self.log.path, "rb") as f:
            for line in f:
                if not line.endswith(b"\n"):
                    return  # a torn last line: the checkpoint does not cover it
                yield line

    def _parse_line(self, line: bytes, k: int) -> dict:
        try:
            row = json.loads(line)
        except (UnicodeDecodeError, json.JSONDecodeError):
            row = None
        if not isinstance(row, dict) or row.get("iteration") != k:
            raise DamagedError(self.log.path, f"line {k + 1} is damaged (not the record of iteration {k})",
                               f"restore the file from a backup, or {_NEW_OUT}")
        return row

    # -- the seal of a finished run ----------------------------------------------------------------
    def write_seal(self, summary: bytes) -> None:
        """Record in ``seal.json`` the size and SHA-256 of the finished run's files, ``summary`` (the
        bytes of the summary about to be written) included. Written before the summary, so that every
        complete run of this layout has a seal: later damage to any file is found, not trusted."""
        files = {n: file_seal(self.path / n) for n in SEALED_FILES if n != SUMMARY and (self.path / n).exists()}
        files[SUMMARY] = {"size": len(summary), "sha256": hashlib.sha256(summary).hexdigest()}
        atomic_write_json(self.path / SEAL, {"layout": LAYOUT, "files": files})

    def _seal_files(self) -> dict[str, Any] | None:
        """The files ``seal.json`` records (None: no seal); an unreadable seal is a :class:`DamagedError`."""
        path = self.path / SEAL
        if not path.exists():
            return None
        remedy = f"restore it from a backup, or {_NEW_OUT}"
        files = read_json_object(path, remedy).get("files")
        if not isinstance(files, dict) or not all(
                k in SEALED_FILES and isinstance(v, dict) and isinstance(v.get("size"), int)
                and isinstance(v.get("sha256"), str) for k, v in files.items()):
            raise DamagedError(path, "is not a seal of this run's files", remedy)
        return files

    def _check_sealed_manifest(self) -> None:
        """A finished run's manifest against its seal (no seal: nothing to check here): an edited
        manifest is damage to ``--resume`` as to ``evaluate``, not another config."""
        files = self._seal_files()
        if files and MANIFEST in files and seal_damage(self.path, {MANIFEST: files[MANIFEST]}):
            raise DamagedError(self.path / MANIFEST, f"is not the file the run finished with (its size or SHA-256 "
                               f"differs from {SEAL})", f"restore it from a backup, or {_NEW_OUT}")

    def check_finished(self) -> list[str]:
        """Check a finished run's files against its seal before anything reads or resumes it, and
        return the result files that differ (resuming rewrites them from the checkpoint). Damage to
        the manifest, checkpoint or log cannot be rewritten: a :class:`DamagedError` naming the file
        (and the log's first damaged line). A run finished before seals (no ``seal.json``) is checked
        as far as it can be -- its checkpoint against the manifest, its log against the checkpoint,
        its result files for reading back -- and :attr:`unsealed` says so."""
        layout = self.manifest().get("layout")  # first: a newer layout's files are not read as this one's
        files = self._seal_files()
        if files is None:
            if isinstance(layout, int) and layout >= SEALING_LAYOUT:  # it finished with a seal: it was removed
                raise DamagedError(self.path / SEAL, f"is missing, but every finished run of layout {layout} has one "
                                   "(written before its summary), so its files cannot be checked",
                                   f"restore it from a backup, or {_NEW_OUT}")
            self.unsealed = True
            self.check_log(self.load_checkpoint(), finished=True)
            return self.unreadable_results()
        bad = {f.name for f in seal_damage(self.path, files)}
        remedy = f"restore it from a backup, or {_NEW_OUT}"
        for name in _CORE_FILES:
            if name not in bad:
                continue
            path = self.path / name
            if not path.exists():
                raise DamagedError(path, f"is missing, but the run finished with it (see {SEAL})", remedy)
            if name == CHECKPOINT:
                self.load_checkpoint()  # says whether the manifest knows it
            elif name == LOG:
                self.check_log(self.load_checkpoint(), finished=True)  # names the first damaged line
            raise DamagedError(path, f"is not the file the run finished with (its size or SHA-256 differs from {SEAL})",
                               remedy)
        return [n for n in RESULT_FILES if n in bad]

    # -- creating and reopening --------------------------------------------------------------------
    def check_openable(self, resume: bool) -> None:
        """The refusals of :meth:`prepare` that write nothing: :func:`devlearn.run.run` checks them
        before it creates the directory or its lock file, and :meth:`prepare` again under the lock."""
        p = self.path
        if p.exists() and not p.is_dir():
            raise ConfigError("--out", f"{p} exists and is not a directory")
        if self._holds_files():
            if not resume:
                raise ConfigError("--out", f"{p} exists and is not empty", "an empty or new directory, or --resume")
            self.require_run("--out")

    def prepare(self, config: dict, resume: bool, resolved: dict | None = None,
                robot: dict | None = None) -> bool:
        """Create or reopen the directory, under its lock (:meth:`lock`). Returns True when an
        existing run is resumed."""
        self.check_openable(resume)
        p = self.path
        if p.is_dir() and (resume or not self._holds_files()):
            self._clear_temp_files()
        if self._holds_files():  # and resume, as check_openable says
            if self.complete:  # a sealed manifest that changed is damage, whatever config it now holds
                self._check_sealed_manifest()
            self.check_same_config(config)
            if not self.complete:  # a finished run mixes nothing
                self.check_same_robot(robot or {})
            return True
        p.mkdir(parents=True, exist_ok=True)
        atomic_write_json(p / MANIFEST, {
            "config": config, "config_hash": config_hash(config), "seed": config.get("seed"),
            "provenance": provenance(), "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            # every option with its value, defaults included: a later change of a default stays visible
            "resolved_options": resolved or {},
            "robot": robot or {}, "layout": LAYOUT, "checkpoint": {"sha256": None, "pending": None},
        })
        return False

    def _holds_files(self) -> bool:
        """Whether the directory holds anything but its lock file and temp files of killed writes."""
        return self.path.is_dir() and any(f.name != RUN_LOCK and not self._is_temp(f) for f in self.path.iterdir())

    def _clear_temp_files(self) -> None:
        """Remove the temp files (``.<name>.*.tmp``) a kill left mid atomic write: the file itself is
        still the old one (or absent, for a run killed while writing its manifest)."""
        for f in self.path.iterdir():
            if self._is_temp(f):
                f.unlink()

    @staticmethod
    def _is_temp(f: Path) -> bool:
        return f.is_file() and f.name.endswith(".tmp") and any(f.name.startswith(f".{n}.") for n in _OWN_FILES)

    def check_same_config(self, config: dict) -> None:
        changes = _diff(self.manifest()["config"], config)
        if changes:
            raise ConfigError("--out", f"{self.path} holds a run with another config ({'; '.join(changes)})",
                              "the same config, or a new --out")

    def check_same_robot(self, robot: dict) -> None:
        m = self.manifest()
        if "robot" not in m:
            return  # a manifest older than robot hashes
        changed = [f"{role} {new['path']}" for role, new in robot.items()
                   if m["robot"].get(role, {}).get("sha256") != new["sha256"]]
        changed += [f"{role} (no longer used)" for role in m["robot"] if role not in robot]
        if changed:
            raise ConfigError("--resume", f"the robot of {self.path} changed since the run started: "
                              + ", ".join(changed), "restore the original files, or a new --out")

    # -- checkpoints -----------------------------------------------------------------------------
    def save_checkpoint(self, payload: dict, cursor: LogCursor) -> None:
        """Write the checkpoint atomically. The manifest first records its hash as pending beside the
        one on disk, so that a kill between the two writes leaves a checkpoint the manifest accepts."""
        data = pickle.dumps({**payload, "log_lines": cursor.lines, "log_size": cursor.size,
                             "log_sha256": cursor.sha256, "log_line_digests": bytes(cursor.line_digests)},
                            protocol=pickle.HIGHEST_PROTOCOL)
        digest = hashlib.sha256(data).hexdigest()
        m = self.manifest()
        self._write_manifest({**m, "checkpoint": {"sha256": self._on_disk, "pending": digest}})
        atomic_write_bytes(self.path / CHECKPOINT, data)
        if self._on_disk is None:  # the first checkpoint: confirm it, so that deleting it is noticed
            self._write_manifest({**m, "checkpoint": {"sha256": digest, "pending": None}})
        self._on_disk = digest

    def _write_manifest(self, m: dict) -> None:
        atomic_write_json(self.path / MANIFEST, m)

    def load_checkpoint(self) -> dict | None:
        """The checkpoint, if this directory wrote one; None for a run killed before its first."""
        m = self.manifest()
        path = self.path / CHECKPOINT
        layout = m.get("layout")
        recorded = m.get("checkpoint", {})
        accepted = {h for h in (recorded.get("sha256"), recorded.get("pending")) if h}
        if not path.exists():
            if layout is not None and recorded.get("sha256"):
                raise DamagedError(path, "is missing but this run directory wrote one",
                                   f"restore it from a backup, or {_NEW_OUT}; the log was not touched")
            if layout is None and self.log.path.exists() and self.log.path.stat().st_size:
                raise DamagedError(path, "is missing but the log holds iterations",
                                   f"restore it from a backup, or {_NEW_OUT}; the log was not touched")
            return None
        data = path.read_bytes()
        digest = hashlib.sha256(data).hexdigest()
        if layout is not None and digest not in accepted:
            raise DamagedError(path, "is not the checkpoint this run directory wrote (damaged, or copied "
                               "from elsewhere); it was not loaded, since unpickling runs code",
                               f"restore it from a backup, or {_NEW_OUT}")
        try:
            ck = pickle.loads(data)
        except Exception as exc:  # noqa: BLE001 - any unpickling failure is a damaged file
            raise DamagedError(path, f"cannot be read ({type(exc).__name__})", f"restore it, or {_NEW_OUT}") from None
        _check_checkpoint(path, ck)
        ck["state"] = upgrade_state(ck["state"], lambda: self._covered_rows(int(ck["log_lines"])))
        self._on_disk = digest
        return ck

    # -- the log against its checkpoint ------------------------------------------------------------
    def restore_log(self, ck: dict | None) -> LogCursor:
        """Cut the log back to the checkpoint ``ck`` (None: no checkpoint, an empty log) and return the
        cursor to continue it. A torn or corrupt tail is dropped; damage inside the checkpointed
        part is a :class:`DamagedError` and changes nothing."""
        data = self._log_bytes(ck)
        size = self._covered_size(data, ck)
        if len(data) != size:
            self.log.truncate_bytes(size)
        prefix = data[:size]
        digests = None if ck is None else ck.get("log_line_digests")
        if digests is None:  # a checkpoint older than line hashes
            digests = b"".join(_line_digest(line) for line in _complete_lines(prefix))
        return LogCursor(0 if ck is None else int(ck["log_lines"]), size, hashlib.sha256(prefix), digests)

    def check_log(self, ck: dict | None, *, finished: bool) -> None:
        """Check the log against the checkpoint ``ck`` and change nothing: damage inside the part it
        covers is a :class:`DamagedError`, as for :meth:`restore_log`. After the covered part, an
        unfinished run may hold a torn or corrupt tail (a kill mid-append, which a resume cuts off); a
        finished run's log ends with its last checkpoint, so anything after it is damage."""
        data = self._log_bytes(ck)
        size = self._covered_size(data, ck)
        if finished and len(data) != size:
            raise DamagedError(self.log.path, f"holds {len(data) - size} bytes after the last iteration the run "
                               "finished with", f"restore it from a backup, or {_NEW_OUT}")

    def _log_bytes(self, ck: dict | None) -> bytes:
        lines = 0 if ck is None else int(ck["log_lines"])
        if not self.log.path.exists():
            if lines:
                raise DamagedError(self.log.path, f"is missing but the checkpoint covers {lines} iterations",
                                   f"restore it from a backup, or {_NEW_OUT}")
            return b""
        return self.log.path.read_bytes()

    def _covered_size(self, data: bytes, ck: dict | None) -> int:
        """The size of the part of the log ``data`` that checkpoint ``ck`` covers, once checked. The
        checkpoint's size and running hash check it at once; when they disagree, its lines are read in
        order so that the error names the first damaged one: a line that is not its iteration's
        record, or one whose hash differs from the checkpoint's (older checkpoints keep no line
        hashes: their error says only that the log changed). Lines are counted in the file as it is,
        not within the checkpoint's byte size, so a line replaced by one of another length is named."""
        if ck is None:
            return 0
        lines = int(ck["log_lines"])
        size, full = ck.get("log_size"), ck.get("log_sha256")
        hashed = size is not None and full is not None
        if hashed:
            prefix = data[:size]
            if len(prefix) == size and prefix.count(b"\n") == lines and hashlib.sha256(prefix).hexdigest() == full:
                return size
        remedy = f"restore it from a backup, or {_NEW_OUT}"
        whole = _complete_lines(data)
        digests = ck.get("log_line_digests")
        for k, line in enumerate(whole[:lines]):
            self._parse_line(line, k)
            if digests is not None and _line_digest(line) != digests[_DIGEST * k:_DIGEST * (k + 1)]:
                raise DamagedError(self.log.path, f"line {k + 1} was changed after its checkpoint was written", remedy)
        if len(whole) < lines:
            raise DamagedError(self.log.path, f"is shorter than its checkpoint ({len(whole)} of {lines} lines)", remedy)
        if hashed:
            raise DamagedError(self.log.path, "was changed after its checkpoint was written", remedy)
        return sum(len(line) for line in whole[:lines])  # a checkpoint older than log hashes: its lines parsed


_CHECKPOINT_KEYS = ("optimizer", "schedule", "state", "log_lines")  # what resuming reads from a checkpoint


def _check_checkpoint(path: Path, ck: Any) -> None:
    """Refuse, by name, a checkpoint that lacks a key resuming reads or holds a value of another kind
    (a forged or foreign pickle whose hash the manifest records): a :class:`DamagedError`, not a
    ``KeyError`` deep inside the resume."""
    from .loop import LoopState

    remedy = f"restore it from a backup, or {_NEW_OUT}"
    if not isinstance(ck, dict):
        raise DamagedError(path, f"is not a devlearn checkpoint (it holds {with_article(type(ck).__name__)}, not a dict)",
                           remedy)
    for key in _CHECKPOINT_KEYS:
        if key not in ck:
            raise DamagedError(path, f"lacks the key {key!r} of a devlearn checkpoint", remedy)
    if not isinstance(ck["state"], LoopState):
        raise DamagedError(path, f"holds {with_article(type(ck['state']).__name__)} under 'state', not the loop's state",
                           remedy)
    from .curricula.base import Curriculum
    from .optimizers.base import Optimizer
    from .schedules.base import Schedule

    for key, kind, what in (("optimizer", Optimizer, "an optimizer"), ("schedule", Schedule, "a schedule"),
                            ("curriculum", Curriculum, "a curriculum")):
        if (key in ck or key != "curriculum") and not isinstance(ck.get(key), kind):
            raise DamagedError(path, f"holds {with_article(type(ck.get(key)).__name__)} under {key!r}, not {what}", remedy)
    for key in ("log_lines", "log_size"):
        v = ck.get(key, 0)
        if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 0):
            raise DamagedError(path, f"holds {v!r} under {key!r}, not a count", remedy)
    if not isinstance(ck.get("log_sha256", ""), (str, type(None))):
        raise DamagedError(path, "holds no SHA-256 string under 'log_sha256'", remedy)
    digests = ck.get("log_line_digests")
    if digests is not None and (not isinstance(digests, bytes) or len(digests) != _DIGEST * ck["log_lines"]):
        raise DamagedError(path, f"holds no hash per log line under 'log_line_digests' for its {ck['log_lines']} lines",
                           remedy)


__all__ = ["BEST", "CHECKPOINT", "EVALUATIONS", "ITERATIONS", "LOG", "MANIFEST", "RESULT_FILES", "RUN_LOCK", "SEAL",
           "SEALED_FILES", "SUMMARY", "LogCursor", "RunDirectory", "file_seal", "read_json_object", "robot_files",
           "seal_damage", "sha256_file", "upgrade_iterations", "upgrade_log_row", "upgrade_state", "upgrade_summary"]
