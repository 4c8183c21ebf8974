"""One lock implementation for run and campaign directories.

:func:`directory_lock` holds an exclusive ``flock`` on a lock file inside the directory and writes
the holder's pid into it. The OS drops the lock when its holder dies, even by ``kill -9``, so a
stale lock file never blocks a later command; the file itself is left in place (removing it would
let a third process lock a new file while a second still holds the old one).

A second holder, in another process or another thread, is refused at once with
:class:`~devlearn.errors.InUseError` naming the pid in the file: two writers of one directory
would interleave their records. A lock taken with ``reentrant=True`` may be taken again by the
thread that holds it (a campaign holds its run's lock while it checks and repairs the run, and
:func:`devlearn.run.run` inside takes it again); the lock is released when the outermost holder
leaves. Locks are told apart by the lock file's device and inode, so a directory renamed away
(a campaign setting a damaged run aside) keeps its lock, and a new directory at the old path
gets its own.
"""

from __future__ import annotations

import os
import threading
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from .errors import InUseError

_held: dict[tuple[int, int], list[int]] = {}  # (st_dev, st_ino) -> [holding thread, depth]
_guard = threading.Lock()


@contextmanager
def directory_lock(directory: str | Path, name: str, what: str, *, reentrant: bool = False) -> Iterator[None]:
    """Hold the exclusive lock ``directory/name`` while the block runs (``what`` names the holder
    in the refusal: "run", "campaign"). The directory must exist; a holder elsewhere raises
    :class:`~devlearn.errors.InUseError` before anything is written."""
    import fcntl

    directory = Path(directory)
    path = directory / name
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)  # not inherited across exec (PEP 446)
    me = threading.get_ident()
    try:
        st = os.fstat(fd)
        key = (st.st_dev, st.st_ino)
        with _guard:
            entry = _held.get(key)
            if reentrant and entry is not None and entry[0] == me:
                entry[1] += 1
                os.close(fd)
                fd = -1
            else:
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except BlockingIOError:
                    holder = os.pread(fd, 64, 0).decode(errors="replace").strip()
                    raise InUseError(directory, what, holder) from None
                _held[key] = [me, 1]
                try:
                    os.ftruncate(fd, 0)
                    os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
                except OSError as exc:
                    del _held[key]
                    if exc.filename is None:
                        exc.filename = str(path)
                    raise
    except BaseException:
        if fd >= 0:
            os.close(fd)
        raise
    try:
        yield
    finally:
        with _guard:
            entry = _held[key]
            entry[1] -= 1
            if entry[1] == 0:
                del _held[key]
                os.close(fd)  # releases the lock


__all__ = ["directory_lock"]
