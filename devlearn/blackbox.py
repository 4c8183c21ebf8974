"""Any black-box function through devlearn's optimizers: :func:`minimize`, in scipy's and pycma's terms.

::

    import devlearn
    res = devlearn.minimize(lambda x: float((x ** 2).sum()), bounds=[(-5.0, 5.0)] * 20,
                            optimizer="cma", budget=2000, seed=0)
    res.x, res.fun, res.nfev, res.success, res.history.loss
    devlearn.minimize(scipy.optimize.rosen, np.zeros(10), bounds=[(-5.0, 5.0)] * 10,
                      method="cma", tol=1e-11, budget=50_000)  # scipy's call: x0 second, stops on tol

The result is a :class:`scipy.optimize.OptimizeResult` (a dict with attribute access): ``x``,
``fun``, ``nfev``, ``nit``, ``success``, ``status``, ``message``, ``seed``, and devlearn's
``history``. The box is ``low``/``up`` or scipy's ``bounds`` (a sequence of ``(lo, hi)`` pairs, or
:class:`scipy.optimize.Bounds`); ``x0``, ``method``, ``args``, ``tol``, ``options`` and ``callback``
are read as scipy reads them (see :func:`minimize`).

The optimizer runs exactly as in the developmental loop -- ``ask(box)``, evaluate, ``tell`` -- for
exactly ``budget`` evaluations unless ``tol`` stops it earlier (:class:`Tolerance`): when the
optimizer's next batch (:meth:`Optimizer.next_batch_size`) would cross the budget, the last ask
asks only the evaluations left (``ask(box, n)``). An optimizer that cannot say its next batch has
only the first candidates of its last batch evaluated, that batch not told.
``box`` may grow: pass a schedule ``t -> Box`` of the fraction ``t`` of the budget spent (for
example :func:`devlearn.testfunctions.growing_box`). A function value must be one finite number: a
string, a vector, NaN or an infinity raises one line naming the point, since no loss policy can
rank it for a plain function.
"""

from __future__ import annotations

import inspect
import math
import numbers
import reprlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import OptimizeResult

from .box import Box
from .errors import ConfigError, with_article
from .optimizers.base import Feedback, Optimizer

BoxSchedule = Callable[[float], Box]
CONVERGED = 1  # the status of a run stopped on its tolerance (tol): success, before the budget was spent
CALLBACK_STOP = 99  # the status of a run the callback stopped (scipy.optimize.minimize's for StopIteration)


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


class MinimizeResult(OptimizeResult):
    """The result of :func:`minimize`: scipy's ``OptimizeResult`` (a dict with attribute access).

    ``x`` the best point, ``fun`` its value, ``nfev`` the evaluations (the budget, unless the run
    stopped on ``tol`` or the callback stopped it), ``nit`` the asks (the optimizer's iterations),
    ``success`` whether the budget was spent or the run stopped on ``tol``, ``status`` 0 (the budget
    spent), :data:`CONVERGED` or :data:`CALLBACK_STOP`, ``message`` why it ended, ``history`` every
    evaluation (:class:`History`), ``seed`` the seed the optimizer's generator was built from (the
    one drawn when ``seed=None``; None for an optimizer instance). Subclassing scipy's class makes
    the result read, print and index as any scipy optimizer's does. Its names are scipy's only
    (``fun``, not a second name for it): one name per figure, as for a run's best."""

    @property
    def trace(self) -> list[tuple[int, float]]:
        """(evaluations, best value so far) after each ask."""
        hist = self["history"]
        ends = np.flatnonzero(np.r_[hist.ask[1:] != hist.ask[:-1], True])
        best = hist.best_so_far
        return [(int(e + 1), float(best[e])) for e in ends]


def as_value(v: Any) -> float:
    """What a function returned for one point, as a float; anything but one real number raises one line.

    Accepted: a real number (Python's or numpy's), or an array holding exactly one (as scipy accepts).
    Refused: a string, even ``"1.0"``; a bool; a complex number; None; an array of several values; an
    integer too large for a float (``10**400``).
    Each is a bug in the function that a silent ``float()`` would hide or numpy would report
    obscurely. The value may still be NaN or infinite: the caller decides what that means."""
    if isinstance(v, (bool, np.bool_)):
        raise TypeError(f"the function returned a bool ({v!r}), expected a number")
    if isinstance(v, numbers.Real):
        try:
            return float(v)
        except OverflowError:  # an integer beyond a float's range (10**400): this point's error, not the run's
            raise ValueError(f"the function returned an integer too large for a float ({reprlib.repr(v)})") from None
    if isinstance(v, (np.ndarray, list, tuple)) or hasattr(v, "__array__"):
        arr = np.asarray(v)
        what = "an array" if isinstance(v, np.ndarray) else with_article(type(v).__name__)
        if arr.dtype.kind in "iuf":
            if arr.size == 1:
                return float(arr.reshape(-1)[0])
            raise ValueError(f"the function returned {what} of shape {arr.shape}, expected a scalar")
        raise TypeError(f"the function returned {what} of {arr.dtype} {reprlib.repr(v)}, expected a number")
    raise TypeError(f"the function returned {with_article(type(v).__name__)} ({reprlib.repr(v)}), expected a number")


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
    """``fun`` as a function of a batch (n, dim) -> (n,) values, each checked (:func:`as_value`,
    :func:`as_values`); the function gets a copy, so changing its argument cannot change the history."""
    if vectorized:
        return lambda x: as_values(fun(x.copy()), len(x))

    def rows(x: np.ndarray) -> np.ndarray:
        out = np.empty(len(x))
        for i, row in enumerate(x):
            v = fun(row.copy())
            try:
                out[i] = as_value(v)
            except (TypeError, ValueError) as exc:  # name the point, as for a NaN
                raise type(exc)(f"{exc} (at x = {row.tolist()})") from None
        return out

    return rows


def _callback_caller(callback: Callable | None) -> Callable[[OptimizeResult], Any] | None:
    """``callback`` called scipy's way: with ``intermediate_result=`` (an ``OptimizeResult``) when that
    is its only parameter, else with a copy of the best point so far (``callback(xk)``)."""
    if callback is None:
        return None
    try:
        params = set(inspect.signature(callback).parameters)
    except (TypeError, ValueError):  # a builtin without a signature: the plain form
        params = set()
    if params == {"intermediate_result"}:
        return lambda res: callback(intermediate_result=res)
    return lambda res: callback(np.copy(res.x))


@dataclass(frozen=True)
class Tolerance:
    """The early stop of :func:`minimize`'s ``tol``: after an ask, the run stops when the best value
    has improved by no more than ``tol`` over the last ``patience`` evaluations, or when the
    optimizer's own criteria hold (:meth:`Optimizer.converged`: pycma's for ``cma``). A window of
    evaluations, not of asks, so that the rule reads the same for every batch size."""

    tol: float
    patience: int

    def stalled(self, best_after: list[float]) -> bool:
        """Whether the best after each evaluation so far (``best_after``) moved by no more than
        ``tol`` over the last ``patience`` evaluations."""
        n = len(best_after)
        return n > self.patience and best_after[n - 1 - self.patience] - best_after[-1] <= self.tol


def default_patience(dim: int) -> int:
    """The window of :class:`Tolerance` when none is given: ``100 + 30 dim`` evaluations, pycma's
    ``tolfun`` window (10 + 30 dim / popsize generations) at a population of 10: long enough that
    one unlucky batch does not stop a search that is still improving."""
    return 100 + 30 * dim


def run_optimizer(
    fun: Callable[[np.ndarray], np.ndarray],
    optimizer: Optimizer,
    budget: int,
    box: Box | BoxSchedule,
    callback: Callable | None = None,
    tolerance: Tolerance | None = None,
) -> MinimizeResult:
    """Drive ``optimizer`` on the batch function ``fun`` for exactly ``budget`` evaluations, or until
    ``tolerance`` holds or ``callback`` (scipy's convention, :func:`minimize`) asks to stop. ``box``
    is a fixed :class:`Box` or a schedule ``t -> Box``."""
    if isinstance(budget, bool) or int(budget) != budget or budget < 1:
        raise ConfigError("budget", f"must be an integer >= 1, got {budget!r}")
    fixed = box if isinstance(box, Box) else None
    call = _callback_caller(callback)

    def box_at(t: float) -> Box:
        return fixed if fixed is not None else box(t)  # type: ignore[operator]

    xs: list[np.ndarray] = []
    losses: list[np.ndarray] = []
    asks: list[np.ndarray] = []
    evals = 0
    best_x, best = np.empty(0), np.inf
    best_after: list[float] = []  # the best value after each evaluation, for the tolerance's window
    stopped = False
    why = ""
    while evals < budget and not stopped:
        b = box_at(evals / budget)
        left = budget - evals
        nxt = optimizer.next_batch_size()
        asked = optimizer.ask(b, n=left) if nxt is not None and nxt > left else optimizer.ask(b)
        x = asked[:left]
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
        best_after.extend(np.minimum.accumulate(np.r_[best, loss])[1:].tolist())
        k = int(np.argmin(loss))
        if loss[k] < best:
            best_x, best = x[k].copy(), float(loss[k])
        if call is not None:  # the callback sees every ask, the last one too
            try:
                stopped = bool(call(OptimizeResult(x=best_x.copy(), fun=best, nfev=evals, nit=len(asks))))
            except StopIteration:
                stopped = True
        if tolerance is not None and evals < budget and not stopped:
            if criteria := optimizer.converged():
                why = f"the optimizer's own criteria hold ({', '.join(criteria)})"
            elif tolerance.stalled(best_after):
                why = f"the best value improved by no more than tol={tolerance.tol:g} over the last " \
                      f"{tolerance.patience} evaluations"
            stopped = bool(why)
    hist = History(np.vstack(xs), np.concatenate(losses), np.concatenate(asks))
    if why:
        status, message = CONVERGED, f"stopped on tol after {evals} of {budget} evaluations: {why}"
    elif evals == budget:
        status, message = 0, f"spent the budget of {budget} evaluations"
    else:
        status, message = CALLBACK_STOP, f"the callback asked to stop after {evals} of {budget} evaluations"
    return MinimizeResult(  # the best the callback saw last: the first evaluation of the lowest loss
        x=best_x, fun=best, nfev=evals, nit=len(asks), success=status != CALLBACK_STOP,
        status=status, message=message, history=hist,
    )


def announce_budget(cls: Any, options: dict[str, Any] | None, budget: int) -> dict[str, Any]:
    """``options`` with ``budget`` set when the optimizer takes one (nevergrad's do) and it is unset:
    the budget is known, and some methods (``NGOpt``) choose by it."""
    import dataclasses

    out = dict(options or {})
    fields = {f.name for f in dataclasses.fields(cls.Options)} if dataclasses.is_dataclass(cls.Options) else set()
    if "budget" in fields and out.get("budget") is None:
        out["budget"] = budget
    return out


def search_box(low: Any = None, up: Any = None, bounds: Any = None, dim: int | None = None) -> Box:
    """The box of :func:`minimize`: ``low``/``up`` (arrays, or scalars with ``dim``), or ``bounds``
    -- scipy's sequence of ``(lo, hi)`` pairs, a :class:`scipy.optimize.Bounds`, or a devlearn
    :class:`Box` (its neutral point kept). Every bound must be finite: the optimizers search a box
    and start from its neutral point, so an unbounded coordinate is refused, not guessed."""
    if bounds is None:
        if low is None or up is None:
            raise ConfigError("bounds", "give the box: low and up, or bounds", "bounds=[(lo, hi), ...] or low=, up=")
        lo, hi = np.asarray(low, dtype=float), np.asarray(up, dtype=float)
    elif low is not None or up is not None:
        raise ConfigError("bounds", "give low and up, or bounds, not both")
    elif isinstance(bounds, Box):
        if dim is not None and dim != bounds.dim:
            raise ConfigError("dim", f"is {dim}, but the bounds have {bounds.dim} dimensions")
        return bounds
    elif hasattr(bounds, "lb") and hasattr(bounds, "ub"):  # scipy.optimize.Bounds
        lo, hi = np.asarray(bounds.lb, dtype=float), np.asarray(bounds.ub, dtype=float)
    else:
        try:
            pairs = [tuple(pair) for pair in bounds]
        except TypeError:
            raise ConfigError("bounds", f"must be a sequence of (lo, hi) pairs or scipy.optimize.Bounds, got "
                              f"{type(bounds).__name__}") from None
        if not pairs or any(len(pair) != 2 for pair in pairs):
            raise ConfigError("bounds", "must be a non-empty sequence of (lo, hi) pairs", "[(lo, hi), ...]")
        lo = np.array([-np.inf if a is None else a for a, _ in pairs], dtype=float)
        hi = np.array([np.inf if b is None else b for _, b in pairs], dtype=float)
    try:
        return _finite_box(lo, hi, dim)
    except ValueError as exc:
        raise ConfigError("bounds", str(exc)) from None


def _finite_box(lo: np.ndarray, hi: np.ndarray, dim: int | None) -> Box:
    """``Box(lo, hi, dim)``, naming the first unbounded or empty coordinate when there is one."""
    flat_lo, flat_hi = np.broadcast_arrays(np.atleast_1d(lo), np.atleast_1d(hi))
    for i, (a, b) in enumerate(zip(flat_lo, flat_hi)):
        if not (np.isfinite(a) and np.isfinite(b)):
            raise ValueError(f"coordinate {i} is unbounded ({a:g}, {b:g}); devlearn's optimizers search a finite box")
        if a > b:
            raise ValueError(f"coordinate {i} has lo {a:g} > hi {b:g}")
    return Box(lo, hi, dim)


SCIPY_ONLY = {  # scipy.optimize.minimize's arguments that no devlearn optimizer can use, and why
    "jac": "devlearn's optimizers use function values only; drop jac",
    "hess": "devlearn's optimizers use function values only; drop hess",
    "hessp": "devlearn's optimizers use function values only; drop hessp",
    "constraints": "devlearn's optimizers search a box only; add a penalty to the function, or give bounds",
}


def _positional_box(point_or_box: tuple, low: Any, up: Any, x0: Any, bounds: Any) -> tuple[Any, Any, Any]:
    """(low, up, x0) from :func:`minimize`'s positional arguments after ``fun``: one is scipy's
    ``x0`` (scipy's order), two are devlearn's ``low, up``; one with ``up=`` by name is ``low``."""
    if len(point_or_box) > 2:
        raise ConfigError("minimize", f"takes at most 2 positional arguments after fun, got {len(point_or_box)}",
                          "x0 (scipy's order) or low, up; everything else by name (args=, bounds=, method=, ...)")
    if len(point_or_box) == 2:
        if low is not None or up is not None:
            raise ConfigError("low", "given twice: positionally (low, up) and by name; give one")
        if bounds is not None:  # scipy's minimize(f, x0, args, bounds=...): its third positional is args
            raise ConfigError("bounds", "given beside two positional arguments after fun, which are devlearn's low "
                              "and up: give one box; in scipy's order, minimize(f, x0, bounds=...), pass args= by name")
        return point_or_box[0], point_or_box[1], x0
    if len(point_or_box) == 1:
        if up is not None and low is None:  # minimize(f, low, up=...): devlearn's low
            return point_or_box[0], up, x0
        if x0 is not None:
            raise ConfigError("x0", "given twice: as the second argument (scipy's x0) and as x0=; give one")
        return low, up, point_or_box[0]
    return low, up, x0


def _scipy_function(fun: Callable, args: Any) -> Callable:
    """``fun`` called as scipy calls it, ``fun(x, *args)`` (a lone ``args`` that is not a tuple is
    one argument, as scipy takes it)."""
    if args is None or args == ():
        return fun
    extra = args if isinstance(args, tuple) else (args,)
    return lambda x: fun(x, *extra)


def _optimizer_name(optimizer: str | Optimizer | None, method: str | None) -> str | Optimizer:
    """The optimizer of ``optimizer=`` or scipy's ``method=`` (a name of the same registry), cma
    when neither is given; both, naming different optimizers, is refused."""
    from .registry import optimizers

    if method is None:
        return "cma" if optimizer is None else optimizer
    if optimizer is not None and optimizer != method:
        raise ConfigError("method", f"names {method!r} and optimizer= names {optimizer!r}; give one (they are the same "
                          "argument: method is scipy's name for it)")
    if not isinstance(method, str):
        raise ConfigError("method", f"must be an optimizer's name, got {type(method).__name__}; an Optimizer "
                          "instance goes in optimizer=")
    try:
        optimizers.get(method)
    except ConfigError as exc:
        raise ConfigError("method", f"{exc.problem} (scipy's methods are not devlearn's optimizers)",
                          exc.accepted) from None
    return method


def _tolerance(tol: Any, patience: Any, dim: int) -> Tolerance | None:
    """``tol`` and ``patience`` as a :class:`Tolerance`, each checked (one line naming it)."""
    if tol is None:
        if patience is not None:
            raise ConfigError("patience", "needs tol= (the improvement it waits for)")
        return None
    if isinstance(tol, bool) or not isinstance(tol, numbers.Real) or not (0 <= float(tol) < math.inf):
        raise ConfigError("tol", f"must be a finite number >= 0, got {tol!r}")
    if patience is None:
        patience = default_patience(dim)
    elif isinstance(patience, bool) or not isinstance(patience, numbers.Integral) or patience < 1:
        raise ConfigError("patience", f"must be an integer >= 1 (evaluations), got {patience!r}")
    return Tolerance(float(tol), int(patience))


def _seed(seed: Any) -> int:
    """The optimizer's seed: ``seed`` itself, or fresh entropy (numpy's ``SeedSequence()``) when it is
    None, as numpy and scipy draw; the caller records it, so the run can be repeated."""
    if seed is None:
        entropy = np.random.SeedSequence().entropy
        assert isinstance(entropy, int)  # drawn, not given: one integer (numpy's pool of 128 bits)
        return entropy
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise ConfigError("seed", f"must be an integer >= 0 or None (fresh entropy), got {seed!r}")
    return int(seed)


def minimize(
    fun: Callable[..., Any],
    *point_or_box: Any,
    low: Any = None,
    up: Any = None,
    bounds: Any = None,
    dim: int | None = None,
    x0: Any = None,
    optimizer: str | Optimizer | None = None,
    method: str | None = None,
    args: Any = (),
    budget: int = 1000,
    tol: float | None = None,
    patience: int | None = None,
    seed: int | None = None,
    vectorized: bool = False,
    options: dict[str, Any] | None = None,
    box: Box | BoxSchedule | None = None,
    callback: Callable | None = None,
    **scipy_only: Any,
) -> MinimizeResult:
    """Minimise ``fun`` over a box with a devlearn optimizer, for ``budget`` evaluations.

    Called as scipy's ``minimize`` is, or with devlearn's box first: ``minimize(f, x0, bounds=...)``
    (one positional argument after ``fun`` is scipy's ``x0``) and ``minimize(f, low, up, dim=...)``
    (two are the box) are both accepted, so neither order is misread.

    ``fun`` takes one point (dim,) and returns one real number, or with ``vectorized=True`` a batch
    (n, dim) and returns n numbers; ``args`` are passed after the point, ``fun(x, *args)``, as scipy
    does. A string, a vector or a non-finite value raises one line naming the point. The box:
    ``low``/``up`` (arrays, or scalars with ``dim``), or ``bounds`` as scipy takes them (a sequence
    of ``(lo, hi)`` pairs or :class:`scipy.optimize.Bounds`; a :class:`Box` too), every bound finite:
    devlearn's optimizers search a box, so ``x0`` alone is refused, saying what to add.
    ``optimizer``, or scipy's name for it ``method``: a name of :data:`devlearn.registry.optimizers`
    (default ``cma``) with its ``options`` (scipy's ``options``, the method's; an optimizer with a
    ``budget`` option is told ``budget``) and ``seed``; or an
    :class:`~devlearn.optimizers.base.Optimizer` instance, driven as it is (no ``options`` or
    ``seed`` then). ``seed=None`` draws fresh entropy, as numpy and scipy do, and the result's
    ``seed`` records it. ``box``: an optional fixed or growing box ``t -> Box`` inside the bounds,
    ``t`` the fraction of the budget spent. ``x0``: the start point of the optimizers that have one
    (default: the box's neutral point, its centre); outside the box beyond round-off it is refused,
    round-off clipped, by :meth:`Box.check_inside`, the rule of the option ``x0`` too
    (:meth:`Optimizer.start_point`).

    ``tol``: an early stop, off by default (the budget is spent exactly). With it the run stops
    after an ask when the best value has improved by no more than ``tol`` over the last
    ``patience`` evaluations (default :func:`default_patience`), or when the optimizer's own
    criteria hold (:meth:`Optimizer.converged`: pycma's ``tolfun``, ``tolx``... for ``cma``; the
    others have none): ``success`` True, ``status`` :data:`CONVERGED`, ``message`` which rule.

    ``callback``, scipy's convention: called after each ask is evaluated, as
    ``callback(intermediate_result=OptimizeResult(x, fun, nfev, nit))`` when its only parameter is
    named ``intermediate_result``, else as ``callback(xk)``; ``x``/``xk`` is the best point so far
    and ``fun`` its value. Returning a true value or raising ``StopIteration`` stops the run
    (``success`` False, ``status`` :data:`CALLBACK_STOP`). scipy's ``jac``, ``hess``, ``hessp`` and
    ``constraints`` are refused by name, one line saying why; any other name is a TypeError.

    Returns a :class:`MinimizeResult`: ``x``, ``fun``, ``nfev``, ``nit``, ``success``, ``status``,
    ``message``, ``history`` and ``seed``.
    """
    from .registry import optimizers
    from .seeding import optimizer_rng

    for name, value in scipy_only.items():
        if name not in SCIPY_ONLY:
            raise TypeError(f"minimize() got an unexpected keyword argument {name!r}")
        if value is not None and not (name == "constraints" and value == ()):
            raise ConfigError(name, SCIPY_ONLY[name])
    low, up, x0 = _positional_box(point_or_box, low, up, x0, bounds)
    if bounds is None and (low is None or up is None) and x0 is not None:
        n = np.size(x0)
        raise ConfigError("bounds", "x0 alone is a start point, and devlearn's optimizers search a finite box",
                          f"bounds=[(lo, hi)] * {n} (or one pair per coordinate), or low=, up=")
    full = search_box(low, up, bounds, dim)
    neutral = full.neutral
    if x0 is not None:
        try:
            start = np.broadcast_to(np.asarray(x0, dtype=float), (full.dim,))
        except ValueError:
            raise ConfigError("x0", f"has shape {np.shape(x0)}, needs ({full.dim},) or a scalar") from None
        neutral = full.check_inside(start, [f"x0[{i}]" for i in range(full.dim)], "x0")
    full = Box(full.low, full.up, neutral=neutral)
    tolerance = _tolerance(tol, patience, full.dim)
    chosen = _optimizer_name(optimizer, method)
    drawn: int | None = None
    if isinstance(chosen, Optimizer):
        if options is not None or seed is not None:
            raise ConfigError("optimizer", "an Optimizer instance comes with its options and generator",
                              "options= and seed= with an optimizer's name")
        if chosen.dim != full.dim:
            raise ConfigError("optimizer", f"was built for {chosen.dim} dimensions, the box has {full.dim}")
        opt = chosen
    else:
        cls = optimizers.get(chosen)
        drawn = _seed(seed)
        opt = cls(full.dim, optimizer_rng(drawn), announce_budget(cls, options, budget))
    res = run_optimizer(_batch_function(_scipy_function(fun, args), vectorized), opt, budget,
                        full if box is None else box, callback, tolerance)
    res["seed"] = drawn
    return res
