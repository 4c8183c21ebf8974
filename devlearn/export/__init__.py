"""A campaign's results in the formats benchmarking tools read: IOHprofiler's (IOHanalyzer,
``iohinspector``) and COCO's ``exdata`` (``cocopp``), with devlearn's maturation state -- psi, the
released joints and the fall share -- in extra columns of every trace.

>>> from devlearn.export import export_campaign        # doctest: +SKIP
>>> export_campaign("out/fig7-smoke", "ioh", "out/fig7-ioh").files[:1]

* :mod:`.source` reads a campaign directory (its iterations table alone, so a kept campaign exports
  too) and says what a function, an algorithm and a run are;
* :mod:`.ioh` and :mod:`.coco` write one format each; :mod:`.outdir` owns the output directory.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..errors import ConfigError
from . import outdir
from .coco import check as check_coco
from .coco import targets_for, write_coco
from .ioh import write_ioh
from .source import CampaignTraces, read_campaign

FORMATS = ("ioh", "coco")


@dataclass(frozen=True)
class ExportResult:
    """What an export wrote."""

    out: Path
    format: str
    files: list[Path]
    runs: int
    functions: list[str]
    algorithms: list[str]
    missing: dict[str, str] = field(default_factory=dict)  # runs left out (allow_incomplete) -> why

    def to_json(self) -> dict:
        return {"out": str(self.out), "format": self.format, "files": len(self.files), "runs": self.runs,
                "functions": self.functions, "algorithms": self.algorithms, "missing": sorted(self.missing)}


def export_campaign(campaign_dir: str | Path, format: str, out: str | Path, *, targets: tuple[float, ...] | None = None,
                    allow_incomplete: bool = False) -> ExportResult:
    """Export the campaign in ``campaign_dir`` to ``out`` in ``format`` (``"ioh"`` or ``"coco"``).

    ``out`` must be new, empty, or an earlier export (its files are replaced). ``targets`` (COCO
    only, in the score's unit; default a walk's 5, 10 and 30 cm) set COCO's optimum to the hardest.
    A run of the grid that is missing, damaged or unfinished is refused, as by a report, unless
    ``allow_incomplete``."""
    if format not in FORMATS:
        raise ConfigError("--format", f"unknown format {format!r}", FORMATS)
    if targets is not None and format != "coco":
        raise ConfigError("--targets", "only the coco format has targets", "--format coco, or no --targets")
    out = Path(out)
    src: CampaignTraces = read_campaign(campaign_dir, allow_incomplete=allow_incomplete)
    if format == "coco":  # its targets and function ids are checked before anything is written
        targets = targets_for(src.score, targets)
        check_coco(src)
    outdir.prepare(out)
    files = write_ioh(src, out) if format == "ioh" else write_coco(src, out, targets)
    files.append(outdir.finish(out, files, f"{format} of {Path(campaign_dir).resolve()}"))
    return ExportResult(out, format, files, src.runs, [f.name for f in src.functions],
                        list(dict.fromkeys(g.algorithm for g in src.groups)), dict(src.missing))


__all__ = ["FORMATS", "ExportResult", "export_campaign"]
