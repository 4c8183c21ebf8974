"""A run's outcome in plain words: what a person should read after ``devlearn run``.

The JSON summary on stdout is for programs. These few lines on stderr are for the person who
typed the command: the best, named and in its unit as the oracle reads it (:mod:`devlearn.score`:
a walk's distance, an arm's reach cost), beside what the neutral posture scores (and what
a robot's helpers say of it: the trolley, how much of it is its lead), the final psi and the joints
it released, the failures by name, and one sentence saying whether the run learned anything. A
run that stays at the neutral posture's score must say so: a number alone (``0.0148``) does not
tell a newcomer that nothing was learned.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .evaluation import is_failure
from .maturation import MotorSpace
from .oracles.base import Oracle
from .score import ScoreReading, format_value

OUTCOME_PREFIX = "devlearn: outcome: "  # how ``devlearn run`` prefixes these lines on stderr
PROGRESS_SCALES = 0.05  # a run "learned" when its best beats the neutral posture by this many fitness scales

_OTHER_ENDS = {"diverged": "diverged", "error": "failed (the oracle raised or returned NaN)"}


def neutral_score(oracle: Oracle) -> float:
    """The fitness of the neutral posture (every joint at its neutral angle, no motion): the score
    a run must beat to have learned anything. NaN when the oracle cannot score it."""
    x = oracle.layout.neutral()[None, :]
    try:
        ev = oracle.evaluate(x, [np.random.SeedSequence(0)])[0]
    except Exception:  # noqa: BLE001 - a user's function may raise anything; the summary then says so
        return math.nan
    return float(ev.fitness) if ev.ok else math.nan


def released_groups(motor_space: MotorSpace, psi: float) -> tuple[int, int, list[str], float, float]:
    """(groups with any range open at ``psi``, all groups, names of the frozen joints, and the
    smallest and largest fraction of a joint's range open among the released joints)."""
    table = motor_space.layout.joints
    frac = motor_space.fractions(psi)
    groups = np.asarray(table.groups)
    opened = {int(g) for g, f in zip(groups, frac) if f > 0}
    frozen = [n for n, f in zip(table.names, frac) if f <= 0]
    open_frac = frac[frac > 0]
    lo, hi = (float(open_frac.min()), float(open_frac.max())) if open_frac.size else (0.0, 0.0)
    return len(opened), table.n_groups, frozen, lo, hi


def describe(summary: dict, oracle: Oracle, motor_space: MotorSpace, *, neutral: float | None = None,
             best_metrics: Mapping[str, Any] | None = None) -> list[str]:
    """The lines to print after a run (see the module docstring). ``neutral`` is the neutral
    posture's score when already known (else it is evaluated: one rollout). ``best_metrics``, the
    metrics of the best's record, add each attachment's lines about it beside the best (the
    trolley's: how much of the distance is its lead)."""
    reading = oracle.reading
    best = summary.get("best_fitness")
    best = math.nan if best is None else float(best)
    ref = neutral_score(oracle) if neutral is None else neutral
    psi = float(summary.get("psi_final", math.nan))
    n_open, n_groups, frozen, lo, hi = released_groups(motor_space, psi) if math.isfinite(psi) else (0, 0, [], 0, 0)
    counts: dict[str, int] = summary.get("status_counts", {})
    total = sum(counts.values())
    lines = [f"best {reading.text(best)}; the neutral posture scores {reading.amount(reading.value(ref))}"]
    if best_metrics:
        from .registry import attachments

        for entry in attachments.entries():
            lines += entry.obj.outcome_lines(best_metrics)
    frozen_text = "every joint released" if not frozen else (
        f"{len(frozen)} of {len(motor_space.layout.joints)} joints still frozen")
    share = f"{lo:.0%}" if round(lo, 2) == round(hi, 2) else f"{lo:.0%}-{hi:.0%}"
    opened = f" at {share} of their ranges" if n_open else ""
    lines.append(f"psi ended at {psi:.2f}: {n_open} of {n_groups} release groups open{opened}, {frozen_text}")
    failed = [f"{n:,} {w}" for w, n in counts.items() if is_failure(w)]  # the task's words: "fell"
    failed += [f"{counts[s]:,} {_OTHER_ENDS[s]}" for s in _OTHER_ENDS if counts.get(s)]
    lines.append(f"of {total:,} evaluations: " + (", ".join(failed) if failed else "none failed"))
    lines.append(verdict(best, ref, oracle.fitness_scale, reading, n_open, n_groups, frozen, summary.get("best_note", "")))
    return lines


def verdict(best: float, ref: float, scale: float, reading: ScoreReading, n_open: int, n_groups: int,
            frozen: Sequence[str], best_note: str = "") -> str:
    """One plain sentence: did the run learn, and if not, the likeliest reason the record shows.
    ``best`` and ``ref`` are fitnesses (higher is better); ``reading`` says them as the oracle's
    quantity, so a cost's sentence says it went lower."""
    if not math.isfinite(best):
        return f"nothing to show: {best_note or 'no evaluation succeeded'}"
    margin = PROGRESS_SCALES * scale
    if math.isfinite(ref) and best - ref <= margin:
        why = (f"the clock opened only {n_open} of {n_groups} release groups" if frozen
               else "although every joint was released")
        return (f"no progress beyond the neutral posture (less than {reading.amount(margin)} better): {why}")
    if not math.isfinite(ref):
        return f"the best {reading.text(best)}; the neutral posture could not be scored to compare it with"
    if reading.value(ref) > 0:
        times = reading.value(best) / reading.value(ref)
        return f"learned: the best {reading.name} is {times:.{1 if times >= 1 else 2}f} times the neutral posture's"
    return (f"learned: the best {reading.name} is {reading.amount(best - ref)} {reading.better} than the neutral "
            "posture's")


__all__ = ["OUTCOME_PREFIX", "PROGRESS_SCALES", "describe", "format_value", "neutral_score", "released_groups", "verdict"]
