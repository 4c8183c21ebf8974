"""The search box [low, up] handed to an optimizer at every ask, with its neutral point.

The box grows during a run as the maturational clock advances; a dimension whose bounds are equal
is frozen at that value. Optimizers must return candidates inside the box. ``neutral`` is the point
a search starts from (the robot's neutral posture; by default the centre): frozen coordinates hold
it, so it is the one point every box of a run shares.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def _as_bounds(low: Any, up: Any, dim: int | None) -> tuple[np.ndarray, np.ndarray]:
    """``low`` and ``up`` as 1-D float arrays; a scalar broadcasts to the other's shape or ``dim``."""
    lo = np.asarray(low, dtype=float)
    hi = np.asarray(up, dtype=float)
    if dim is not None:
        if isinstance(dim, bool) or int(dim) != dim or dim < 1:
            raise ValueError(f"box dim must be an integer >= 1, got {dim!r}")
        shape: tuple[int, ...] = (int(dim),)
    elif lo.ndim == 1 or hi.ndim == 1:
        shape = lo.shape if lo.ndim == 1 else hi.shape
    else:
        raise ValueError("scalar box bounds need a dim: Box(-5.0, 5.0, dim=20)")
    try:
        lo, hi = np.broadcast_to(lo, shape).copy(), np.broadcast_to(hi, shape).copy()
    except ValueError:
        raise ValueError(f"box bounds must be 1-D of equal shape (or scalars), got {lo.shape} and {hi.shape}"
                         + (f" for dim {dim}" if dim is not None else "")) from None
    return lo, hi


class Box:
    """Per-parameter bounds (scalars broadcast to ``dim``); ``low == up`` freezes a parameter.

    ``Box(low, up)`` with arrays, or ``Box(-5.0, 5.0, dim=20)``. ``neutral`` (inside the box; default
    the centre) is where optimizers with a start point begin (:meth:`Optimizer.start_point`).
    Immutable and hashable: optimizers compare boxes to see the box grow.
    """

    __slots__ = ("low", "up", "neutral")
    low: np.ndarray
    up: np.ndarray
    neutral: np.ndarray

    def __init__(self, low: Any, up: Any, dim: int | None = None, neutral: Any = None):
        lo, hi = _as_bounds(low, up, dim)
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))) or np.any(lo > hi):
            raise ValueError("box bounds must be finite with low <= up")
        if neutral is None:
            mid = 0.5 * (lo + hi)
        else:
            mid = np.array(np.broadcast_to(np.asarray(neutral, dtype=float), lo.shape))
            if not (np.all(mid >= lo) and np.all(mid <= hi)):
                raise ValueError("the box's neutral point must lie inside it")
        for name, arr in (("low", lo), ("up", hi), ("neutral", mid)):
            arr.flags.writeable = False
            object.__setattr__(self, name, arr)

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError("Box is immutable")

    def __reduce__(self):
        return (Box, (np.array(self.low), np.array(self.up), None, np.array(self.neutral)))

    def __repr__(self) -> str:
        return f"Box(low={self.low!r}, up={self.up!r})"

    @property
    def dim(self) -> int:
        return int(self.low.size)

    @property
    def width(self) -> np.ndarray:
        return self.up - self.low

    @property
    def center(self) -> np.ndarray:
        return 0.5 * (self.low + self.up)

    @property
    def free(self) -> np.ndarray:
        """Mask of the parameters that are not frozen."""
        return self.up > self.low

    def tolerance(self, rtol: float = 1e-12) -> np.ndarray:
        """Per-parameter round-off allowance ``rtol * max(1, |low|, |up|)``."""
        return rtol * np.maximum(1.0, np.maximum(np.abs(self.low), np.abs(self.up)))

    def excess(self, x: np.ndarray) -> np.ndarray:
        """How far each row of ``x`` lies outside the box, per parameter (0 inside)."""
        x = np.asarray(x, dtype=float)
        return np.maximum(np.maximum(self.low - x, x - self.up), 0.0)

    def clip(self, x: np.ndarray) -> np.ndarray:
        return np.clip(x, self.low, self.up)

    def contains(self, x: np.ndarray) -> bool:
        x = np.asarray(x, dtype=float)
        return bool(np.all((x >= self.low) & (x <= self.up)))

    def uniform(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` points drawn uniformly in the box, shape (n, dim)."""
        return self.low + rng.random((n, self.dim)) * self.width

    def check_inside(self, x: np.ndarray, names: list[str], field: str = "parameters", space: str = "the box",
                     accepted: str = "a point inside the box") -> np.ndarray:
        """``x`` (dim,) when it lies inside the box up to round-off (:meth:`tolerance`); else a
        :class:`~devlearn.errors.ConfigError` of one line naming the coordinates outside ``space``
        and their ranges (the first five, then how many more): an oracle or a function evaluates what
        it is given, and a point outside its ranges (a period of 0 s, a joint past its limit) means
        nothing, while clipping it silently would evaluate another point than the one asked for."""
        from .errors import ConfigError

        x = np.asarray(x, dtype=float)
        out = np.flatnonzero(self.excess(x) > self.tolerance())
        if out.size:
            shown = [f"{names[i]} = {x[i]:g} not in [{self.low[i]:g}, {self.up[i]:g}]" for i in out[:5]]
            more = f" and {out.size - 5} more" if out.size > 5 else ""
            noun = "parameter lies" if out.size == 1 else "parameters lie"
            raise ConfigError(field, f"{out.size} {noun} outside {space}: {', '.join(shown)}{more}", accepted)
        return self.clip(x)

    def __eq__(self, other: object) -> bool:
        return (isinstance(other, Box) and np.array_equal(self.low, other.low) and np.array_equal(self.up, other.up)
                and np.array_equal(self.neutral, other.neutral))

    def __hash__(self) -> int:
        return hash((self.low.tobytes(), self.up.tobytes(), self.neutral.tobytes()))


def check_points(x: Any, dim: int, field: str = "parameters") -> np.ndarray:
    """``x`` as a float array of one point (dim,) or a batch (n, dim), all finite; else one clear error."""
    from .errors import ConfigError

    arr = np.asarray(x, dtype=float)
    if arr.ndim not in (1, 2) or arr.shape[-1] != dim:
        raise ConfigError(field, f"wrong shape {arr.shape}", f"({dim},) or (n, {dim})")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(field, "contains NaN or infinity", "finite numbers")
    return arr
