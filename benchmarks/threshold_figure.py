"""The threshold curves as a figure: distance against the fraction of the range opened, per box.

Reads CSVs written by ``benchmarks/threshold.py`` (any number; each row a box at a fraction f on
a variant) and draws one panel per ``--panel TITLE=FILE,FILE...``: per (variant, box), pycma's
best (solid) and the best of the random gaits (dotted) against f (``FILE@BOX``: that box of the
file only), in cm beyond that variant's
standing drift, with the threshold line at 1.9 cm (5 % of the CoM height: the rule
``threshold.md`` reads the threshold by). A line stops where every random gait fell.

    python benchmarks/threshold_figure.py --out benchmarks/results/threshold/curves \\
        --panel "release groups alone (shipped model)=benchmarks/results/threshold/base_group1.csv,..." \\
        --panel "the trunk pair on each variant=benchmarks/results/threshold/variants/servo-soft.csv,..."
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

if __package__ in (None, ""):  # run as a file (python benchmarks/X.py): the checkout on the path, as python -m gives
    sys.path[0] = str(Path(__file__).resolve().parents[1])

THRESHOLD_CM = 1.9  # 5 % of the standing CoM height (0.381 m), beyond the drift


def curves(files: list[Path], boxes: list[str | None] | None = None) -> pd.DataFrame:
    """The rows of ``files`` (of box ``boxes[i]`` only in file i, where given), with the distance
    beyond each variant's standing drift."""
    frames = []
    for f, box in zip(files, boxes or [None] * len(files)):
        try:
            df = pd.read_csv(f)
        except FileNotFoundError:
            raise SystemExit(f"threshold_figure.py: {f}: not found") from None
        missing = {"variant", "standing_cm", "box", "fraction", "max_cm", "cma_best_cm"} - set(df.columns)
        if missing:
            raise SystemExit(f"threshold_figure.py: {f}: not a threshold.py CSV (no {', '.join(sorted(missing))})")
        if box is not None:
            if box not in set(df["box"]):
                raise SystemExit(f"threshold_figure.py: {f}: no box {box!r} (it has {', '.join(sorted(set(df['box'])))})")
            df = df[df["box"] == box]
        frames.append(df)
    out = pd.concat(frames, ignore_index=True)
    out["cma_beyond"] = out["cma_best_cm"] - out["standing_cm"]
    out["max_beyond"] = out["max_cm"] - out["standing_cm"]
    return out


def draw(panels: list[tuple[str, pd.DataFrame]], path: Path) -> None:
    fig, axes = plt.subplots(1, len(panels), figsize=(7.5 * len(panels), 5.5), squeeze=False)
    for ax, (title, df) in zip(axes[0], panels):
        colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
        for k, ((variant, box), g) in enumerate(df.groupby(["variant", "box"], sort=False)):
            g = g.sort_values("fraction")
            label = box if df["variant"].nunique() == 1 else f"{variant} ({box})"
            c = colours[k % len(colours)]
            ax.plot(g["fraction"], g["cma_beyond"], "-o", color=c, ms=3, lw=1.6, label=label)
            ax.plot(g["fraction"], g["max_beyond"], ":", color=c, lw=1.0)
        ax.axhline(THRESHOLD_CM, color="k", lw=0.8, ls="--")
        ax.axhline(0.0, color="k", lw=0.5)
        ax.set_xlabel("fraction of the range opened")
        ax.set_ylabel("distance beyond the standing drift (cm)")
        ax.set_title(title, fontsize=11)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper left")
    fig.text(0.01, 0.005, "solid: pycma's best (120 rollouts); dotted: best of 30 random gaits; dashed: the "
             "threshold rule (1.9 cm beyond the drift)", fontsize=8)
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    fig.savefig(path.with_suffix(".png"), dpi=120)
    fig.savefig(path.with_suffix(".svg"), metadata={"Date": None})
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--panel", action="append", required=True, metavar="TITLE=FILE[@BOX],...",
                    help="a panel's title and CSVs; FILE@BOX keeps one box of the file (e.g. @group:1-2)")
    ap.add_argument("--out", type=Path, required=True, help="figure path without suffix (.png and .svg written)")
    args = ap.parse_args()
    panels = []
    for item in args.panel:
        title, sep, files = item.partition("=")
        if not sep or not files:
            raise SystemExit(f"threshold_figure.py: --panel {item!r}: expected TITLE=FILE,FILE...")
        specs = [f.partition("@") for f in files.split(",")]
        panels.append((title, curves([Path(f) for f, _, _ in specs], [b or None for _, _, b in specs])))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    draw(panels, args.out)
    print(f"threshold_figure.py: {args.out.with_suffix('.png')}")


if __name__ == "__main__":
    main()
