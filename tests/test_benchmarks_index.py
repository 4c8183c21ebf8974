"""benchmarks/README.md indexes every script and campaign file of ``benchmarks/``: a file a reader
cannot find from the index is a measurement nobody knows how to rerun."""

from pathlib import Path

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def unindexed(readme: str, folder: Path) -> list[str]:
    """The scripts and campaign files of ``folder`` that ``readme`` does not link as ``[`name`](name)``."""
    names = sorted(p.name for p in folder.iterdir() if p.suffix in (".py", ".toml") and p.name != "__init__.py")
    return [n for n in names if f"[`{n}`]({n})" not in readme]


def test_every_benchmark_file_is_in_the_index():
    assert unindexed((BENCHMARKS / "README.md").read_text(), BENCHMARKS) == []


def test_a_file_missing_from_the_index_is_named(tmp_path):
    (tmp_path / "a.py").write_text("")
    (tmp_path / "b.toml").write_text("")
    (tmp_path / "__init__.py").write_text("")
    assert unindexed("[`a.py`](a.py)", tmp_path) == ["b.toml"]
