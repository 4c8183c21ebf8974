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
:func:`devlearn.options.build_options`) and implement :meth:`_ask` and :meth:`_tell`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..box import Box
from ..evaluation import Status
from ..options import build_options


@dataclass(frozen=True)
class NoOptions:
    """This component takes no options."""


@dataclass(frozen=True, eq=False)
class Feedback:
    """What the loop tells an optimizer about the batch it asked for."""

    candidates: np.ndarray  # (n, dim), as returned by ask
    fitness: np.ndarray  # (n,) distance travelled (m); NaN when diverged or error
    status: tuple[Status, ...]
    loss: np.ndarray  # (n,) finite, lower is better, from the loop's LossPolicy

    @property
    def feasible(self) -> np.ndarray:
        """Mask of the candidates whose rollout ran to the end (status ``ok``)."""
        return np.array([s is Status.OK for s in self.status], dtype=bool)

    def __len__(self) -> int:
        return len(self.status)


class Optimizer(ABC):
    """Base class of every devlearn optimizer (see the module docstring for the contract)."""

    Options: ClassVar[type] = NoOptions
    name: ClassVar[str] = "optimizer"

    def __init__(self, dim: int, rng: np.random.Generator, options: Any = None):
        if not isinstance(rng, np.random.Generator):
            raise TypeError("an optimizer is seeded only by the numpy Generator the loop gives it")
        self.dim = int(dim)
        self.rng = rng
        self.options = build_options(self.Options, options, owner=f"optimizer {self.name!r}")
        self._pending: np.ndarray | None = None
        self.n_asks = 0

    def ask(self, box: Box) -> np.ndarray:
        """Return the next batch of candidates, shape (n, dim), every one inside ``box``."""
        if box.dim != self.dim:
            raise ValueError(f"box has {box.dim} dimensions, optimizer {self.dim}")
        if self._pending is not None:
            raise RuntimeError("ask called twice without tell")
        x = np.asarray(self._ask(box), dtype=float)
        if x.ndim != 2 or x.shape[1] != self.dim or x.shape[0] < 1:
            raise RuntimeError(f"{self.name} returned a batch of shape {x.shape}")
        # Guard against floating-point round-off only; optimizers must already respect the box.
        x = box.clip(x)
        self._pending = x
        self.n_asks += 1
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

    @abstractmethod
    def _ask(self, box: Box) -> np.ndarray: ...

    @abstractmethod
    def _tell(self, feedback: Feedback) -> None: ...
