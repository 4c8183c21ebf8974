"""The ``devlearn`` command line. Each sub-command lives in its own module of this package,
exposing ``add_parser(subparsers)`` and ``main(args) -> int``.

No traceback reaches the user: bad input exits 2 and a damaged file, a directory in use by another
devlearn process, an OS error or an internal fault exits 1, each with one line. ``--debug`` (or
``DEVLEARN_DEBUG=1``) lets the exception through, traceback and all, for a bug report.

Stopped from outside, a command says so in one line and how to continue: Ctrl-C (SIGINT) exits 130,
``kill`` (SIGTERM: a scheduler's time limit, ``systemctl stop``) exits 143, the shells' 128 + signal.
SIGTERM is turned into :class:`Terminated`, a ``KeyboardInterrupt``, so that a run or campaign stops
at the same places and cleans up the same way for both, its checkpoint intact.
"""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys
import warnings
from collections.abc import Iterator
from contextlib import contextmanager

from ..errors import (
    RERUN_RUN,
    ConfigError,
    DamagedError,
    DevlearnError,
    DevlearnWarning,
    PluginError,
    Terminated,
    one_line,
    os_error_line,
    stopped,
)

# Sub-command modules, in the order ``devlearn --help`` lists them.
COMMANDS = ("list", "run", "evaluate", "campaign", "reevaluate", "report", "export", "plan", "render")
DEBUG_ENV = "DEVLEARN_DEBUG"


@contextmanager
def sigterm_raises() -> Iterator[None]:
    """While the command runs, SIGTERM raises :class:`Terminated` in this process (the one that set
    the handler: a worker forked with it dies as SIGTERM asks); the previous handler afterwards.
    Outside the main thread (a command run from a library's thread) signals cannot be set: nothing changes."""
    owner = os.getpid()

    def handler(signum, frame):
        if os.getpid() != owner:
            signal.signal(signal.SIGTERM, signal.SIG_DFL)
            os.kill(os.getpid(), signal.SIGTERM)
            return
        raise Terminated()

    try:
        previous = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Shows each option's default (when it has a value) and keeps the epilog's example as written."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        if "%(default)" in text or default in (None, False, [], argparse.SUPPRESS) or not action.option_strings:
            return text
        return f"{text} (default: %(default)s)"


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str):  # one line, exit 2 (argparse's own convention)
        self.exit(2, f"{self.prog}: error: {message}\n")


def parser() -> argparse.ArgumentParser:
    from .. import __version__

    p = _Parser(prog="devlearn", description="Developmental motor learning with maturational constraints.",
                epilog=f"--debug or {DEBUG_ENV}=1 shows the traceback of an error.")
    p.add_argument("--version", action="version", version=f"devlearn {__version__}")
    p.add_argument("--debug", action="store_true", help="show the traceback of an error instead of one line")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in COMMANDS:
        importlib.import_module(f".{name}_cmd", __name__).add_parser(sub)
    for command in sub.choices.values():  # --debug is accepted after the sub-command too
        command.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help=argparse.SUPPRESS)
    return p


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    if issubclass(category, DevlearnWarning):
        print(f"devlearn: warning: {message}", file=sys.stderr)
    else:
        sys.stderr.write(warnings.formatwarning(message, category, filename, lineno, line))


def _debug(args: argparse.Namespace) -> bool:
    return bool(getattr(args, "debug", False)) or os.environ.get(DEBUG_ENV, "") not in ("", "0")


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    debug = _debug(args)
    previous = warnings.showwarning
    warnings.showwarning = _show_warning
    try:
        with sigterm_raises():
            return int(args.func(args) or 0)
    except BrokenPipeError:  # e.g. `devlearn list | head`: the reader left, nothing to report
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except KeyboardInterrupt as exc:  # Ctrl-C, or SIGTERM (Terminated)
        word, code = stopped(exc)
        print(f"devlearn: {word}; rerun {_rerun(args)} to continue", file=sys.stderr)
        return code
    except Exception as exc:  # noqa: BLE001 - every error becomes one line; --debug lets it through
        if debug:
            raise
        code, line = _one_line(exc, _rerun(args))
        print(f"devlearn: error: {line}", file=sys.stderr)
        return code
    finally:
        warnings.showwarning = previous


def _rerun(args: argparse.Namespace) -> str:
    """What continues the command: ``devlearn run`` with ``--resume``; the others as they were."""
    return RERUN_RUN if getattr(args, "command", None) == "run" else "the same command"


def _one_line(exc: Exception, rerun: str = RERUN_RUN) -> tuple[int, str]:
    """(exit status, message) for an exception: 2 for bad input, 1 for a fault. The message is one
    line whatever the exception carries (a library's message quoted over several lines is joined)."""
    if isinstance(exc, (ConfigError, PluginError)):
        return 2, one_line(str(exc))
    if isinstance(exc, DamagedError):
        return 1, one_line(str(exc))
    if isinstance(exc, OSError):
        return 1, os_error_line(exc, rerun)
    text = " ".join(str(exc).split()) or "(no message)"
    if isinstance(exc, DevlearnError):
        return 1, text
    return 1, f"internal error ({type(exc).__name__}: {text}); rerun with --debug and report the traceback"
