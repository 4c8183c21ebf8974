"""The run directory: its file names, writers and readers, and the checks that keep it whole.

A run directory holds

* ``manifest.json``    the full config, its hash, the seed, provenance, the hashes of the robot's
  files and of the checkpoint this directory wrote (written first, updated per checkpoint);
* ``log.jsonl``        one line per iteration (summary + every candidate), appended and fsynced;
* ``checkpoint.pkl``   optimizer, schedule and loop state after the last logged iteration (atomic),
  with the size and hash of the log it belongs to;
* at the end: ``evaluations.parquet`` (one row per rollout), ``iterations.parquet``, ``best.json``
  and ``summary.json``, whose presence marks the run complete;
* ``.run.lock``        the lock a process writing the directory holds (:mod:`devlearn.locks`).

A checkpoint is a pickle, and unpickling runs code: **a run directory is code**, to be opened
only when it comes from someone you trust. A checkpoint is loaded only when its SHA-256 is one
this directory's manifest recorded, so a damaged checkpoint or one copied from elsewhere is
refused before it is unpickled. Resume checks the log against the checkpoint: lines after the
checkpoint (a torn or corrupt tail) are cut off, a change inside the checkpointed part is refused.
"""

from __future__ import annotations

import hashlib
import json
import pickle
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ConfigError, DamagedError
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
RUN_LOCK = ".run.lock"
RESULT_FILES = (EVALUATIONS, ITERATIONS, BEST, SUMMARY)  # written by finalize, summary last
_OWN_FILES = (MANIFEST, LOG, CHECKPOINT, *RESULT_FILES)
LAYOUT = 2  # manifests with checkpoint and robot hashes; older ones (no "layout") are read without them

_NEW_OUT = "start a new --out (this directory is left as it is)"


def sha256_file(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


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
    """Size and running SHA-256 of the log's lines so far (a checkpoint records both)."""

    def __init__(self, lines: int = 0, size: int = 0, digest: "hashlib._Hash | None" = None):
        self.lines, self.size = lines, size
        self._hash = digest or hashlib.sha256()

    def add(self, line: bytes) -> None:
        self.lines += 1
        self.size += len(line)
        self._hash.update(line)

    @property
    def sha256(self) -> str:
        return self._hash.hexdigest()


class RunDirectory:
    """The files of one run (see the module docstring)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.log = JsonlLog(self.path / LOG)
        self.was_complete = False  # set by devlearn.run.run when it found the run already complete
        self.rewritten: list[str] = []  # set by devlearn.run.run: result files it found unreadable and rewrote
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
        return read_json_object(self.path / MANIFEST, f"restore it from a backup, or {_NEW_OUT}")

    def summary(self) -> dict:
        return read_json_object(self.path / SUMMARY, "rerun with --resume to rewrite it")

    def best(self) -> tuple[np.ndarray, dict]:
        """The best candidate: ``best.json`` of a finished run, else the best of the loop state its
        checkpoint holds (the loop's best is the run's one notion of best)."""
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
        if state is None or state.best_params is None or state.best_record is None:
            raise ConfigError("run directory", f"{self.path} holds no candidate that did not fall")
        return state.best_params.copy(), {**state.best_record, "params": state.best_params.tolist()}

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
        """Make a finished run unfinished again (its summary first), so that resuming it rewrites its
        results from its checkpoint."""
        for name in (SUMMARY, EVALUATIONS, ITERATIONS, BEST):
            (self.path / name).unlink(missing_ok=True)

    def log_rows(self) -> list[dict]:
        """The log's complete lines; a line that is not JSON is a :class:`DamagedError`."""
        rows = []
        for k, line in enumerate(self._log_lines()):
            rows.append(self._parse_line(line, k))
        return rows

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
            if not (p / MANIFEST).exists():
                raise ConfigError("--out", f"{p} is not a devlearn run directory (no {MANIFEST})")

    def prepare(self, config: dict, resume: bool, resolved: dict | None = None,
                robot: dict | None = None) -> bool:
        """Create or reopen the directory, under its lock (:meth:`lock`). Returns True when an
        existing run is resumed."""
        self.check_openable(resume)
        p = self.path
        if p.is_dir() and (resume or not self._holds_files()):
            self._clear_temp_files()
        if self._holds_files():  # and resume, as check_openable says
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
                             "log_sha256": cursor.sha256}, protocol=pickle.HIGHEST_PROTOCOL)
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
        if not isinstance(ck, dict) or "log_lines" not in ck:
            raise DamagedError(path, "is not a devlearn checkpoint", f"restore it, or {_NEW_OUT}")
        self._on_disk = digest
        return ck

    def restore_log(self, ck: dict | None) -> LogCursor:
        """Cut the log back to the checkpoint ``ck`` (None: no checkpoint, an empty log) and return the
        cursor to continue it. A torn or corrupt tail is dropped; damage inside the checkpointed
        part is a :class:`DamagedError` and changes nothing."""
        lines = 0 if ck is None else int(ck["log_lines"])
        data = self.log.path.read_bytes() if self.log.path.exists() else b""
        if lines and not self.log.path.exists():
            raise DamagedError(self.log.path, f"is missing but the checkpoint covers {lines} iterations",
                               f"restore it from a backup, or {_NEW_OUT}")
        size = ck.get("log_size") if ck is not None else 0
        if size is None:  # a checkpoint older than log hashes: count lines
            size = self._prefix_size(data, lines)
        prefix = data[:size]
        digest = hashlib.sha256(prefix)
        hashed = ck is not None and "log_sha256" in ck
        if len(data) < size or prefix.count(b"\n") != lines or (ck is not None and hashed
                                                                and digest.hexdigest() != ck["log_sha256"]):
            self._raise_first_damage(prefix, lines)
        if not hashed:  # an older checkpoint: at least every covered line must be its iteration's record
            for k, line in enumerate(prefix.splitlines(keepends=True)):
                self._parse_line(line, k)
        if len(data) != size:
            self.log.truncate_bytes(size)
        return LogCursor(lines, size, digest)

    def _prefix_size(self, data: bytes, lines: int) -> int:
        keep = 0
        for _ in range(lines):
            nl = data.find(b"\n", keep)
            if nl < 0:
                self._raise_first_damage(data, lines)
            keep = nl + 1
        return keep

    def _raise_first_damage(self, prefix: bytes, lines: int) -> None:
        parts = prefix.splitlines(keepends=True)
        for k, line in enumerate(parts[:lines]):
            self._parse_line(line, k)
        if len(parts) < lines or not prefix.endswith(b"\n"):
            raise DamagedError(self.log.path, f"is shorter than its checkpoint ({len(parts)} of {lines} lines)",
                               f"restore it from a backup, or {_NEW_OUT}")
        raise DamagedError(self.log.path, "was changed after its checkpoint was written",
                           f"restore it from a backup, or {_NEW_OUT}")


__all__ = ["BEST", "CHECKPOINT", "EVALUATIONS", "ITERATIONS", "LOG", "MANIFEST", "RESULT_FILES", "RUN_LOCK", "SUMMARY",
           "LogCursor", "RunDirectory", "read_json_object", "robot_files", "sha256_file"]
