"""The ``function`` oracle: any black-box function through the loop, the registry and campaigns.

A candidate is a point of ``dim`` plain coordinates (:class:`~devlearn.coordinates.CoordinateLayout`),
so the maturational cases gate *coordinates* by release group exactly as they gate a robot's joints:
``case="none"`` searches the whole box ``[low, up]``, a gated case opens each group's coordinates
around their neutral value as psi grows. The function is minimised: a record's ``fitness`` (the
score, higher is better) is ``-f(x)``, its loss under the loop's policy ``f(x)``; ``metrics["value"]``
holds ``f(x)``. A non-finite value is an ``error`` record (the loop ranks it worst), never a number.

Each point has its own record: a function of one point is called point by point, and a point that
raises, or returns anything but one finite number (a string, a vector, NaN), is an ``error`` record
whose ``metrics["error"]`` says why (``"ValueError: ..."``, ``"the function returned nan"``), the
other points of the batch unaffected. A vectorized function that raises for a batch is called again
on each of its points alone, so that one bad point costs only its own record there too (a record
never depends on which points share its batch, :mod:`devlearn.oracles.base`).

Options: ``function`` is ``sphere``, ``rosenbrock`` or ``rastrigin`` (the shifted test functions of
:mod:`devlearn.testfunctions`, whose domain is then the default box) or an importable
``module:attribute`` taking a point (dim,) -- or a batch (n, dim) with ``vectorized=true`` -- and
returning a number each; ``low``, ``up``, ``neutral`` (default: the centre) and ``groups`` (release
group per coordinate, default all 1) take one value or one per coordinate. The function is resolved
lazily in each process, so the oracle pickles as its options.

``timeout`` (s, default none): a point whose function call takes longer is an ``error`` record,
``metrics["error"]`` saying ``timed out after T s (option timeout)``, and the batch goes on. In the
main thread of a process (a run, a worker of its pool) the call is interrupted by ``SIGALRM`` at
the next Python instruction; elsewhere (a campaign's run threads) it runs in a thread of its own that
is abandoned, still running, once the time is up. A timed-out record depends on the machine's speed,
so a timeout belongs well above the function's usual time: it is a guard against a point that hangs.

``fitness_scale`` (default 1.0) is the oracle's unit of fitness (:attr:`Oracle.fitness_scale`): the
gradient clock reads progress in it, and a fall penalty left unset is a multiple of it. A function has
no body size to borrow, so the default is one unit of its value; set it to the size of a meaningful
improvement when the function's values are much larger or smaller (no candidate of this oracle falls,
so only the clock reads it in practice).
"""

from __future__ import annotations

import importlib
import math
import signal
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Annotated

import numpy as np

from ..blackbox import as_value, as_values
from ..coordinates import CoordinateLayout
from ..errors import ConfigError, one_line
from ..evaluation import Evaluation, Status
from ..memory import BYTES_PER_LAYOUT_PARAMETER, check_arrays
from ..options import Range
from ..registry import oracles
from ..score import ScoreReading
from ..testfunctions import FUNCTIONS, get_function
from .base import Oracle


@dataclass(frozen=True)
class FunctionOptions:
    """Options of ``function`` (see the module docstring)."""

    function: str = "sphere"
    dim: Annotated[int, Range(ge=1)] = 10
    low: tuple[float, ...] | None = None
    up: tuple[float, ...] | None = None
    neutral: tuple[float, ...] | None = None
    groups: tuple[int, ...] | None = None
    vectorized: bool = False
    # one unit of the function's value (see the module docstring)
    fitness_scale: Annotated[float, Range(gt=0)] = 1.0
    # s per call of the function (see the module docstring); None: no limit
    timeout: Annotated[float, Range(gt=0, note="s per call, or none")] | None = None

    def __post_init__(self) -> None:
        if self.function not in FUNCTIONS and ":" not in self.function:
            raise ValueError(f"function must be one of {sorted(FUNCTIONS)} or module:attribute, got {self.function!r}")
        if self.function not in FUNCTIONS and (self.low is None or self.up is None):
            raise ValueError("a module:attribute function needs low and up")


class EvaluationTimeout(BaseException):
    """A call of the function ran past the ``timeout`` option. A BaseException, so that a function's
    own ``except Exception`` cannot swallow it."""


def call_with_timeout(fun: Callable, x: np.ndarray, timeout: float | None) -> object:
    """``fun(x)``, or :class:`EvaluationTimeout` after ``timeout`` s (module docstring: ``SIGALRM`` in
    a main thread, a thread of its own elsewhere)."""
    if timeout is None:
        return fun(x)
    message = f"timed out after {timeout:g} s (option timeout)"
    if threading.current_thread() is threading.main_thread() and hasattr(signal, "setitimer"):
        def alarm(signum, frame):
            raise EvaluationTimeout(message)

        previous = signal.signal(signal.SIGALRM, alarm)
        signal.setitimer(signal.ITIMER_REAL, timeout)
        try:
            return fun(x)
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, previous)
    out: dict[str, object] = {}

    def call() -> None:
        try:
            out["value"] = fun(x)
        except BaseException as exc:  # noqa: BLE001 - handed back to the caller's thread
            out["error"] = exc

    worker = threading.Thread(target=call, name="devlearn-function-call", daemon=True)
    worker.start()
    worker.join(timeout)
    if worker.is_alive():
        raise EvaluationTimeout(message)
    if "error" in out:
        raise out["error"]  # type: ignore[misc]
    return out["value"]


def _resolve(spec: str) -> Callable:
    module, _, attr = spec.partition(":")
    try:
        obj = importlib.import_module(module)
        for part in attr.split("."):
            obj = getattr(obj, part)
    except (ImportError, AttributeError) as exc:
        raise ConfigError("oracle 'function' option 'function'", f"cannot import {spec!r}: {exc}") from None
    if not callable(obj):
        raise ConfigError("oracle 'function' option 'function'", f"{spec!r} is not callable")
    return obj


@oracles.register("function")
class FunctionOracle(Oracle):
    """Any function of plain coordinates (minimised), its coordinates gated by release groups."""

    Options = FunctionOptions
    name = "function"

    def __init__(self, options=None):
        super().__init__(options)
        o = self.options
        low, up = o.low, o.up
        if o.function in FUNCTIONS:
            _, flo, fup, _ = FUNCTIONS[o.function]
            low, up = (flo,) if low is None else low, (fup,) if up is None else up
        check_arrays("oracle 'function' option 'dim'", f"dim = {o.dim:,} asks {o.dim:,} coordinates",
                     o.dim * BYTES_PER_LAYOUT_PARAMETER)  # before the layout holds one spec per coordinate
        self._layout = CoordinateLayout.of(o.dim, low, up, o.groups, o.neutral)
        self._fun: Callable | None = None
        self.function  # noqa: B018 - resolve once here so that a bad name fails at construction

    def __getstate__(self):
        state = dict(self.__dict__)
        state["_fun"] = None
        return state

    @property
    def reading(self) -> ScoreReading:
        """Lines print the function's value, lower being better (the fitness is minus it)."""
        return ScoreReading(f"{self.options.function} value", negated=True)

    @property
    def layout(self) -> CoordinateLayout:  # type: ignore[override]  # plays the ParameterLayout's part
        return self._layout

    @property
    def fitness_scale(self) -> float:
        """The ``fitness_scale`` option: one unit of the function's value by default."""
        return self.options.fitness_scale

    @property
    def function(self) -> Callable:
        """The function of this process: a built-in test function (of a batch) or the user's."""
        if self._fun is None:
            o = self.options
            self._fun = get_function(o.function, o.dim) if o.function in FUNCTIONS else _resolve(o.function)
        return self._fun

    @property
    def metric_names(self) -> tuple[str, ...]:
        """``value``, the function's value ``f(x)`` (an ``error`` record holds ``error`` instead)."""
        return ("value",)

    @property
    def vectorized(self) -> bool:
        """Whether :attr:`function` takes a batch (n, dim): the built-in ones do."""
        return self.options.vectorized or self.options.function in FUNCTIONS

    def evaluate(self, params: np.ndarray, seeds: Sequence[np.random.SeedSequence]) -> list[Evaluation]:
        x = np.atleast_2d(self._layout.validate(params))
        if len(seeds) != len(x):
            raise ValueError(f"need one seed per candidate: {len(x)} candidates, {len(seeds)} seeds")
        if not self.vectorized:
            return [self._point(row) for row in x]
        try:
            values = as_values(call_with_timeout(self.function, x.copy(), self.options.timeout), len(x))
        except (Exception, EvaluationTimeout) as exc:  # noqa: BLE001 - the batch failed: each point alone
            if len(x) == 1:
                return [_failed(exc)]
            return [self.evaluate(row[None, :], [seed])[0] for row, seed in zip(x, seeds)]
        return [_record(float(v)) for v in values]

    def _point(self, x: np.ndarray) -> Evaluation:
        """The record of one point under a function of one point: its value, or why it has none."""
        try:
            v = call_with_timeout(self.function, x.copy(), self.options.timeout)  # a copy: it may change it
        except (Exception, EvaluationTimeout) as exc:  # noqa: BLE001 - the user's function failed for this point only
            return _failed(exc)
        try:
            return _record(as_value(v))
        except (TypeError, ValueError) as exc:  # not one number: the message says what came back
            return Evaluation(math.nan, Status.ERROR, 0.0, {"error": str(exc)})


def _record(v: float) -> Evaluation:
    """The record of a value: ``ok`` with fitness ``-v`` when finite, else ``error`` saying so."""
    if math.isfinite(v):
        return Evaluation(-v, Status.OK, 0.0, {"value": v})
    return Evaluation(math.nan, Status.ERROR, 0.0, {"error": f"the function returned {v!r}"})


def _failed(exc: BaseException) -> Evaluation:
    """The ``error`` record of a point whose function raised: the exception's type and message (a
    timeout: what it was)."""
    text = one_line(str(exc))
    if isinstance(exc, EvaluationTimeout):
        return Evaluation(math.nan, Status.ERROR, 0.0, {"error": text})
    return Evaluation(math.nan, Status.ERROR, 0.0, {"error": f"{type(exc).__name__}: {text}" if text else type(exc).__name__})
