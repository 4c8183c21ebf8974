"""The report of a benchmark script: lines printed as they come, and the same lines saved to a file
under the command that made them, so a committed result says how to rerun it."""

from __future__ import annotations

import sys
from pathlib import Path


class Report:
    def __init__(self, script: str):
        self.script = script
        self.lines: list[str] = []

    def say(self, line: str = "") -> None:
        print(line, flush=True)
        self.lines.append(line)

    def save(self, out: str | None) -> None:
        """Write the lines to ``out`` (nothing when None), headed by the command line."""
        if out:
            command = f"$ python benchmarks/{self.script} {' '.join(sys.argv[1:])}".rstrip()
            Path(out).write_text("\n".join([command, "", *self.lines]) + "\n")


def print_and_save_table(table, out=None) -> None:
    """Print a pandas table on stdout (3 significant digits) and, given ``out``, write it as CSV
    (6 significant digits, the folder made if needed): what a results page quotes and keeps."""
    import pandas as pd

    with pd.option_context("display.width", 220, "display.max_columns", 30):
        print(table.to_string(index=False, float_format=lambda v: f"{v:.3g}"))
    if out is not None:
        out = Path(out)
        out.parent.mkdir(parents=True, exist_ok=True)
        table.to_csv(out, index=False, float_format="%.6g")
