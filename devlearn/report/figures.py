"""Figures of a report (matplotlib, Agg backend): panels of median curves with their bands.

Every figure is drawn from a long table of *series* (panel, line, x, median, low, high, n, band)
that is saved beside the PNG as CSV, so the numbers behind each figure can be checked and re-plotted.

Rules, so that a figure can go into a paper as it is:

* each figure is a PNG at least ``MIN_WIDTH_PX`` = 1,200 px wide (``DPI`` = 200, more for a narrow
  figure) and, beside it, the same figure as SVG (vector; dense scatter points rasterized inside it);
* lines that coincide stay distinguishable: the k-th line of a panel has its own colour, dash
  pattern and hollow marker shape (markers staggered along x), and earlier lines are drawn wider,
  underneath later ones, so a line lying exactly on another shows as a coloured edge around it
  (``released_joints``: case2, case3 and none all at 17 joints);
* a band is what :func:`.stats.median_band` made it: a 95 % bootstrap CI of the median from 5 runs,
  the min-max range below; the legend says which for every line (``case1 (n=3, band: range)``);
* a panel with nothing to draw says so in the panel instead of showing empty axes (the runtime
  ECDF: "no run reached any target").
"""

from __future__ import annotations

import io
import math
import textwrap
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # no display: reports are written by scripts and CI
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

from ..storage import atomic_write_bytes  # noqa: E402
from .analysis import Series  # noqa: E402
from .stats import CI, MIN_CI_RUNS, RANGE  # noqa: E402

# a PNG is at least 1200 x 600 px and at 120 dpi at least: readable on a page and a screen, and some
# 60 to 100 KB a figure, so that a study's page with its report stays within its 5 MB
MIN_WIDTH_PX, MIN_HEIGHT_PX, DPI = 1200, 600, 120
LINESTYLES: tuple = ("-", "--", "-.", ":", (0, (5, 1, 1, 1, 1, 1)), (0, (8, 2)), (0, (1, 2, 4, 2)), (0, (3, 1, 1, 1)))
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")
CASE_COLORS = {"case1": "tab:blue", "case2": "tab:red", "case3": "tab:green", "case4": "tab:orange", "none": "tab:gray"}
NO_DATA = "no runs"


def colors_for(lines: list[str]) -> dict[str, str]:
    cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    if all(line in CASE_COLORS for line in lines):
        return {line: CASE_COLORS[line] for line in lines}
    return {line: cycle[i % len(cycle)] for i, line in enumerate(lines)}


def line_styles(lines: Sequence[str]) -> dict[str, dict]:
    """Each line's dash pattern, hollow marker and width (see the module docstring): the first line is
    the widest (2.8 pt) and each later one narrower, down to 1.2 pt, drawn on top of the earlier ones."""
    n = len(lines)
    out = {}
    for k, line in enumerate(lines):
        lw = 1.2 + 1.6 * (n - 1 - k) / (n - 1) if n > 1 else 1.8
        out[line] = {"ls": LINESTYLES[k % len(LINESTYLES)], "marker": MARKERS[k % len(MARKERS)], "lw": lw,
                     "ms": 3.5 + 0.9 * lw, "mfc": "none", "mew": 1.0, "zorder": 2 + k}
    return out


def _markevery(k: int, n_lines: int, n_points: int, every_point: bool) -> int | tuple[int, int]:
    """About 8 markers per line, line k's shifted by k / n_lines of the spacing so lines that coincide
    show their markers side by side; every point when asked (isolated values between gaps must show)."""
    if every_point or n_points <= 8:
        return 1
    step = max(1, n_points // 8)
    return (k * step) // max(1, n_lines), step


def band_note(series: Sequence[Series]) -> str:
    """The caption's statement of what the bands are, from the series drawn (:func:`.stats.median_band`)."""
    kinds = {s.band for s in series if s.band}
    if kinds == {CI}:
        return f"band: 95 % percentile-bootstrap CI of the median ({MIN_CI_RUNS} seeds or more)"
    if kinds == {RANGE}:
        return (f"band: min-max range over seeds (fewer than {MIN_CI_RUNS} seeds are too few for a confidence "
                "interval)")
    if kinds:
        return (f"band: 95 % percentile-bootstrap CI of the median where a line has {MIN_CI_RUNS} seeds or more, "
                "the min-max range where it has fewer (the legend says which)")
    return "no band (one seed)"


def _legend_label(line: str, s: Series, reached: bool) -> str:
    extra = [f"n={s.n}"]
    if s.band:
        extra.append(f"band: {s.band}")
    if reached and not np.any(np.nan_to_num(s.median) > 0):
        extra.append("reached none")
    elif not reached and len(s.median) and not np.isfinite(s.median).any():
        extra.append("no line: the median run has no value, every rollout of it failed")  # -inf: nothing stood
    return f"{line} ({', '.join(extra)})"


def _figure(nrows: int, ncols: int, **kw) -> tuple[Figure, np.ndarray]:
    """Panels of 4.2 x 3.2 in; a lone panel 6.4 x 4.4 in, so its legend leaves room for the lines."""
    size = (6.4, 4.4) if nrows == ncols == 1 else (4.2 * ncols, 3.2 * nrows)
    return plt.subplots(nrows, ncols, figsize=size, squeeze=False, **kw)


def _note(ax, text: str) -> None:
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", fontsize=10, color="0.35",
            wrap=True)


def panel_figure(
    series: list[Series], path: Path, *, panels: list[str], lines: list[str], xlabel: str, ylabel: str,
    title: str, logx: bool = False, step: bool = False, ylim: tuple[float, float] | None = None,
    scale: float = 1.0, legend_title: str = "", band: bool = True, every_point: bool = False,
    reached: bool = False,
) -> Path:
    """Write one PNG and SVG of ``len(panels)`` panels (at most 3 per row) and the CSV of its series.

    ``every_point``: a marker on every point (a value isolated between gaps still shows). ``reached``:
    the series are fractions reached (the runtime ECDF): a line that never leaves 0 is labelled
    "reached none", and a panel where no line does is drawn as the note "no run reached any target"."""
    path = Path(path)
    n = max(1, len(panels))
    ncols = min(3, n)
    nrows = math.ceil(n / ncols)
    fig, axes = _figure(nrows, ncols, sharey=True)
    colors = colors_for(lines)
    styles = line_styles(lines)
    finite = np.concatenate([v[np.isfinite(v)] * scale for s in series for v in (s.median, s.low, s.high)] + [np.zeros(1)])
    floor = finite.min() - 0.05 * (finite.max() - finite.min() or 1.0)  # where a band reaching -inf is cut
    for k, panel in enumerate(panels):
        ax = axes[k // ncols][k % ncols]
        here = [(line, s) for line in lines for s in series if s.panel == panel and s.line == line]
        nothing = not here or (reached and not any(np.any(np.nan_to_num(s.median) > 0) for _, s in here))
        if nothing:
            _note(ax, "no run reached any target" if here else NO_DATA)
        for line, s in ([] if nothing else here):
            kw: dict[str, object] = {"where": "post"} if step else {}
            draw = ax.step if step else ax.plot
            med, low, high = (np.where(np.isfinite(v), v * scale, np.nan) for v in (s.median, s.low, s.high))
            k_line = lines.index(line)
            draw(s.x, med, color=colors[line], **styles[line], label=_legend_label(line, s, reached),
                 markevery=_markevery(k_line, len(lines), len(s.x), every_point), **kw)
            if band and s.band and s.n >= 2:
                # a bound at -inf (runs that never stood) is drawn at the bottom of the axes
                bottom = np.where(np.isneginf(s.low), floor, low)
                ax.fill_between(s.x, bottom, high, where=np.isfinite(high), color=colors[line], alpha=0.15, lw=0,
                                step="post" if step else None, zorder=1)
        ax.set_title(panel, fontsize=10)
        ax.set_xlabel(xlabel)
        if k % ncols == 0:
            ax.set_ylabel(ylabel)
        if logx and not nothing:
            ax.set_xscale("log")
        elif not logx:  # x counts iterations or rollouts: integer ticks only (no iteration 0.5)
            ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        if ylim is not None:
            ax.set_ylim(*ylim)
        ax.grid(True, alpha=0.3)
        if not nothing:
            ax.legend(fontsize=7, title=legend_title or None, title_fontsize=7, loc="best")
    for k in range(n, nrows * ncols):
        axes[k // ncols][k % ncols].set_visible(False)
    _save(fig, path, title, ncols)
    frame = pd.concat([s.frame() for s in series], ignore_index=True) if series else pd.DataFrame(
        columns=["panel", "line", "x", "median", "low", "high", "n", "band"])
    write_csv(frame, path.with_suffix(".csv"))
    return path


def figure_files(path: Path) -> dict[str, Path]:
    """The files a figure function writes for ``figures/<name>.png``: the PNG, its SVG and its CSV,
    keyed by their path relative to the report."""
    path = Path(path)
    return {f"figures/{path.stem}{ext}": path.with_suffix(ext) for ext in (".png", ".svg", ".csv")}


def _write_figure(fig: Figure, path: Path) -> None:
    """The PNG (at least ``MIN_WIDTH_PX`` x ``MIN_HEIGHT_PX``, at ``DPI`` or the least that reaches
    them) and, beside it, the SVG of a finished figure; then close it. The SVG carries no date, so the
    same numbers give the same file."""
    dpi = max(DPI, math.ceil(MIN_WIDTH_PX / fig.get_figwidth()), math.ceil(MIN_HEIGHT_PX / fig.get_figheight()))
    for ext, kw in ((".png", {"dpi": dpi}), (".svg", {"metadata": {"Date": None}})):
        buf = io.BytesIO()
        fig.savefig(buf, format=ext[1:], **kw)
        data = buf.getvalue()
        atomic_write_bytes(path.with_suffix(ext), palette_png(data) if ext == ".png" else data)
    plt.close(fig)


def write_figure(fig: Figure, path: Path) -> None:
    """A finished figure written as every report figure is (:func:`_write_figure`): for a section
    that draws its own axes."""
    _write_figure(fig, path)


def palette_png(data: bytes) -> bytes:
    """PNG bytes again, with a palette of at most 256 colours (Pillow's octree, no dithering). A plot's
    few colours and their antialiasing fit one, and so do a rendered scene's, at a third of the bytes
    and no visible change: what keeps a study's figures within its 5 MB."""
    from PIL import Image

    im: Image.Image = Image.open(io.BytesIO(data))
    if im.mode == "RGBA" and im.getchannel("A").getextrema()[0] == 255:  # opaque: the alpha channel says nothing
        im = im.convert("RGB")
    elif im.mode not in ("RGB", "RGBA"):
        im = im.convert("RGBA")
    out = io.BytesIO()
    im.quantize(256, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE).save(out, format="PNG", optimize=True)
    return out.getvalue()


def write_csv(df: pd.DataFrame, path: Path) -> None:
    """A CSV written atomically, floats at full precision (repr round trip)."""
    atomic_write_bytes(path, df.to_csv(index=False, float_format=None).encode())


def _save(fig: Figure, path: Path, title: str, ncols: int) -> None:
    fig.suptitle("\n".join(textwrap.wrap(title, 48 * ncols)), fontsize=11)
    fig.tight_layout()
    _write_figure(fig, path)


def _axes(n: int):
    ncols = min(3, max(1, n))
    nrows = math.ceil(max(1, n) / ncols)
    fig, axes = _figure(nrows, ncols)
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
        ax.scatter(p[xn], p[yn], s=5, color="0.75", lw=0, label="rollouts that stood", zorder=1,
                   rasterized=True)  # thousands of points: a bitmap inside the SVG, the fronts stay vectors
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
                 title: str, ylabel: str = "distance (m)") -> Path:
    """Per (line, case) panel: each seed's furthest rollout that stood per iteration (dots) and the
    run's best within its stage (line), a dashed vertical line before the first iteration of each new
    stage, labelled with the stage's name. ``its`` needs the columns group, case, seed, iteration,
    batch_max_fitness and best_fitness; the rows drawn go to the CSV beside it."""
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
                ax.plot(part["iteration"], part["best_fitness"], color=color, lw=1.4,
                        label=f"seed {seed}" if j == 0 else None)
            ax.plot(g["iteration"], g["batch_max_fitness"], color=color, ls="none", marker=".", ms=4, alpha=0.6)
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
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        if seeds:
            ax.legend(fontsize=7, loc="best")
    _save(fig, path, title, ncols)
    write_csv(its, path.with_suffix(".csv"))
    return path


__all__ = ["CASE_COLORS", "DPI", "MIN_WIDTH_PX", "Series", "band_note", "colors_for", "figure_files", "line_styles",
           "panel_figure", "pareto_figure", "stage_figure", "write_csv"]
