"""A campaign directory's files: its record, the seals of finished runs, and the lock.

``campaign.json`` is written first; ``verified/<run_id>.json`` seals a finished, consolidated run
(size and SHA-256 of each of its files and dataset files), so that a rerun finds damage;
``damaged/<run_id>.<k>/`` keeps, as found, a run directory that could not be resumed.

A study's kept copy of a finished campaign (``benchmarks/keep_campaign.py``) drops the per-rollout
files: ``kept.json`` says that it is kept, what it drops, and seals, run by run, both the files it
keeps and those it drops (as they were when kept). Its runs read as kept, checked against that
record, never as damaged; rerunning the campaign into the copy regenerates each kept run (the
trimmed directory is set aside under ``kept/<run_id>.<k>/``) and checks the regenerated dataset
files against the record.
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator

from ..errors import ConfigError, DamagedError
from ..locks import directory_lock
from ..provenance import config_hash, provenance
from ..rundir import CHECKPOINT, LOG, MANIFEST, SEALED_FILES, SUMMARY, RunDirectory, file_seal, read_json_object, seal_damage
from ..storage import atomic_write_json
from .dataset import TABLES, partition_file
from .kept import regenerated_difference
from .spec import Campaign, RunSpec

CAMPAIGN_FILE, STATUS_FILE, KEPT_FILE = "campaign.json", "status.json", "kept.json"
VERIFIED_DIR, DAMAGED_DIR, KEPT_DIR = "verified", "damaged", "kept"
SEALED_RUN_FILES = SEALED_FILES  # those a run seals for itself; the campaign adds its dataset files


def diff(old: Any, new: Any, prefix: str = "") -> list[str]:
    """``key: old -> new`` for every leaf that differs between two JSON-like values."""
    if isinstance(old, dict) and isinstance(new, dict):
        out = []
        for k in list(old) + [k for k in new if k not in old]:
            out += diff(old.get(k, "<absent>"), new.get(k, "<absent>"), f"{prefix}{k}.")
        return out
    return [] if old == new else [f"{prefix.rstrip('.')}: {old!r} -> {new!r}"]


_AXES = ("optimizers", "schedules", "curricula", "variants", "cases", "seeds")


def extends(old: dict, new: dict) -> list[str] | None:
    """What ``new`` adds to ``old`` (optimizers, schedules, curricula, variants, cases, seeds: each old entry
    kept unchanged), or None when it changes anything else: then it is another grid. A cell's random
    streams depend on the cell alone (:mod:`devlearn.campaign.spec`), so adding cells changes no
    finished run's records."""
    if diff({k: v for k, v in old.items() if k not in _AXES}, {k: v for k, v in new.items() if k not in _AXES}):
        return None
    added = []
    for axis in _AXES:
        a, b = old.get(axis), new.get(axis)
        if a == b:
            continue
        if isinstance(a, dict) and isinstance(b, dict) and all(k in b and b[k] == v for k, v in a.items()):
            added += [f"{axis} {k}" for k in b if k not in a]
        elif isinstance(a, list) and isinstance(b, list) and all(v in b for v in a):
            added += [f"{axis} {v}" for v in b if v not in a]
        else:
            return None
    return added


@dataclass
class Verification:
    """What :meth:`CampaignDirectory.verify` found, run by run, in the order asked."""

    whole: list[str] = field(default_factory=list)  # sealed, every sealed file as sealed
    unsealed: list[str] = field(default_factory=list)  # finished and consolidated, but with no seal to check
    bad: dict[str, str] = field(default_factory=dict)  # run_id -> why it is not whole (missing, damaged, unfinished)
    kept: list[str] = field(default_factory=list)  # a study's kept copy of the run, whole as kept.json records it


class NotReproducedError(DamagedError):
    """A regenerated kept run whose records are not the kept ones: reported as a failed run and never
    sealed, so that a later rerun reports it again instead of taking it for the kept run."""


def _versions(prov: Any) -> str:
    """``devlearn 0.1.0 (abc1234), MuJoCo 3.3.0 on AMD EPYC`` from a provenance record (``on an
    unrecorded CPU`` for records written before the CPU model was recorded)."""
    if not isinstance(prov, dict):
        return "unrecorded versions"
    commit, libraries = prov.get("git_commit"), prov.get("libraries")
    mujoco = libraries.get("mujoco", "?") if isinstance(libraries, dict) else "?"
    machine = prov.get("machine")
    cpu = machine.get("cpu") if isinstance(machine, dict) else None
    return (f"devlearn {prov.get('devlearn', '?')}" + (f" ({str(commit)[:7]})" if commit else "")
            + f", MuJoCo {mujoco} on {cpu or 'an unrecorded CPU'}")


class CampaignDirectory:
    """The files of one campaign (see the module docstring)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.runs = self.path / "runs"
        self.dataset = self.path / "dataset"

    def run_dir(self, spec: RunSpec) -> Path:
        return self.runs / spec.run_id

    def record(self) -> dict:
        return read_json_object(self.path / CAMPAIGN_FILE, "restore it from a backup, or start a new --out")

    def _sealed_files(self, spec: RunSpec) -> list[Path]:
        rd = self.run_dir(spec)
        return [rd / n for n in SEALED_RUN_FILES if (rd / n).exists()] + \
            [partition_file(self.dataset, t, spec) for t in TABLES]

    def _seal_path(self, run: RunSpec | str) -> Path:
        return self.path / VERIFIED_DIR / f"{run if isinstance(run, str) else run.run_id}.json"

    def seal(self, spec: RunSpec) -> None:
        """Record the size and SHA-256 of a finished, consolidated run's files."""
        atomic_write_json(self._seal_path(spec), {"run_id": spec.run_id, "files": {
            str(f.relative_to(self.path)): file_seal(f) for f in self._sealed_files(spec)}})

    def damaged_files(self, run: RunSpec | str) -> list[Path] | None:
        """Files of a finished run (its spec or id) that differ from its seal (None: no readable seal)."""
        try:
            return seal_damage(self.path, read_json_object(self._seal_path(run), "")["files"])
        except (DamagedError, KeyError, TypeError):
            return None

    # -- a study's kept copy ------------------------------------------------------------------------
    def kept_record(self) -> dict | None:
        """``kept.json`` of a study's kept copy (None: not a kept copy); unreadable, a :class:`DamagedError`."""
        path = self.path / KEPT_FILE
        if not path.exists():
            return None
        record = read_json_object(path, "restore it from the study's copy")
        if not isinstance(record.get("runs"), dict):
            raise DamagedError(path, "holds no 'runs' object of a kept campaign", "restore it from the study's copy")
        return record

    def kept_entry(self, run: RunSpec | str) -> dict | None:
        """What ``kept.json`` records of a run still in its kept form (its files sealed as kept, and
        those the copy dropped); None once it was regenerated (sealed in ``verified/``) or when the
        directory is not a kept copy."""
        run_id = run if isinstance(run, str) else run.run_id
        rd = self.runs / run_id
        if (rd / LOG).exists() or (rd / CHECKPOINT).exists():
            return None
        return self.kept_files(run_id)

    def kept_files(self, run_id: str) -> dict | None:
        """``kept.json``'s entry of a run not yet sealed in ``verified/`` (kept, or being regenerated)."""
        record = self.kept_record()
        entry = None if record is None else record["runs"].get(run_id)
        if entry is None or self._seal_path(run_id).exists():
            return None
        if not isinstance(entry, dict) or not isinstance(entry.get("files"), dict) \
                or not isinstance(entry.get("dropped"), dict):
            raise DamagedError(self.path / KEPT_FILE, f"holds no files of the kept run {run_id}",
                               "restore it from the study's copy")
        return entry

    def kept_damage(self, run: RunSpec | str, entry: dict) -> list[Path]:
        """The kept files of a kept run that differ from ``kept.json``."""
        try:
            return seal_damage(self.path, entry["files"])
        except (KeyError, TypeError):
            raise DamagedError(self.path / KEPT_FILE, "is not the record of a kept campaign",
                               "restore it from the study's copy") from None

    def set_kept_aside(self, spec: RunSpec) -> Path:
        """Move a kept run's trimmed directory (where the copy has one) and its dataset files to
        ``kept/<run_id>.<k>/`` so that the run is regenerated into ``runs/<run_id>`` (the kept files
        are kept, never overwritten)."""
        (self.path / KEPT_DIR).mkdir(exist_ok=True)
        k = 1
        while (target := self.path / KEPT_DIR / f"{spec.run_id}.{k}").exists():
            k += 1
        if self.run_dir(spec).is_dir():
            self.run_dir(spec).rename(target)
        else:  # copies kept before trimmed run directories were: the dataset is all they keep
            target.mkdir()
        for table in TABLES:
            f = partition_file(self.dataset, table, spec)
            if f.is_file():
                dest = target / f.relative_to(self.path)
                dest.parent.mkdir(parents=True, exist_ok=True)
                f.rename(dest)
        return target

    def kept_without_run_dir(self, spec: RunSpec) -> bool:
        """A run that a copy kept before trimmed run directories were keeps in its dataset alone:
        no ``runs/<run_id>/``, its kept tables still in place (not yet set aside)."""
        return not self.run_dir(spec).exists() and self.kept_files(spec.run_id) is not None and any(
            partition_file(self.dataset, t, spec).is_file() for t in TABLES)

    def kept_aside(self, run_id: str) -> Path | None:
        """The last ``kept/<run_id>.<k>/`` that :meth:`set_kept_aside` made (None: none)."""
        kept_dir, prefix = self.path / KEPT_DIR, f"{run_id}."
        found = [(int(p.name[len(prefix):]), p) for p in (kept_dir.iterdir() if kept_dir.is_dir() else ())
                 if p.name.startswith(prefix) and p.name[len(prefix):].isdigit()]
        return max(found)[1] if found else None

    def check_regenerated(self, spec: RunSpec, entry: dict) -> None:
        """A regenerated kept run's dataset files against ``kept.json``: the kept records again, by
        :mod:`devlearn.campaign.kept`'s rules (byte for byte, or every kept value where columns were
        added since); a difference is a :class:`DamagedError` naming the file and what differs."""
        want = {rel: seal for rel, seal in {**entry["files"], **entry["dropped"]}.items()
                if rel.startswith("dataset/")}
        aside = self.kept_aside(spec.run_id)
        for rel, seal in want.items():
            why = regenerated_difference(self.path / rel, seal, None if aside is None else aside / rel)
            if why is not None:
                raise NotReproducedError(
                    self.path / rel, f"regenerated, {why} ({KEPT_FILE})",
                    "records are exact under one devlearn and MuJoCo on one CPU model, and the kept ones were "
                    f"written by {_versions(self.record().get('provenance'))}, the rerun by "
                    f"{_versions(provenance())}; regenerate under the kept versions on that CPU model")

    def archived(self, spec: RunSpec) -> bool:
        """A finished run kept as a study's pages keep it: its run directory trimmed to the manifest
        and the summary (no log, no checkpoint), its records in the dataset, whole. The dataset is
        then the only record of the run, so a rerun seals it as it is: rebuilding the dataset from
        a run directory without a log would write empty tables over the records."""
        import pandas as pd

        rd = self.run_dir(spec)
        if (rd / LOG).exists() or (rd / CHECKPOINT).exists() or not (rd / MANIFEST).is_file():
            return False
        for table in TABLES:
            f = partition_file(self.dataset, table, spec)
            try:
                if not f.is_file() or pd.read_parquet(f).empty:
                    return False
            except Exception:  # noqa: BLE001 - pyarrow raises several types for a damaged file
                return False
        return True

    def verify(self, run_ids: Iterable[str]) -> Verification:
        """Which runs are whole, checked as a rerun checks them (:meth:`damaged_files` against each
        seal), so that a report covers the runs a rerun would keep as they are and names the others.

        A finished run without a seal (written before seals, or the campaign killed between its end
        and its seal) counts when its three dataset files are there: a rerun seals it without
        changing them, so refusing it would refuse every campaign written before seals."""
        present: dict[str, set[str]] = {}
        for table in TABLES:
            for f in (self.dataset / table).glob("optimizer=*/case=*/*.parquet"):
                if not f.name.startswith("."):
                    present.setdefault(f.stem, set()).add(table)
        out = Verification()
        for run_id in run_ids:
            damaged = self.damaged_files(run_id)
            entry = self.kept_entry(run_id) if damaged is None else None
            if entry is not None:
                if bad := self.kept_damage(run_id, entry):
                    out.bad[run_id] = ", ".join(f"{f.relative_to(self.path)} "
                                                f"{'changed since it was kept' if f.is_file() else 'missing'}"
                                                for f in bad[:2]) + (f" and {len(bad) - 2} more files" if len(bad) > 2 else "")
                else:
                    out.kept.append(run_id)
            elif damaged:
                shown = [f"{f.relative_to(self.path)} {'changed since it was sealed' if f.is_file() else 'missing'}"
                         for f in damaged[:2]]
                out.bad[run_id] = ", ".join(shown) + (f" and {len(damaged) - 2} more files" if len(damaged) > 2 else "")
            elif damaged is not None:
                out.whole.append(run_id)
            elif not (self.runs / run_id / SUMMARY).is_file():
                out.bad[run_id] = "not finished"
            elif missing := [t for t in TABLES if t not in present.get(run_id, set())]:
                out.bad[run_id] = f"finished, but its dataset lacks its {' and '.join(missing)} file" + \
                    ("s" if len(missing) > 1 else "")
            else:
                out.unsealed.append(run_id)
        return out

    def reopen(self, spec: RunSpec) -> None:
        """Make a finished run unfinished again (its seal first), so that resuming it rewrites its
        results from its checkpoint."""
        self._seal_path(spec).unlink(missing_ok=True)
        RunDirectory(self.run_dir(spec)).reopen()

    def set_aside(self, spec: RunSpec) -> Path:
        """Move a damaged run directory, as found, to ``damaged/<run_id>.<k>`` (never overwritten)."""
        self._seal_path(spec).unlink(missing_ok=True)
        (self.path / DAMAGED_DIR).mkdir(exist_ok=True)
        k = 1
        while (target := self.path / DAMAGED_DIR / f"{spec.run_id}.{k}").exists():
            k += 1
        self.run_dir(spec).rename(target)
        return target

    def prepare(self, campaign: Campaign, source_text: str | None) -> bool:
        """Create the directory or check that it holds this grid. True when it already existed."""
        p = self.path
        if p.exists() and not p.is_dir():
            raise ConfigError("--out", f"{p} exists and is not a directory")
        if p.is_dir() and not (p / CAMPAIGN_FILE).exists():
            _clear_torn_start(p, CAMPAIGN_FILE)  # killed while writing campaign.json: start afresh
        if p.exists() and any(p.iterdir()):
            if not (p / CAMPAIGN_FILE).exists():
                raise ConfigError("--out", f"{p} is not empty and holds no {CAMPAIGN_FILE}",
                                  "an empty or new directory, or a campaign directory")
            old = self.record()
            amended = self._amendments(old, campaign)
            changes = diff(old["grid"], campaign.grid())
            if changes:
                added = extends(old["grid"], campaign.grid())
                if added is None:
                    raise ConfigError(
                        "--out", f"{p} holds campaign {old.get('name')!r} (profile {old.get('profile')!r}) with another "
                        "grid: " + "; ".join(changes), "the same campaign file and profile, a grid that only adds "
                        "optimizers, schedules, curricula, variants, cases or seeds, or a new --out")
                self._write_record(campaign, source_text, old.get("created"),
                                   [*old.get("extended", []), {"added": added, "at": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                                                               "provenance": provenance()}], old.get("provenance"),
                                   old.get("analysis"), amended)
                self.added = added
            elif amended != old.get("amendments", []):
                self._write_record(campaign, old.get("source_text"), old.get("created"), old.get("extended"),
                                   old.get("provenance"), old.get("analysis"), amended)
            return True
        p.mkdir(parents=True, exist_ok=True)
        self._write_record(campaign, source_text)
        return False

    added: list[str] = []  # what the last prepare added to an existing grid

    def _amendments(self, old: dict, campaign: Campaign) -> list[dict]:
        """The record's amendments to its declared analysis, plus this campaign's declaration when it
        differs from the last one: a declaration made after runs finished is kept beside the first,
        with how many had finished, so that its tests read as exploratory, never as declared."""
        amendments = list(old.get("amendments", []))
        new = campaign.analysis.to_json() if campaign.analysis is not None else None
        last = amendments[-1]["analysis"] if amendments else old.get("analysis")
        if last is not None:  # read as this version reads it: an older record's form is the same declaration
            from .analysis import analysis_from_record

            parsed = analysis_from_record({"analysis": last})
            last = parsed.to_json() if parsed is not None else None
        if new is None or new == last:
            return amendments
        finished = len(list((self.path / VERIFIED_DIR).glob("*.json"))) if (self.path / VERIFIED_DIR).is_dir() else 0
        return [*amendments, {"analysis": new, "at": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "runs_finished": finished}]

    def _write_record(self, campaign: Campaign, source_text: str | None, created: str | None = None,
                      extended: list | None = None, first_provenance: dict | None = None,
                      declared: dict | None = None, amendments: list | None = None) -> None:
        grid = campaign.grid()
        record = campaign.to_json()
        record.pop("analysis", None)
        if amendments is None:  # a new directory: its analysis is the declared one
            declared = campaign.analysis.to_json() if campaign.analysis is not None else None
        atomic_write_json(self.path / CAMPAIGN_FILE, {
            **record, **({"analysis": declared} if declared is not None else {}),
            **({"amendments": amendments} if amendments else {}),
            "grid_hash": config_hash(grid), "runs": [r.run_id for r in campaign.runs()],
            # JSON objects are written with sorted keys: keep the file's order for reports
            "order": {"optimizers": [c.label for c in campaign.optimizers],
                      "schedules": [c.label for c in campaign.schedules],
                      **({"curricula": [c.label for c in campaign.curricula]} if campaign.curricula is not None else {}),
                      **({"variants": [v.label for v in campaign.variants]} if campaign.variants is not None else {})},
            "source_text": source_text, "provenance": first_provenance or provenance(),
            "created": created or time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            **({"extended": extended} if extended else {}),
        })


LOCK_FILE = ".campaign.lock"


@contextmanager
def campaign_lock(path: Path) -> Iterator[None]:
    """Hold the campaign directory's lock (:func:`devlearn.locks.directory_lock`): a second
    ``devlearn campaign`` on the same directory would resume the same runs twice."""
    with directory_lock(path, LOCK_FILE, "campaign"):
        yield


def _clear_torn_start(directory: Path, first_file: str) -> None:
    """A process killed while atomically writing a directory's first file leaves only the temp file
    (``.<name>.*.tmp``): remove it so the directory starts afresh."""
    if directory.is_dir() and not (directory / first_file).exists():
        for f in directory.iterdir():
            if f.is_file() and f.name.startswith(f".{first_file}.") and f.name.endswith(".tmp"):
                f.unlink()


__all__ = ["CAMPAIGN_FILE", "DAMAGED_DIR", "KEPT_DIR", "KEPT_FILE", "LOCK_FILE", "STATUS_FILE", "VERIFIED_DIR",
           "CampaignDirectory", "NotReproducedError", "Verification", "campaign_lock", "diff"]
