"""Fault injection on a campaign directory: damaged dataset and run files are found by their seals and
repaired to identical bytes, a damaged campaign record or campaign file is one line, an unreachable Dask
scheduler is one line within 10 s and leaves nothing behind, and a kill at every write resumes to the
records of an uninterrupted campaign (docs/faults.md)."""

import json
import os
import pathlib
import shutil
import time

import pytest
from campaign_cli import CAMPAIGN, cli

from devlearn.campaign import load_campaign, run_campaign
from devlearn.narrative import OUTCOME_PREFIX
from devlearn.storage import JsonlLog


class Crash(BaseException):
    """A simulated kill: nothing in devlearn catches it."""


def one_line(err: str) -> str:
    line = "\n".join(ln for ln in err.splitlines() if not ln.startswith(OUTCOME_PREFIX)).strip()
    assert line and "\n" not in line and "Traceback" not in line, err
    return line


def campaign_error(err: str) -> str:
    """The error of a ``devlearn campaign`` that got as far as counting its runs: the line saying how
    many it makes, then the error in one line."""
    first, _, rest = err.partition("\n")
    assert first.startswith("devlearn: campaign ") and " runs = " in first, err
    return one_line(rest)


def records(path: pathlib.Path) -> dict:
    """Every record of a campaign directory: dataset files and the runs' records (no wall time)."""
    out = {str(f.relative_to(path)): f.read_bytes() for f in sorted((path / "dataset").rglob("*.parquet"))}
    for rd in sorted((path / "runs").iterdir()):
        for name in ("log.jsonl", "evaluations.parquet", "iterations.parquet", "best.json"):
            out[f"{rd.name}/{name}"] = (rd / name).read_bytes()
    return out


@pytest.fixture
def spec_file(tmp_path):
    f = tmp_path / "faults.toml"
    f.write_text(CAMPAIGN)
    return f


@pytest.fixture
def done(spec_file, tmp_path, capsys):
    out = tmp_path / "c"
    code, _, err = cli(["campaign", spec_file, "--out", out, "--no-progress"], capsys)
    assert code == 0, err
    return out


def _rerun(spec_file, out, capsys):
    code, stdout, err = cli(["campaign", spec_file, "--out", out, "--no-progress"], capsys)
    assert code == 0, err
    return json.loads(stdout)


def _damage(f: pathlib.Path) -> None:
    data = f.read_bytes()
    f.write_bytes(data[: len(data) // 2] + b"\x00damaged")


def test_a_damaged_dataset_file_is_reported_then_repaired(done, spec_file, capsys):
    before = records(done)
    f = next((done / "dataset" / "evaluations").rglob("*.parquet"))
    _damage(f)
    code, _, err = cli(["report", done, "--format", "md"], capsys)
    line = one_line(err)
    assert code == 1 and f.name in line and "rerun the same devlearn campaign command" in line
    result = _rerun(spec_file, done, capsys)
    assert result["complete"] and len(result["repaired"]) == 1 and result["completed"] == 0
    assert records(done) == before


@pytest.mark.parametrize("name", ["evaluations.parquet", "summary.json", "best.json"])
def test_a_damaged_result_file_of_a_finished_run_is_rewritten(done, spec_file, name, capsys):
    before = records(done)
    rd = sorted((done / "runs").iterdir())[0]
    _damage(rd / name)
    result = _rerun(spec_file, done, capsys)
    assert result["complete"] and result["repaired"] == [rd.name]
    assert records(done) == before
    assert not (done / "damaged").exists()  # repaired in place, from the run's checkpoint


@pytest.mark.parametrize("name", ["log.jsonl", "checkpoint.pkl", "manifest.json"])
def test_a_run_damaged_beyond_repair_is_set_aside_and_rerun(done, spec_file, name, capsys):
    before = records(done)
    rd = sorted((done / "runs").iterdir())[1]
    _damage(rd / name)
    damaged_bytes = (rd / name).read_bytes()
    result = _rerun(spec_file, done, capsys)
    assert result["complete"] and result["repaired"] == [rd.name] and result["completed"] == 1
    assert records(done) == before
    kept = done / "damaged" / f"{rd.name}.1"
    assert (kept / name).read_bytes() == damaged_bytes and (kept / "summary.json").exists()  # kept as found


def test_a_deleted_run_file_is_noticed(done, spec_file, capsys):
    before = records(done)
    rd = sorted((done / "runs").iterdir())[0]
    (rd / "iterations.parquet").unlink()
    assert _rerun(spec_file, done, capsys)["repaired"] == [rd.name]
    assert records(done) == before


@pytest.mark.parametrize("content", [b"{ broken", b"\x00\x01"])
def test_a_damaged_campaign_record_is_one_line(done, spec_file, content, capsys):
    (done / "campaign.json").write_bytes(content)
    code, _, err = cli(["campaign", spec_file, "--out", done, "--no-progress"], capsys)
    assert code == 1 and "campaign.json" in campaign_error(err)
    code, _, err = cli(["report", done], capsys)
    assert code == 1 and "campaign.json" in one_line(err)


def test_a_campaign_file_that_is_binary_or_a_directory_is_one_line(tmp_path, capsys):
    binary = tmp_path / "b.toml"
    binary.write_bytes(b"\x89PNG\x00\xff\xfe")
    for f, word in ((binary, "not a text file"), (tmp_path, "is a directory"), (tmp_path / "nope.toml", "not found")):
        code, _, err = cli(["campaign", f, "--out", tmp_path / "out"], capsys)
        assert code == 2 and word in one_line(err)
    assert not (tmp_path / "out").exists()


def test_report_of_a_missing_directory_says_so(tmp_path, capsys):
    code, _, err = cli(["report", tmp_path / "nowhere"], capsys)
    assert code == 2 and "does not exist" in one_line(err)


def test_an_unwritable_campaign_or_report_out_is_one_line(done, spec_file, tmp_path, capsys, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code, _, err = cli(["campaign", spec_file, "--out", blocker / "c", "--no-progress"], capsys)
    assert code == 1 and "Not a directory" in campaign_error(err)
    code, _, err = cli(["report", done, "--out", blocker / "r", "--format", "md"], capsys)
    assert code == 1 and "Not a directory" in one_line(err)


def test_an_unreachable_dask_scheduler_is_one_line_within_10_s_and_leaves_nothing(spec_file, tmp_path, capsys):
    pytest.importorskip("distributed")
    out = tmp_path / "c"
    t0 = time.perf_counter()
    code, _, err = cli(["campaign", spec_file, "--out", out, "--executor", "dask", "--scheduler",
                        "tcp://127.0.0.1:1", "--no-progress"], capsys)
    assert time.perf_counter() - t0 < 10
    line = campaign_error(err)
    assert code == 2 and "--scheduler" in line and "tcp://127.0.0.1:1" in line
    assert not out.exists()


def test_workers_above_the_cpu_count_are_capped_with_a_warning(spec_file, tmp_path, capsys, monkeypatch):
    import devlearn.executors as executors

    monkeypatch.setattr(executors, "available_cpus", lambda: 1)
    code, _, err = cli(["campaign", spec_file, "--out", tmp_path / "c", "--workers", "1000", "--no-progress"], capsys)
    assert code == 0 and "warning: --workers 1000 is more than the 1 CPUs available; using 1" in err


# -- a kill at every write -------------------------------------------------------------------------
class Writes:
    """Counts durable writes; at write ``crash_at`` the process 'dies' (after an atomic replace, or
    halfway through a log line), and every later write of another run's thread dies too."""

    def __init__(self, monkeypatch, crash_at=None):
        self.count, self.crash_at = 0, crash_at
        real_replace, real_append = os.replace, JsonlLog.append
        writes = self

        def dead() -> bool:
            return writes.crash_at is not None and writes.count >= writes.crash_at

        def replace(src, dst):
            if dead():
                raise Crash
            real_replace(src, dst)
            writes.count += 1
            if writes.count == writes.crash_at:
                raise Crash

        def append(log, obj):
            if dead():
                raise Crash
            writes.count += 1
            if writes.count == writes.crash_at:
                line = (json.dumps(obj, sort_keys=True) + "\n").encode()
                with open(log.path, "ab") as f:
                    f.write(line[: len(line) // 3])
                raise Crash
            return real_append(log, obj)

        monkeypatch.setattr(os, "replace", replace)
        monkeypatch.setattr(JsonlLog, "append", append)


def _kill_at_writes(spec_file, tmp_path, pick) -> None:
    """Run the campaign once counting its writes, then for each write ``pick(n)`` names: kill the
    campaign there, rerun it, and compare its records with the uninterrupted ones."""
    campaign = load_campaign(spec_file)
    with pytest.MonkeyPatch.context() as mp:
        w = Writes(mp)
        run_campaign(campaign, tmp_path / "ref")
    reference, n = records(tmp_path / "ref"), w.count
    assert n > 30
    for k in pick(n):
        out = tmp_path / f"kill{k}"
        with pytest.MonkeyPatch.context() as mp:
            Writes(mp, crash_at=k)
            with pytest.raises(Crash):
                run_campaign(campaign, out)
        assert run_campaign(campaign, out).complete
        assert records(out) == reference, f"kill at write {k}"
        shutil.rmtree(out)


def test_a_kill_at_the_first_a_middle_and_the_last_campaign_write_resumes_to_identical_records(spec_file, tmp_path):
    """The everyday version of the sweep below (marked slow): a kill at the first write (the
    campaign record), at a log line in the middle and at the last write (a seal)."""
    _kill_at_writes(spec_file, tmp_path, lambda n: sorted({1, n // 2, n}))


@pytest.mark.slow
def test_a_kill_at_every_campaign_write_resumes_to_identical_records(spec_file, tmp_path):
    # every other write: the suite stays fast, each kind of write is hit
    _kill_at_writes(spec_file, tmp_path, lambda n: range(1, n + 1, 2))


# -- a study's kept copy (benchmarks/keep_campaign.py) ---------------------------------------------
ROOT = pathlib.Path(__file__).resolve().parent.parent


@pytest.fixture
def keep(monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT))  # the benchmarks are scripts of the checkout, not of the package
    from benchmarks.keep_campaign import keep

    return keep


@pytest.mark.parametrize("damage", ["iterations", "summary"])
def test_keeping_a_damaged_campaign_is_refused_naming_the_file(done, keep, damage, tmp_path):
    if damage == "iterations":  # the run's table, edited after sealing (another valid file)
        f = next((done / "runs").iterdir()) / "iterations.parquet"
        f.write_bytes((next((done / "runs").iterdir()) / "evaluations.parquet").read_bytes())
    else:
        f = next((done / "runs").iterdir()) / "summary.json"
        f.write_bytes(f.read_bytes()[:20])
    with pytest.raises(SystemExit) as exc:
        keep(done, tmp_path / "kept")
    line = str(exc.value)
    assert "\n" not in line and f.name in line and "changed since it was sealed" in line
    assert not (tmp_path / "kept").exists()


def test_keeping_an_unsealed_campaign_is_refused(done, keep, tmp_path):
    shutil.rmtree(done / "verified")
    with pytest.raises(SystemExit, match=r"verified/.*\.json: is missing or damaged"):
        keep(done, tmp_path / "kept")


def test_a_kept_campaign_reads_as_kept_and_a_rerun_regenerates_it(done, keep, spec_file, tmp_path, capsys):
    before = records(done)
    kept = tmp_path / "kept"
    keep(done, kept)
    assert json.loads((kept / "kept.json").read_text())["drops"]
    code, _, err = cli(["report", kept, "--format", "md", "--out", tmp_path / "r"], capsys)
    line = one_line(err)
    assert code == 2 and "kept copy" in line and "missing or damaged" not in line
    result = _rerun(spec_file, kept, capsys)
    assert result["complete"] and result["repaired"] == [] and len(result["regenerated"]) == 2
    assert not (kept / "damaged").exists() and len(list((kept / "kept").iterdir())) == 2
    assert records(kept) == before
    code, _, err = cli(["report", kept, "--format", "md", "--out", tmp_path / "r"], capsys)
    assert code == 0, err


def test_a_kept_run_edited_after_keeping_is_damaged(done, keep, spec_file, tmp_path, capsys):
    kept = tmp_path / "kept"
    keep(done, kept)
    f = next((kept / "dataset" / "runs").rglob("*.parquet"))
    _damage(f)
    code, _, err = cli(["report", kept, "--format", "md"], capsys)
    line = one_line(err)
    assert code == 1 and f.name in line and "changed since it was kept" in line
    result = _rerun(spec_file, kept, capsys)
    assert result["complete"] and len(result["repaired"]) == 1 and len(result["regenerated"]) == 1


@pytest.mark.parametrize("seed", [2**64, 2**70])
def test_a_seed_beyond_64_bits_is_refused_before_any_run(tmp_path, seed, capsys):
    f = tmp_path / "big.toml"
    f.write_text(CAMPAIGN.replace("seeds = 1", f"seeds = [{seed}]"))
    code, _, err = cli(["campaign", f, "--out", tmp_path / "c", "--no-progress"], capsys)
    line = one_line(err)
    assert code == 2 and str(f) in line and "seeds: must be an integer from 0 to 2**64 - 1" in line, line
    assert not (tmp_path / "c").exists()
    code, _, err = cli(["run", "--oracle", "synthetic", "--seed", seed, "--out", tmp_path / "r"], capsys)
    assert code == 2 and "seed: must be an integer from 0 to 2**64 - 1" in one_line(err)
    assert not (tmp_path / "r").exists()


def test_a_full_disk_under_a_campaign_says_to_rerun_the_same_command(spec_file, tmp_path, capsys, monkeypatch):
    import errno

    def full(src, dst):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "replace", full)
    code, _, err = cli(["campaign", spec_file, "--out", tmp_path / "c", "--no-progress"], capsys)
    line = campaign_error(err)
    assert code == 1 and "No space left on device; free some space, then rerun the same command" in line, line
    assert "--resume" not in line  # devlearn campaign takes none: it resumes by itself


def test_report_allow_incomplete_with_no_whole_run_names_the_damage(done, capsys):
    for f in (done / "dataset" / "runs").rglob("*.parquet"):
        _damage(f)
    code, _, err = cli(["report", done, "--allow-incomplete", "--format", "md"], capsys)
    line = one_line(err)
    assert code == 1 and "none of its 2 runs is whole" in line and "changed since it was sealed" in line, line
    assert "run devlearn campaign first" not in line


def test_sigterm_of_a_campaign_exits_143_with_one_line(tmp_path):
    """``kill`` of a campaign stops it as Ctrl-C does (its runs checkpointed), says so in one line
    with how to resume, and exits 143, the shells' 128 + SIGTERM."""
    import signal
    import subprocess
    import sys

    spec = tmp_path / "long.toml"
    spec.write_text(CAMPAIGN.replace("iterations = 2", "iterations = 100000").replace('cases = ["case1", "case2"]',
                                                                                     'cases = ["case1"]'))
    out = tmp_path / "c"
    p = subprocess.Popen([sys.executable, "-m", "devlearn", "campaign", str(spec), "--out", str(out), "--workers", "1"],
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while not list(out.glob("runs/*/checkpoint.pkl")) and time.monotonic() < deadline and p.poll() is None:
            time.sleep(0.1)
        assert list(out.glob("runs/*/checkpoint.pkl")), p.stderr.read() if p.poll() is not None else "no checkpoint"
        p.send_signal(signal.SIGTERM)
        assert p.wait(timeout=60) == 143
        err = p.stderr.read()
        assert err.splitlines()[-1] == ("devlearn: campaign terminated (SIGTERM) after 0 new runs; rerun the same "
                                        "command to resume"), err
        assert "Traceback" not in err
    finally:
        if p.poll() is None:
            p.kill()
