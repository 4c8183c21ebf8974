"""Standard test functions driven through the optimizer contract, for tests and benchmarks.

Sphere, Rosenbrock and Rastrigin with their optimum *shifted* to a fixed point ``x*`` of the inner
half of the domain (as in BBOB): an optimizer that starts at the centre of the box must still find
it. Every function has minimum 0 at ``x*``.

:func:`devlearn.minimize` runs an optimizer on them exactly as the developmental loop does --
``ask(box)``, evaluate, ``tell(Feedback)`` -- for an exact budget: ``minimize(fn, bounds=fn.box,
optimizer=..., budget=..., vectorized=True)``. The box is either the whole domain or, with
:func:`growing_box` (``box=growing_box(fn)``), one that grows like a maturational schedule
(parameters released in groups, each widening from 10 % to the whole domain); the optimum lies in
the final box only.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .box import Box


def sphere(x: np.ndarray) -> np.ndarray:
    """sum_i x_i^2 (rows of ``x``)."""
    x = np.atleast_2d(x)
    return np.sum(x**2, axis=1)


def rosenbrock(x: np.ndarray) -> np.ndarray:
    """sum_i 100 (x_{i+1} - x_i^2)^2 + (1 - x_i)^2, minimum 0 at (1, ..., 1)."""
    x = np.atleast_2d(x)
    return np.sum(100.0 * (x[:, 1:] - x[:, :-1] ** 2) ** 2 + (1.0 - x[:, :-1]) ** 2, axis=1)


def rastrigin(x: np.ndarray) -> np.ndarray:
    """10 d + sum_i x_i^2 - 10 cos(2 pi x_i), minimum 0 at 0."""
    x = np.atleast_2d(x)
    return 10.0 * x.shape[1] + np.sum(x**2 - 10.0 * np.cos(2 * np.pi * x), axis=1)


@dataclass(frozen=True)
class TestFunction:
    """A shifted standard function on the box ``[low, up]^dim``."""

    __test__ = False  # not a pytest class

    name: str
    dim: int
    low: float
    up: float
    base: Callable[[np.ndarray], np.ndarray]
    base_optimum: float  # where ``base`` has its minimum (per coordinate)
    optimum: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        half = 0.5 * (self.up - self.low)
        u = np.random.default_rng(2012).uniform(-0.5, 0.5, self.dim)  # its own generator, fixed
        object.__setattr__(self, "optimum", 0.5 * (self.low + self.up) + half * u)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return self.base(np.atleast_2d(x) - self.optimum + self.base_optimum)

    @property
    def box(self) -> Box:
        return Box(np.full(self.dim, self.low), np.full(self.dim, self.up))


FUNCTIONS: dict[str, tuple[Callable, float, float, float]] = {
    "sphere": (sphere, -5.0, 5.0, 0.0),
    "rosenbrock": (rosenbrock, -5.0, 5.0, 1.0),
    "rastrigin": (rastrigin, -5.12, 5.12, 0.0),
}


def get_function(name: str, dim: int) -> TestFunction:
    base, low, up, opt = FUNCTIONS[name]
    return TestFunction(name, dim, low, up, base, opt)


def growing_box(fn: TestFunction, groups: int = 5, released_by: float = 0.5, growth: float = 0.25):
    """A box schedule ``t -> Box`` for progress ``t`` in [0, 1] (fraction of the budget spent).

    Parameter ``i`` belongs to release group ``g = i * groups // dim``, released at
    ``t_g = released_by * g / groups``; from then its open fraction grows linearly from 0.1 to 1
    in ``growth``. The open interval shrinks towards the domain centre (the "neutral posture"), as
    :class:`devlearn.maturation.MotorSpace` does.
    """
    full = fn.box
    g = np.arange(fn.dim) * groups // fn.dim
    t_release = released_by * g / groups
    c = full.center

    def box_at(t: float) -> Box:
        f = np.where(t >= t_release, np.clip(0.1 + 0.9 * (t - t_release) / growth, 0.0, 1.0), 0.0)
        return Box(c - f * (c - full.low), c + f * (full.up - c))

    return box_at


def nevergrad_alone(fn: TestFunction, method: str, budget: int, seed: int, num_workers: int = 30) -> float:
    """Best loss of nevergrad's own ``method`` on ``fn``'s box, as a nevergrad user runs it: a bounded
    ``ng.p.Array(lower=, upper=)``, ``num_workers`` asks then their tells, for exactly ``budget``
    evaluations (the reference :mod:`devlearn.optimizers.nevergrad_adapter` is measured against)."""
    from .optimizers.nevergrad_adapter import import_nevergrad

    ng = import_nevergrad()
    state = np.random.get_state()  # building a bounded Array draws a throw-away seed from np.random
    try:
        param = ng.p.Array(shape=(fn.dim,), lower=fn.low, upper=fn.up)
    finally:
        np.random.set_state(state)
    param.random_state = np.random.RandomState(seed)
    opt = ng.optimizers.registry[method](param, budget=budget, num_workers=num_workers)
    best, evals = np.inf, 0
    while evals < budget:
        cands = [opt.ask() for _ in range(min(num_workers, budget - evals))]
        loss = fn(np.array([c.value for c in cands]))
        for c, v in zip(cands, loss):
            opt.tell(c, float(v))
        best, evals = min(best, float(loss.min())), evals + len(cands)
    return best
