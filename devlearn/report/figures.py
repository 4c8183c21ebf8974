"""Figures of a report (matplotlib, Agg backend): panels of median curves with 95 % bootstrap bands.

Every figure is drawn from a long table of *series* (panel, line, x, median, low, high, n) that is
saved beside the PNG as CSV, so the numbers behind each figure can be checked and re-plotted.
"""

from __future__ import annotations

import io
import math
import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # no display: reports are written by scripts and CI
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from ..storage import atomic_write_bytes  # noqa: E402
from .analysis import Series  # noqa: E402

STYLES = ("-", "--", "-.", ":")
CASE_COLORS = {"case1": "tab:blue", "case2": "tab:red", "case3": "tab:green", "case4": "tab:orange", "none": "tab:gray"}


def colors_for(lines: list[str]) -> dict[str, str]:
    cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    if all(line in CASE_COLORS for line in lines):
        return {line: CASE_COLORS[line] for line in lines}
    return {line: cycle[i % len(cycle)] for i, line in enumerate(lines)}


def panel_figure(
    series: list[Series], path: Path, *, panels: list[str], lines: list[str], xlabel: str, ylabel: str,
    title: str, logx: bool = False, step: bool = False, ylim: tuple[float, float] | None = None,
    scale: float = 1.0, legend_title: str = "", band: bool = True,
) -> Path:
    """Write one PNG of ``len(panels)`` panels (at most 3 per row) and the CSV of its series."""
    path = Path(path)
    n = max(1, len(panels))
    ncols = min(3, n)
    nrows = math.ceil(n / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.2 * ncols, 3.2 * nrows), squeeze=False, sharey=True)
    colors = colors_for(lines)
    styles = {line: STYLES[i % len(STYLES)] for i, line in enumerate(lines)}  # overlapping lines stay visible
    finite = np.concatenate([v[np.isfinite(v)] * scale for s in series for v in (s.median, s.low, s.high)] + [np.zeros(1)])
    floor = finite.min() - 0.05 * (finite.max() - finite.min() or 1.0)  # where a band reaching -inf is cut
    for k, panel in enumerate(panels):
        ax = axes[k // ncols][k % ncols]
        for line in lines:
            for s in series:
                if s.panel != panel or s.line != line:
                    continue
                kw = {"where": "post"} if step else {}
                draw = ax.step if step else ax.plot
                med, low, high = (np.where(np.isfinite(v), v * scale, np.nan) for v in (s.median, s.low, s.high))
                draw(s.x, med, color=colors[line], ls=styles[line], lw=1.6, label=f"{line} (n={s.n})", **kw)
                if band and s.n >= 2:
                    # a bound at -inf (runs that never stood) is drawn at the bottom of the axes
                    bottom = np.where(np.isneginf(s.low), floor, low)
                    ax.fill_between(s.x, bottom, high, where=np.isfinite(high), color=colors[line], alpha=0.2, lw=0,
                                    step="post" if step else None)
        ax.set_title(panel, fontsize=10)
        ax.set_xlabel(xlabel)
        if k % ncols == 0:
            ax.set_ylabel(ylabel)
        if logx:
            ax.set_xscale("log")
        if ylim is not None:
            ax.set_ylim(*ylim)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, title=legend_title or None, title_fontsize=7, loc="best")
    for k in range(n, nrows * ncols):
        axes[k // ncols][k % ncols].set_visible(False)
    fig.suptitle("\n".join(textwrap.wrap(title, 48 * ncols)), fontsize=11)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, dpi=160, format="png")  # a 4.2 x 3.2 in panel is 670 x 510 px: readable on a results page
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())
    frame = pd.concat([s.frame() for s in series], ignore_index=True) if series else pd.DataFrame(
        columns=["panel", "line", "x", "median", "low", "high", "n"])
    write_csv(frame, path.with_suffix(".csv"))
    return path


def write_csv(df: pd.DataFrame, path: Path) -> None:
    """A CSV written atomically, floats at full precision (repr round trip)."""
    atomic_write_bytes(path, df.to_csv(index=False, float_format=None).encode())


__all__ = ["CASE_COLORS", "Series", "colors_for", "panel_figure", "write_csv"]
