"""Progress of a run: a bar on a terminal, a plain line every so often anywhere else.

A bar redraws itself with carriage returns, which a log file or a pipe keeps as one ever-growing
line, or (tqdm's choice when stderr is not a terminal) never shows. So a run whose stderr is not a
terminal prints one plain line every :data:`LINE_INTERVAL_S` seconds instead, as pip does: a
piped or ``nohup``-ed run that lasts minutes still says how far it is.
"""

from __future__ import annotations

import sys
import time
from typing import IO, Literal

LINE_INTERVAL_S = 30.0  # seconds between two plain progress lines (a bar on a terminal redraws at will)

Mode = Literal["bar", "lines"]


def auto_mode(stream: IO[str] | None = None) -> Mode:
    """``"bar"`` when the stream (default stderr) is a terminal, else ``"lines"``."""
    stream = sys.stderr if stream is None else stream
    try:
        return "bar" if stream.isatty() else "lines"
    except (AttributeError, ValueError):  # a closed or exotic stream
        return "lines"


class Progress:
    """One run's progress: ``update(iteration, best=..., psi=..., falls=...)`` after each iteration,
    ``write(line)`` for a message, ``close()`` at the end.

    ``mode="bar"`` draws a tqdm bar (placed by ``position``/``leave`` when a campaign stacks
    several); ``mode="lines"`` prints ``desc: iteration i/N, best ..., psi ..., falls ...`` at most
    every ``interval`` seconds, and the last iteration always."""

    def __init__(self, total: int | None, initial: int, *, mode: Mode, desc: str, unit: str = "m",
                 position: int | None = None, leave: bool = True, interval: float = LINE_INTERVAL_S,
                 stream: IO[str] | None = None, clock=time.monotonic):
        self.total, self.mode, self.desc, self.unit = total, mode, desc, unit
        self.interval, self.clock = interval, clock
        self.stream = sys.stderr if stream is None else stream
        self._last = clock()
        self._fell = False  # whether a rollout fell yet: the progress word follows (update)
        self._bar = None
        if mode == "bar":
            from tqdm.auto import tqdm

            self._bar = tqdm(total=total, initial=initial, desc=desc, unit="it", dynamic_ncols=True,
                             position=position, leave=leave, file=self.stream)

    def update(self, iteration: int, *, best: float, psi: float, falls: float, fell: bool = True) -> None:
        """``falls`` is the share of the iteration that did not end ok; ``fell`` whether any of it fell.
        The word is "falls" once a rollout fell, "failed" until then: a task that cannot fall (a
        function oracle) never reads of falls."""
        self._fell = self._fell or fell
        word = "falls" if self._fell else "failed"
        if self._bar is not None:
            self._bar.update(1)
            self._bar.set_postfix(best=f"{best:.3f}{self.unit}", psi=f"{psi:.2f}", **{word: f"{falls:.0%}"},
                                  refresh=False)
            return
        now = self.clock()
        last = self.total is not None and iteration >= self.total - 1
        if now - self._last < self.interval and not last:
            return
        self._last = now
        of = f"/{self.total - 1}" if self.total is not None else ""
        print(f"{self.desc}: iteration {iteration}{of}, best {best:.3f} {self.unit}, psi {psi:.2f}, "
              f"{word} {falls:.0%}", file=self.stream, flush=True)

    def write(self, message: str) -> None:
        """One line on the stream, above the bar when there is one."""
        if self._bar is not None:
            self._bar.write(message, file=self.stream)
        else:
            print(message, file=self.stream, flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


__all__ = ["LINE_INTERVAL_S", "Progress", "auto_mode"]
