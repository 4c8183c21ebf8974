"""Any black-box function through devlearn's optimizers: :func:`minimize`.

::

    import devlearn
    res = devlearn.minimize(lambda x: float((x ** 2).sum()), -5.0, 5.0, dim=20,
                            optimizer="cma", budget=2000, seed=0)
    res.x, res.loss, res.history.loss

The optimizer runs exactly as in the developmental loop -- ``ask(box)``, evaluate, ``tell`` -- for
exactly ``budget`` evaluations: when the optimizer's next batch (:meth:`Optimizer.next_batch_size`)
would cross the budget, the last ask asks only the evaluations left (``ask(box, n)``). An optimizer
that cannot say its next batch has only the first candidates of its last batch evaluated, that
batch not told.
``box`` may grow: pass a schedule ``t -> Box`` of the fraction ``t`` of the budget spent (for
example :func:`devlearn.testfunctions.growing_box`). A function value must be finite; a NaN or an
infinity raises, naming the point, since no loss policy can rank it for a plain function.
"""

from __future__ import annotations

import numbers
import reprlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from .box import Box
from .optimizers.base import Feedback, Optimizer

BoxSchedule = Callable[[float], Box]


@dataclass(frozen=True)
class History:
    """Every evaluation in order: points ``x`` (n, dim), losses (n,), and the ask each came from."""

    x: np.ndarray
    loss: np.ndarray
    ask: np.ndarray

    @property
    def best_so_far(self) -> np.ndarray:
        """The running minimum of the losses (n,)."""
        return np.minimum.accumulate(self.loss)


@dataclass(frozen=True)
class MinimizeResult:
    """The best point, its loss, and the history of a :func:`minimize` run."""

    x: np.ndarray
    loss: float
    evaluations: int
    asks: int
    history: History

    @property
    def best_loss(self) -> float:
        return self.loss

    @property
    def trace(self) -> list[tuple[int, float]]:
        """(evaluations, best loss so far) after each ask."""
        ends = np.flatnonzero(np.r_[self.history.ask[1:] != self.history.ask[:-1], True])
        best = self.history.best_so_far
        return [(int(e + 1), float(best[e])) for e in ends]


def as_value(v: Any) -> float:
    """What a function returned for one point, as a float; anything but one real number raises one line.

    Accepted: a real number (Python's or numpy's), or an array holding exactly one (as scipy accepts).
    Refused: a string, even ``"1.0"``; a bool; a complex number; None; an array of several values.
    Each is a bug in the function that a silent ``float()`` would hide or numpy would report
    obscurely. The value may still be NaN or infinite: the caller decides what that means."""
    if isinstance(v, (bool, np.bool_)):
        raise TypeError(f"the function returned a bool ({v!r}), expected a number")
    if isinstance(v, numbers.Real):
        return float(v)
    if isinstance(v, (np.ndarray, list, tuple)) or hasattr(v, "__array__"):
        arr = np.asarray(v)
        what = "an array" if isinstance(v, np.ndarray) else f"a {type(v).__name__}"
        if arr.dtype.kind in "iuf":
            if arr.size == 1:
                return float(arr.reshape(-1)[0])
            raise ValueError(f"the function returned {what} of shape {arr.shape}, expected a scalar")
        raise TypeError(f"the function returned {what} of {arr.dtype} {reprlib.repr(v)}, expected a number")
    raise TypeError(f"the function returned a {type(v).__name__} ({reprlib.repr(v)}), expected a number")


def as_values(v: Any, n: int) -> np.ndarray:
    """What a vectorized function returned for a batch of ``n`` points, as (n,) floats: ``n`` real
    numbers (shape (n,), or one of (n, 1), (1, n)); else one line saying what came back."""
    arr = np.asarray(v)
    if arr.dtype.kind not in "iuf":
        raise TypeError(f"the function returned {arr.dtype} values for a batch of {n}, expected numbers")
    if arr.size != n or np.squeeze(arr).ndim > 1:
        raise ValueError(f"the function returned shape {arr.shape} for a batch of {n}, expected ({n},)")
    return arr.astype(float).reshape(n)


def _batch_function(fun: Callable, vectorized: bool) -> Callable[[np.ndarray], np.ndarray]:
    """``fun`` as a function of a batch (n, dim) -> (n,) losses."""
    if vectorized:
        return lambda x: np.asarray(fun(x), dtype=float).reshape(len(x))
    return lambda x: np.array([float(fun(row)) for row in x])


def run_optimizer(
    fun: Callable[[np.ndarray], np.ndarray],
    optimizer: Optimizer,
    budget: int,
    box: Box | BoxSchedule,
    check: Callable[[np.ndarray, Box], None] | None = None,
) -> MinimizeResult:
    """Drive ``optimizer`` on the batch function ``fun`` for exactly ``budget`` evaluations.

    ``box`` is a fixed :class:`Box` or a schedule ``t -> Box``; ``check(x, box)``, if given, sees
    every batch (tests assert the box contract there)."""
    if isinstance(budget, bool) or int(budget) != budget or budget < 1:
        raise ValueError(f"budget must be an integer >= 1, got {budget!r}")
    fixed = box if isinstance(box, Box) else None

    def box_at(t: float) -> Box:
        return fixed if fixed is not None else box(t)  # type: ignore[operator]

    xs: list[np.ndarray] = []
    losses: list[np.ndarray] = []
    asks: list[np.ndarray] = []
    evals = 0
    while evals < budget:
        b = box_at(evals / budget)
        left = budget - evals
        nxt = optimizer.next_batch_size()
        asked = optimizer.ask(b, n=left) if nxt is not None and nxt > left else optimizer.ask(b)
        x = asked[:left]
        if check is not None:
            check(x, b)
        loss = np.asarray(fun(x), dtype=float)
        if loss.shape != (len(x),):
            raise ValueError(f"the function returned shape {loss.shape} for a batch of {len(x)}")
        bad = ~np.isfinite(loss)
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise ValueError(f"the function returned {loss[k]!r} at {x[k].tolist()}; values must be finite")
        xs.append(x)
        losses.append(loss)
        asks.append(np.full(len(x), len(asks)))
        evals += len(x)
        if len(x) == len(asked):  # else the budget ended inside a batch that cannot be told
            optimizer.tell(Feedback.from_loss(x, loss))
    hist = History(np.vstack(xs), np.concatenate(losses), np.concatenate(asks))
    k = int(np.argmin(hist.loss))
    return MinimizeResult(hist.x[k].copy(), float(hist.loss[k]), evals, len(asks), hist)


def announce_budget(cls: Any, options: dict[str, Any] | None, budget: int) -> dict[str, Any]:
    """``options`` with ``budget`` set when the optimizer takes one (nevergrad's do) and it is unset:
    the budget is known, and some methods (``NGOpt``) choose by it."""
    import dataclasses

    out = dict(options or {})
    fields = {f.name for f in dataclasses.fields(cls.Options)} if dataclasses.is_dataclass(cls.Options) else set()
    if "budget" in fields and out.get("budget") is None:
        out["budget"] = budget
    return out


def minimize(
    fun: Callable[[np.ndarray], Any],
    low: Any,
    up: Any,
    *,
    dim: int | None = None,
    optimizer: str = "cma",
    budget: int = 1000,
    seed: int = 0,
    vectorized: bool = False,
    options: dict[str, Any] | None = None,
    box: BoxSchedule | None = None,
    x0: Any = None,
) -> MinimizeResult:
    """Minimise ``fun`` over the box ``[low, up]`` with a registered optimizer, for exactly ``budget``
    evaluations.

    ``fun`` takes one point (dim,) and returns a number, or with ``vectorized=True`` a batch (n, dim)
    and returns n numbers. ``low``/``up`` are arrays or scalars (then give ``dim``). ``optimizer`` is
    any name of :data:`devlearn.registry.optimizers` with its ``options`` (an optimizer with a
    ``budget`` option is told ``budget``); ``seed`` seeds it (the same stream as a run's).
    ``box``: an optional growing box ``t -> Box`` inside ``[low, up]``, ``t`` the fraction of
    the budget spent. ``x0``: the start point (default: the box's neutral point, its centre) for the
    optimizers that have one. Returns the best point, its loss and the history.
    """
    from .registry import optimizers
    from .seeding import optimizer_rng

    full = Box(low, up, dim)
    neutral = full.center if x0 is None else full.clip(np.broadcast_to(np.asarray(x0, dtype=float), (full.dim,)))
    full = Box(full.low, full.up, neutral=neutral)
    cls = optimizers.get(optimizer)
    opt = cls(full.dim, optimizer_rng(seed), announce_budget(cls, options, budget))
    return run_optimizer(_batch_function(fun, vectorized), opt, budget, full if box is None else box)
