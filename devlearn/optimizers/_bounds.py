"""How devlearn's optimizers follow a box that grows during the run.

The box ``[low, up]`` handed to every ask only grows as the maturational clock advances; a
parameter with ``low == up`` is *frozen* (its joint is not released yet). The Gaussian adapters
(``cma``, ``pi2``, ``pgpe``) apply the same three rules, so that the comparison between optimizers
is about the optimizers; nevergrad's optimizers search their own bounded unit cube mapped onto the
current box (:mod:`devlearn.optimizers.nevergrad_adapter`) and follow rule 1:

1. **Inside the box.** Every candidate an optimizer returns lies in the current box (pycma: its
   ``BoundTransform`` on the free parameters; the Gaussian optimizers: clipping; nevergrad:
   its own bounds on the unit cube, mapped onto the box).
2. **Released parameters start afresh.** A parameter whose width leaves zero (its joint is
   released) starts with a search standard deviation ``sigma0 * width``, exactly like a parameter
   free from the start: a step size that has shrunk while the joint was frozen would leave the new
   joint unexplored.
3. **A widening parameter** (option ``widen``) either keeps the standard deviation it has learned
   (``keep``) or has it stretched with the box (``scale``: multiplied by ``width_new / width_old``,
   so the search keeps its size relative to the open motor space and a converged parameter stays
   converged in proportion). Either way it stays within ``[min_std, max_std] * width`` of the
   *current* box (``max_std`` defaults to pycma's ``maxstd_boundrange``, 1/3). Defaults: ``keep``
   for ``cma`` and ``pi2``, whose own adaptation grows the step size when the box opens, ``scale``
   for ``pgpe``, which has no mechanism that grows it quickly (measured:
   ``benchmarks/results/widen.md``).
"""

from __future__ import annotations

import numpy as np

from ..box import Box


def unit_point(x: np.ndarray, box: Box) -> np.ndarray:
    """``x`` in the box's unit-cube coordinates ``(x - low) / width`` (0.5 where frozen)."""
    w = box.width
    return np.divide(np.asarray(x, dtype=float) - box.low, w, out=np.full(box.dim, 0.5), where=w > 0)


def from_unit(u: np.ndarray, box: Box) -> np.ndarray:
    """The points ``low + u * width`` of the box for unit-cube rows ``u`` (inside up to round-off):
    how the optimizers that search a fixed unit cube (nevergrad's bounds, pymoo's NSGA-II) map it
    onto the current box."""
    return box.clip(box.low + np.clip(u, 0.0, 1.0) * box.width)


def searchable(box: Box, rtol: float = 1e-12) -> np.ndarray:
    """Mask of the parameters wide enough to search: width > ``rtol * max(1, |low|, |up|)``.

    A width of a few ulps is frozen for numerical purposes (pycma's bound transform returns NaN on
    a denormal interval); such a parameter is held at ``low``, which lies in the box.
    """
    return box.width > rtol * np.maximum(1.0, np.maximum(np.abs(box.low), np.abs(box.up)))


def released(previous: Box | None, box: Box) -> np.ndarray:
    """Mask of the parameters frozen in ``previous`` and free in ``box`` (none for the first box)."""
    if previous is None:
        return np.zeros(box.dim, dtype=bool)
    return (previous.width <= 0) & (box.width > 0)


def std_limits(std: np.ndarray, box: Box, min_std: float, max_std: float) -> np.ndarray:
    """``std`` clipped into ``[min_std, max_std] * width`` (zero on frozen parameters)."""
    w = box.width
    return np.clip(std, min_std * w, max_std * w)


def widening(previous: Box | None, box: Box) -> np.ndarray:
    """Per-parameter factor ``width_new / width_old`` (1 where the old width was 0, or no box).

    An old width of a few ulps gives an infinite factor; :func:`std_limits` then caps the std at
    ``max_std * width``, so the overflow is expected and not warned about.
    """
    if previous is None:
        return np.ones(box.dim)
    with np.errstate(over="ignore"):
        return np.divide(box.width, previous.width, out=np.ones(box.dim), where=previous.width > 0)


def follow_box(
    std: np.ndarray, previous: Box | None, box: Box, sigma0: float, min_std: float, max_std: float,
    widen: str = "keep",
) -> np.ndarray:
    """Rules 2 and 3 for a diagonal Gaussian's per-parameter standard deviations."""
    if widen == "scale":  # a zero std stays zero (0 * inf would be NaN); std_limits then lifts it
        with np.errstate(invalid="ignore"):
            std = np.where(std > 0, std * widening(previous, box), std)
    std = np.where(released(previous, box), sigma0 * box.width, std)
    return std_limits(std, box, min_std, max_std)


class FixedScaleProjection:
    """An optimizer-space coordinate ``z = (x - center) / scale`` fixed at the first box, the
    projection of any ``z`` into the current box, and the distance it was moved.

    nevergrad freezes its parametrization (bounds included) once an optimizer is built, so the
    nevergrad adapter lets the optimizer search an *unbounded* space in these coordinates. Because
    the map from ``z`` to parameters never changes, the optimizer's state (a swarm, a population, a
    covariance) keeps its meaning while the box grows. ``scale`` is half the width of the first box
    (so the first box is ``[-1, 1]`` in every free coordinate) and ``frozen_scale`` for parameters
    frozen in the first box (by default the mean half-width of its free ones).
    """

    def __init__(self, box: Box, frozen_scale: float | None = None):
        half = 0.5 * box.width
        free = half > 0
        if frozen_scale is None:
            frozen_scale = float(np.mean(half[free])) if free.any() else 1.0
        self.center = box.center.copy()
        self.scale = np.where(free, half, frozen_scale)

    def to_params(self, z: np.ndarray, box: Box) -> tuple[np.ndarray, np.ndarray]:
        """The projection of ``z`` into ``box`` and the Euclidean distance (in ``z`` units) moved."""
        raw = self.center + self.scale * np.asarray(z, dtype=float)
        x = box.clip(raw)
        return x, np.linalg.norm((raw - x) / self.scale, axis=-1)
