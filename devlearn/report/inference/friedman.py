"""Friedman's test over cells, with Nemenyi's critical difference and its diagram."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import pandas as pd
from scipy import stats

from .verdicts import _fmt_p


@dataclass(frozen=True)
class FriedmanResult:
    """Friedman's omnibus test over blocks x treatments and its pairwise post-hoc p-values.

    ``mean_ranks``: per treatment, its mean rank within blocks, 1 = best (midranks for ties), sorted best
    first; ``pairwise_p``: treatments x treatments post-hoc p-values (1 on the diagonal); ``cd``: Nemenyi's
    critical difference of mean ranks at ``alpha`` (None with Conover's test, which has no single one);
    ``dropped``: blocks left out for holding NaN."""

    statistic: float
    p: float
    mean_ranks: pd.Series
    pairwise_p: pd.DataFrame
    cd: float | None
    n_blocks: int
    alpha: float
    posthoc: str
    dropped: int


def friedman_cd(
    table: pd.DataFrame, *, alpha: float = 0.05, higher_is_better: bool = True,
    posthoc: Literal["nemenyi", "conover"] = "nemenyi",
) -> FriedmanResult:
    """Friedman's test across cells and the post-hoc comparisons a critical-difference diagram draws.

    ``table``: rows = blocks (e.g. (case, seed)), columns = treatments (e.g. optimizers), values = one
    metric, higher better unless ``higher_is_better=False``; ``-inf``/``+inf`` rank as values; a block
    with a NaN is dropped (Friedman needs complete blocks; ``dropped`` counts them). Rule: the omnibus
    test is scipy's ``friedmanchisquare`` (tie-corrected chi-square; every block fully tied: statistic 0,
    p 1); the pairwise p-values come from scikit-posthocs: Nemenyi's test (``posthoc_nemenyi_friedman``,
    Demšar 2006, whose critical difference CD = q_alpha sqrt(k (k + 1) / (6 N)) the diagram shows) or
    Conover's (``posthoc_conover_friedman``, more powerful, Holm-adjusted). Why: one test across all
    cells first, so the pairwise tests are not a fishing trip, and a figure that shows which treatments
    the data cannot tell apart.
    """
    import scikit_posthocs as sp  # imports statsmodels (about 2 s): only when used

    if not 0 < alpha < 1:
        raise ValueError(f"alpha lies in (0, 1), got {alpha}")
    values = table.to_numpy(dtype=float)
    complete = ~np.isnan(values).any(axis=1)
    values = values[complete]
    n_blocks, k = values.shape
    if k < 3 or n_blocks < 2:
        raise ValueError(f"Friedman's test needs at least 3 treatments and 2 complete blocks, got {k} and {n_blocks}")
    oriented = -values if higher_is_better else values  # rank 1 = best
    ranks = stats.rankdata(oriented, axis=1)
    labels = [str(c) for c in table.columns]
    mean_ranks = pd.Series(ranks.mean(axis=0), index=labels, name="mean rank").sort_values(kind="stable")
    if np.all(oriented == oriented[:, :1]):
        statistic, p = 0.0, 1.0
    else:
        res = stats.friedmanchisquare(*oriented.T)
        statistic, p = float(res.statistic), float(res.pvalue)
    if posthoc == "nemenyi":
        pw = sp.posthoc_nemenyi_friedman(oriented)
        q = float(stats.studentized_range.ppf(1 - alpha, k, np.inf)) / math.sqrt(2)
        cd: float | None = q * math.sqrt(k * (k + 1) / (6 * n_blocks))
    elif posthoc == "conover":
        pw = sp.posthoc_conover_friedman(oriented, p_adjust="holm")
        cd = None
    else:
        raise ValueError(f"posthoc is 'nemenyi' or 'conover', got {posthoc!r}")
    pairwise = pd.DataFrame(np.asarray(pw, dtype=float), index=labels, columns=labels)
    return FriedmanResult(statistic, p, mean_ranks, pairwise, cd, n_blocks, alpha, posthoc, int((~complete).sum()))


def cd_diagram(result: FriedmanResult, path: str | Path, *, title: str | None = None) -> Path:
    """Write ``result`` as a critical-difference diagram (PNG, matplotlib's Agg canvas, no pyplot state):
    mean ranks on an axis with 1 = best on the left, a bar joining treatments whose post-hoc p >= alpha,
    Nemenyi's CD drawn above the axis, and the Friedman p in the title. Returns the path."""
    import io

    import scikit_posthocs as sp
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from ...storage import atomic_write_bytes

    k = len(result.mean_ranks)
    fig = Figure(figsize=(7.5, 1.6 + 0.32 * k))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    sp.critical_difference_diagram(result.mean_ranks, result.pairwise_p, alpha=result.alpha, cd=result.cd, ax=ax,
                                   label_fmt_left="{label} ({rank:.2f})", label_fmt_right="({rank:.2f}) {label}",
                                   label_props={"fontsize": 9})
    ax.set_xlim(1, k)  # the whole scale of ranks, 1 to k, as in Demšar's figures
    ax.set_xticks(range(1, k + 1))
    head = title or "Mean ranks (1 = best)"
    ax.set_title(f"{head}\nFriedman p {_fmt_p(result.p)}, {result.n_blocks} blocks; a bar joins treatments "
                 f"{result.posthoc.capitalize()} cannot tell apart (alpha {result.alpha:g})", fontsize=9, pad=22)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=150, bbox_inches="tight")
    path = Path(path)
    atomic_write_bytes(path, buf.getvalue())
    return path
