"""Exceptions and warnings raised by devlearn.

Every error a user can cause is one line that the CLI prints as is:

* :class:`ConfigError` -- bad input (an unknown name, an option out of range, a malformed file
  given on the command line); the CLI exits with status 2.
* :class:`DamagedError` -- a file devlearn wrote earlier is damaged, missing or foreign; the CLI
  exits with status 1, since the fault is in the data, not in the command.
* :class:`InUseError` -- another devlearn process holds the directory; the CLI exits with status 1,
  since the same command succeeds unchanged once that process is done.
* :class:`Terminated` -- SIGTERM, a ``KeyboardInterrupt`` raised by the CLI's handler, so a run
  stops as it does on Ctrl-C; the CLI exits with status 143 (Ctrl-C: 130).
* :class:`FirstBatchFailed` -- the oracle could evaluate no candidate of a run's first batch; and
  :class:`OptimizerFailed` -- a third-party optimizer failed inside its own code in a way devlearn
  knows. Both exit with status 1: the input was well formed, the task or a library is at fault.

Operating-system errors (a read-only directory, a full disk) reach the CLI as ``OSError`` and are
turned into one line by :func:`os_error_line`, also with status 1.
"""

from __future__ import annotations

import errno
from collections.abc import Iterable
from pathlib import Path


class DevlearnError(Exception):
    """Base class of all devlearn errors."""


class ConfigError(DevlearnError, ValueError):
    """Bad user input: an unknown name, an option out of range, a malformed vector.

    The message is a single line that names the field and says what is accepted.
    """

    def __init__(self, field: str, problem: str, accepted: str | Iterable[str] | None = None):
        if accepted is not None and not isinstance(accepted, str):
            accepted = ", ".join(str(a) for a in accepted) or "(none)"
        message = f"{field}: {problem}" + (f"; accepted: {accepted}" if accepted else "")
        super().__init__(message)
        self.field = field
        self.problem = problem
        self.accepted = accepted


class DamagedError(DevlearnError):
    """A file of a run or campaign directory is damaged, missing or not written by that directory.

    The message names the file, says what is wrong and what to do; nothing was changed on disk.
    """

    def __init__(self, path: str | Path, problem: str, remedy: str):
        super().__init__(f"{path}: {problem}; {remedy}")
        self.path = Path(path)
        self.problem = problem
        self.remedy = remedy


class InUseError(DevlearnError):
    """A run or campaign directory is held by another devlearn process (its lock is taken).

    The message names the directory and the holder's pid; nothing was written. Not bad input: the
    same command succeeds once the holder is done, so the CLI exits with status 1.
    """

    def __init__(self, path: str | Path, what: str, holder: str):
        who = f"pid {holder}" if holder else "its pid not yet written: it is starting"
        super().__init__(f"{path}: in use by another devlearn {what} ({who}); "
                         "wait for it to finish, or choose another --out")
        self.path = Path(path)
        self.holder = holder


class FirstBatchFailed(DevlearnError):
    """No candidate of a run's first batch (iteration 0) was evaluated: every record is ``error`` or
    ``diverged``, one at least ``error``.

    The task itself is broken (a function that always raises or returns NaN, a model that cannot be
    built), so the rest of the budget would record nothing but the same error; the message quotes
    the first record's error."""


class OptimizerFailed(DevlearnError):
    """A third-party optimizer failed inside its own code in a way devlearn knows; the message names
    the versions involved and what works instead."""


class PluginError(DevlearnError):
    """A third-party plugin advertised through an entry point failed to load."""


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised by the CLI's handler where the process is (:mod:`devlearn.cli`): a
    KeyboardInterrupt, so everything that ends a run cleanly on Ctrl-C does so on ``kill`` too."""


def stopped(exc: KeyboardInterrupt) -> tuple[str, int]:
    """(the word, the exit status) of a command stopped from outside: ``interrupted``, 130 for
    Ctrl-C; ``terminated (SIGTERM)``, 143 for ``kill`` (the shells' 128 + the signal's number)."""
    return ("terminated (SIGTERM)", 143) if isinstance(exc, Terminated) else ("interrupted", 130)


class DevlearnWarning(UserWarning):
    """Something devlearn changed on the user's behalf (a capped worker count); the CLI prints it as one line."""


_OS_REMEDY = {
    errno.ENOSPC: "free some space, then rerun {rerun}",
    errno.EDQUOT: "free some space, then rerun {rerun}",
    errno.EACCES: "choose a writable location or fix its permissions",
    errno.EPERM: "choose a writable location or fix its permissions",
    errno.EROFS: "choose a location on a writable filesystem",
    errno.ENOENT: "check the path",
    errno.ENOTDIR: "check the path: a part of it is a file",
    errno.EISDIR: "give a file, not a directory",
    errno.EEXIST: "a file is in the way: choose another path",
}


def with_article(word: str) -> str:
    """``a dict``, ``an object``: a word (a type's name) with its indefinite article."""
    return f"{'an' if word[:1].lower() in 'aeiou' else 'a'} {word}"


def one_line(text: str) -> str:
    """``text`` (a library's message over several lines) joined into one line: lines are joined by
    "; ", or by a space after a line that ends with ":", so the CLI's one-line rule holds."""
    lines = [line.strip() for line in str(text).splitlines() if line.strip()]
    out = ""
    for line in lines:
        out += ("" if not out else " " if out.endswith(":") else "; ") + line
    return out


RERUN_RUN = "the same command with --resume"  # what resumes a devlearn run; any other command: the same command


def os_error_line(exc: OSError, rerun: str = RERUN_RUN) -> str:
    """One line for an operating-system error: the file, what the OS said, what to do. ``rerun``:
    what continues the command (``devlearn run``: with ``--resume``; ``devlearn campaign`` resumes
    by itself, and takes no ``--resume``)."""
    where = exc.filename if exc.filename is not None else "(no file)"
    what = exc.strerror or str(exc) or type(exc).__name__
    remedy = _OS_REMEDY.get(exc.errno or -1, "check the file and the disk, then rerun the same command")
    return f"{where}: {what}; {remedy.format(rerun=rerun)}"
