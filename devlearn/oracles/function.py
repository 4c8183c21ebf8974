"""The ``function`` oracle: any black-box function through the loop, the registry and campaigns.

A candidate is a point of ``dim`` plain coordinates (:class:`~devlearn.coordinates.CoordinateLayout`),
so the maturational cases gate *coordinates* by release group exactly as they gate a robot's joints:
``case="none"`` searches the whole box ``[low, up]``, a gated case opens each group's coordinates
around their neutral value as psi grows. The function is minimised: a record's ``fitness`` (the
score, higher is better) is ``-f(x)``, its loss under the loop's policy ``f(x)``; ``metrics["value"]``
holds ``f(x)``. A non-finite value is an ``error`` record (the loop ranks it worst), never a number.

Options: ``function`` is ``sphere``, ``rosenbrock`` or ``rastrigin`` (the shifted test functions of
:mod:`devlearn.testfunctions`, whose domain is then the default box) or an importable
``module:attribute`` taking a point (dim,) -- or a batch (n, dim) with ``vectorized=true`` -- and
returning a number each; ``low``, ``up``, ``neutral`` (default: the centre) and ``groups`` (release
group per coordinate, default all 1) take one value or one per coordinate. The function is resolved
lazily in each process, so the oracle pickles as its options.

``fitness_scale`` (default 1.0) is the oracle's unit of fitness (:attr:`Oracle.fitness_scale`): the
gradient clock reads progress in it, and a fall penalty left unset is a multiple of it. A function has
no body size to borrow, so the default is one unit of its value; set it to the size of a meaningful
improvement when the function's values are much larger or smaller (no candidate of this oracle falls,
so only the clock reads it in practice).
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..coordinates import CoordinateLayout
from ..errors import ConfigError
from ..evaluation import Evaluation, Status
from ..registry import oracles
from ..testfunctions import FUNCTIONS, get_function
from .base import Oracle


@dataclass(frozen=True)
class FunctionOptions:
    """Options of ``function`` (see the module docstring)."""

    function: str = "sphere"
    dim: int = 10
    low: tuple[float, ...] | None = None
    up: tuple[float, ...] | None = None
    neutral: tuple[float, ...] | None = None
    groups: tuple[int, ...] | None = None
    vectorized: bool = False
    fitness_scale: float = 1.0  # one unit of the function's value (see the module docstring)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.fitness_scale) and self.fitness_scale > 0):
            raise ValueError(f"fitness_scale must be finite and > 0, got {self.fitness_scale}")
        if self.dim < 1:
            raise ValueError(f"dim must be >= 1, got {self.dim}")
        if self.function not in FUNCTIONS and ":" not in self.function:
            raise ValueError(f"function must be one of {sorted(FUNCTIONS)} or module:attribute, got {self.function!r}")
        if self.function not in FUNCTIONS and (self.low is None or self.up is None):
            raise ValueError("a module:attribute function needs low and up")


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
        self._layout = CoordinateLayout.of(o.dim, low, up, o.groups, o.neutral)
        self._fun: Callable | None = None
        self.function  # noqa: B018 - resolve once here so that a bad name fails at construction

    def __getstate__(self):
        state = dict(self.__dict__)
        state["_fun"] = None
        return state

    @property
    def layout(self) -> CoordinateLayout:  # type: ignore[override]  # plays the ParameterLayout's part
        return self._layout

    @property
    def fitness_scale(self) -> float:
        """The ``fitness_scale`` option: one unit of the function's value by default."""
        return self.options.fitness_scale

    @property
    def function(self) -> Callable:
        """The function of this process, as a batch function (n, dim) -> (n,)."""
        if self._fun is None:
            o = self.options
            if o.function in FUNCTIONS:
                self._fun = get_function(o.function, o.dim)
            else:
                f = _resolve(o.function)
                self._fun = f if o.vectorized else _Rows(f)
        return self._fun

    def evaluate(self, params: np.ndarray, seeds: Sequence[np.random.SeedSequence]) -> list[Evaluation]:
        x = np.atleast_2d(self._layout.validate(params))
        if len(seeds) != len(x):
            raise ValueError(f"need one seed per candidate: {len(x)} candidates, {len(seeds)} seeds")
        try:
            values = np.asarray(self.function(x), dtype=float).reshape(len(x))
        except Exception as exc:  # noqa: BLE001 - the user's function failed: every record says so
            return [Evaluation(math.nan, Status.ERROR, 0.0, {"error": repr(exc)}) for _ in x]
        out = []
        for v in values:
            if math.isfinite(v):
                out.append(Evaluation(-float(v), Status.OK, 0.0, {"value": float(v)}))
            else:
                out.append(Evaluation(math.nan, Status.ERROR, 0.0, {"error": f"non-finite value {v!r}"}))
        return out


class _Rows:
    """A function of one point applied to each row of a batch (picklable when ``f`` is)."""

    def __init__(self, f: Callable):
        self.f = f

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return np.array([float(self.f(row)) for row in x])
