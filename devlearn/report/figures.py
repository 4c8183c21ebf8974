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
from matplotlib.ticker import MaxNLocator  # noqa: E402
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
    scale: float = 1.0, legend_title: str = "", band: bool = True, marker: str | None = None,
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
                kw: dict[str, object] = {"where": "post"} if step else {}
                draw = ax.step if step else ax.plot
                med, low, high = (np.where(np.isfinite(v), v * scale, np.nan) for v in (s.median, s.low, s.high))
                if marker:  # an isolated value (between gaps) still shows
                    kw = {**kw, "marker": marker, "ms": 3}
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


def _save(fig, path: Path, title: str, ncols: int) -> None:
    fig.suptitle("\n".join(textwrap.wrap(title, 48 * ncols)), fontsize=11)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, dpi=160, format="png")
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())


def _axes(n: int):
    ncols = min(3, max(1, n))
    nrows = math.ceil(max(1, n) / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.2 * ncols, 3.2 * nrows), squeeze=False)
    for k in range(n, nrows * ncols):
        axes[k // ncols][k % ncols].set_visible(False)
    return fig, [axes[k // ncols][k % ncols] for k in range(n)], ncols


def _axis_label(name: str, unit: str, maximize: bool) -> str:
    return f"{name}" + (f" ({unit})" if unit else "") + (", more is better" if maximize else ", less is better")


def pareto_figure(points: pd.DataFrame, path: Path, *, panels: list[str], lines: list[str],
                  axes_of: list[tuple[str, str, bool]], title: str) -> Path:
    """Per case, the rollouts that stood (grey), each optimizer's front pooled over seeds (markers and
    line) and each seed's front (lighter); the first two objectives, ``axes_of`` = (name, unit,
    maximize). The points go to the CSV beside it."""
    path = Path(path)
    fig, axes, ncols = _axes(len(panels))
    colors = colors_for(lines)
    (xn, xu, xmax), (yn, yu, ymax) = axes_of[0], axes_of[1]
    for ax, panel in zip(axes, panels):
        p = points[points["case"] == panel]
        ax.scatter(p[xn], p[yn], s=5, color="0.75", lw=0, label="rollouts that stood", zorder=1)
        for line in lines:
            q = p[p["algorithm"] == line]
            if q.empty:
                continue
            for k, (_, s) in enumerate(q[q["seed_front"]].groupby("seed")):
                s = s.sort_values(xn)
                ax.plot(s[xn], s[yn], color=colors[line], alpha=0.3, lw=0.8, marker=".", ms=4, zorder=2,
                        label=f"{line}, per seed" if k == 0 else None)
            f = q[q["front"]].sort_values(xn)
            ax.plot(f[xn], f[yn], color=colors[line], lw=1.6, marker="o", ms=4, zorder=3,
                    label=f"{line}, pooled ({q['run_id'].nunique()} runs, {len(f)} points)")
        ax.set_title(panel, fontsize=10)
        ax.set_xlabel(_axis_label(xn, xu, xmax))
        ax.set_ylabel(_axis_label(yn, yu, ymax))
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    _save(fig, path, title, ncols)
    write_csv(points, path.with_suffix(".csv"))
    return path


def stage_figure(its: pd.DataFrame, segments: pd.DataFrame, path: Path, *, panels: list[tuple[str, str]],
                 title: str) -> Path:
    """Per (line, case) panel: each seed's best distance per iteration (dots) and best so far within its
    stage (line), a dashed vertical line before the first iteration of each new stage, labelled with
    the stage's name. ``its`` needs the columns group, case, seed, iteration, best_fitness and
    global_best_fitness; the rows drawn go to the CSV beside it."""
    path = Path(path)
    fig, axes, ncols = _axes(len(panels))
    cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, (group, case) in zip(axes, panels):
        cell = its[(its["group"] == group) & (its["case"] == case)]
        seeds = sorted(cell["seed"].unique())
        for k, seed in enumerate(seeds):
            g = cell[cell["seed"] == seed].sort_values("iteration")
            color = cycle[k % len(cycle)]
            seg = segments[(segments["group"] == group) & (segments["case"] == case) & (segments["seed"] == seed)]
            for j, (_, s) in enumerate(seg.iterrows()):  # the best so far restarts with each stage: no line across
                part = g[(g["iteration"] >= s["first_iteration"]) & (g["iteration"] <= s["last_iteration"])]
                ax.plot(part["iteration"], part["global_best_fitness"], color=color, lw=1.4,
                        label=f"seed {seed}" if j == 0 else None)
            ax.plot(g["iteration"], g["best_fitness"], color=color, ls="none", marker=".", ms=4, alpha=0.6)
            for _, s in seg.iloc[1:].iterrows():
                x = s["first_iteration"] - 0.5
                ax.axvline(x, color=color, ls="--", lw=0.9, alpha=0.8)
                ax.text(x, 0.98, f" {s['stage']}", transform=ax.get_xaxis_transform(), rotation=90, va="top",
                        ha="right", fontsize=6, color=color)
        first = segments[(segments["group"] == group) & (segments["case"] == case)]
        start = ", ".join(sorted(set(first[first["first_iteration"] == first.groupby("run_id")["first_iteration"]
                                              .transform("min")]["stage"])))
        ax.set_title(f"{group} / {case}" + (f" (starts: {start})" if start and start != "fixed" else ""), fontsize=9)
        if not cell.empty:
            ax.set_xlim(cell["iteration"].min() - 0.5, cell["iteration"].max() + 0.5)
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.set_xlabel("iteration")
        ax.set_ylabel("distance (m)")
        ax.grid(True, alpha=0.3)
        if seeds:
            ax.legend(fontsize=7, loc="best")
    _save(fig, path, title, ncols)
    write_csv(its, path.with_suffix(".csv"))
    return path


__all__ = ["CASE_COLORS", "Series", "colors_for", "panel_figure", "pareto_figure", "stage_figure", "write_csv"]
