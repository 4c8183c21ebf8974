"""Figures a researcher can paste into a paper: PNGs at least 1,200 px wide with an SVG beside each,
lines that coincide still told apart, no empty ECDF panel, and no "95 % CI" from fewer than 5 seeds."""

import struct

import matplotlib.colors as mcolors
import matplotlib.image as mimage
import numpy as np
import pandas as pd
import pytest

from devlearn.campaign import parse_campaign, run_campaign
from devlearn.report import figures, make_report
from devlearn.report.analysis import Series
from devlearn.report.stats import bootstrap_median_ci, median_band

FIGURES = ("best_vs_iteration", "best_vs_rollouts", "fall_rate", "psi", "released_joints", "ecdf_targets")


def _grid(optimizers, cases, seeds):
    return {"grid": {"oracle": "synthetic", "cases": cases, "seeds": seeds, "iterations": 2,
                     "optimizers": [{"name": o, "options": {"batch_size": 3, **({"initial_samples": 4}
                                                                               if o == "hill-climber" else {})}}
                                    for o in optimizers]}}


@pytest.fixture(scope="module")
def campaigns(tmp_path_factory):
    root = tmp_path_factory.mktemp("figs")
    run_campaign(parse_campaign(_grid(["hill-climber", "random-search"], ["case1", "case2"], 2)), root / "two")
    run_campaign(parse_campaign(_grid(["hill-climber"], ["case1", "case2", "case3", "case4", "none"], 1)),
                 root / "five_cases")
    run_campaign(parse_campaign(_grid(["hill-climber"], ["case3"], 5)), root / "five_seeds")
    return root


@pytest.fixture
def drawn(monkeypatch):
    """Every figure a report draws, by file name, as matplotlib drew it."""
    out = {}
    real = figures._write_figure

    def keep(fig, path):
        out[path.stem] = fig
        real(fig, path)

    monkeypatch.setattr(figures, "_write_figure", keep)
    return out


def _png_size(path):
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR"
    return struct.unpack(">II", head[16:24])


def _panels(fig):
    return [ax for ax in fig.axes if ax.get_visible()]


def test_every_figure_is_at_least_1200_px_wide_with_an_svg_beside_it(campaigns, tmp_path, drawn):
    res = make_report(campaigns / "two", tmp_path / "r", formats=("md",), n_resamples=200)
    for name in FIGURES:
        png, svg = res.path / "figures" / f"{name}.png", res.path / "figures" / f"{name}.svg"
        width, height = _png_size(png)
        assert width >= 1200 and height >= 600, (name, width, height)
        fig = drawn[name]
        assert fig.get_figwidth() * max(figures.DPI, 1200 / fig.get_figwidth()) >= 1200
        text = svg.read_text()
        assert text.startswith("<?xml") and "<svg" in text and "<path" in text
        assert f"figures/{name}.svg" in res.files and f"figures/{name}.png" in res.files
    one = make_report(campaigns / "five_seeds", tmp_path / "one", formats=("md",), n_resamples=200)
    assert _png_size(one.path / "figures" / "best_vs_iteration.png")[0] >= 1200  # a lone panel too


def test_lines_of_a_panel_differ_in_dash_marker_and_width(campaigns, tmp_path, drawn):
    make_report(campaigns / "five_cases", tmp_path / "r", formats=("md",), n_resamples=200)
    for name in ("released_joints", "best_vs_iteration", "psi"):
        (ax,) = _panels(drawn[name])
        lines = [ln for ln in ax.get_lines() if not ln.get_label().startswith("_")]
        assert len(lines) == 5
        markers = [ln.get_marker() for ln in lines]
        assert len(set(markers)) == 5 and all(m not in ("None", "", None) for m in markers)
        widths = [round(ln.get_linewidth(), 3) for ln in lines]
        assert len(set(widths)) == 5  # each line lying on another leaves an edge
        assert len({str(ln._unscaled_dash_pattern) for ln in lines}) == 5  # five different dash patterns
        assert widths == sorted(widths, reverse=True)  # the earlier line wider, underneath
        assert all(ln.get_zorder() < nxt.get_zorder() for ln, nxt in zip(lines, lines[1:]))


def test_three_lines_that_coincide_all_show_their_colour(tmp_path):
    x = np.arange(40.0)
    y = np.full(40, 17.0)
    series = [Series("p", line, x, y, y, y, 3, "range") for line in ("case2", "case3", "none")]
    path = figures.panel_figure(series, tmp_path / "same.png", panels=["p"], lines=["case2", "case3", "none"],
                                xlabel="iteration", ylabel="released joints", title="t", step=True, band=False)
    img = mimage.imread(path)[..., :3]
    shown = {line: int((np.abs(img - np.array(mcolors.to_rgb(figures.CASE_COLORS[line]))).max(axis=2) < 0.06).sum())
             for line in ("case2", "case3", "none")}
    # each colour shows about as much as the line drawn last (with one width and no markers, the two
    # lines underneath kept under a fifth of its pixels: legend samples and dash gaps only)
    assert min(shown.values()) >= 0.3 * max(shown.values()), shown


def test_an_ecdf_panel_with_no_hit_says_so_instead_of_empty_axes(campaigns, tmp_path, drawn):
    res = make_report(campaigns / "two", tmp_path / "r", formats=("md",), targets=(50.0,), n_resamples=200)
    panels = _panels(drawn["ecdf_targets"])
    assert len(panels) == 2  # one per case, none left blank
    for ax in panels:
        assert not ax.get_lines() and ax.get_legend() is None
        assert [t.get_text() for t in ax.texts] == ["no run reached any target"]
    md = (res.path / "report.md").read_text()
    assert "a panel where none does says so" in md

    hit = Series("a", "x", np.array([1.0, 5.0, 9.0]), np.array([0.0, 0.5, 0.5]), *[np.full(3, np.nan)] * 2, 2)
    miss = Series("a", "y", hit.x, np.zeros(3), *[np.full(3, np.nan)] * 2, 2)
    none = Series("b", "x", hit.x, np.zeros(3), *[np.full(3, np.nan)] * 2, 2)
    kept = {}
    real = figures._write_figure
    figures._write_figure = lambda fig, path: (kept.setdefault("fig", fig), real(fig, path))
    try:
        figures.panel_figure([hit, miss, none], tmp_path / "e.png", panels=["a", "b"], lines=["x", "y"],
                             xlabel="rollouts", ylabel="fraction", title="t", step=True, logx=True, band=False,
                             reached=True)
    finally:
        figures._write_figure = real
    a, b = _panels(kept["fig"])
    assert [t.get_text() for t in a.get_legend().get_texts()] == ["x (n=2)", "y (n=2, reached none)"]
    assert len(a.get_lines()) == 2 and not a.texts
    assert not b.get_lines() and [t.get_text() for t in b.texts] == ["no run reached any target"]


def test_fewer_than_five_seeds_give_a_range_never_a_ci(campaigns, tmp_path, drawn):
    res = make_report(campaigns / "two", tmp_path / "r", formats=("md",), n_resamples=200)
    for name in ("best_vs_iteration", "fall_rate", "psi", "released_joints"):
        labels = [t.get_text() for ax in _panels(drawn[name]) for t in ax.get_legend().get_texts()]
        assert labels and all(label.endswith("(n=2, band: range)") for label in labels), labels
        assert set(pd.read_csv(res.path / "figures" / f"{name}.csv")["band"]) == {"range"}
    md = (res.path / "report.md").read_text()
    assert "95 % CI" not in md.replace("with 5 runs or more, the 95 % percentile-bootstrap CI", "")
    assert "band: min-max range over seeds (fewer than 5 seeds are too few for a confidence interval)" in md
    assert "final best (m), median [min, max]" in md
    summary = pd.read_csv(res.path / "tables" / "summary.csv")
    assert set(summary["best_band"]) == {"range"}
    runs = pd.read_csv(res.path / "tables" / "runs.csv")
    for _, row in summary.iterrows():
        best = runs[(runs["case"] == row["case"]) & (runs["optimizer"] == row["algorithm"])]["best_fitness"]
        assert (row["best_low"], row["best_high"]) == (best.min(), best.max())


def test_five_seeds_or_more_give_a_bootstrap_ci_and_say_so(campaigns, tmp_path, drawn):
    res = make_report(campaigns / "five_seeds", tmp_path / "r", formats=("md",), n_resamples=200)
    labels = [t.get_text() for t in _panels(drawn["best_vs_iteration"])[0].get_legend().get_texts()]
    assert labels == ["case3 (n=5, band: 95 % CI)"]
    md = (res.path / "report.md").read_text()
    assert "band: 95 % percentile-bootstrap CI of the median (5 seeds or more)" in md
    assert "final best (m), median [95 % CI]" in md and "min-max range over seeds" not in md


def test_median_band_is_a_range_under_five_runs_and_the_bootstrap_from_five():
    data = np.random.default_rng(4).normal(size=(4, 3))
    rng = np.random.default_rng(0)
    med, lo, hi, kind = median_band(data, rng)
    assert kind == "range" and (lo == data.min(axis=0)).all() and (hi == data.max(axis=0)).all()
    assert rng.random() == np.random.default_rng(0).random()  # no draw for a range: later bands unchanged
    data5 = np.vstack([data, data[:1] + 0.3])
    *got, kind = median_band(data5, np.random.default_rng(1), n_resamples=300)
    want = bootstrap_median_ci(data5, np.random.default_rng(1), n_resamples=300)
    assert kind == "95 % CI" and all((a == b).all() for a, b in zip(got, want))
    _, lo1, hi1, kind1 = median_band(data[:1], rng)
    assert kind1 == "" and np.isnan(lo1).all() and np.isnan(hi1).all()
    _, lo_inf, _, _ = median_band(np.array([[-np.inf], [0.2], [0.4]]), rng)
    assert lo_inf[0] == -np.inf  # a run that never stood is the bottom of the range


def test_count_axes_tick_whole_numbers(campaigns, tmp_path, drawn):
    """Iterations and rollouts are counts: a 2-iteration campaign's axes tick 0, 1, 2, never 0.5."""
    make_report(campaigns / "two", tmp_path / "r", formats=("md",), n_resamples=200)
    for name in ("best_vs_iteration", "fall_rate", "psi", "released_joints", "best_vs_rollouts"):
        for ax in _panels(drawn[name]):
            lo, hi = ax.get_xlim()
            ticks = [t for t in ax.get_xticks() if lo <= t <= hi]
            assert len(ticks) >= 2 and all(float(t).is_integer() for t in ticks), (name, ticks)


def test_a_line_whose_median_run_never_stood_says_so_in_the_legend(tmp_path):
    # every rollout of the median run failed: its best is -inf and nothing can be drawn, so the
    # legend says why the line is missing instead of naming a line that is not there
    x = np.array([0.0, 1.0, 2.0])
    stood = Series("p", "case1", x, np.array([0.1, 0.2, 0.3]), *[np.full(3, np.nan)] * 2, 3)
    fell = Series("p", "case2", x, np.full(3, -np.inf), *[np.full(3, np.nan)] * 2, 3)
    kept = {}
    real = figures._write_figure
    figures._write_figure = lambda fig, path: (kept.setdefault("fig", fig), real(fig, path))
    try:
        figures.panel_figure([stood, fell], tmp_path / "b.png", panels=["p"], lines=["case1", "case2"],
                             xlabel="iteration", ylabel="best (m)", title="t", band=False)
    finally:
        figures._write_figure = real
    (ax,) = _panels(kept["fig"])
    assert [t.get_text() for t in ax.get_legend().get_texts()] == [
        "case1 (n=3)", "case2 (n=3, no line: the median run has no value, every rollout of it failed)"]
