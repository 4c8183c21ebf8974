"""Durable files: atomic writes, an append-only JSONL log that tolerates a torn last line.

* :func:`atomic_write_bytes` writes a temp file in the same directory, fsyncs it, ``os.replace``\\ s
  it over the target and fsyncs the directory: a reader sees the old file or the new one, never half.
* :class:`JsonlLog` appends one JSON object per line and fsyncs; :meth:`JsonlLog.read` drops a
  truncated last line (a ``kill -9`` mid-write) and :meth:`JsonlLog.truncate_bytes` cuts the log
  back to a checkpoint on resume (:mod:`devlearn.rundir` decides where).

An ``OSError`` raised by these writers always names the file written (a full disk fails a
``write`` or an ``fsync``, which carry no file name of their own), so that its one line says which
file; the temp file of an atomic write is named by its target, the file the user knows.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator

_UMASK = os.umask(0)
os.umask(_UMASK)


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass  # some filesystems cannot fsync a directory
    finally:
        os.close(fd)


@contextmanager
def naming(path: str | Path, *aliases: str) -> Iterator[None]:
    """Give an ``OSError`` raised in the block the file name ``path`` when it has none, or when it
    names one of ``aliases`` (a temp file standing in for ``path``)."""
    try:
        yield
    except OSError as exc:
        if exc.filename is None or str(exc.filename) in aliases:
            exc.filename = str(path)
        raise


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as exc:  # it names a temp file that never existed
        exc.filename = str(path)
        raise
    _write_replace(fd, tmp, path, data)
    _fsync_dir(path.parent)


def _write_replace(fd: int, tmp: str, path: Path, data: bytes) -> None:
    try:
        with naming(path, tmp):
            os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp creates 0600; give the file the usual permissions
            with os.fdopen(fd, "wb") as f:
                f.write(data)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def json_default(v: Any) -> Any:
    if hasattr(v, "tolist"):
        return v.tolist()
    if isinstance(v, Path):
        return str(v)
    raise TypeError(f"not JSON serialisable: {type(v).__name__}")


def _clean(v: Any) -> Any:
    """Replace non-finite floats by None recursively (JSON has no NaN)."""
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    return v


def dumps(obj: Any, **kw: Any) -> str:
    return json.dumps(_clean(obj), default=json_default, allow_nan=False, **kw)


def json_bytes(obj: Any) -> bytes:
    """The bytes :func:`atomic_write_json` writes for ``obj`` (a seal hashes them before they are written)."""
    return (dumps(obj, indent=2, sort_keys=True) + "\n").encode()


def atomic_write_json(path: str | Path, obj: Any) -> None:
    atomic_write_bytes(path, json_bytes(obj))


class JsonlLog:
    """Append-only JSON-lines file, fsynced per append."""

    def __init__(self, path: str | Path):
        self.path = Path(path)

    def append(self, obj: Any) -> bytes:
        """Append ``obj`` as one line and fsync; returns the bytes written."""
        line = (dumps(obj, sort_keys=True) + "\n").encode()
        with naming(self.path), open(self.path, "ab") as f:
            f.write(line)
            f.flush()
            os.fsync(f.fileno())
        return line

    def read(self) -> list[dict]:
        if not self.path.exists():
            return []
        rows = []
        with open(self.path, encoding="utf-8") as f:
            for line in f:
                if not line.endswith("\n"):
                    break  # torn last line
                rows.append(json.loads(line))
        return rows

    def truncate_bytes(self, size: int) -> None:
        """Cut the file back to its first ``size`` bytes (a tail the checkpoint does not cover)."""
        with naming(self.path), open(self.path, "r+b") as f:
            f.truncate(size)
            f.flush()
            os.fsync(f.fileno())
