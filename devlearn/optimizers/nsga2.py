"""NSGA-II (Deb et al. 2002) through pymoo's ask/tell: ``nsga2``, a Pareto front in one run.

Why pymoo's NSGA-II for multi-objective search: it is the reference elitist multi-objective
evolutionary algorithm -- non-dominated sorting ranks a population into fronts, crowding distance
keeps each front spread, and the parents survive with their children (elitism) -- so one run
returns a whole front of trade-offs (distance against energy, say) instead of one weighted
compromise; and Deb's constraint-domination (a feasible point beats any infeasible one, infeasible
ones are compared by violation) is exactly what a fallen gait needs: it is never preferred to one
that stood, and fallen gaits are ranked by how far from standing they were. pymoo is the maintained
implementation with a true ask/tell interface (``algorithm.ask()`` / ``algorithm.tell(infills=)``).

With one objective NSGA-II is a plain elitist genetic algorithm (SBX crossover, polynomial
mutation, binary tournaments, (mu + lambda) survival).

Coordinates and the growing box
    pymoo searches a fixed unit cube ``[0, 1]^dim`` over *all* parameters (its problem never
    changes, so its operators and duplicate elimination keep working); a unit point ``u`` is
    evaluated at ``x = low + u * (up - low)`` of the current box, so a frozen parameter
    (``low == up``) lands on its box value whatever ``u`` says. When the box changes (checked at
    every ask) every individual pymoo holds -- the survivors, the offspring not yet asked and the
    offspring told in the current generation -- is re-expressed in the new box,
    ``u' = (low + u * width - low') / width'``, so each keeps its *absolute* point and the
    objectives it was told stay true (the box only grows, so ``u'`` stays in ``[0, 1]``; a shrinking
    box would clip). A parameter released by the growth therefore starts at its frozen value in
    every individual; polynomial mutation and crossover with later mutants spread it. (Drawing it
    afresh would move points whose objectives are known, and make them stale.)
Feasibility
    ``Feedback.constraint_violation`` (0 when the rollout stood) is pymoo's inequality constraint
    ``G`` (n, 1): pymoo's survival puts feasible individuals first (ranked by non-dominated sorting
    and crowding) and fills up with infeasible ones by increasing violation; its binary tournament
    compares by violation when either side is infeasible.
Batches (exact ``n``)
    A pymoo generation is ``pop_size`` offspring (the first: ``pop_size`` uniform samples). It may be
    handed out over several asks: ``ask(box)`` returns the rest of the current generation,
    ``ask(box, n)`` exactly ``n`` of pymoo's offspring, and when those run out before the generation
    is complete pymoo is asked for more offspring of the same parents (another mating; pymoo's ask
    does not advance it). The generation is told to pymoo once ``pop_size`` (or more) offspring are
    told: survival then keeps ``pop_size`` of parents + offspring. Offspring left unasked at that
    point are discarded (never evaluated). If pymoo's mating can produce no new offspring (duplicate
    elimination on a collapsed population) the rest are uniform in the unit cube, from the loop's
    generator.
Randomness
    pymoo draws from ``algorithm.random_state``, a ``numpy.random.Generator`` that ``setup`` makes from
    ``seed``; the seed is drawn from the loop's generator, so every draw (sampling, tournaments,
    SBX, mutation, crowding ties) comes from it, the global ``np.random`` is never touched and no
    fresh OS entropy is used (pymoo's operators fall back to ``default_rng(None)`` only when no
    ``random_state`` is passed; the algorithm always passes it -- the tests check both). The whole
    optimizer (pymoo's algorithm included) pickles and resumes to the identical next ask.
:meth:`objectives_changed`
    The survivors' objectives were told under the old objectives. They stay the parents of the
    generation being assembled (their old ranks are the best guide there is), but at the end of that
    generation survival ranks the fresh offspring only: the stale survivors are dropped, and so are
    offspring already told in the current generation (the generation is completed with fresh
    ones). The objective count may change there.
Start point
    None: the first population is uniform in the box (pymoo's ``FloatRandomSampling``), like
    ``random-search`` and the paper's hill-climber.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Any

import numpy as np

from ..box import Box
from ..options import Range
from ..registry import optimizers
from ._bounds import from_unit
from ._rng import child_seed
from .base import Feedback, Optimizer


@dataclass(frozen=True)
class NSGA2Options:
    """Options of ``nsga2`` (defaults: pymoo's NSGA-II, with the paper's batch of 30).

    ``pop_size``: the population, also the offspring per generation (30, the paper's batch).
    ``crossover_eta``, ``crossover_prob``: SBX's distribution index and probability (pymoo: 15, 0.9).
    ``mutation_eta``: polynomial mutation's distribution index (pymoo: 20; each variable mutates with
    probability ``min(0.5, 1/dim)``, pymoo's default). ``eliminate_duplicates``: pymoo's duplicate
    elimination of offspring (default on, as in pymoo).
    """

    pop_size: Annotated[int, Range(ge=2)] = 30
    crossover_eta: Annotated[float, Range(gt=0)] = 15.0
    crossover_prob: Annotated[float, Range(ge=0, le=1)] = 0.9
    mutation_eta: Annotated[float, Range(gt=0)] = 20.0
    eliminate_duplicates: bool = True



def reexpress(u: np.ndarray, old: Box, new: Box) -> np.ndarray:
    """Unit points ``u`` of ``old`` as unit points of ``new`` at the same absolute point (module
    docstring); a parameter still frozen in ``new`` keeps its ``u``."""
    x = old.low + np.asarray(u, dtype=float) * old.width
    w = new.width
    out = np.divide(x - new.low, w, out=np.array(u, dtype=float), where=w > 0)
    return np.clip(out, 0.0, 1.0)


@optimizers.register("nsga2")
class NSGA2(Optimizer):
    """NSGA-II (pymoo): non-dominated sorting and crowding, a Pareto front in one run, falls ranked last.

    Falls by constraint-domination; pymoo's fixed unit cube mapped onto the growing box (module docstring)."""

    Options = NSGA2Options
    name = "nsga2"
    multi_objective = True

    def __init__(self, dim, rng, options=None):
        super().__init__(dim, rng, options)
        self.algorithm: Any = None  # pymoo's NSGA2, built at the first ask
        self.box: Box | None = None
        self._queue: Any = None  # pymoo offspring not yet asked (Population)
        self._asked: Any = None  # the pending ask's individuals
        self._told: list[Any] = []  # individuals told in the current generation, not yet told to pymoo
        self.n_objectives: int | None = None
        self._stale = False

    # -- construction and box following --------------------------------------------------------
    def _build(self, box: Box) -> None:
        from pymoo.algorithms.moo.nsga2 import NSGA2 as PymooNSGA2
        from pymoo.core.problem import Problem
        from pymoo.core.termination import NoTermination
        from pymoo.operators.crossover.sbx import SBX
        from pymoo.operators.mutation.pm import PM

        o = self.options
        # pymoo needs an objective count to build the problem; the first tell sets the run's own
        problem = Problem(n_var=self.dim, n_obj=2, n_ieq_constr=1, xl=0.0, xu=1.0)
        self.algorithm = PymooNSGA2(
            pop_size=o.pop_size, crossover=SBX(eta=o.crossover_eta, prob=o.crossover_prob),
            mutation=PM(eta=o.mutation_eta), eliminate_duplicates=o.eliminate_duplicates,
            output=None, termination=NoTermination(),
        )
        self.algorithm.setup(problem, seed=child_seed(self.rng))
        self.box = box

    def _populations(self) -> list[Any]:
        """Every population whose unit points must follow the box."""
        pops = [self.algorithm.pop, self._queue, *self._told]
        return [p for p in pops if p is not None and len(p) > 0]

    def _follow(self, box: Box) -> None:
        assert self.box is not None
        for pop in self._populations():
            pop.set("X", reexpress(pop.get("X"), self.box, box))
        self.box = box

    # -- ask / tell -------------------------------------------------------------------------------
    def _offspring(self) -> Any:
        from pymoo.core.population import Population

        off = self.algorithm.ask()
        if off is None or len(off) == 0:  # mating found no new offspring: uniform ones instead
            self.algorithm.termination.force_termination = False
            off = Population.new(X=self.rng.random((self.options.pop_size, self.dim)))
            off.set("n_gen", self.algorithm.n_iter, "n_iter", self.algorithm.n_iter)
        return off

    def _ask(self, box: Box, n: int | None = None) -> np.ndarray:
        from pymoo.core.population import Population

        if self.algorithm is None:
            self._build(box)
        elif box != self.box:
            self._follow(box)
        k = self.next_batch_size() if n is None else n
        parts = []
        while k > 0:
            if self._queue is None or len(self._queue) == 0:
                self._queue = self._offspring()
            take, self._queue = self._queue[:k], self._queue[k:]
            parts.append(take)
            k -= len(take)
        self._asked = Population.merge(*parts) if len(parts) > 1 else parts[0]
        return from_unit(self._asked.get("X"), box)

    def next_batch_size(self) -> int:
        """The rest of the current generation."""
        return self.options.pop_size - sum(len(p) for p in self._told)

    def largest_batch(self) -> tuple[int, str | None]:
        return self.options.pop_size, "pop_size"

    def _tell(self, feedback: Feedback) -> None:
        from pymoo.core.population import Population

        f = feedback.objective_losses
        g = feedback.constraint_violation
        if not (np.all(np.isfinite(f)) and np.all(np.isfinite(g)) and np.all(g >= 0)):
            raise ValueError("nsga2 needs finite objectives and finite violations >= 0")
        m = f.shape[1]
        if self.n_objectives is None or (self._stale and m != self.n_objectives):
            self.n_objectives = m
            self.algorithm.problem.n_obj = m
        elif m != self.n_objectives:
            raise ValueError(f"nsga2 was told {self.n_objectives} objectives, now {m}")
        pop, self._asked = self._asked, None
        pop.set("F", f, "G", g[:, None])
        self._told.append(pop)
        if sum(len(p) for p in self._told) < self.options.pop_size:
            return
        infills = Population.merge(*self._told) if len(self._told) > 1 else self._told[0]
        self._told, self._queue = [], None
        if self._stale and self.algorithm.is_initialized:
            self.algorithm.pop = Population.empty()  # survival among the fresh offspring only
        self._stale = False
        self.algorithm.tell(infills=infills)

    def objectives_changed(self) -> None:
        """The survivors' objectives are stale: they parent one more generation, then only fresh
        offspring compete in survival; offspring told in this generation are dropped (module
        docstring)."""
        self._told = []
        self._stale = True

    # -- reports ----------------------------------------------------------------------------------
    def population(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The current survivors: parameters (k, dim) in the current box, objectives (k, m) and
        violations (k,) as told (empty before the first generation is told)."""
        pop = None if self.algorithm is None else self.algorithm.pop
        if pop is None or len(pop) == 0 or self.box is None:
            return np.empty((0, self.dim)), np.empty((0, self.n_objectives or 1)), np.empty(0)
        x = from_unit(pop.get("X"), self.box)
        return x, np.asarray(pop.get("F"), dtype=float), np.asarray(pop.get("G"), dtype=float)[:, 0]

    def pareto_front(self) -> tuple[np.ndarray, np.ndarray]:
        """The non-dominated feasible survivors: parameters (k, dim) in the current box and
        objectives (k, m), in the survivors' order.

        pymoo's own front, ``algorithm.opt``: the survivors of rank 0, ranked among the feasible
        ones by the last survival (its fronts are kept whole or truncated last, so the survivors
        of rank 0 are exactly the non-dominated feasible survivors, duplicates included). With no
        feasible survivor pymoo's ``opt`` is the least infeasible one; that is no front here.
        """
        opt = None if self.algorithm is None else self.algorithm.opt
        if opt is None or len(opt) == 0 or self.box is None:
            return np.empty((0, self.dim)), np.empty((0, self.n_objectives or 1))
        feasible = np.asarray(opt.get("G"), dtype=float)[:, 0] <= 0
        x = from_unit(opt.get("X")[feasible], self.box)
        return x, np.asarray(opt.get("F"), dtype=float)[feasible]
