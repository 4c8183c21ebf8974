"""A study's copy of a finished campaign: what a results page keeps, and the checksums of the rest.

A campaign directory holds every rollout (``dataset/evaluations``, the runs' logs and
checkpoints): tens of MB a campaign, more than a study keeps (``benchmarks/study_sizes.py``). This
copies what the page's tables and figures are made from, and what a reader needs to check a
regenerated campaign against:

* ``campaign.json`` and ``status.json``;
* ``dataset/iterations/`` (one row per iteration and run) and ``dataset/runs/`` (one row per run);
* for each finished run, ``runs/<run_id>/`` with its ``manifest.json``, ``summary.json`` and
  ``best.json``: a run trimmed this way is sealed as its dataset holds it, so the campaign command
  with ``--out`` set to the copy reruns it and regenerates the per-rollout data;
* ``dataset/evaluations.sha256``: the SHA-256 of every per-rollout file, for ``sha256sum -c``
  from ``dataset/`` after that rerun (records are deterministic).

An unfinished run (no ``summary.json``) is refused: a page states finished runs.

    python benchmarks/keep_campaign.py out/ooc-paper benchmarks/results/fig7_clocks/campaigns/linear-paper
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

if __package__ in (None, ""):  # run as a file (python benchmarks/X.py): the checkout on the path, as python -m gives
    sys.path[0] = str(Path(__file__).resolve().parents[1])

from devlearn.rundir import sha256_file  # noqa: E402
from devlearn.storage import atomic_write_bytes  # noqa: E402

RUN_FILES = ("manifest.json", "summary.json", "best.json")


def keep(src: Path, dest: Path) -> list[Path]:
    """Copy the kept part of campaign ``src`` into ``dest`` (created; must be new or empty) and
    return the files written."""
    if not (src / "campaign.json").is_file():
        raise SystemExit(f"keep_campaign.py: {src} is not a campaign directory (no campaign.json)")
    unfinished = sorted(r.name for r in (src / "runs").glob("*") if not (r / "summary.json").is_file())
    if unfinished:
        raise SystemExit(f"keep_campaign.py: {src}: {len(unfinished)} runs unfinished ({', '.join(unfinished[:3])}"
                         f"{' ...' if len(unfinished) > 3 else ''}); finish the campaign first")
    if dest.exists() and any(dest.iterdir()):
        raise SystemExit(f"keep_campaign.py: {dest} is not empty (a study's copy is made once)")
    written = []
    for name in ("campaign.json", "status.json"):
        if (src / name).is_file():
            written.append(_copy(src / name, dest / name))
    for table in ("iterations", "runs"):
        for f in sorted((src / "dataset" / table).rglob("*")):
            if f.is_file():
                written.append(_copy(f, dest / f.relative_to(src)))
    for run in sorted((src / "runs").glob("*")):
        for name in RUN_FILES:
            if (run / name).is_file():
                written.append(_copy(run / name, dest / "runs" / run.name / name))
    evaluations = sorted(f for f in (src / "dataset" / "evaluations").rglob("*") if f.is_file())
    sums = "".join(f"{sha256_file(f)}  {f.relative_to(src / 'dataset')}\n" for f in evaluations)
    atomic_write_bytes(dest / "dataset" / "evaluations.sha256", sums.encode())
    written.append(dest / "dataset" / "evaluations.sha256")
    return written


def _copy(a: Path, b: Path) -> Path:
    b.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(b, a.read_bytes())
    shutil.copystat(a, b)
    return b


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("campaign", type=Path, help="a finished campaign directory")
    ap.add_argument("dest", type=Path, help="the study's copy (new or empty)")
    args = ap.parse_args()
    written = keep(args.campaign, args.dest)
    size = sum(f.stat().st_size for f in written)
    print(f"keep_campaign.py: {len(written)} files, {size / 1e6:.2f} MB into {args.dest}")


if __name__ == "__main__":
    main()
