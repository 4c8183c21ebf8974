"""Copies kept before copies recorded themselves (no kept.json): ``keep_campaign.py --record`` gives
them one, after which they read as kept and a rerun regenerates them, checked on the values they
keep even where today's tables hold more or renamed columns."""

import json
import pathlib
import shutil

import pandas as pd
import pytest
from campaign_cli import CAMPAIGN, cli

from devlearn.campaign.kept import regenerated_difference, shared_column_difference
from devlearn.provenance import cpu_model
from devlearn.results import parquet_bytes
from devlearn.rundir import file_seal

ROOT = pathlib.Path(__file__).resolve().parent.parent

@pytest.fixture
def tools(monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT))  # the benchmarks are scripts of the checkout, not of the package
    from benchmarks import keep_campaign

    return keep_campaign


@pytest.fixture
def spec_file(tmp_path):
    f = tmp_path / "old.toml"
    f.write_text(CAMPAIGN)
    return f


@pytest.fixture
def done(spec_file, tmp_path, capsys):
    code, _, err = cli(["campaign", spec_file, "--out", tmp_path / "c", "--no-progress"], capsys)
    assert code == 0, err
    return tmp_path / "c"


def _tables(path: pathlib.Path) -> dict:
    return {str(f.relative_to(path)): f.read_bytes() for f in sorted((path / "dataset").rglob("*.parquet"))}


def _old_copy(done, tools, dest, with_run_dirs: bool) -> pathlib.Path:
    """A copy as studies kept them before kept.json: the dataset's iterations and runs tables, the
    per-rollout checksums, and (later copies) trimmed run directories."""
    tools.keep(done, dest)
    (dest / "kept.json").unlink()
    if not with_run_dirs:
        shutil.rmtree(dest / "runs")
    return dest


def _rename_to_old_names(f: pathlib.Path) -> None:
    """Write an iterations table as devlearn wrote it before the run's best had one name."""
    df = pd.read_parquet(f).rename(columns={"best_fitness": "global_best_fitness"})
    f.write_bytes(parquet_bytes(df.rename(columns={"batch_max_fitness": "best_fitness"})))


@pytest.mark.parametrize("with_run_dirs", [True, False])
def test_an_old_copy_recorded_reads_as_kept_and_regenerates(done, tools, spec_file, tmp_path, capsys, with_run_dirs):
    before = _tables(done)
    old = _old_copy(done, tools, tmp_path / "old", with_run_dirs)
    code, _, err = cli(["report", old, "--format", "md", "--out", tmp_path / "r"], capsys)
    assert code == 1 and "missing or damaged" in err  # what such a copy read as before it was recorded

    tools.record(old)
    record = json.loads((old / "kept.json").read_text())
    assert record["recorded"]["how"] and len(record["runs"]) == 2
    code, _, err = cli(["report", old, "--format", "md", "--out", tmp_path / "r"], capsys)
    assert code == 2 and "kept copy" in err and "missing or damaged" not in err

    code, out, err = cli(["campaign", spec_file, "--out", old, "--no-progress"], capsys)
    assert code == 0, err
    result = json.loads(out)
    assert result["complete"] and result["repaired"] == [] and len(result["regenerated"]) == 2
    assert _tables(old) == before
    code, _, err = cli(["report", old, "--format", "md", "--out", tmp_path / "r"], capsys)
    assert code == 0, err


def test_an_old_copy_in_old_column_names_regenerates_on_its_values(done, tools, spec_file, tmp_path, capsys):
    old = _old_copy(done, tools, tmp_path / "old", with_run_dirs=True)
    for f in (old / "dataset" / "iterations").rglob("*.parquet"):
        _rename_to_old_names(f)
    tools.record(old)
    code, out, err = cli(["campaign", spec_file, "--out", old, "--no-progress"], capsys)
    assert code == 0, err
    assert len(json.loads(out)["regenerated"]) == 2


def test_an_old_copy_whose_kept_value_differs_is_not_reproduced(done, tools, spec_file, tmp_path, capsys):
    old = _old_copy(done, tools, tmp_path / "old", with_run_dirs=False)
    f = sorted((old / "dataset" / "iterations").rglob("*.parquet"))[0]
    df = pd.read_parquet(f)
    df.loc[0, "psi"] += 1e-9
    f.write_bytes(parquet_bytes(df))
    tools.record(old)  # sealed as found: the copy itself is whole, its values are not the rerun's
    for _ in range(2):  # and again: the run that is not the kept one is never sealed as it
        code, out, err = cli(["campaign", spec_file, "--out", old, "--no-progress"], capsys)
        result = json.loads(out)
        assert code != 0 and len(result["failed"]) == 1
        why = next(iter(result["failed"].values()))
        assert "NotReproducedError" in why and "differs in column psi (by up to 1e-09, relative" in why
        assert "written by devlearn" in why and "MuJoCo" in why
        assert "one CPU model" in why and f"on {cpu_model() or 'an unrecorded CPU'}" in why  # the rerun's CPU
    assert len(list((old / "verified").glob("*.json"))) == 1


def test_recording_refuses_a_copy_that_records_itself_or_lacks_its_checksums(done, tools, tmp_path):
    kept = tmp_path / "kept"
    tools.keep(done, kept)
    with pytest.raises(SystemExit, match="kept.json: exists"):
        tools.record(kept)
    (kept / "kept.json").unlink()
    (kept / "dataset" / "evaluations.sha256").unlink()
    with pytest.raises(SystemExit, match="holds no dataset/evaluations.sha256"):
        tools.record(kept)


def test_recording_refuses_uncommitted_changes_in_git(done, tools, tmp_path):
    import subprocess

    old = _old_copy(done, tools, tmp_path / "repo" / "old", with_run_dirs=True)
    git = ["git", "-C", str(tmp_path / "repo"), "-c", "user.name=t", "-c", "user.email=t@t"]
    subprocess.run([*git, "init", "-q"], check=True)
    subprocess.run([*git, "add", "."], check=True)
    subprocess.run([*git, "commit", "-qm", "kept"], check=True)
    f = sorted((old / "dataset" / "runs").rglob("*.parquet"))[0]
    f.write_bytes(f.read_bytes() + b"x")
    with pytest.raises(SystemExit, match="uncommitted changes"):
        tools.record(old)
    subprocess.run([*git, "checkout", "-q", "--", "."], check=True)
    tools.record(old)
    head = subprocess.run([*git, "rev-parse", "HEAD"], capture_output=True, text=True, check=True).stdout.strip()
    assert json.loads((old / "kept.json").read_text())["recorded"]["git_commit"] == head


def test_the_comparison_rules(tmp_path):
    df = pd.DataFrame({"a": [1.0, float("nan")], "b": [1, 2]})
    kept, same, more, fewer, other = (tmp_path / f"{n}.parquet" for n in ("kept", "same", "more", "fewer", "other"))
    kept.write_bytes(parquet_bytes(df))
    same.write_bytes(parquet_bytes(df))
    more.write_bytes(parquet_bytes(df.assign(c=0.5)))
    fewer.write_bytes(parquet_bytes(df[["a"]]))
    other.write_bytes(parquet_bytes(df.assign(b=[1, 3])))
    assert shared_column_difference(more, kept) is None  # a column added since: the kept values are there
    assert shared_column_difference(fewer, kept) == "lacks the kept column b"
    assert shared_column_difference(other, kept) == "differs in column b (by up to 1, relative 0.5)"
    seal = file_seal(kept)
    assert regenerated_difference(same, seal, None) is None  # byte for byte
    assert regenerated_difference(tmp_path / "gone.parquet", seal, kept) == "missing"
    assert regenerated_difference(more, {"sha256": seal["sha256"]}, None) is not None  # c is not a known addition
    assert regenerated_difference(more, {"sha256": seal["sha256"]}, None, added=("c",)) is None
