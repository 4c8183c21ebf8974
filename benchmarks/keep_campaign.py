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

Records gain metrics (the trolley's tow measures, :data:`ADDED_METRICS`): a copy kept before
regenerates files with more columns, whose bytes differ. ``--check`` compares each regenerated file
with its checksum as it is, and else once more without the added columns, which gives the kept
bytes exactly when every older column is unchanged:

    python benchmarks/keep_campaign.py --check benchmarks/results/trolley_stage/campaign

An unfinished run (no ``summary.json``) is refused: a page states finished runs. So is a damaged
one: every run is checked against its seal as it is copied (a file changed since it was sealed is
named in one line, and nothing is written). ``kept.json`` records that the copy is kept, what it
drops, and the seals of what it keeps and drops: the copy reads as kept (``devlearn report``), and
a rerun into it regenerates each run and checks the regenerated dataset files against that record.

    python benchmarks/keep_campaign.py out/ooc-paper benchmarks/results/fig7_clocks/campaigns/linear-paper

A copy kept before copies wrote ``kept.json`` gets one with ``--record``: its kept files sealed as
found (refused where git holds uncommitted changes to them), its per-rollout files by their kept
checksums. A rerun into it then regenerates each run and checks the kept values
(:mod:`devlearn.campaign.kept`), where a byte-for-byte check cannot pass: its tables were written
before columns were added or renamed.

    python benchmarks/keep_campaign.py --record benchmarks/results/threshold/case1_above/campaign
"""

from __future__ import annotations

import argparse
import hashlib
import shutil
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path

if __package__ in (None, ""):  # run as a file (python benchmarks/X.py): the checkout on the path, as python -m gives
    sys.path[0] = str(Path(__file__).resolve().parents[1])

from devlearn.campaign.directory import KEPT_FILE, CampaignDirectory  # noqa: E402
from devlearn.campaign.kept import ADDED_COLUMNS, same_without_added  # noqa: E402
from devlearn.errors import DamagedError  # noqa: E402
from devlearn.rundir import file_seal, read_json_object, sha256_file  # noqa: E402
from devlearn.storage import atomic_write_bytes, atomic_write_json  # noqa: E402

RUN_FILES = ("manifest.json", "summary.json", "best.json")
ADDED_METRICS = ADDED_COLUMNS  # the metric columns records gained after studies were kept
SAME, SAME_WITHOUT_ADDED, DIFFERENT, MISSING = "same", "same without the added columns", "different", "missing"
DROPS = ["dataset/evaluations/ (one row per rollout; its SHA-256 in dataset/evaluations.sha256)",
         "runs/<run_id>/ log.jsonl, checkpoint.pkl, evaluations.parquet, iterations.parquet, seal.json",
         "verified/ (the seals: this file seals what is kept and what was dropped)"]


def _refuse(path: Path, problem: str) -> SystemExit:
    return SystemExit(f"keep_campaign.py: {path}: {problem}")


def keep(src: Path, dest: Path) -> list[Path]:
    """Copy the kept part of campaign ``src`` into ``dest`` (created; must be new or empty) and
    return the files written.

    Every run is checked against its seal (``verified/<run_id>.json``) first, and every file copied
    is the one sealed, byte for byte: a damaged campaign is refused in one line naming the file,
    and nothing is written. ``kept.json`` records that the copy is kept, what it drops and the seal
    of each file, kept or dropped, so that the copy reads as kept, not as damaged."""
    if not (src / "campaign.json").is_file():
        raise SystemExit(f"keep_campaign.py: {src} is not a campaign directory (no campaign.json)")
    unfinished = sorted(r.name for r in (src / "runs").glob("*") if not (r / "summary.json").is_file())
    if unfinished:
        raise SystemExit(f"keep_campaign.py: {src}: {len(unfinished)} runs unfinished ({', '.join(unfinished[:3])}"
                         f"{' ...' if len(unfinished) > 3 else ''}); finish the campaign first")
    if dest.exists() and any(dest.iterdir()):
        raise SystemExit(f"keep_campaign.py: {dest} is not empty (a study's copy is made once)")
    cd = CampaignDirectory(src)
    copies: dict[Path, bytes] = {}  # everything is checked before anything is written
    for name in ("campaign.json", "status.json"):
        if (src / name).is_file():
            try:
                read_json_object(src / name, "")
            except DamagedError as exc:
                raise _refuse(src / name, f"{exc.problem}; restore it before keeping the campaign") from None
            copies[src / name] = (src / name).read_bytes()
    kept_runs: dict[str, dict] = {}
    evaluations: list[tuple[str, str]] = []
    for run in sorted((src / "runs").glob("*")):
        seal_file = src / "verified" / f"{run.name}.json"
        try:
            sealed = read_json_object(seal_file, "")["files"]
        except (DamagedError, KeyError, TypeError):
            raise _refuse(seal_file, "is missing or damaged, so the run cannot be checked; rerun the same devlearn "
                          "campaign command to check and seal it, then keep it") from None
        damaged = cd.damaged_files(run.name) or []
        if damaged:
            raise _refuse(damaged[0], ("changed since it was sealed" if damaged[0].is_file() else "is missing")
                          + f" ({seal_file.relative_to(src)}); rerun the same devlearn campaign command to repair it, "
                          "then keep it")
        files, dropped = {}, {}
        for rel, seal in sealed.items():
            kept = rel.startswith(("dataset/iterations/", "dataset/runs/")) or (
                rel.startswith("runs/") and Path(rel).name in RUN_FILES)
            if not kept:
                dropped[rel] = seal
                if rel.startswith("dataset/evaluations/"):
                    evaluations.append((seal["sha256"], rel.removeprefix("dataset/")))
                continue
            data = (src / rel).read_bytes()
            if len(data) != seal["size"] or hashlib.sha256(data).hexdigest() != seal["sha256"]:  # changed meanwhile
                raise _refuse(src / rel, f"changed since it was sealed ({seal_file.relative_to(src)}); rerun the same "
                              "devlearn campaign command to repair it, then keep it")
            copies[src / rel] = data
            files[rel] = seal
        kept_runs[run.name] = {"files": files, "dropped": dropped}
    written = []
    for a, data in copies.items():
        b = dest / a.relative_to(src)
        b.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(b, data)
        shutil.copystat(a, b)
        written.append(b)
    sums = "".join(f"{digest}  {name}\n" for digest, name in sorted(evaluations, key=lambda e: e[1]))
    atomic_write_bytes(dest / "dataset" / "evaluations.sha256", sums.encode())
    written.append(dest / "dataset" / "evaluations.sha256")
    atomic_write_json(dest / KEPT_FILE, {"kept_from": str(src), "at": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                                         "drops": DROPS, "runs": kept_runs})
    written.append(dest / KEPT_FILE)
    return written


def check(kept: Path, added: Sequence[str] = ADDED_METRICS) -> dict[str, str]:
    """Each per-rollout file of a regenerated copy ``kept`` against its ``evaluations.sha256``:
    :data:`SAME`, :data:`SAME_WITHOUT_ADDED` (its table written again without the ``added``
    columns has the kept bytes: every older column is unchanged), :data:`DIFFERENT` or :data:`MISSING`."""
    out = {}
    for line in (kept / "dataset" / "evaluations.sha256").read_text().splitlines():
        digest, name = line.split("  ", 1)
        f = kept / "dataset" / name
        if not f.is_file():
            out[name] = MISSING
        elif sha256_file(f) == digest:
            out[name] = SAME
        else:
            out[name] = SAME_WITHOUT_ADDED if same_without_added(f, digest, added) else DIFFERENT
    return out


def record(copy: Path) -> Path:
    """Write ``kept.json`` for a copy kept before copies recorded themselves, from what it holds,
    so that it reads as kept (``devlearn report``) and a rerun into it regenerates and checks it.

    Each run's kept files (its iterations table, its runs table and trimmed run directory where the
    copy has them) are sealed as found; its per-rollout file, which the copy dropped, by the SHA-256
    that ``evaluations.sha256`` kept (no size). In a git checkout, a kept file with uncommitted
    changes is refused: the record seals the committed copy, and says at which commit."""
    if (copy / KEPT_FILE).exists():
        raise _refuse(copy / KEPT_FILE, "exists: the copy already records itself")
    for name in ("campaign.json", "dataset/evaluations.sha256"):
        if not (copy / name).is_file():
            raise _refuse(copy, f"holds no {name}, so it is not a study's kept copy")
    try:
        run_ids = read_json_object(copy / "campaign.json", "")["runs"]
    except (DamagedError, KeyError) as exc:
        raise _refuse(copy / "campaign.json", f"holds no list of the grid's runs ({exc})") from None
    evaluations: dict[str, tuple[str, str]] = {}
    for line in (copy / "dataset" / "evaluations.sha256").read_text().splitlines():
        digest, name = line.split("  ", 1)
        evaluations[Path(name).stem] = (digest, f"dataset/{name}")
    commit = _git_commit(copy)
    runs: dict[str, dict] = {}
    for run_id in run_ids:
        if run_id not in evaluations:
            raise _refuse(copy / "dataset" / "evaluations.sha256", f"has no checksum of run {run_id}")
        digest, rel = evaluations[run_id]
        iterations, runs_row = (rel.replace("dataset/evaluations/", f"dataset/{t}/", 1) for t in ("iterations", "runs"))
        if not (copy / iterations).is_file():
            raise _refuse(copy / iterations, "is missing: the copy does not keep this run")
        files = [iterations, *([runs_row] if (copy / runs_row).is_file() else []),  # the oldest copies keep no runs table
                 *(f"runs/{run_id}/{n}" for n in RUN_FILES if (copy / "runs" / run_id / n).is_file())]
        runs[run_id] = {"files": {f: file_seal(copy / f) for f in files}, "dropped": {rel: {"sha256": digest}}}
    path = copy / KEPT_FILE
    atomic_write_json(path, {
        "kept_from": None, "at": None, "drops": DROPS, "runs": runs,
        "recorded": {"at": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "git_commit": commit,
                     "how": "keep_campaign.py --record, after the copy was kept: its kept files sealed as found "
                            "(at git_commit, when not null), its per-rollout files by their kept SHA-256, without sizes"}})
    return path


def _git_commit(copy: Path) -> str | None:
    """HEAD of the git checkout holding ``copy`` (None outside git); a kept file with uncommitted
    changes is refused."""
    def git(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run(["git", "-C", str(copy), *args], capture_output=True, text=True, check=False)
    try:
        head = git("rev-parse", "HEAD")
    except OSError:  # no git on this machine
        return None
    if head.returncode != 0:
        return None
    changed = git("status", "--porcelain", "--", ".").stdout.strip()
    if changed:
        raise _refuse(copy, f"has uncommitted changes ({changed.splitlines()[0].strip()}); commit or restore "
                      "them, so that the record seals the committed copy")
    return head.stdout.strip()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("campaign", type=Path, help="a finished campaign directory (with --check: a regenerated copy)")
    ap.add_argument("dest", type=Path, nargs="?", help="the study's copy (new or empty)")
    ap.add_argument("--record", action="store_true",
                    help="write kept.json for CAMPAIGN, a copy kept before copies recorded themselves")
    ap.add_argument("--check", action="store_true",
                    help="check the regenerated copy CAMPAIGN against its evaluations.sha256 (exit 1 on a difference)")
    args = ap.parse_args()
    if args.record:
        print(f"keep_campaign.py: wrote {record(args.campaign)}")
        return
    if args.check:
        found = check(args.campaign)
        for word in (SAME, SAME_WITHOUT_ADDED, DIFFERENT, MISSING):
            names = [n for n, w in found.items() if w == word]
            print(f"keep_campaign.py: {len(names)} files {word}" + (f": {', '.join(names[:3])}" if names and word
                                                                     in (DIFFERENT, MISSING) else ""))
        sys.exit(1 if any(w in (DIFFERENT, MISSING) for w in found.values()) else 0)
    if args.dest is None:
        ap.error("the study's copy (dest) is required")
    written = keep(args.campaign, args.dest)
    size = sum(f.stat().st_size for f in written)
    print(f"keep_campaign.py: {len(written)} files, {size / 1e6:.2f} MB into {args.dest}")


if __name__ == "__main__":
    main()
