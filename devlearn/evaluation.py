"""The record an oracle returns for one candidate, and the statuses it can have."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any


class Status(StrEnum):
    """How a rollout ended.

    ``ok``        ran to the end of the simulated time;
    ``fell``      ended early by a fall (fitness = displacement at the fall);
    ``diverged``  the simulation blew up: fitness is NaN, never a number that looks valid;
    ``error``     the oracle raised for this candidate (message in ``metrics['error']``).
    """

    OK = "ok"
    FELL = "fell"
    DIVERGED = "diverged"
    ERROR = "error"


@dataclass(frozen=True)
class Evaluation:
    """One candidate's outcome: fitness (distance travelled, m), status, simulated time, metrics."""

    fitness: float
    status: Status
    sim_time: float
    metrics: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "status", Status(self.status))
        fitness = float(self.fitness)
        if self.status in (Status.DIVERGED, Status.ERROR):
            fitness = math.nan  # a diverged or failed rollout never reports a number
        elif not math.isfinite(fitness):
            raise ValueError(f"a {self.status.value} evaluation needs a finite fitness, got {self.fitness!r}")
        object.__setattr__(self, "fitness", fitness)
        object.__setattr__(self, "sim_time", float(self.sim_time))
        object.__setattr__(self, "metrics", dict(self.metrics))

    @property
    def ok(self) -> bool:
        return self.status is Status.OK

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict: NaN becomes null."""
        return {
            "fitness": None if math.isnan(self.fitness) else self.fitness,
            "status": self.status.value,
            "sim_time": self.sim_time,
            "metrics": {k: _json_value(v) for k, v in self.metrics.items()},
        }

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> "Evaluation":
        fitness = d.get("fitness")
        return cls(math.nan if fitness is None else fitness, Status(d["status"]), d["sim_time"],
                   {k: (math.nan if v is None else v) for k, v in d.get("metrics", {}).items()})


def status_counts(statuses: Iterable[Status | str]) -> tuple[tuple[str, int], ...]:
    """How many of ``statuses`` are of each status that occurs, in :class:`Status` order."""
    values = [Status(s).value for s in statuses]
    return tuple((s.value, values.count(s.value)) for s in Status if s.value in values)


def describe_counts(counts: Iterable[tuple[str, int]]) -> str:
    """``"28 fell, 2 diverged"``: the statuses that occurred, so a message names only those."""
    return ", ".join(f"{n} {s}" for s, n in counts)


def _json_value(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if hasattr(v, "item"):  # numpy scalar
        v = v.item()
        return None if isinstance(v, float) and not math.isfinite(v) else v
    return v
