"""A campaign as iohinspector reads it: ``devlearn export --format ioh``, loaded by iohinspector's
``DataManager`` and drawn by its own fixed-budget plot -- the best distance and, from the export's
extra column, psi, per case (IOHprofiler's functions), median over seeds against rollouts.

It checks by eye what ``tests/test_export.py`` checks by number: the curves are the report's Fig. 7
curves (``benchmarks/results/fig7_paper_acroban/best_vs_rollouts.png``), read through another tool.
Needs the ``export`` extra (``pip install "devlearn[export]"``).

    python benchmarks/export_figure.py benchmarks/results/fig7_paper_acroban/campaign \\
        --out docs/images/export_iohinspector_fig7.png
"""

from __future__ import annotations

import argparse
import io
import sys
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

if __package__ in (None, ""):  # run as a file (python benchmarks/X.py): the checkout on the path, as python -m gives
    sys.path[0] = str(Path(__file__).resolve().parents[1])

from devlearn.export import export_campaign  # noqa: E402
from devlearn.report.figures import palette_png  # noqa: E402
from devlearn.storage import atomic_write_bytes  # noqa: E402


def figure(campaign: Path, out: Path) -> int:
    """Draw the figure into ``out`` (a PNG); returns its size in bytes."""
    import iohinspector
    import polars as pl

    with tempfile.TemporaryDirectory() as tmp:
        export_campaign(campaign, "ioh", Path(tmp) / "ioh")
        dm = iohinspector.DataManager()
        dm.add_folder(str(Path(tmp) / "ioh"))
        data = dm.load(monotonic=False, include_meta_data=True)
    first = int(data.filter(data["evaluations"] > 1)["evaluations"].min())  # the first batch's end: a best exists
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.6))
    for ax, column, label in ((axes[0], "raw_y", "best distance so far (m)"), (axes[1], "psi", "psi (extra column)")):
        iohinspector.plot_single_function_fixed_budget(
            data, fval_var=column, free_vars=["function_name"], eval_min=first, maximization=True, measures=["median"],
            ax=ax, plot_args={"xscale": "log", "yscale": "linear", "xlabel": "rollouts", "ylabel": label,
                              "title": f"iohinspector: {label.split(' (')[0]}, median of 3 seeds"})
    finals = data.sort("evaluations").group_by(["function_name", "data_id"]).agg(pl.col("raw_y").last())
    stood = {f: float(g["raw_y"].median()) > float("-inf") for (f,), g in finals.group_by(["function_name"])}
    for ax in axes:
        handles, labels = ax.get_legend_handles_labels()
        keep = []
        for h, lab in zip(handles, labels):
            name = lab.strip("(),' ")
            if name in stood:  # a median run none of whose rollouts stood has no distance to draw (-inf)
                gone = ax is axes[0] and not stood[name]
                keep.append((h, name.rsplit("-", 1)[1] + (": none stood (median run)" if gone else "")))
        ax.legend([h for h, _ in keep], [lab for _, lab in keep], title="function", fontsize=8)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    data_png = palette_png(buf.getvalue())
    atomic_write_bytes(out, data_png)
    return len(data_png)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("campaign", type=Path, help="a campaign directory (a kept one exports too)")
    ap.add_argument("--out", type=Path, required=True, help="the PNG to write")
    args = ap.parse_args()
    print(f"{args.out}: {figure(args.campaign, args.out)} bytes")


if __name__ == "__main__":
    main()
