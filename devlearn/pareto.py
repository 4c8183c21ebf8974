"""Pareto helpers for reports: which points are non-dominated, and the hypervolume they cover.

Every objective is minimised (devlearn's losses: lower is better). A point *dominates* another when
it is no worse in every objective and better in at least one; equal points do not dominate each
other, so duplicates of a front point are all kept. Objective values must be finite: NaN or inf
raises ``ValueError`` (NaN compares false both ways, so it has no place in a dominance order).
"""

from __future__ import annotations

from typing import Any

import numpy as np


def _as_points(F: Any) -> np.ndarray:
    f = np.asarray(F, dtype=float)
    if f.ndim == 1:
        f = f[:, None]
    if f.ndim != 2:
        raise ValueError(f"objective values must be (n, m), got shape {f.shape}")
    if not np.all(np.isfinite(f)):
        raise ValueError("objective values must be finite")
    return f


def nondominated(F: Any) -> np.ndarray:
    """Mask (n,) of the rows of ``F`` (n, m) that no other row dominates (minimisation).

    Duplicates of a non-dominated row are all kept (module docstring); a 1-D ``F`` is one
    objective, so every row at its minimum is kept. pymoo's ``find_non_dominated`` (moocore's
    ``is_nondominated`` keeping weakly dominated duplicates): O(n log n) for two objectives and no
    (n, n, m) comparison arrays, which reach gigabytes at ~25,000 points.
    """
    f = _as_points(F)
    mask = np.zeros(len(f), dtype=bool)
    if len(f):
        from pymoo.util.nds.non_dominated_sorting import find_non_dominated

        mask[find_non_dominated(f)] = True
    return mask


def hypervolume(F: Any, reference: Any) -> float:
    """The hypervolume dominated by the rows of ``F`` (n, m) and bounded by ``reference`` (m,).

    pymoo's exact indicator (``pymoo.indicators.hv.HV``). A point that does not strictly dominate
    the reference (some objective >= the reference's) contributes 0 -- it bounds no volume -- so the
    indicator never rewards points worse than the reference.
    """
    f = _as_points(F)
    ref = np.asarray(reference, dtype=float).reshape(-1)
    if len(f) and ref.size != f.shape[1]:
        raise ValueError(f"reference has {ref.size} objectives, the points {f.shape[1]}")
    if not np.all(np.isfinite(ref)):
        raise ValueError("the reference point must be finite")
    inside = f[np.all(f < ref, axis=1)] if len(f) else f
    if len(inside) == 0:
        return 0.0
    from pymoo.indicators.hv import HV

    return float(HV(ref_point=ref)(inside[nondominated(inside)]))
