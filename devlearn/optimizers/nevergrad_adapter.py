"""nevergrad's optimizers (Rapin & Teytaud 2018) behind devlearn's contract: ``pso`` and ``ng:<Name>``.

``pso`` is nevergrad's ``PSO`` (SPSO2011-style particle swarm, Zambrano-Bigiarini et al. 2013);
``ng:<Name>`` is any optimizer of ``nevergrad.optimizers.registry`` by its exact name
(``devlearn list --all`` prints them). NGOpt is never chosen for you: its pick of a method depends
on the budget and the number of workers, which would make a comparison depend on them too.

Bounds: nevergrad's own, on the unit cube mapped onto the current box
    nevergrad searches a *bounded* ``ng.p.Array`` on ``[0, 1]^dim`` (its own bound handling, as a
    nevergrad user would set it with ``lower=`` / ``upper=``), and a candidate ``u`` is evaluated at
    ``x = low + u * (up - low)`` of the box of the ask. On a fixed box this is nevergrad's bounded
    optimizer up to an affine map, which its methods do not see (``benchmarks/optimizers_table.py
    --nevergrad`` measures it side by side). When the box grows the map stretches with it: the
    optimizer's state (a swarm, a population) keeps its place *relative to the open space*, a
    frozen parameter (width 0) is held at its value whatever ``u`` says, and once released the
    population's spread in that coordinate, never selected on, explores it at once. Nothing is
    rebuilt: a frozen nevergrad parametrization cannot change its bounds, and rebuilding whenever
    psi moves (every iteration under a continuous schedule) would throw the optimizer's state away.
Start point
    The parametrization's initial value is :meth:`~devlearn.optimizers.base.Optimizer.start_point`
    (option ``x0``, else the box's neutral point) mapped into the cube; nevergrad's one-point
    methods (``OnePlusOne``, ``CMA``, ``NGOpt``'s picks among them) start there, its population
    methods (``TwoPointsDE``, ``PSO``) draw their first population in the bounds by their own rule.
Batches and seeding
    One ask is ``batch_size`` nevergrad asks (the optimizer is built with ``num_workers =
    batch_size``), told back in ask order: an ordered ask/tell sequence, hence reproducible (unlike
    ``minimize(executor=...)``). The parametrization's ``random_state`` is seeded from the loop's
    generator; the whole optimizer pickles.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..box import Box
from ..errors import ConfigError
from ..registry import optimizers
from ._rng import random_state
from .base import Feedback, Optimizer


@dataclass(frozen=True)
class NevergradOptions:
    """Options of ``pso`` and ``ng:<Name>``.

    ``batch_size``: candidates per ask (30, the paper's batch); also nevergrad's ``num_workers``.
    ``budget``: the rollout budget announced to nevergrad (some optimizers set their schedule
    from it); None announces none. ``x0``: the start point (None: the box's neutral point).
    """

    batch_size: int = 30
    budget: int | None = None
    x0: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if self.batch_size < 1:
            raise ValueError(f"batch_size must be >= 1, got {self.batch_size}")
        if self.budget is not None and self.budget < 1:
            raise ValueError(f"budget must be >= 1 or none, got {self.budget}")


def _nevergrad():
    """``import nevergrad``, leaving the global numpy RNG as it was.

    Importing nevergrad 1.0 draws from ``np.random`` at import time; devlearn promises never to
    disturb the global RNG, so the first import is wrapped in a save/restore of its state.
    """
    import sys

    if "nevergrad" not in sys.modules:
        state = np.random.get_state()
        try:
            import nevergrad  # noqa: F401
        finally:
            np.random.set_state(state)
    return sys.modules["nevergrad"]


def nevergrad_names() -> list[str]:
    """The exact names of ``nevergrad.optimizers.registry``."""
    return sorted(_nevergrad().optimizers.registry)


def unit_point(x: np.ndarray, box: Box) -> np.ndarray:
    """``x`` in the box's unit-cube coordinates ``(x - low) / width`` (0.5 where frozen)."""
    w = box.width
    return np.divide(np.asarray(x, dtype=float) - box.low, w, out=np.full(box.dim, 0.5), where=w > 0)


def from_unit(u: np.ndarray, box: Box) -> np.ndarray:
    """The points ``low + u * width`` of the box for unit-cube rows ``u`` (inside up to round-off)."""
    return box.clip(box.low + np.clip(u, 0.0, 1.0) * box.width)


class NevergradOptimizer(Optimizer):
    """Any nevergrad optimizer on its own bounds, the unit cube mapped onto the growing box."""

    Options = NevergradOptions
    name = "ng"

    def __init__(self, dim, rng, options=None, *, method: str, name: str | None = None):
        self.name = name or f"ng:{method}"  # before super(): option errors name the optimizer
        super().__init__(dim, rng, options)
        ng = _nevergrad()

        if method not in ng.optimizers.registry:
            raise ConfigError("optimizer", f"unknown nevergrad optimizer {method!r}", "see devlearn list --all")
        self.method = method
        if self.options.batch_size > 1 and getattr(ng.optimizers.registry[method], "no_parallelization", False):
            raise ConfigError(
                f"optimizer {self.name!r} option 'batch_size'",
                f"{method} evaluates one candidate at a time, got batch_size={self.options.batch_size}", "1",
            )
        self.ng_optimizer = None  # built at the first ask, when the first box is known
        self._asked: list | None = None

    def _build(self, box: Box) -> None:
        ng = _nevergrad()

        o = self.options
        # exactly nevergrad's own bounded array (uniform first samples, sigma 1/6), then the start point;
        # building it draws a throw-away seed from np.random, restored so the global RNG is untouched
        state = np.random.get_state()
        try:
            param = ng.p.Array(shape=(self.dim,), lower=0.0, upper=1.0)
        finally:
            np.random.set_state(state)
        param.random_state = random_state(self.rng)
        param.value = unit_point(self.start_point(box), box)
        self.ng_optimizer = ng.optimizers.registry[self.method](param, budget=o.budget, num_workers=o.batch_size)

    def _ask(self, box: Box, n: int | None = None) -> np.ndarray:
        if self.ng_optimizer is None:
            self._build(box)
        try:
            self._asked = [self.ng_optimizer.ask() for _ in range(self.options.batch_size if n is None else n)]
        except AssertionError:
            if self.options.budget is None:  # NGOpt and its kin choose by the budget, and assert it
                raise ConfigError(f"optimizer {self.name!r} option 'budget'",
                                  f"nevergrad's {self.method} needs a budget", "budget=N (rollouts)") from None
            raise
        u = np.array([c.value for c in self._asked], dtype=float).reshape(len(self._asked), self.dim)
        return from_unit(u, box)

    def next_batch_size(self) -> int | None:
        return self.options.batch_size

    def _tell(self, feedback: Feedback) -> None:
        for candidate, loss in zip(self._asked, feedback.loss):
            self.ng_optimizer.tell(candidate, float(loss))
        self._asked = None


@optimizers.register("pso")
class PSO(NevergradOptimizer):
    """Particle swarm optimisation (nevergrad's PSO) on its own bounds, mapped onto the growing box."""

    def __init__(self, dim, rng, options=None):
        super().__init__(dim, rng, options, method="PSO", name="pso")


class NevergradFactory:
    """What ``ng:<Name>`` resolves to: called like an optimizer class, ``(dim, rng, options)``."""

    Options = NevergradOptions

    def __init__(self, method: str):
        self.method = method
        self.name = f"ng:{method}"
        self.__doc__ = f"nevergrad's {method} on its own bounds, mapped onto the growing box."

    def __call__(self, dim, rng, options=None) -> NevergradOptimizer:
        return NevergradOptimizer(dim, rng, options, method=self.method)

    def __repr__(self) -> str:
        return f"NevergradFactory({self.method!r})"


optimizers.register_prefix(
    "ng:", NevergradFactory, nevergrad_names,
    "any optimizer of nevergrad.optimizers.registry by exact name, on its own bounds mapped onto the box",
)
