"""A clock driven by competence progress (after Baranes & Oudeyer 2011, explauto's interest models).

The paper proposes to set psi "depending on the learning activity, and more precisely on
competence progress" (IV-A2), and names the "inverse of the learning" as a rule to explore (VI).
This clock is that inverse: it releases motor space when the learner has stopped progressing in
the space it has. Competence is the iteration's highest fitness among the rollouts that stood
(``IterationSummary.batch_max_fitness``). Over a sliding window of the last
``window`` competences, learning progress is, as in explauto's ``DiscreteProgress``, the
difference of the means of the newer and the older half; here it is also judged against its own
noise, so the rule has no unit::

    t = (mean(newer half) - mean(older half)) / se      (Welch's standard error of the difference)
    dpsi = max_step   if t < z   (no significant progress: a plateau, or a decline)
    dpsi = 0          otherwise  (the learner is improving: psi waits)

A window holding one repeated value has no competence signal at all and does not move psi.
Iterations where every candidate fell add no competence (the schedule's note says so).

Defaults and why: ``window = 20`` (two halves of 10 iterations, enough to average the noise of a
30-sample iteration best); ``z = 2`` (progress must stand two standard errors clear of noise);
``max_step = 4/300`` psi per iteration, the paper's case 1 pace (psi = 4 after 300 iterations,
V-B): a learner that plateaus for a whole run reaches about that, one that keeps improving waits.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Annotated

import numpy as np

from ..options import Range
from ..registry import schedules
from .base import IterationSummary, Schedule


@dataclass(frozen=True)
class CompetenceProgressOptions:
    window: Annotated[int, Range(ge=4, note="an even number: two halves")] = 20
    z: Annotated[float, Range(ge=0)] = 2.0
    max_step: Annotated[float, Range(ge=0)] = 4.0 / 300.0

    def __post_init__(self) -> None:
        if self.window % 2:
            raise ValueError(f"window must be an even number >= 4, got {self.window}")


def learning_progress(competences: np.ndarray) -> float:
    """|mean of the newer half - mean of the older half| of a window (explauto's progress)."""
    return abs(progress_t(competences)[0])


def progress_t(competences: np.ndarray) -> tuple[float, float]:
    """(mean(newer half) - mean(older half), that difference over its Welch standard error).

    The t value is +-inf when both halves are constant but differ, NaN when they are equal."""
    c = np.asarray(competences, dtype=float)
    half = len(c) // 2
    old, new = c[:half], c[half:]
    diff = float(np.mean(new) - np.mean(old))
    se = math.sqrt(float(np.var(old, ddof=1)) / len(old) + float(np.var(new, ddof=1)) / len(new)) \
        if half >= 2 else 0.0
    if se > 0:
        return diff, diff / se
    return diff, math.copysign(math.inf, diff) if diff else math.nan


@schedules.register("competence-progress")
class CompetenceProgressSchedule(Schedule):
    """psi advances while competence progress is not significant (a plateau), by max_step."""

    Options = CompetenceProgressOptions
    name = "competence-progress"

    def __init__(self, options=None):
        super().__init__(options)
        self.window: deque[float] = deque(maxlen=self.options.window)
        self.progress = math.nan

    def _dpsi(self, summary: IterationSummary) -> float:
        if math.isfinite(summary.batch_max_fitness):
            self.window.append(float(summary.batch_max_fitness))
        if len(self.window) < self.options.window:
            return 0.0
        self.progress, t = progress_t(np.array(self.window))
        if math.isnan(t):  # one repeated value: no signal
            return 0.0
        return self.options.max_step if t < self.options.z else 0.0
