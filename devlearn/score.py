"""How a person reads an oracle's fitness: the name and unit that progress and outcome lines print.

A fitness is maximised, so a task that minimises a cost reports minus the cost, and a line that
prints it bare (``best -6.41``) leaves the reader to guess what was measured and in which direction.
So every oracle declares a :class:`ScoreReading` (:attr:`devlearn.oracles.base.Oracle.reading`,
a MuJoCo robot's from its task): the quantity's name, its unit, and whether the fitness is minus that
quantity. The printers show the quantity under its name (``best reach cost 6.41``, ``best distance
walked 64.0 cm``) and never special-case an oracle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


def format_value(value: float, unit: str) -> str:
    """``0.0148, "m"`` -> ``"1.5 cm"``; other units as ``3 significant digits + unit``."""
    if not math.isfinite(value):
        return "none"
    if unit == "m" and abs(value) < 1.0:
        return f"{_unsigned_zero(f'{value * 100:.1f}')} cm"
    return _unsigned_zero(f"{value:.3g}") + (f" {unit}" if unit else "")


def _unsigned_zero(text: str) -> str:
    """``-0.0`` -> ``0.0``: a value that rounds to zero has no sign worth printing."""
    return text[1:] if text.startswith("-") and float(text) == 0 else text


@dataclass(frozen=True)
class ScoreReading:
    """What an oracle's fitness measures, as lines print it: ``name`` (``"distance walked"``,
    ``"reach cost"``), ``unit`` (``"m"``; ``""`` for none) and ``negated``: whether the fitness is
    minus the named quantity (a cost), so that lines print the cost itself, lower being better."""

    name: str
    unit: str = ""
    negated: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise ValueError(f"a score reading needs a name, got {self.name!r}")

    def value(self, fitness: float) -> float:
        """The named quantity of a record whose fitness is ``fitness``."""
        return -fitness if self.negated else fitness

    def amount(self, value: float) -> str:
        """A quantity of this score (a value or a margin) in its unit: ``"1.5 cm"``, ``"36"``."""
        return format_value(value, self.unit)

    def text(self, fitness: float) -> str:
        """``"distance walked 1.5 cm"``, ``"reach cost 36"``: a fitness as the named quantity."""
        return f"{self.name} {self.amount(self.value(fitness))}"

    def fixed(self, fitness: float, digits: int = 3) -> str:
        """The named quantity with a fixed number of decimals, for progress lines that redraw:
        ``"distance walked 0.100 m"``, ``"reach cost 36.001"``; ``"distance walked none"`` before any
        record ended ok (no best yet)."""
        if not math.isfinite(fitness):
            return f"{self.name} none"
        return f"{self.name} {self.value(fitness):.{digits}f}" + (f" {self.unit}" if self.unit else "")

    @property
    def better(self) -> str:
        """The direction of improvement of the named quantity: ``"higher"``, or ``"lower"`` for a cost."""
        return "lower" if self.negated else "higher"


__all__ = ["ScoreReading", "format_value"]
