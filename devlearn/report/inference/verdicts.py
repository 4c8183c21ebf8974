"""Verdicts in words, and declared families of tests with Holm's correction."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from ..stats import MIN_CI_RUNS, a12, a12_magnitude, holm
from .effect import _boot_a12, _check_margin, _percentile, _tost_from_boot
from .power import min_detectable_a12
from .ranks import _sample, mann_whitney

HIGHER, LOWER = "higher is better", "lower is better"


def _higher_is_better(direction: str) -> bool:
    d = direction.strip().lower()
    if d in (HIGHER, "higher", "max", "maximize"):
        return True
    if d in (LOWER, "lower", "min", "minimize"):
        return False
    raise ValueError(f"direction is {HIGHER!r} or {LOWER!r}, got {direction!r}")


def _fmt_p(p: float) -> str:
    return "< 0.0001" if p < 1e-4 else f"{p:.2g}"


def _fmt_a12(a12_value: float, ci: tuple[float, float]) -> str:
    low, high = ci
    band = "" if math.isnan(low) or math.isnan(high) else f" [{low:.2f}, {high:.2f}]"
    return f"A12 {a12_value:.2f}{band}"


def _margin_text(margin: float) -> str:
    return f"A12 [{0.5 - margin:.2f}, {0.5 + margin:.2f}]"


def _power_text(mde: float, power: float) -> str:
    pct = f"{100 * power:.0f} %"
    if math.isnan(mde):
        return f"no A12 reaches {pct} power at this n and family size"
    hi, lo = math.ceil(mde * 100 - 1e-9) / 100, math.floor((1 - mde) * 100 + 1e-9) / 100  # never flatter
    return f"{pct} power only from A12 >= {hi:.2f} or <= {lo:.2f}"


def verdict(
    p_adj: float, alpha: float, a12_value: float, ci: tuple[float, float], mde: float, margin: float | None = None,
    tost: float | None = None, *, labels: tuple[str, str] = ("A", "B"), direction: str | None = None,
    power: float = 0.8, p_label: str = "Holm p",
) -> str:
    """One test in words.

    Rule: ``p_adj`` < ``alpha``: "A > B" (A's values larger, A12 > 0.5) or "A < B", with "A better" when a
    ``direction`` is given, the adjusted p and A12 with its interval; equivalence when a ``margin`` is
    declared and its (adjusted) TOST p ``tost`` < ``alpha``: "equivalent within A12 [0.36, 0.64]" (a
    significant difference inside the margin says both); otherwise "not detected" with the power line,
    the smallest A12 (``mde``, from :func:`min_detectable_a12`) the test finds with ``power``. NaN
    ``p_adj``: "no test". Why: a non-significant test is never "no difference"; it is a difference
    this campaign could not see, and the reader needs how large one it could.
    """
    a, b = labels
    if math.isnan(p_adj):
        return "no test (fewer than 2 runs in a group)"
    effect = _fmt_a12(a12_value, ci)
    tost_p = math.nan if tost is None else float(tost)
    equivalent = margin is not None and tost_p < alpha
    if p_adj < alpha:
        text = f"{a} {'>' if a12_value > 0.5 else '<'} {b}"
        if direction is not None:
            better = a if (a12_value > 0.5) == _higher_is_better(direction) else b
            text += f": {better} better"
        text += f" ({p_label} {_fmt_p(p_adj)}, {effect})"
        if margin is not None and equivalent:
            text += f"; inside the declared margin: equivalent within {_margin_text(margin)} (TOST p {_fmt_p(tost_p)})"
        return text
    if margin is not None and equivalent:
        return f"equivalent within {_margin_text(margin)} (TOST p {_fmt_p(tost_p)}, {effect})"
    text = f"not detected ({p_label} {_fmt_p(p_adj)}, {effect}; {_power_text(mde, power)})"
    if margin is not None:
        shown = "" if math.isnan(tost_p) else f" (TOST p {_fmt_p(tost_p)})"
        text += f"; equivalence within {_margin_text(margin)} not shown{shown}"
    return text


# --- declared families -----------------------------------------------------------------------------------

@dataclass(frozen=True)
class Comparison:
    """One declared test: ``a`` against ``b`` on ``metric`` within ``family`` (Holm's family), with the
    direction that is better and an optional A12 equivalence ``margin``."""

    family: str
    metric: str
    a: str
    b: str
    sample_a: Sequence[float] | np.ndarray
    sample_b: Sequence[float] | np.ndarray
    direction: str = HIGHER
    margin: float | None = None


DECLARED_COLUMNS = [
    "family", "metric", "A", "B", "direction", "n_A", "n_B", "median_A", "median_B", "U", "p", "method",
    "family_size", "p_holm", "significant", "better", "a12", "a12_low", "a12_high", "effect", "margin",
    "tost_p", "tost_p_holm", "equivalent", "mde_a12", "verdict",
]


def _comparison(row: Comparison | Mapping[str, Any] | Sequence[Any]) -> Comparison:
    if isinstance(row, Comparison):
        return row
    if isinstance(row, Mapping):
        return Comparison(**row)
    return Comparison(*row)


def declared_tests(
    rows: Sequence[Comparison | Mapping[str, Any] | Sequence[Any]], *, rng: np.random.Generator, alpha: float = 0.05,
    power: float = 0.8, confidence: float = 0.95, n_resamples: int = 9999, n_sim: int = 4000,
) -> pd.DataFrame:
    """Run declared comparisons, one row per test, with Holm's correction within each family.

    ``rows``: :class:`Comparison` objects, mappings with its field names, or sequences in its field order
    (family, metric, A, B, sample A, sample B, direction, optional margin). Per test: :func:`mann_whitney`
    (no test, NaN, when a group has fewer than 2 runs; NaN values raise), Holm over the tests of its
    family, A12 with its :func:`a12_ci` interval (``confidence``), TOST (:func:`tost_a12`, the same
    resamples) when a margin is declared, Holm over the family's TOST p-values, the min detectable A12
    (:func:`min_detectable_a12` at the test's n and its family's size) and the :func:`verdict`.

    Columns (:data:`DECLARED_COLUMNS`): family, metric, A, B, direction; n_A, n_B, median_A, median_B;
    U (of A), p (two-sided), method; family_size (tests with a p in the family), p_holm, significant
    (p_holm < alpha), better (the better label when significant, else ""); a12 (P(A > B) + ties / 2 in
    raw values, whatever the direction), a12_low, a12_high, effect (Vargha-Delaney magnitude); margin
    (NaN without), tost_p, tost_p_holm, equivalent (tost_p_holm < alpha); mde_a12 (NaN: none reachable);
    verdict.
    """
    comps = [_comparison(r) for r in rows]
    recs: list[dict[str, Any]] = []
    boots: list[np.ndarray | None] = []
    for c in comps:
        higher = _higher_is_better(c.direction)
        x = _sample(c.sample_a, f"{c.family}/{c.metric} {c.a}")
        y = _sample(c.sample_b, f"{c.family}/{c.metric} {c.b}")
        u, p, method = (mann_whitney(x, y, rng=rng) if min(len(x), len(y)) >= 2 else (math.nan, math.nan, ""))
        boots.append(_boot_a12(x, y, rng, n_resamples) if min(len(x), len(y)) >= MIN_CI_RUNS else None)
        margin = math.nan if c.margin is None else float(c.margin)
        if not math.isnan(margin):
            _check_margin(margin)
        recs.append({"family": c.family, "metric": c.metric, "A": c.a, "B": c.b, "direction": HIGHER if higher else LOWER,
                     "n_A": len(x), "n_B": len(y), "median_A": float(np.median(x)) if len(x) else math.nan,
                     "median_B": float(np.median(y)) if len(y) else math.nan, "U": float(u), "p": float(p),
                     "method": method, "a12": a12(x, y), "margin": margin})
    if not recs:
        return pd.DataFrame(columns=DECLARED_COLUMNS)
    df = pd.DataFrame(recs)
    df["family_size"] = df.groupby("family", sort=False)["p"].transform(lambda s: int(s.notna().sum())).astype(int)
    df["p_holm"] = np.nan
    df["tost_p"] = np.nan
    df["tost_p_holm"] = np.nan
    for i, boot in enumerate(boots):
        low, high = _percentile(boot, confidence) if boot is not None else (math.nan, math.nan)
        df.loc[i, ["a12_low", "a12_high"]] = [low, high]
        if not math.isnan(df.loc[i, "margin"]):
            df.loc[i, "tost_p"] = _tost_from_boot(boot, float(df.loc[i, "margin"]), alpha).p
    for _, idx in df.groupby("family", sort=False).groups.items():
        df.loc[idx, "p_holm"] = holm(df.loc[idx, "p"].to_numpy(dtype=float))
        has = [i for i in idx if not math.isnan(df.loc[i, "tost_p"])]
        if has:
            df.loc[has, "tost_p_holm"] = holm(df.loc[has, "tost_p"].to_numpy(dtype=float))
    df["significant"] = df["p_holm"] < alpha
    df["equivalent"] = df["tost_p_holm"] < alpha
    mdes: dict[tuple[int, int, int], float] = {}
    better, mde_col, verdicts = [], [], []
    for r in df.itertuples(index=False):
        key = (int(r.n_A), int(r.n_B), max(1, int(r.family_size)))
        if math.isnan(r.p):
            mde = math.nan
        else:
            if key not in mdes:
                mdes[key] = min_detectable_a12(*key[:2], family_size=key[2], alpha=alpha, power=power, rng=rng,
                                               n_sim=n_sim)
            mde = mdes[key]
        mde_col.append(mde)
        higher = r.direction == HIGHER
        better.append((r.A if (r.a12 > 0.5) == higher else r.B) if r.significant else "")
        row_margin = None if math.isnan(r.margin) else float(r.margin)
        verdicts.append(verdict(float(r.p_holm), alpha, float(r.a12), (float(r.a12_low), float(r.a12_high)), mde,
                                row_margin, None if row_margin is None else float(r.tost_p_holm), labels=(str(r.A), str(r.B)),
                                direction=str(r.direction), power=power,
                                p_label="Holm p" if r.family_size > 1 else "p"))
    df["better"] = better
    df["effect"] = [a12_magnitude(v) for v in df["a12"]]
    df["mde_a12"] = mde_col
    df["verdict"] = verdicts
    return df[DECLARED_COLUMNS].reset_index(drop=True)
