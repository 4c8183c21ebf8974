"""The report's "exploration per joint against updates": each joint's share of the search
distribution's variance, as the runs recorded it (``iterations.exploration_share``,
:class:`~devlearn.optimizers.exploration.JointExploration`), one panel per optimizer x case.

Rules:

* a joint's line is the median over seeds, per iteration, of its share (seeds pair by iteration,
  since every run of a cell updates at the same iterations);
* joints are coloured in joint-table order, proximal (the first release group) to distal, along one
  sequential colour map (viridis), so an order of freeing reads as an order of colours;
* only cells whose runs recorded exploration are drawn: an optimizer without a Gaussian search
  distribution (the hill-climber) reports none, and a report says which it left out.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.ticker import MaxNLocator

from .data import CampaignData
from .document import Document, Figure, Heading, Paragraph
from .figures import figure_files, plt, write_csv, write_figure

COLUMN = "exploration_share"
COLORMAP = "viridis"


def has_exploration(iterations: pd.DataFrame) -> bool:
    """Whether any iteration of the campaign recorded its exploration per joint."""
    return COLUMN in iterations.columns and bool(iterations[COLUMN].map(_is_list).any())


def _is_list(v: object) -> bool:
    return isinstance(v, (list, tuple, np.ndarray)) and len(v) > 0


def exploration_medians(iterations: pd.DataFrame, column: str = COLUMN) -> pd.DataFrame:
    """A long table (algorithm, case, iteration, joint (1-based), median, n) of each joint's
    median over runs, from the iterations that recorded ``column``."""
    rows = iterations[iterations[column].map(_is_list)] if column in iterations.columns else iterations.iloc[:0]
    out: list[dict] = []
    for (alg, case, it), g in rows.groupby(["algorithm", "case", "iteration"], sort=False):
        m = np.vstack([np.asarray(v, dtype=float) for v in g[column]])
        with np.errstate(all="ignore"):
            med = np.nanmedian(m, axis=0) if np.isfinite(m).any() else np.full(m.shape[1], np.nan)
        out.extend({"algorithm": alg, "case": case, "iteration": int(it), "joint": j + 1, "median": float(med[j]),
                    "n": int(len(g))} for j in range(m.shape[1]))
    return pd.DataFrame(out, columns=["algorithm", "case", "iteration", "joint", "median", "n"])


def exploration_figure(table: pd.DataFrame, path: Path, algorithms: list[str], cases: list[str]) -> Path:
    """One row of panels per optimizer, one column per case; a line per joint (module docstring).
    The PNG, its SVG and the CSV of ``table`` go beside ``path``."""
    path = Path(path)
    n_joints = int(table["joint"].max()) if len(table) else 1
    cmap = plt.get_cmap(COLORMAP)
    colours = [cmap(k / max(1, n_joints - 1)) for k in range(n_joints)]
    fig, axes = plt.subplots(len(algorithms), len(cases), figsize=(2.9 * len(cases) + 1.4, 2.4 * len(algorithms) + 0.6),
                             squeeze=False, sharex=True, sharey=True)
    for r, alg in enumerate(algorithms):
        for c, case in enumerate(cases):
            ax = axes[r][c]
            cell = table[(table["algorithm"] == alg) & (table["case"] == case)]
            for j in range(1, n_joints + 1):
                line = cell[cell["joint"] == j].sort_values("iteration")
                ax.plot(line["iteration"], line["median"], color=colours[j - 1], lw=1.3)
            if r == 0:
                ax.set_title(case, fontsize=10)
            if c == 0:
                ax.set_ylabel(f"{alg}\nshare of exploration", fontsize=9)
            if r == len(algorithms) - 1:
                ax.set_xlabel("update (iteration)")
            ax.xaxis.set_major_locator(MaxNLocator(integer=True))  # no update 0.5
            ax.grid(True, alpha=0.3)
    names = [f"joint {j}" for j in range(1, n_joints + 1)]  # joint-table order: the records carry no names
    sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(0.5, n_joints + 0.5))
    bar = fig.colorbar(sm, ax=axes, ticks=range(1, n_joints + 1), fraction=0.025, pad=0.02)
    bar.ax.set_yticklabels(names[:n_joints], fontsize=7)
    bar.ax.invert_yaxis()  # proximal at the top
    bar.set_label("joint, proximal (top) to distal", fontsize=8)
    fig.suptitle("Exploration per joint against updates: median share over seeds", fontsize=11)
    write_figure(fig, path)
    write_csv(table, path.with_suffix(".csv"))
    return path


def section(doc: Document, data: CampaignData, figdir: Path) -> dict[str, Path]:
    """The section and its figure, when the campaign's iterations hold exploration draws; else nothing."""
    if not has_exploration(data.iterations):
        return {}
    table = exploration_medians(data.iterations)
    algs = [a for a in data.algorithms if (table["algorithm"] == a).any()]
    path = exploration_figure(table, figdir / "exploration_per_joint.png", algs, data.cases)
    left = [a for a in data.algorithms if a not in algs]
    doc.add(Heading("Exploration per joint"),
            Figure("figures/exploration_per_joint.png",
                   "Each joint's share of the search distribution's width-normalised variance after each update "
                   "(it sums to 1 over the joints), median over seeds; one line per joint in joint-table order, "
                   "proximal (dark) to distal (light). A frozen joint's share is 0."))
    if left:
        doc.add(Paragraph("No exploration recorded (no Gaussian search distribution): "
                          + ", ".join(f"`{a}`" for a in left) + "."))
    return figure_files(path)


__all__ = ["COLUMN", "exploration_figure", "exploration_medians", "has_exploration", "section"]
