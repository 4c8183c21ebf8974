"""nevergrad's optimizers (Rapin & Teytaud 2018) behind devlearn's contract: ``pso`` and ``ng:<Name>``.

``pso`` is nevergrad's ``PSO`` (SPSO2011-style particle swarm, Zambrano-Bigiarini et al. 2013);
``ng:<Name>`` is any optimizer of ``nevergrad.optimizers.registry`` by its exact name
(``devlearn list --all`` prints them). NGOpt is never chosen for you: its pick of a method depends
on the budget and the number of workers, which would make a comparison depend on them too.

Two ways to follow the growing box (option ``bounds``; a frozen nevergrad parametrization cannot
change its bounds, and rebuilding whenever psi moves -- every iteration under a continuous
schedule -- would throw the optimizer's state away, so neither rebuilds):

``bounds="nevergrad"`` (default of ``ng:<Name>``): nevergrad's own bounds on the unit cube
    nevergrad searches a *bounded* ``ng.p.Array`` on ``[0, 1]^dim``, exactly as a nevergrad user
    declares one (``lower=``, ``upper=``: nevergrad's bound handling, uniform first samples), and a
    candidate ``u`` is evaluated at ``x = low + u * (up - low)`` of the box of the ask. On a fixed
    box this is nevergrad's bounded optimizer up to an affine map its methods do not see, so a
    nevergrad user gets nevergrad's results. When the box grows the map stretches with it: the
    state keeps its place relative to the open space, and a frozen parameter is held at its value
    whatever ``u`` says.
``bounds="projection"`` (default of ``pso``): an unbounded search in fixed coordinates
    nevergrad searches an *unbounded* ``ng.p.Array`` in coordinates fixed at the first box
    (:class:`~devlearn.optimizers._bounds.FixedScaleProjection`, the first box is ``[-1, 1]`` in its
    free coordinates); every candidate is projected (clipped) into the current box, and nevergrad is
    told ``loss(projection) + bound_penalty * ||z - z_projected||``, so a point outside the box is
    worse than its projection and, once the box has grown over it, carries no penalty. The points
    keep their meaning as the box grows (the losses told stay true), and nevergrad's PSO runs far
    better unbounded than on its own bounds; but nevergrad's methods do not see the bounds.

``benchmarks/results/nevergrad_bounds.md`` measures both, and nevergrad alone.
Start point
    :meth:`~devlearn.optimizers.base.Optimizer.start_point` (option ``x0``, else the box's neutral
    point) is the parametrization's initial value: nevergrad's one-point methods (``OnePlusOne``,
    ``CMA``) start there and, unbounded, its population methods sample around it; on nevergrad's
    own bounds its population methods (``TwoPointsDE``, ``PSO``) draw their first population
    uniformly in the bounds, by nevergrad's rule.
Batches and seeding
    One ask is ``batch_size`` nevergrad asks (the optimizer is built with ``num_workers =
    batch_size``), told back in ask order: an ordered ask/tell sequence, hence reproducible (unlike
    ``minimize(executor=...)``). The parametrization's ``random_state`` is seeded from the loop's
    generator; the whole optimizer pickles.
Several objectives (``multi_objective = True``)
    Why nevergrad for this job: any of its ~540 optimizers becomes a multi-objective one, through
    the same adapter (bounds, seeding, batches) as the single-objective runs -- a like-for-like
    comparison with ``nsga2``. When the feedback has m > 1 objectives, each candidate is told its
    loss vector (``optimizer.tell(candidate, [l1, ..., lm])``); nevergrad then minimises minus the
    hypervolume of its Pareto front with respect to an upper-bound reference point
    (``HypervolumePareto``; optimizers such as DE use the front directly) and keeps the front,
    ``optimizer.pareto_front()``. With one objective nothing changes: ``loss`` is told.

    * Reference point: option ``reference`` (one upper bound per objective, in the losses' units);
      by default it is taken once from the first multi-objective batch: per objective, the maximum
      over the candidates that stood (over all when none did) plus a tenth of their range (of
      ``max(|max|, 1)`` when the range is 0), so the first batch's extremes add volume. nevergrad's
      own default (the maximum of the first 15 losses, which are told 0) is not used: it would seed
      its front from a fresh unseeded ``RandomState``; the reference is told explicitly, through
      ``ng.p.MultiobjectiveReference``, before the first loss vector.
    * A fallen candidate (``violation > 0``) is told the point ``max(losses, reference) + (1 +
      violation) * max(|reference|, 1)``, beyond the reference in every objective -- it adds no
      hypervolume, and nevergrad's scalar for it (the summed excess) grows with its violation, so
      fallen gaits are ranked by how far they were from standing, and below the front -- and its
      violation is passed as ``constraint_violation``, which keeps it out of nevergrad's archive of
      bests. :meth:`NevergradOptimizer.pareto_front` reports
      only points inside the reference, so a fall never appears on the front.
    * With ``bounds=projection`` the projection penalty is added to every objective told.
:meth:`objectives_changed`
    nevergrad cannot forget: its archive, its front (hypervolume reference included) and its
    search state (population, step sizes) were all built on the old losses, and none of them can be
    reset in place. So the adapter rebuilds the nevergrad optimizer at the next ask, in the same
    coordinates (the same projection), with the best candidate of the last batch told (lowest
    ``loss``, a candidate that stood first) as the parametrization's initial value: one-point
    methods restart there, population methods on nevergrad's bounds restart uniformly (nevergrad's
    rule). The search state is lost; the announced ``budget`` becomes what is left of it; a default
    reference is taken again from the next batch.
"""

from __future__ import annotations

import traceback
from dataclasses import dataclass
from typing import Annotated, Any, Literal

import numpy as np

from ..box import Box
from ..errors import ConfigError, OptimizerFailed
from ..options import Range
from ..pareto import nondominated
from ..registry import optimizers
from ._bounds import FixedScaleProjection, from_unit, unit_point
from ._rng import random_state
from .base import BudgetNeeded, Feedback, Optimizer


@dataclass(frozen=True)
class NevergradOptions:
    """Options of ``pso`` and ``ng:<Name>``.

    ``batch_size``: candidates per ask (30, the paper's batch); also nevergrad's ``num_workers``.
    ``budget``: the rollout budget announced to nevergrad (some optimizers set their schedule
    from it); None announces none. ``x0``: the start point (None: the box's neutral point).
    ``bounds``: ``nevergrad`` or ``projection`` (module docstring). With ``projection`` only:
    ``bound_penalty``, the loss added per unit of projected distance (in the loss's units per
    first-box half-width), and ``frozen_scale``, the coordinate scale of parameters frozen in the
    first box (default: the mean half-width of its free ones). ``reference``: with several
    objectives, the hypervolume's upper-bound reference point, one value per objective (None: from
    the first batch, see the module docstring).
    """

    batch_size: Annotated[int, Range(ge=1)] = 30
    budget: Annotated[int, Range(ge=1)] | None = None
    x0: tuple[float, ...] | None = None
    bounds: Literal["nevergrad", "projection"] = "nevergrad"
    bound_penalty: Annotated[float, Range(gt=0)] = 1.0
    frozen_scale: Annotated[float, Range(gt=0)] | None = None
    reference: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if self.reference is not None and not (len(self.reference) >= 2 and np.all(np.isfinite(self.reference))):
            raise ValueError(f"reference must be finite, one value per objective (>= 2), got {self.reference}")
        if self.bounds == "nevergrad" and (self.bound_penalty != 1.0 or self.frozen_scale is not None):
            raise ValueError("bound_penalty and frozen_scale apply to bounds=projection only")


def import_nevergrad():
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


def _in_metamodel(exc: BaseException) -> bool:
    """Whether ``exc`` was raised inside nevergrad's ``metamodel.py``: nevergrad 1.0.12 calls
    ``float()`` on a one-element array there (``learn_on_k_best``), which numpy 2.4 refuses."""
    return any(f.filename.replace("\\", "/").endswith("nevergrad/optimization/metamodel.py")
               for f in traceback.extract_tb(exc.__traceback__))


def _chain(optimizer: Any) -> list[str]:
    """The names of a nevergrad optimizer and of the ones it delegates to (NGOpt's ``optim``)."""
    names: list[str] = []
    while optimizer is not None and len(names) < 8:
        names.append(str(getattr(optimizer, "name", type(optimizer).__name__)))
        optimizer = getattr(optimizer, "optim", None)
    return names


def nevergrad_names() -> list[str]:
    """The exact names of ``nevergrad.optimizers.registry``."""
    return sorted(import_nevergrad().optimizers.registry)


@dataclass(frozen=True)
class PSOOptions(NevergradOptions):
    """Options of ``pso``: those of ``ng:<Name>``, with ``bounds="projection"`` by default (nevergrad's
    PSO runs far better unbounded, see the module docstring)."""

    bounds: Literal["nevergrad", "projection"] = "projection"


class NevergradOptimizer(Optimizer):
    """Any nevergrad optimizer following the growing box (its own bounds, or a projection)."""

    Options = NevergradOptions
    name = "ng"
    multi_objective = True  # loss vectors when the feedback has several objectives (module docstring)

    def __init__(self, dim, rng, options=None, *, method: str, name: str | None = None):
        self.name = name or f"ng:{method}"  # before super(): option errors name the optimizer
        super().__init__(dim, rng, options)
        ng = import_nevergrad()

        if method not in ng.optimizers.registry:
            raise ConfigError("optimizer", f"unknown nevergrad optimizer {method!r}", "see devlearn list --all")
        self.method = method
        if self.options.batch_size > 1 and getattr(ng.optimizers.registry[method], "no_parallelization", False):
            raise ConfigError(
                f"optimizer {self.name!r} option 'batch_size'",
                f"{method} evaluates one candidate at a time, got batch_size={self.options.batch_size}", "1",
            )
        self.ng_optimizer: Any = None  # built at the first ask, when the first box is known
        self.projection: FixedScaleProjection | None = None  # with bounds="projection"
        self._asked: Any = None  # the nevergrad candidates of the pending ask
        self._moved: np.ndarray | None = None
        self.reference: np.ndarray | None = None  # with several objectives (module docstring)
        self._reference_told = False
        self._front: dict[str, tuple[np.ndarray, np.ndarray]] = {}  # uid -> (parameters, objectives) on the front
        self._best_z: np.ndarray | None = None  # nevergrad's value of the last batch's best candidate
        self._rebuild = False
        self.n_told = 0
        self.box: Box | None = None  # the box of the last ask, where recommendation() maps nevergrad's value

    def _build(self, box: Box, start_z: np.ndarray | None = None) -> None:
        ng = import_nevergrad()

        o = self.options
        x0 = self.start_point(box)
        budget = o.budget if o.budget is None else max(1, o.budget - self.n_told)
        # building an Array draws a throw-away seed from np.random: restored, the global RNG is untouched
        state = np.random.get_state()
        try:
            if o.bounds == "projection":
                if self.projection is None:  # fixed at the first box, kept by a rebuild
                    self.projection = FixedScaleProjection(box, o.frozen_scale)
                param = ng.p.Array(shape=(self.dim,))
                start = (x0 - self.projection.center) / self.projection.scale
            else:  # exactly nevergrad's own bounded array (uniform first samples, sigma 1/6)
                param = ng.p.Array(shape=(self.dim,), lower=0.0, upper=1.0)
                start = unit_point(x0, box)
        finally:
            np.random.set_state(state)
        param.random_state = random_state(self.rng)
        param.value = start if start_z is None else start_z
        self.ng_optimizer = ng.optimizers.registry[self.method](param, budget=budget, num_workers=o.batch_size)
        self.reference = None if o.reference is None else np.array(o.reference, dtype=float)
        self._reference_told = False
        self._front = {}
        self._rebuild = False

    def _ask(self, box: Box, n: int | None = None) -> np.ndarray:
        if self.ng_optimizer is None or self._rebuild:
            self._build(box, None if self.ng_optimizer is None else self._best_z)
        try:
            self._asked = [self.ng_optimizer.ask() for _ in range(self.options.batch_size if n is None else n)]
        except AssertionError:
            if self.options.budget is None:  # NGOpt and its kin choose by the budget, and assert it
                raise BudgetNeeded(f"optimizer {self.name!r} option 'budget'",
                                   f"nevergrad's {self.method} needs a budget", "budget=N (rollouts), or a run's "
                                   "--evaluations N, which is announced as its budget") from None
            raise
        except TypeError as exc:
            if _in_metamodel(exc):
                raise OptimizerFailed(self._metamodel_failure(exc)) from exc
            raise
        z = np.array([c.value for c in self._asked], dtype=float).reshape(len(self._asked), self.dim)
        self.box = box
        if self.projection is None:
            return from_unit(z, box)
        x, self._moved = self.projection.to_params(z, box)
        return x

    def recommendation(self) -> np.ndarray | None:
        """nevergrad's own ``recommend()``, mapped into the box of the last ask as its candidates
        are, asked of a copy so that this changes nothing. None before the first tell, once the
        objectives changed (the archive it would read is of the old ones) and with several
        objectives (a front has no one point)."""
        box = getattr(self, "box", None)  # a checkpoint written before the box was kept has none
        if self.ng_optimizer is None or box is None or self.n_told == 0 or self._rebuild or self._reference_told:
            return None
        import copy

        state = np.random.get_state()
        try:
            z = np.array(copy.deepcopy(self.ng_optimizer).recommend().value, dtype=float).reshape(1, self.dim)
        finally:
            np.random.set_state(state)
        if self.projection is None:
            return from_unit(z, box)[0]
        return self.projection.to_params(z, box)[0][0]

    def next_batch_size(self) -> int | None:
        return self.options.batch_size

    def unpicklable_reason(self, exc: BaseException) -> str:
        """nevergrad's methods that run in a thread of their own pickle only by replaying their
        history, which nevergrad 1.0 does not reproduce exactly (a resumed run would ask other
        candidates): say which method it is, and what NGOpt chose."""
        chain = _chain(self.ng_optimizer) if self.ng_optimizer is not None else [self.method]
        chose = f", which chose {' > '.join(chain[1:])}," if len(chain) > 1 else ""
        return f"nevergrad's {self.method}{chose} runs in a thread of its own and does not pickle: {exc}"

    def _metamodel_failure(self, exc: TypeError) -> str:
        """One line for nevergrad's metamodel failing under this numpy: the versions, what nevergrad
        chose, and what works (a batch size for which NGOpt chooses no metamodel, when one does)."""
        ng = import_nevergrad()
        o = self.options
        chose = _chain(self.ng_optimizer)
        works = "use another optimizer (cma, ng:TwoPointsDE)"
        if chose[0] != self.method or len(chose) > 1:  # a selector (NGOpt and kin) chose the metamodel
            picked = " > ".join(chose[1:]) or chose[0]
            chose_text = f"; {self.method} chose {picked} for {self.dim} dimensions, budget {o.budget}, " \
                         f"batch_size {o.batch_size}"
            for k in (2, 4, 8, 16, 30):
                alt = self._choice(k) if k != o.batch_size else None
                if alt is not None and not any("MetaModel" in name for name in alt):
                    works += f", or with batch_size={k} {self.method} chooses {' > '.join(alt[1:]) or alt[0]}"
                    break
        else:
            chose_text = ""
        return (f"optimizer {self.name!r}: nevergrad {ng.__version__}'s metamodel fails under numpy {np.__version__} "
                f"({type(exc).__name__}: {exc}, in nevergrad/optimization/metamodel.py){chose_text}; {works}")

    def _choice(self, batch_size: int) -> list[str] | None:
        """The chain of optimizers ``method`` would choose at ``batch_size`` (a throw-away instance;
        the global numpy RNG left as it was); None when nevergrad cannot say."""
        ng = import_nevergrad()
        state = np.random.get_state()
        try:
            bounded = self.options.bounds == "nevergrad"
            param = ng.p.Array(shape=(self.dim,), lower=0.0, upper=1.0) if bounded else ng.p.Array(shape=(self.dim,))
            probe = ng.optimizers.registry[self.method](param, budget=self.options.budget, num_workers=batch_size)
            return _chain(probe)
        except Exception:  # noqa: BLE001 - only a hint for the message: no hint rather than a second error
            return None
        finally:
            np.random.set_state(state)

    def _tell(self, feedback: Feedback) -> None:
        penalty = 0.0 if self._moved is None else self.options.bound_penalty * self._moved
        if feedback.objective_losses.shape[1] > 1:
            self._tell_objectives(feedback, penalty)
        else:
            for candidate, loss in zip(self._asked, feedback.loss + penalty):
                self.ng_optimizer.tell(candidate, float(loss))
        stood = feedback.constraint_violation <= 0
        best = int(np.lexsort((feedback.loss, ~stood))[0])  # lowest loss, a candidate that stood first
        self._best_z = np.array(self._asked[best].value, dtype=float)
        self.n_told += len(feedback)
        self._asked = self._moved = None

    def _tell_objectives(self, feedback: Feedback, penalty: Any) -> None:
        """Loss vectors, the reference point and fallen candidates (module docstring)."""
        ng = import_nevergrad()
        raw = feedback.objective_losses
        f = raw + np.reshape(penalty, (-1, 1))
        v = feedback.constraint_violation
        if self.reference is None:
            pool = f[v <= 0] if np.any(v <= 0) else f
            hi, lo = pool.max(axis=0), pool.min(axis=0)
            span = np.where(hi > lo, hi - lo, np.maximum(np.abs(hi), 1.0))
            self.reference = hi + 0.1 * span
        ref = self.reference
        if ref.size != f.shape[1]:
            raise ConfigError(f"optimizer {self.name!r} option 'reference'",
                              f"has {ref.size} values for {f.shape[1]} objectives")
        if not self._reference_told:
            self.ng_optimizer.tell(ng.p.MultiobjectiveReference(), ref)
            self._reference_told = True
        beyond = np.maximum(np.abs(ref), 1.0)
        x = np.asarray(feedback.candidates, dtype=float)
        for i, candidate in enumerate(self._asked):
            if v[i] > 0:
                self.ng_optimizer.tell(candidate, np.maximum(f[i], ref) + (1.0 + v[i]) * beyond,
                                       constraint_violation=[float(v[i])])
            else:
                self.ng_optimizer.tell(candidate, f[i])
                if np.all(f[i] < ref):
                    self._front[candidate.uid] = (x[i].copy(), raw[i].copy())
        on_front = {c.uid for c in self.ng_optimizer.pareto_front()}
        self._front = {uid: point for uid, point in self._front.items() if uid in on_front}

    def objectives_changed(self) -> None:
        """nevergrad cannot forget its archive and front: it is rebuilt at the next ask, around the
        last batch's best candidate (module docstring)."""
        if self.ng_optimizer is not None:
            self._rebuild = True

    def pareto_front(self) -> tuple[np.ndarray, np.ndarray]:
        """nevergrad's Pareto front inside the reference: the parameters each point was evaluated at
        (k, dim) and its objectives as the loop gave them (k, m); empty with one objective."""
        if not self._front:
            return np.empty((0, self.dim)), np.empty((0, 0 if self.reference is None else self.reference.size))
        x, f = (np.array(a) for a in zip(*self._front.values()))
        keep = nondominated(f)  # the objectives as given (nevergrad's front saw the projection penalty too)
        return x[keep], f[keep]


@optimizers.register("pso")
class PSO(NevergradOptimizer):
    """Particle swarm optimisation (nevergrad's PSO), unbounded and projected into the growing box."""

    Options = PSOOptions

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
