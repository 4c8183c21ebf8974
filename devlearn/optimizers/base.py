"""The optimizer contract: ask/tell over a box that grows during the run.

Modelled on nevergrad's ``optimization/base.py`` ask/tell, with three differences the developmental
loop needs:

1. the current box is handed over at *every* ask (it grows as the maturational clock psi
   advances), and every candidate returned must lie inside it;
2. one ask returns a whole batch (an iteration), told back at once with a :class:`Feedback`
   holding raw fitness, statuses and the loop's finite losses (see :mod:`devlearn.outcome`);
3. the only randomness is the ``numpy.random.Generator`` the loop passes in; the whole optimizer
   (generator included) pickles, so a checkpointed run resumes to the identical next ask.

The best point of a run is the loop's (:class:`~devlearn.loop.LoopState`, the best candidate
that did not fall), the same for every optimizer; an optimizer keeps only the state its search needs.

Subclasses set ``Options`` to a frozen dataclass of their options (validated strictly by
:func:`devlearn.options.build_options`) and implement :meth:`_ask` and :meth:`_tell`. An ``_ask``
that accepts ``n`` (``_ask(box, n=None)``) supports :meth:`Optimizer.ask`'s exact batch sizes, so a
budget can be met exactly; every built-in optimizer does.

Two rules live here, once for every optimizer:

* **Start point.** :meth:`Optimizer.start_point` is where an optimizer with a start point begins:
  the option ``x0`` when the optimizer has one and it is set, else the box's neutral point (the
  robot's neutral posture; a frozen parameter can only be there).
* **Inside the box.** A candidate beyond the box by more than round-off (``1e-12`` relative,
  :meth:`Box.tolerance`) raises :class:`OutOfBox`; round-off is clipped. Clipping more would hide a
  broken optimizer from the loop's own check.
"""

from __future__ import annotations

import inspect
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..box import Box
from ..errors import ConfigError
from ..evaluation import Status
from ..options import build_options


class OutOfBox(RuntimeError):
    """An optimizer returned a candidate outside the box by more than round-off."""


class BudgetNeeded(ConfigError):
    """An optimizer that chooses its method by its budget (nevergrad's ``NGOpt``) was given none: a
    run that knows its budget (``evaluations``) announces it instead (:func:`devlearn.run.build`)."""


@dataclass(frozen=True)
class NoOptions:
    """This component takes no options."""


@dataclass(frozen=True, eq=False)
class Feedback:
    """What the loop tells an optimizer about the batch it asked for.

    ``score`` is the oracle's raw number, higher is better (for a robot the distance walked, m;
    NaN when there is none); ``loss`` the finite number to minimise: the run's objectives combined
    into one by the loop (:mod:`devlearn.objectives`; the distance alone by default, through the
    loss policy). A single-objective optimizer ranks by ``loss``.

    With several objectives, ``objectives`` holds each one's loss (n, m), finite, lower is better,
    in the order of the run's objectives, and ``violation`` (n,) how far each candidate is from
    feasible: 0 when its rollout stood, > 0 when it fell, diverged or failed (larger is worse). A
    multi-objective optimizer (``multi_objective = True``) searches on these two; with one
    objective they are ``loss[:, None]`` and the same violation.
    :meth:`from_loss` builds the feedback of a plain function: every status ``ok``, score ``-loss``.
    """

    candidates: np.ndarray  # (n, dim), as returned by ask
    score: np.ndarray  # (n,) raw score, higher is better; NaN when diverged or error
    status: tuple[Status, ...]
    loss: np.ndarray  # (n,) finite, lower is better: the objectives combined (devlearn.objectives)
    objectives: np.ndarray | None = None  # (n, m) finite, lower is better; None: loss[:, None]
    violation: np.ndarray | None = None  # (n,) >= 0, 0 when feasible; None: from status

    @property
    def objective_losses(self) -> np.ndarray:
        """(n, m) the loss of each objective (``loss[:, None]`` when the run has one)."""
        if self.objectives is not None:
            return np.asarray(self.objectives, dtype=float)
        return np.asarray(self.loss, dtype=float)[:, None]

    @property
    def constraint_violation(self) -> np.ndarray:
        """(n,) 0 for a candidate whose rollout stood, > 0 otherwise (see the class docstring)."""
        if self.violation is not None:
            return np.asarray(self.violation, dtype=float)
        return np.where(self.feasible, 0.0, 1.0)

    @classmethod
    def from_loss(cls, candidates: np.ndarray, loss: np.ndarray) -> "Feedback":
        """The feedback of losses alone (a black-box function: every evaluation ``ok``)."""
        loss = np.asarray(loss, dtype=float)
        return cls(np.asarray(candidates, dtype=float), -loss, tuple([Status.OK] * len(loss)), loss)

    @property
    def fitness(self) -> np.ndarray:
        """The robot's name for :attr:`score` (distance travelled, m)."""
        return self.score

    @property
    def feasible(self) -> np.ndarray:
        """Mask of the candidates whose rollout ran to the end (status ``ok``)."""
        return np.array([s is Status.OK for s in self.status], dtype=bool)

    def __len__(self) -> int:
        return len(self.status)


class Optimizer(ABC):
    """Base class of every devlearn optimizer (see the module docstring for the contract)."""

    Options: ClassVar[type] = NoOptions
    name: str = "optimizer"  # the registry's name; an instance may refine it (ng:<Name>)
    multi_objective: ClassVar[bool] = False  # True: searches on Feedback.objectives (a Pareto front)

    def __init__(self, dim: int, rng: np.random.Generator, options: Any = None):
        if not isinstance(rng, np.random.Generator):
            raise TypeError("an optimizer is seeded only by the numpy Generator the loop gives it")
        self.dim = int(dim)
        self.rng = rng
        self.options = build_options(self.Options, options, owner=f"optimizer {self.name!r}")
        self._pending: np.ndarray | None = None

    def ask(self, box: Box, n: int | None = None) -> np.ndarray:
        """Return the next batch of candidates, shape (n, dim), every one inside ``box``.

        ``n=None`` asks the optimizer's own batch (its ``batch_size``, ``popsize``...); an integer
        asks exactly ``n`` candidates, so that a budget is met exactly."""
        if box.dim != self.dim:
            raise ValueError(f"box has {box.dim} dimensions, optimizer {self.dim}")
        if self._pending is not None:
            raise RuntimeError("ask called twice without tell")
        if n is None:
            raw = self._ask(box)
        else:
            if isinstance(n, bool) or int(n) != n or n < 1:
                raise ValueError(f"ask needs n >= 1 candidates, got {n!r}")
            if "n" not in inspect.signature(self._ask).parameters:
                raise ConfigError(f"optimizer {self.name!r}", "asks its own batch size only (its _ask takes no n)")
            ask_n: Any = self._ask  # the optional signature _ask(box, n)
            raw = ask_n(box, n=int(n))
        x = np.asarray(raw, dtype=float)
        if x.ndim != 2 or x.shape[1] != self.dim or x.shape[0] < 1 or (n is not None and x.shape[0] != n):
            raise RuntimeError(f"{self.name} returned a batch of shape {x.shape}"
                               + (f" for n={n}" if n is not None else ""))
        over = box.excess(x) - box.tolerance()
        if np.any(over > 0) or not np.all(np.isfinite(x)):
            i, j = np.unravel_index(int(np.nanargmax(np.where(np.isfinite(x), over, np.inf))), x.shape)
            raise OutOfBox(f"optimizer {self.name!r} asked candidate {i} outside the box: parameter {j} = "
                           f"{x[i, j]!r} not in [{box.low[j]!r}, {box.up[j]!r}]")
        x = box.clip(x)  # round-off only
        self._pending = x
        return x.copy()

    def tell(self, feedback: Feedback) -> None:
        """Receive the outcome of the last batch asked."""
        if self._pending is None:
            raise RuntimeError("tell called without a pending ask")
        if feedback.candidates.shape != self._pending.shape or not np.array_equal(feedback.candidates, self._pending):
            raise ValueError("tell must receive the candidates of the last ask, in order")
        self._pending = None
        loss = np.asarray(feedback.loss, dtype=float)
        if not np.all(np.isfinite(loss)):
            raise ValueError("losses told to an optimizer must be finite (see LossPolicy)")
        self._tell(feedback)

    def objectives_changed(self) -> None:  # noqa: B027 - optional hook, empty by design
        """The losses told from now on are not comparable with those told before (an objective
        schedule moved to another stage: another objective, or the trolley withdrawn). An optimizer
        that keeps losses across batches (an incumbent, a baseline, personal bests) forgets them
        here and keeps its search distribution; one that reads each batch alone needs nothing."""

    def converged(self) -> list[str]:
        """The names of the optimizer's own termination criteria that hold now; none by default (an
        optimizer without such criteria). The loop never asks, since a run's budget is its only stop;
        :func:`devlearn.minimize` with ``tol`` stops on them."""
        return []

    def next_batch_size(self) -> int | None:
        """How many candidates the next ``ask(box)`` returns (None: unknown), so that a caller with a
        budget can ask exactly what is left instead."""
        return None

    def largest_batch(self) -> tuple[int, str | None] | None:
        """The largest batch an ``ask(box)`` returns during a run, and the option that sets it (None:
        unknown). A run checks that such a batch fits in memory before it writes anything
        (:func:`devlearn.memory.check_batches`). The default, :meth:`next_batch_size` under the option
        ``batch_size`` when there is one, is right for an optimizer whose batches are all alike."""
        n = self.next_batch_size()
        return None if n is None else (n, "batch_size" if hasattr(self.options, "batch_size") else None)

    def unpicklable_reason(self, exc: BaseException) -> str:
        """Why this optimizer did not pickle (``exc``, what pickling raised), in a few words for a
        run's refusal (:func:`devlearn.run.check_checkpointable`); a wrapper of a library may name
        what the library chose."""
        return f"{type(exc).__name__}: {exc}"

    def exploration_variances(self) -> np.ndarray | None:
        """(dim,) the variance of the search distribution along each parameter (its covariance's
        diagonal, step size included), or None: an optimizer without a Gaussian search distribution,
        or before its first ask."""
        return None

    def search_mean(self) -> np.ndarray | None:
        """(dim,) the mean of the search distribution in parameter space, or None (as
        :meth:`exploration_variances`): where a linearised diagnostic takes its derivatives."""
        return None

    def recommendation(self) -> np.ndarray | None:
        """(dim,) the point this optimizer itself would return as its result, or None when it has
        none of its own (a hill-climber's, a random search's result is the loop's best). A
        distribution's mean (CMA-ES, PI-BB, PGPE) or a library's ``recommend()`` (nevergrad): a
        point never evaluated as such, so re-scoring it (``devlearn reevaluate``) reads the
        search's centre instead of its luckiest rollout. Inside the box of the last ask."""
        return None

    def exploration_per_joint(self, layout: Any, reference: Box | None = None) -> np.ndarray | None:
        """(J,) each joint's share of the exploration (:mod:`devlearn.optimizers.exploration`):
        ``layout`` maps parameters to joints; widths from ``reference`` (default: the layout's whole
        motor space). None when :meth:`exploration_variances` is None."""
        from .exploration import exploration_shares

        var = self.exploration_variances()
        if var is None:
            return None
        if reference is None:
            j = layout.joints
            reference = layout.box(j.low, j.high)
        return exploration_shares(var, layout.joint_of_parameter(), reference.width, layout.n_joints)

    def start_point(self, box: Box) -> np.ndarray:
        """Where a search with a start point begins in ``box``: option ``x0`` if set, else
        ``box.neutral`` (see the module docstring). An ``x0`` outside the box beyond round-off is an
        error, round-off is clipped: :meth:`Box.check_inside`, the rule ``devlearn.minimize`` applies
        to its own ``x0``."""
        x0 = getattr(self.options, "x0", None)
        if x0 is None:
            return np.array(box.neutral, dtype=float)
        x = np.asarray(x0, dtype=float).reshape(-1)
        if x.size == 1:
            x = np.full(self.dim, float(x[0]))
        if x.size != self.dim:
            raise ConfigError(f"optimizer {self.name!r} option 'x0'", f"has {x.size} values, needs {self.dim}")
        return box.check_inside(x, [f"x0[{i}]" for i in range(self.dim)], f"optimizer {self.name!r} option 'x0'")

    @abstractmethod
    def _ask(self, box: Box) -> np.ndarray:
        """The next batch; implementations may take ``n: int | None = None`` (see :meth:`ask`)."""

    @abstractmethod
    def _tell(self, feedback: Feedback) -> None: ...
