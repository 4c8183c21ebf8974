"""Whether a regenerated run reproduces a study's kept copy of it, allowing for columns added since.

Records are deterministic, so a kept run rerun by the same devlearn gives its kept files byte for
byte. But tables gain columns as devlearn grows (the trolley's tow measures; an iteration figure
renamed), and a copy kept before holds fewer: its bytes cannot be met again, though every value it
holds can. So a regenerated file reproduces its kept record when:

* its bytes are the kept bytes (its seal's SHA-256); or
* the kept file is at hand (a kept table set aside under ``kept/``): read in today's column names
  (:func:`devlearn.rundir.upgrade_iterations`), both hold the same rows, and every column that
  both hold has the kept values, exactly (NaN equal to NaN); or
* only the kept checksum is (a per-rollout table the copy dropped): the regenerated table without
  the columns added since (:data:`ADDED_COLUMNS`) has the kept checksum.

A column the regenerated table lacks is a difference: the kept copy would hold a value the rerun
cannot show.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..rundir import sha256_file, upgrade_iterations

# the per-rollout metric columns records gained after studies were kept (attachments/trolley/hooks.py)
ADDED_COLUMNS: tuple[str, ...] = ("metric.trolley_travel", "metric.beyond_lead", "metric.hand_pull")


def same_without_added(path: Path, digest: str, added: Sequence[str] = ADDED_COLUMNS) -> bool:
    """True when table ``path`` written again without the ``added`` columns it holds has SHA-256
    ``digest`` (devlearn writes tables deterministically, :func:`devlearn.results.parquet_bytes`)."""
    import pandas as pd

    from ..results import parquet_bytes

    df = pd.read_parquet(path)
    old = df.drop(columns=[c for c in added if c in df.columns])
    return len(old.columns) < len(df.columns) and hashlib.sha256(parquet_bytes(old)).hexdigest() == digest


def shared_column_difference(regenerated: Path, kept: Path) -> str | None:
    """Why table ``regenerated`` does not reproduce table ``kept`` (in today's names) on the columns
    both hold (None: it does): a column the regenerated one lacks, another number of rows, or the
    first column whose values differ."""
    import pandas as pd

    new, old = pd.read_parquet(regenerated), upgrade_iterations(pd.read_parquet(kept))
    if lost := [c for c in old.columns if c not in new.columns]:
        return f"lacks the kept column{'s' if len(lost) > 1 else ''} {', '.join(lost[:3])}"
    if len(new) != len(old):
        return f"holds {len(new)} rows, the kept copy {len(old)}"
    for c in old.columns:
        a, b = old[c].reset_index(drop=True), new[c].reset_index(drop=True)
        if not b.equals(a):
            return f"differs in column {c}{_by_how_much(a, b)}"
    return None


def _by_how_much(kept: Any, regenerated: Any) -> str:
    """`` (by up to X, relative Y)`` for numeric columns: a difference in the last bits, grown
    through a run, reads apart from another run."""
    import numpy as np
    import pandas as pd

    if not (pd.api.types.is_numeric_dtype(kept) and pd.api.types.is_numeric_dtype(regenerated)):
        return ""
    a, b = kept.to_numpy(float), regenerated.to_numpy(float)
    both = np.isfinite(a) & np.isfinite(b)
    if not both.any() or (np.isfinite(a) != np.isfinite(b)).any():
        return ""
    gap = np.abs(a - b)[both]
    scale = np.maximum(np.abs(a[both]), np.finfo(float).tiny)
    return f" (by up to {gap.max():.2g}, relative {float((gap / scale).max()):.2g})"


def regenerated_difference(path: Path, seal: dict[str, Any], kept: Path | None,
                           added: Sequence[str] = ADDED_COLUMNS) -> str | None:
    """Why regenerated file ``path`` does not reproduce its kept record (None: it does), by the
    rules of this module. ``seal`` is the kept record's ``{"sha256", "size"?}``; ``kept`` the kept
    file itself, when the copy kept it."""
    if not path.is_file():
        return "missing"
    size = seal.get("size")
    if (size is None or path.stat().st_size == size) and sha256_file(path) == seal["sha256"]:
        return None
    if kept is not None and kept.is_file():
        return shared_column_difference(path, kept)
    if same_without_added(path, seal["sha256"], added):
        return None
    return "differs from its kept checksum, also without the columns added since"


__all__ = ["ADDED_COLUMNS", "regenerated_difference", "same_without_added", "shared_column_difference"]
