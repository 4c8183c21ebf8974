"""benchmarks/threshold_figure.py reads threshold.py's CSVs relative to each variant's drift, and refuses others."""

from pathlib import Path

import pandas as pd
import pytest

import devlearn  # noqa: F401  (imported first: the checkout on the path below must not shadow the installed package)

ROOT = Path(__file__).resolve().parent.parent


def test_curves_are_read_beyond_the_drift_and_drawn(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT))  # the benchmarks are scripts of the checkout, not of the package
    from benchmarks.threshold_figure import curves, draw

    f = tmp_path / "v.csv"
    pd.DataFrame({"variant": "base", "standing_cm": 1.4, "box": "group:1-2", "fraction": [0.0, 0.5, 1.0],
                  "max_cm": [1.4, 2.0, float("nan")], "cma_best_cm": [1.4, 3.8, 9.3]}).to_csv(f, index=False)
    df = curves([f])
    assert list(df["cma_beyond"].round(2)) == [0.0, 2.4, 7.9]
    draw([("t", df)], tmp_path / "fig")
    assert (tmp_path / "fig.png").stat().st_size > 0 and (tmp_path / "fig.svg").is_file()
    bad = tmp_path / "bad.csv"
    pd.DataFrame({"a": [1]}).to_csv(bad, index=False)
    with pytest.raises(SystemExit, match="not a threshold.py CSV"):
        curves([bad])
