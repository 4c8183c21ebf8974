"""Progress of a run: a bar on a terminal, a plain line every so often anywhere else.

A bar redraws itself with carriage returns, which a log file or a pipe keeps as one ever-growing
line, or (tqdm's choice when stderr is not a terminal) never shows. So a run whose stderr is not a
terminal prints one plain line every :data:`LINE_INTERVAL_S` seconds instead, as pip does: a
piped or ``nohup``-ed run that lasts minutes still says how far it is.

Both say the best as the oracle reads it (:class:`~devlearn.score.ScoreReading`: ``best distance
walked 0.412 m``, ``best reach cost 6.410``) and the share of the iteration that did not end ok in
the task's word for a failure (``fell 20%``), never an oracle's special case.

A terminal that reports 0 columns (a serial console, a container's pty never sized) would get no
bar at all from tqdm, so the bar is then drawn :data:`FALLBACK_COLUMNS` wide.
"""

from __future__ import annotations

import os
import sys
import time
from typing import IO, Literal

from .score import ScoreReading

LINE_INTERVAL_S = 30.0  # seconds between two plain progress lines (a bar on a terminal redraws at will)
PLAIN = ScoreReading("fitness")  # the reading of a bare fitness, when no oracle says otherwise
FALLBACK_COLUMNS = 80  # the bar's width on a terminal that reports none (shutil.get_terminal_size's fallback)

Mode = Literal["bar", "lines"]


def auto_mode(stream: IO[str] | None = None) -> Mode:
    """``"bar"`` when the stream (default stderr) is a terminal, else ``"lines"``."""
    stream = sys.stderr if stream is None else stream
    try:
        return "bar" if stream.isatty() else "lines"
    except (AttributeError, ValueError):  # a closed or exotic stream
        return "lines"


def terminal_columns(stream: IO[str]) -> int:
    """The width of the terminal ``stream`` writes to, 0 when it reports none (or is no terminal)."""
    try:
        return os.get_terminal_size(stream.fileno()).columns
    except (AttributeError, ValueError, OSError):  # no file descriptor, a closed stream, not a terminal
        return 0


class Progress:
    """One run's progress: ``update(iteration, best=..., psi=..., falls=...)`` after each iteration,
    ``write(line)`` for a message, ``close()`` at the end.

    ``reading`` names the best and its unit, ``failure`` is the task's word for the share that did
    not end ok (the module docstring). ``mode="bar"`` draws a tqdm bar (placed by
    ``position``/``leave`` when a campaign stacks several), as wide as the terminal or
    :data:`FALLBACK_COLUMNS` when it reports 0 columns; ``mode="lines"`` prints ``desc: iteration
    i/N, best ..., psi ..., fell ...`` at most every ``interval`` seconds, and the last iteration always."""

    def __init__(self, total: int | None, initial: int, *, mode: Mode, desc: str,
                 reading: ScoreReading = PLAIN, failure: str = "failed",
                 position: int | None = None, leave: bool = True, interval: float = LINE_INTERVAL_S,
                 stream: IO[str] | None = None, clock=time.monotonic):
        self.total, self.mode, self.desc, self.reading, self.failure = total, mode, desc, reading, failure
        self.interval, self.clock = interval, clock
        self.stream = sys.stderr if stream is None else stream
        self._last = clock()
        self._bar = None
        if mode == "bar":
            from tqdm.auto import tqdm

            sized = terminal_columns(self.stream) > 0  # else tqdm, reading 0 columns, would draw nothing
            self._bar = tqdm(total=total, initial=initial, desc=desc, unit="it", dynamic_ncols=sized,
                             ncols=None if sized else FALLBACK_COLUMNS, position=position, leave=leave,
                             file=self.stream)

    def status(self, best: float, psi: float, falls: float) -> str:
        """``best distance walked 0.100 m, psi 1.00, fell 25%``: what a bar's postfix and a line say."""
        return f"best {self.reading.fixed(best)}, psi {psi:.2f}, {self.failure} {falls:.0%}"

    def update(self, iteration: int, *, best: float, psi: float, falls: float) -> None:
        """``falls`` is the share of the iteration that did not end ok, said in the task's word."""
        if self._bar is not None:
            self._bar.update(1)
            self._bar.set_postfix_str(self.status(best, psi, falls), refresh=False)
            return
        now = self.clock()
        last = self.total is not None and iteration >= self.total - 1
        if now - self._last < self.interval and not last:
            return
        self._last = now
        of = f"/{self.total - 1}" if self.total is not None else ""
        print(f"{self.desc}: iteration {iteration}{of}, {self.status(best, psi, falls)}", file=self.stream, flush=True)

    def write(self, message: str) -> None:
        """One line on the stream, above the bar when there is one."""
        if self._bar is not None:
            self._bar.write(message, file=self.stream)
        else:
            print(message, file=self.stream, flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


__all__ = ["FALLBACK_COLUMNS", "LINE_INTERVAL_S", "Progress", "auto_mode", "terminal_columns"]
