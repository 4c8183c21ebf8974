"""The oracle contract: evaluate a batch of parameter vectors, one record per candidate.

An oracle owns a :class:`~devlearn.maturation.ParameterLayout` (which joints, which parameter
ranges) and maps a batch ``(n, dim)`` plus one ``numpy.random.SeedSequence`` per candidate (derived
by the loop from (iteration, index), see :mod:`devlearn.seeding`) to ``n``
:class:`~devlearn.evaluation.Evaluation` records. Contract:

* the record of a candidate depends only on its parameters, its seed and the oracle's options --
  never on which other candidates share the batch, the batch size, the worker or the thread count;
* an oracle pickles cheaply (the loop ships it to worker processes): heavy state such as a compiled
  MuJoCo model is rebuilt lazily in each process;
* a candidate the oracle cannot evaluate comes back with status ``error`` (message in
  ``metrics['error']``); a simulation that blows up comes back ``diverged``; neither carries a number.
* :attr:`Oracle.metric_names` declares the other keys its records' metrics hold, so that an
  objective reading a metric that does not exist is refused before a run.
"""

from __future__ import annotations

import dataclasses
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import numpy as np

from ..evaluation import Evaluation
from ..maturation import ParameterLayout
from ..options import build_options, options_as_dict
from ..score import ScoreReading


class Oracle(ABC):
    """Base class of every fitness oracle (see the module docstring)."""

    Options: ClassVar[type]
    name: ClassVar[str] = "oracle"
    fitness_unit: ClassVar[str] = ""  # the fitness's unit as people read it ("m" for a distance); "" when it has none
    score_name: ClassVar[str] = "fitness"  # what the fitness measures, in words ("distance walked")
    failure: ClassVar[str] = "failed"  # the word of an evaluation its task's failure rule ended ("fell")
    default_schedule: ClassVar[str] = "gradient"  # the clock ``devlearn run`` uses when none is named
    options: Any  # an instance of options_class(); subclasses narrow the type

    def __init__(self, options: Any = None):
        cls = self.options_class()
        if dataclasses.is_dataclass(options) and not isinstance(options, cls):
            options = options_as_dict(options)  # an instance of a sibling class: rebuilt, checked again
        self.options = build_options(cls, options, owner=f"oracle {self.name!r}")

    def options_class(self) -> type:
        """The class of this oracle's options (``Options``; an oracle may pick it from its robot)."""
        return self.Options

    def with_options(self, overrides: Mapping[str, Any]) -> "Oracle":
        """This oracle with some options changed (a curriculum's stage: the trolley withdrawn);
        checked like any options, so an option the robot lacks is one clear error."""
        if not overrides:
            return self
        return type(self)({**options_as_dict(self.options), **dict(overrides)})

    @property
    @abstractmethod
    def layout(self) -> ParameterLayout:
        """The parameter layout (joints and fixed period/phase ranges) this oracle evaluates."""

    @property
    @abstractmethod
    def fitness_scale(self) -> float:
        """One characteristic unit of this oracle's fitness: rules that must not depend on the unit
        read fitness in it -- the gradient clock's progress, the default fall penalty
        (:data:`~devlearn.outcome.FALL_PENALTY_SCALES` of them). A walking oracle declares the
        robot's standing CoM height, so distances are read in body sizes."""

    @property
    def reading(self) -> ScoreReading:
        """How progress and outcome lines print this oracle's fitness (:mod:`devlearn.score`): by
        default as ``score_name`` in ``fitness_unit``; an oracle whose fitness is minus a cost
        declares the cost instead, so a line says what it measures and which way is better."""
        return ScoreReading(self.score_name, self.fitness_unit)

    @property
    def metric_names(self) -> tuple[str, ...] | None:
        """The keys of :attr:`Evaluation.metrics` this oracle's records report (``error`` aside),
        declared so that an objective naming another (a misspelled ``max:enrgy``) is refused before
        a run instead of silently reading NaN; None (the default) when they are known only from the
        records, which the loop then checks at the first batch."""
        return None

    @property
    def bytes_per_candidate(self) -> float:
        """About how many bytes this oracle's own arrays take per candidate of a batch it evaluates
        (a trajectory per candidate), added to the batch rule of :func:`devlearn.memory.check_batches`;
        0 (the default) when they are small beside the rule's own per-candidate bytes."""
        return 0.0

    def prepare(self) -> None:
        """Build, in this process, what :meth:`evaluate` builds lazily (a compiled model), so a
        worker can do it while the run is still being set up; it changes no record. The default
        has nothing to build."""
        return None

    @abstractmethod
    def evaluate(self, params: np.ndarray, seeds: Sequence[np.random.SeedSequence]) -> list[Evaluation]:
        """Evaluate ``params`` (n, dim), one seed per row; return n records in order."""
