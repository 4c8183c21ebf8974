"""The paper's clock (IV-B, MATURATION): psi follows the gradient of the learning curve.

    dpsi <- grad(fitBest(step));   psi(step) = max(psi(step-1) + dpsi, psi(step-1))

The paper does not say how the gradient is estimated, nor in which unit. Choices (all options):

* **The gradient** is the least-squares slope ``b`` (fitness per iteration) of the last ``window``
  values of ``fitBest(step)``, the iteration's highest fitness among the candidates that stood
  (``IterationSummary.batch_max_fitness``; iterations where every candidate fell are skipped, and
  the schedule's note says so).
* **It must be significant.** The clock moves only when ``b > z * se(b)``, with ``se(b)`` the
  standard error of the least-squares slope from the window's own residuals (``window >= 3``).
  A learning curve made of noise has slopes of a few standard errors either way; the paper's clock
  moves on learning, not on the draw of 30 samples.
* **In units of the task.** ``dpsi = gain * b / scale``: ``scale`` is the oracle's
  :attr:`~devlearn.oracles.base.Oracle.fitness_scale` (for walking, the robot's CoM height: a
  distance in body sizes), or the ``scale`` option. So the same curve in metres or centimetres,
  on Acroban or on a robot twice its size, gives the same psi.
* ``gain = 5.3`` psi per scale unit: calibrated once, from the paper, which reports psi = 4 when
  case 1's best had risen to 30 cm (V-B), from the 1.4 cm a robot standing in the trolley drifts:
  0.286 m is 0.75 of Acroban's 0.381 m CoM height, and 4 / 0.75 = 5.3. Summed over a steady rise
  the windowed slopes add up to the rise, so psi grows by ``gain`` per scale unit of progress.
* ``window = 10`` iterations: long enough to estimate a slope and its error from a 30-sample
  iteration best, short enough to follow a learning curve that changes over tens of iterations.
* ``z = 2``: about a 2.5 % one-sided chance per window that noise alone moves the clock, by a
  step of the size of the noise.
* ``max_step = 1`` psi per iteration: a guard against one freak rollout opening the whole motor
  space at once, not part of the paper's rule (``inf`` is the paper's rule exactly).
* ``signal = "iteration-best"`` is the paper's fitBest(step); ``"global-best"`` reads the run's best
  (``IterationSummary.best_fitness``), the option for a clock that moves on records only: monotone
  within a stage, NaN after a stage change until a candidate stands again.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Annotated, Literal

import numpy as np

from ..errors import ConfigError
from ..options import Range
from ..registry import schedules
from .base import IterationSummary, Schedule


@dataclass(frozen=True)
class GradientOptions:
    gain: Annotated[float, Range(ge=0)] = 5.3
    scale: Annotated[float, Range(gt=0, note="or unset: the oracle's fitness_scale")] | None = None
    window: Annotated[int, Range(ge=3, note="a slope and its standard error")] = 10
    z: Annotated[float, Range(ge=0)] = 2.0
    signal: Literal["iteration-best", "global-best"] = "iteration-best"
    max_step: Annotated[float, Range(gt=0, finite=False)] = 1.0


def slope_and_error(values: np.ndarray) -> tuple[float, float]:
    """Least-squares slope of ``values`` against 0..n-1 and its standard error (NaN when undefined:
    fewer than 2 points for the slope, fewer than 3 for the error)."""
    y = np.asarray(values, dtype=float)
    n = len(y)
    if n < 2:
        return math.nan, math.nan
    t = np.arange(n, dtype=float)
    t -= t.mean()
    sxx = float(np.dot(t, t))
    slope = float(np.dot(t, y - y.mean()) / sxx)
    if n < 3:
        return slope, math.nan
    resid = y - y.mean() - slope * t
    return slope, math.sqrt(float(np.dot(resid, resid)) / (n - 2) / sxx)


@schedules.register("gradient")
class GradientSchedule(Schedule):
    """The paper's rule: dpsi = gain * (significant slope of the iteration best) / fitness scale."""

    Options = GradientOptions
    name = "gradient"

    def __init__(self, options=None):
        super().__init__(options)
        self.history: deque[float] = deque(maxlen=self.options.window)

    def scale_for(self, summary: IterationSummary) -> float:
        """The fitness unit: the ``scale`` option, else the oracle's declared one."""
        if self.options.scale is not None:
            return float(self.options.scale)
        if math.isfinite(summary.fitness_scale) and summary.fitness_scale > 0:
            return float(summary.fitness_scale)
        raise ConfigError("schedule 'gradient' scale",
                          "the oracle declares no fitness_scale: give one, in the oracle's fitness unit",
                          "--schedule-opt scale=VALUE")

    def _dpsi(self, summary: IterationSummary) -> float:
        o = self.options
        value = summary.batch_max_fitness if o.signal == "iteration-best" else summary.best_fitness
        scale = self.scale_for(summary)
        if not math.isfinite(value):
            return 0.0
        self.history.append(float(value))
        slope, se = slope_and_error(np.array(self.history))
        if not (math.isfinite(slope) and math.isfinite(se)) or slope <= o.z * se:
            return 0.0
        return min(o.gain * slope / scale, o.max_step)
