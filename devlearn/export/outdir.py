"""Where an export writes: a new or empty directory, or one that an earlier devlearn export wrote.

An export lists the files it wrote in :data:`MARKER` (not a ``.json`` or ``.info`` file, which the
readers would try to load). Exporting again into that directory first removes those files, so that a
campaign that lost an algorithm or a case leaves none of its old files behind; nothing else is ever
removed, and a directory holding files no export listed is refused.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import ConfigError
from ..storage import atomic_write_bytes

MARKER = "devlearn-export.txt"
HEADER = "# files written by devlearn export"


def _listed(out: Path) -> list[Path]:
    lines = (out / MARKER).read_text(encoding="utf-8").splitlines()
    files = []
    for line in lines[1:]:
        p = (out / line).resolve()
        if line and p.is_relative_to(out.resolve()):  # never a file outside the export
            files.append(p)
    return files


def prepare(out: Path) -> None:
    """Make ``out`` ready for an export: created, or emptied of an earlier export's files."""
    if out.exists() and not out.is_dir():
        raise ConfigError("--out", f"{out} exists and is not a directory", "a new or empty directory")
    if not out.exists() or not any(out.iterdir()):
        out.mkdir(parents=True, exist_ok=True)
        return
    marker = out / MARKER
    if not marker.is_file() or not marker.read_text(encoding="utf-8").startswith(HEADER):
        raise ConfigError("--out", f"{out} is not empty and holds no earlier devlearn export",
                          "a new or empty directory, or one devlearn export wrote")
    listed = set(_listed(out))
    foreign = sorted(f for f in out.rglob("*") if f.is_file() and f.resolve() not in listed and f != marker)
    if foreign:
        raise ConfigError("--out", f"{out} holds files no devlearn export wrote ({foreign[0].relative_to(out)}"
                          f"{f' and {len(foreign) - 1} more' if len(foreign) > 1 else ''})",
                          "a new or empty directory, or move them out")
    for f in listed:
        f.unlink(missing_ok=True)
    for d in sorted((d for d in out.rglob("*") if d.is_dir()), key=lambda d: len(d.parts), reverse=True):
        if not any(d.iterdir()):
            d.rmdir()
    marker.unlink()


def write(out: Path, rel: str, data: bytes) -> Path:
    """One export file, written atomically."""
    path = out / rel
    atomic_write_bytes(path, data)
    return path


def finish(out: Path, files: list[Path], what: str) -> Path:
    """Write the list of the export's files (the last file: an interrupted export is not mistaken for
    a whole one, and its files are refused as foreign until removed)."""
    text = "\n".join([f"{HEADER}: {what}", *sorted(str(f.relative_to(out)) for f in files)]) + "\n"
    return write(out, MARKER, text.encode())


__all__ = ["MARKER", "finish", "prepare", "write"]
