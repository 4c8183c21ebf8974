"""CMA-ES (Hansen & Ostermeier 2001; Hansen 2016, arXiv:1604.00772) through pycma's ask/tell.

A thin adapter: pycma's :class:`cma.CMAEvolutionStrategy` does all the work; this module only
makes it follow devlearn's growing box (see :mod:`devlearn.optimizers._bounds`) and seeds it from
the loop's generator. It consumes ``feedback.loss`` -- the loop's single loss policy
(:mod:`devlearn.outcome`) -- and invents no penalty of its own.

Coordinates and bounds
    pycma searches the parameters themselves. Free parameters are bounded by pycma's own
    ``BoundTransform`` (a smooth piecewise linear/quadratic map onto ``[low, up]``). pycma rejects
    ``low == up``, so frozen parameters (and those narrower than ~1e-12 relative, see
    :func:`~devlearn.optimizers._bounds.searchable`) are given no bound inside pycma and are set to
    ``low`` in every candidate returned (their internal coordinate is a neutral random walk that
    never reaches a rollout).
When the box changes (checked at every ask)
    * the boundary handler is replaced by a ``BoundTransform`` on the new box (``es.opts.set``
      would silently ignore new bounds);
    * the mean is kept at the same *absolute* point: its phenotype under the old box is mapped back
      through the new transform (``BoundTransform.inverse``), so the distribution does not jump;
    * ``maxstd`` is reset to ``max_std * width`` of the new box (pycma's default,
      ``maxstd_boundrange`` = 1/3, is computed from the bounds once at construction);
    * a widened parameter's standard deviation is left to CMA's own step-size control (``widen=
      "keep"``, default: it measured far better than ``scale``, which multiplies it by
      ``width_new / width_old``);
    * a released parameter (width leaving 0) gets the standard deviation ``sigma0 * width``, like a
      parameter free from the start, through pycma's own ``minstd``/``maxstd`` rescaling of
      ``sigma_vec`` (``_stds_into_limits``, which also rescales the evolution path ``pc2``).
Randomness
    pycma's ``randn`` option is a :class:`~devlearn.optimizers._rng.GeneratorRandn` on the loop's
    generator and ``seed=nan``: pycma never touches ``np.random``. The whole strategy pickles.
Start point
    The first mean is :meth:`~devlearn.optimizers.base.Optimizer.start_point`: option ``x0``, else
    the box's neutral point (the neutral posture), also for a restart.
Batches
    A pycma generation may be assembled from several asks: ``ask(box)`` hands out the rest of the
    current population, ``ask(box, n)`` exactly ``n`` candidates of the current distribution, and
    pycma is told once ``popsize`` candidates (or more) have been told back. So a budget can be met
    exactly without discarding a generation.
The published code's rules (Stulp's ``dmp_bbo_matlab``, the proximo-distal studies' PI-BB; off by
default, so that earlier runs are unchanged), where they mean something for pycma:
    * ``min_std`` (a fraction of the width; pycma's ``minstd``) and ``max_std`` (``maxstd``) are
      the code's absolute floor and cap (``boundcovar.m`` at bb8357c, lines 81-99), on each
      parameter's standard deviation: for the separable variant these are its covariance's
      eigenvalues, as in the code; for full CMA-ES the coordinates' deviations, not eigenvalues.
      The code's relative floor has no pycma counterpart and is not applied: pycma's step size
      rescales every eigenvalue at once, so the ratios the floor would hold are CMA's own.
    * ``first_is_mean``: the first candidate of each generation is the mean
      (``generate_samples.m``, lines 64-67), through pycma's ``inject(..., force=True)``, which
      pycma keeps out of its active update.
Stopping and restarts
    With ``restarts="none"`` (default) the loop does not consult pycma's termination criteria: the
    rollout budget is the only stop of a run; :func:`devlearn.minimize` with ``tol`` stops on them
    (:meth:`CMAES.converged`). ``"ipop"`` and ``"bipop"`` restart when ``es.stop()`` (pycma's
    own criteria) fires at the start of a generation, following ``cma.fmin``'s schedule (pycma has
    restarts only in ``fmin``, which drives the objective itself): IPOP multiplies the population
    by ``incpopsize`` at each restart (Auger & Hansen 2005); BIPOP interleaves such large runs with
    small-population local runs (``sigma0 * 0.01**U``, popsize ``popsize0 * mult**(U**2)``, at most
    half the large runs' evaluations in iterations) whenever the small runs have spent fewer
    evaluations than the large ones (Hansen 2009). ``U`` is drawn from the loop's generator; at most
    ``max_restarts`` restarts, then the last run goes on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Annotated, Any, Literal

import numpy as np

from ..box import Box
from ..errors import ConfigError
from ..options import Range
from ..registry import optimizers
from ._bounds import searchable, widening
from ._rng import GeneratorRandn
from .base import Feedback, Optimizer


@dataclass(frozen=True)
class CMAOptions:
    """Options of ``cma``.

    ``popsize``: pycma's default 4 + 3 ln(dim) when None. ``sigma0``: the initial (and, for a
    released parameter, the restart) standard deviation as a fraction of the box width -- pycma's
    ``sigma0`` with ``CMA_stds`` set to the widths, so every parameter is searched on its own scale.
    ``max_std``: the per-parameter cap as a fraction of the current width (pycma's
    ``maxstd_boundrange`` default). ``diagonal``: the separable variant (sep-CMA, Ros & Hansen
    2008); None chooses it from 100 dimensions on, because there full CMA's covariance learning
    rate (~2/dim^2) leaves the covariance almost unchanged within a budget of ~10^4 rollouts while
    each update costs O(dim^3). ``active``: pycma's active covariance update (``CMA_active``).
    ``widen``: how the standard deviations follow a widening box (:mod:`devlearn.optimizers._bounds`).
    ``x0``: the initial mean (None: the box's neutral point). ``restarts``: ``none``, ``ipop`` or
    ``bipop`` (module docstring), with ``incpopsize`` and ``max_restarts`` as in ``cma.fmin``.
    ``min_std``, ``first_is_mean``: the published code's rules (module docstring), off by default.
    """

    popsize: Annotated[int, Range(ge=2)] | None = None
    sigma0: Annotated[float, Range(gt=0, le=1, note="a fraction of the box width")] = 0.25
    max_std: Annotated[float, Range(gt=0, le=10, note="a fraction of the box width")] = 1.0 / 3.0
    diagonal: bool | None = None
    active: bool = True
    widen: Literal["keep", "scale"] = "keep"
    x0: tuple[float, ...] | None = None
    restarts: Literal["none", "ipop", "bipop"] = "none"
    incpopsize: Annotated[float, Range(ge=1)] = 2.0
    max_restarts: Annotated[int, Range(ge=0)] = 9
    min_std: float = 0.0  # the per-parameter floor, a fraction of the width (pycma's minstd); 0: none
    first_is_mean: bool = False  # the first candidate of each generation is the mean (module docstring)

    def __post_init__(self) -> None:
        if not (0 <= self.min_std <= self.max_std):
            raise ValueError(f"need 0 <= min_std <= max_std, got {self.min_std}, {self.max_std}")


def _pycma_bounds(box: Box) -> list[np.ndarray]:
    free = searchable(box)
    return [np.where(free, box.low, -np.inf), np.where(free, box.up, np.inf)]


@optimizers.register("cma")
class CMAES(Optimizer):
    """CMA-ES (pycma) following the growing box: bound transform swapped, mean kept, maxstd reset."""

    Options = CMAOptions
    name = "cma"

    def __init__(self, dim, rng, options=None):
        super().__init__(dim, rng, options)
        if self.dim < 2:  # pycma 4.x: rescaling sigma_vec into maxstd raises in 1-D (DiagonalDecoding.set_i)
            raise ConfigError("optimizer 'cma'", f"needs at least 2 parameters, got {self.dim}")
        self.es: Any | None = None  # pycma's CMAEvolutionStrategy, built at the first ask (the first box is known then)
        self.box: Box | None = None
        self._asked: Any = None  # pycma's candidates of the pending ask
        self._generation: tuple[list, list] = ([], [])  # candidates and losses told, not yet told to pycma
        self.runs: list[dict] = []  # one per pycma run: regime, popsize, evaluations, stop reason

    @property
    def diagonal(self) -> bool:
        return self.dim >= 100 if self.options.diagonal is None else self.options.diagonal

    # -- construction and box following --------------------------------------------------------
    def _build(self, box: Box, popsize: int | None = None, sigma_factor: float = 1.0,
               maxiter: float | None = None, regime: str = "first") -> None:
        import cma
        from cma.boundary_handler import BoundTransform

        o = self.options
        popsize = o.popsize if popsize is None else popsize
        free = searchable(box)
        scale = np.where(free, box.width, float(np.mean(box.width[free])) if free.any() else 1.0)
        opts = {
            "bounds": _pycma_bounds(box),
            "BoundaryHandler": BoundTransform,
            "CMA_stds": scale,
            "maxstd": np.where(free, o.max_std * box.width, np.inf),
            "CMA_diagonal": self.diagonal,
            "CMA_active": o.active,
            "randn": GeneratorRandn(self.rng),
            "seed": math.nan,  # never seed np.random
            "verbose": -9,
            "verb_disp": 0,
            "verb_log": 0,
        }
        if o.min_std > 0:  # only when set: pycma's default path otherwise, for earlier runs' records
            opts["minstd"] = np.where(free, o.min_std * box.width, 0.0)
        if popsize is not None:
            opts["popsize"] = popsize
        if maxiter is not None:
            opts["maxiter"] = maxiter
        es = self.es = cma.CMAEvolutionStrategy(self.start_point(box), o.sigma0 * sigma_factor, opts)
        self.runs.append({"regime": regime, "popsize": int(es.popsize), "evaluations": 0, "stop": None})
        if not isinstance(es.boundary_handler, BoundTransform):  # pycma drops a box with no bound
            es.boundary_handler = BoundTransform(_pycma_bounds(box))
        self.box = box

    def _strategy(self) -> Any:
        """pycma's strategy of the current run. It exists from the first ask on: asking for it before
        is a bug of the caller, raised here rather than as an AttributeError of None."""
        if self.es is None:
            raise RuntimeError("cma has no search distribution before its first ask")
        return self.es

    def _phenotype_mean(self) -> np.ndarray:
        """The mean as a point in parameter space (under the current box)."""
        assert self.box is not None
        es = self._strategy()
        x = es.boundary_handler.repair(np.array(es.mean, dtype=np.float64))
        return np.where(searchable(self.box), x, self.box.low)

    def _follow(self, box: Box) -> None:
        from cma.boundary_handler import BoundTransform

        o, es = self.options, self._strategy()
        free = searchable(box)
        x_mean = box.clip(self._phenotype_mean())
        handler = BoundTransform(_pycma_bounds(box))
        es.boundary_handler = handler
        es.mean = np.where(free, handler.inverse(x_mean), x_mean)
        maxstd = np.where(free, o.max_std * box.width, np.inf)
        assert self.box is not None  # _follow runs once the first ask has built es in a box
        was_free = searchable(self.box)
        newly = free & ~was_free
        # pin the std of released parameters to sigma0 * width and, with widen="scale", of widened ones
        # to std * width_new / width_old (capped), for one rescaling by pycma's own code
        target = np.full(self.dim, np.nan)
        target[newly] = o.sigma0 * box.width[newly]
        if o.widen == "scale":
            f = widening(self.box, box)
            grown = was_free & free & (f != 1.0)
            target[grown] = np.minimum(es.stds[grown] * f[grown], maxstd[grown])
        pinned = ~np.isnan(target)
        es.opts["minstd"] = np.where(pinned, target, 0.0)
        es.opts["maxstd"] = np.where(pinned, target, maxstd)
        es._stds_into_limits()  # pycma's own rescaling of sigma_vec (and pc2) into [minstd, maxstd]
        es.opts["minstd"] = np.where(free, o.min_std * box.width, 0.0) if o.min_std > 0 else 0.0
        es.opts["maxstd"] = maxstd
        self.box = box

    # -- restarts ---------------------------------------------------------------------------------
    def _restart(self, box: Box, stop: dict) -> None:
        """A new pycma run by ``cma.fmin``'s IPOP / BIPOP schedule (see the module docstring)."""
        o = self.options
        self.runs[-1]["stop"] = sorted(stop)
        popsize0 = self.runs[0]["popsize"]
        n_small = sum(r["regime"] == "small" for r in self.runs[1:])
        mult = o.incpopsize ** (len(self.runs) - n_small)  # fmin: incpopsize ** (irun - runs_with_small)
        if o.restarts == "bipop":
            small = sum(r["evaluations"] for r in self.runs if r["regime"] in ("first", "small"))
            large = sum(r["evaluations"] for r in self.runs if r["regime"] == "large")
            if small < max(1, large):
                mult = o.incpopsize ** (len(self.runs) - n_small - 1)
                popsize = max(2, int(popsize0 * mult ** (self.rng.random() ** 2)))
                sigma_factor = 0.01 ** self.rng.random()
                self._build(box, popsize, sigma_factor, maxiter=0.5 * large / popsize, regime="small")
                return
        self._build(box, int(round(popsize0 * mult)), regime="large")

    def _stop(self) -> dict:
        """pycma's termination criteria of the current run, when restarts are on and left."""
        if self.options.restarts == "none" or len(self.runs) > self.options.max_restarts:
            return {}
        return dict(self._strategy().stop())

    # -- ask / tell -------------------------------------------------------------------------------
    def _ask(self, box: Box, n: int | None = None) -> np.ndarray:
        if self.es is None:
            self._build(box)
        elif box != self.box:
            self._follow(box)
        told = len(self._generation[0])
        if told == 0 and (stop := self._stop()):
            self._restart(box, stop)
        es = self._strategy()
        k = es.popsize - told if n is None else n
        if told == 0 and self.options.first_is_mean:
            es.inject([np.array(es.mean, dtype=np.float64)], force=True)  # ask's first candidate
        self._asked = es.ask() if k == es.popsize else es.ask(number=k)
        x = np.array(self._asked, dtype=float)
        return np.where(searchable(box), x, box.low)

    def converged(self) -> list[str]:
        """pycma's own termination criteria (``es.stop()``: ``tolfun``, ``tolx``, ``tolstagnation``,
        ...) that hold once a generation is told; none before the first generation, in the middle of
        one, or while restarts are on and left, since a criterion then restarts the search instead."""
        if self.es is None or self._generation[0] or self.es.countiter == 0 or self._stop():
            return []
        return sorted(dict(self.es.stop()))

    def search_mean(self) -> np.ndarray | None:
        """The mean as a point in parameter space (pycma's mean through the box's transform)."""
        return None if self.es is None or self.box is None else self._phenotype_mean()

    def recommendation(self) -> np.ndarray | None:
        """The distribution's mean (:meth:`search_mean`), as pycma's ``es.result.xfavorite``."""
        return self.search_mean()

    def exploration_variances(self) -> np.ndarray | None:
        """``(sigma * sigma_vec)^2 * diag(C)`` per parameter (pycma's ``stds`` squared); 0 for a
        frozen parameter, which never reaches a rollout."""
        if self.es is None or self.box is None:
            return None
        return np.where(searchable(self.box), np.asarray(self.es.stds, dtype=float) ** 2, 0.0)

    def next_batch_size(self) -> int | None:
        """The rest of the current population (known once the first ask has built pycma's strategy)."""
        if self.es is None:
            return self.options.popsize or 4 + int(3 * math.log(self.dim))  # pycma's default popsize
        return int(self.es.popsize) - len(self._generation[0])

    def largest_batch(self) -> tuple[int, str | None] | None:
        """The first population (an IPOP restart multiplies it by ``incpopsize``, unbounded in advance)."""
        return self.options.popsize or 4 + int(3 * math.log(self.dim)), "popsize"

    def _tell(self, feedback: Feedback) -> None:
        cands, losses = self._generation
        cands.extend(self._asked)
        losses.extend(float(v) for v in feedback.loss)
        self._asked = None
        self.runs[-1]["evaluations"] += len(feedback)
        es = self._strategy()
        if len(cands) >= es.popsize:
            es.tell(cands, losses)
            self._generation = ([], [])
