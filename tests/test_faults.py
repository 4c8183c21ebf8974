"""Fault injection on a run directory: truncated, corrupt, deleted and foreign files, OS errors (read-only,
disk full) and a kill at every write. Each fault gets one line and the documented exit status, no earlier
record changes, and a repairable run resumes to the records of an uninterrupted one (docs/faults.md)."""

import errno
import json
import os
import pathlib
import pickle
import shutil

import pytest

from devlearn.cli import main
from devlearn.narrative import OUTCOME_PREFIX
from devlearn.run import RunConfig, run
from devlearn.rundir import file_seal
from devlearn.storage import JsonlLog

CFG = RunConfig(oracle="synthetic", optimizer_options={"initial_samples": "6", "batch_size": "3"}, iterations=3,
                seed=2)
ARGS = ["run", "--oracle", "synthetic", "--optimizer-opt", "initial_samples=6", "--optimizer-opt", "batch_size=3",
        "--iterations", "3", "--seed", "2", "--no-progress"]
RECORDS = ("log.jsonl", "evaluations.parquet", "iterations.parquet", "best.json")


class Crash(BaseException):
    """A simulated kill: nothing in devlearn catches it."""


def cli(args, capsys):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def resume(path, capsys):
    return cli([*ARGS, "--out", path, "--resume"], capsys)


def one_line(err: str) -> str:
    line = "\n".join(ln for ln in err.splitlines() if not ln.startswith(OUTCOME_PREFIX)).strip()
    assert line and "\n" not in line and "Traceback" not in line, err
    return line


def records(path: pathlib.Path) -> dict:
    out = {name: (path / name).read_bytes() for name in RECORDS}
    summary = json.loads((path / "summary.json").read_text())
    summary.pop("wall_time_s")
    out["summary"] = summary
    return out


def files(path: pathlib.Path) -> dict:
    return {f.name: f.read_bytes() for f in path.iterdir() if f.is_file()}


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    path = tmp_path_factory.mktemp("faults") / "ref"
    run(CFG, path)
    return records(path)


@pytest.fixture
def cut(tmp_path, run_interrupted):
    """A run stopped after iteration 2 (three log lines, checkpointed)."""
    path = tmp_path / "cut"
    run_interrupted(CFG, path, at=2)
    return path


# -- the log ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("tail", [b'{"iteration": 3, "candi', b"garbage\n", b"\x00\xff\n{}\n"])
def test_a_torn_or_corrupt_tail_is_cut_back_to_the_checkpoint(cut, tail, reference, capsys):
    with open(cut / "log.jsonl", "ab") as f:
        f.write(tail)
    code, _, err = resume(cut, capsys)
    assert code == 0, err
    assert records(cut) == reference


def test_a_corrupt_middle_line_is_refused_and_nothing_changes(cut, capsys):
    lines = (cut / "log.jsonl").read_bytes().splitlines(keepends=True)
    lines[1] = b"this line was damaged\n"
    (cut / "log.jsonl").write_bytes(b"".join(lines))
    before = files(cut)
    code, _, err = resume(cut, capsys)
    line = one_line(err)
    assert code == 1 and "log.jsonl" in line and "line 2" in line and "--out" in line
    assert files(cut) == before
    # evaluating the run's best refuses the damaged run the same way: its best is not trusted
    code, _, err = cli(["evaluate", "--oracle", "synthetic", "--params", cut], capsys)
    assert code == 1 and one_line(err) == line
    assert files(cut) == before


def test_a_valid_but_edited_line_is_refused(cut, capsys):
    rows = (cut / "log.jsonl").read_text().splitlines(keepends=True)
    row = json.loads(rows[1])
    row["best_fitness"] = 99.0
    rows[1] = json.dumps(row, sort_keys=True) + "\n"
    (cut / "log.jsonl").write_text("".join(rows))
    before = files(cut)
    code, _, err = resume(cut, capsys)
    assert code == 1 and "log.jsonl" in one_line(err)
    assert files(cut) == before


def test_a_log_shorter_than_its_checkpoint_is_refused(cut, capsys):
    data = (cut / "log.jsonl").read_bytes()
    (cut / "log.jsonl").write_bytes(data[: data.index(b"\n") + 1])
    before = files(cut)
    code, _, err = resume(cut, capsys)
    assert code == 1 and "shorter than its checkpoint" in one_line(err)
    assert files(cut) == before


def test_a_deleted_log_is_refused(cut, capsys):
    (cut / "log.jsonl").unlink()
    before = files(cut)
    code, _, err = resume(cut, capsys)
    assert code == 1 and "log.jsonl" in one_line(err) and "missing" in err
    assert files(cut) == before


@pytest.mark.parametrize("name", ["summary.json", "best.json", "evaluations.parquet", "iterations.parquet"])
def test_a_damaged_result_of_a_finished_run_is_rewritten_on_resume(name, tmp_path, reference, capsys):
    out = tmp_path / "r"
    assert cli([*ARGS, "--out", out], capsys)[0] == 0
    data = (out / name).read_bytes()
    (out / name).write_bytes(data[: len(data) // 2])
    code, _, err = cli(["evaluate", "--oracle", "synthetic", "--params", out], capsys)
    assert code == 1 and name in one_line(err) and "--resume" in err  # the seal finds it, whichever file
    code, _, err = resume(out, capsys)
    assert code == 0 and f"{name} differed from the run's seal; rewritten from the checkpoint" in one_line(err)
    assert records(out) == reference


# -- the checkpoint and the manifest ---------------------------------------------------------------
def test_a_deleted_checkpoint_is_refused_and_the_log_kept(cut, capsys):
    (cut / "checkpoint.pkl").unlink()
    before = files(cut)
    code, _, err = resume(cut, capsys)
    line = one_line(err)
    assert code == 1 and "checkpoint.pkl" in line and "missing" in line
    assert files(cut) == before


@pytest.mark.parametrize("damage", ["truncated", "empty", "garbage"])
def test_a_damaged_checkpoint_is_refused_before_unpickling(cut, damage, capsys):
    data = (cut / "checkpoint.pkl").read_bytes()
    (cut / "checkpoint.pkl").write_bytes({"truncated": data[:len(data) // 2], "empty": b"",
                                          "garbage": b"\x80\x05garbage"}[damage])
    before = files(cut)
    code, _, err = resume(cut, capsys)
    line = one_line(err)
    assert code == 1 and "checkpoint.pkl" in line and "not the checkpoint this run directory wrote" in line
    assert files(cut) == before


class _Touch:
    """A pickle that creates a file when it is loaded: proof that the checkpoint was not unpickled."""

    def __init__(self, path):
        self.path = pathlib.Path(path)

    def __reduce__(self):
        return (pathlib.Path.touch, (self.path,))


def test_a_foreign_checkpoint_is_never_unpickled(cut, tmp_path, run_interrupted, capsys):
    marker = tmp_path / "code-ran"
    (cut / "checkpoint.pkl").write_bytes(pickle.dumps(_Touch(marker)))
    code, _, err = resume(cut, capsys)
    assert code == 1 and "not the checkpoint" in one_line(err)
    assert not marker.exists()
    other = tmp_path / "other"  # a genuine checkpoint of another run directory is refused too
    run_interrupted(CFG, other, at=2)
    shutil.copy(other / "checkpoint.pkl", cut / "checkpoint.pkl")
    code, _, err = resume(cut, capsys)
    assert code == 1 and "copied from elsewhere" in one_line(err)


@pytest.mark.parametrize("content", [b"not json", b"[1, 2]", b"\xff\xfe"])
def test_a_damaged_manifest_is_one_line(cut, content, capsys):
    (cut / "manifest.json").write_bytes(content)
    before = files(cut)
    code, _, err = resume(cut, capsys)
    assert code == 1 and "manifest.json" in one_line(err)
    assert files(cut) == before


def test_temp_files_of_a_killed_atomic_write_are_ignored(cut, reference, capsys):
    (cut / ".checkpoint.pkl.k1l2.tmp").write_bytes(b"half a pickle")
    (cut / ".manifest.json.x9.tmp").write_bytes(b"{")
    code, _, err = resume(cut, capsys)
    assert code == 0, err
    assert records(cut) == reference
    assert not list(cut.glob(".*.tmp"))


def test_a_run_killed_while_writing_its_manifest_starts_afresh(tmp_path, reference, capsys):
    out = tmp_path / "r"
    out.mkdir()
    (out / ".manifest.json.abc.tmp").write_text('{"config"')
    code, _, err = resume(out, capsys)
    assert code == 0, err
    assert records(out) == reference


def test_a_run_directory_of_the_layout_before_hashes_still_resumes(cut, reference, capsys):
    manifest = json.loads((cut / "manifest.json").read_text())
    for key in ("layout", "checkpoint", "robot"):
        del manifest[key]
    (cut / "manifest.json").write_text(json.dumps(manifest))
    ck = pickle.loads((cut / "checkpoint.pkl").read_bytes())
    del ck["log_size"], ck["log_sha256"]
    (cut / "checkpoint.pkl").write_bytes(pickle.dumps(ck))
    with open(cut / "log.jsonl", "ab") as f:
        f.write(b'{"torn')
    code, _, err = resume(cut, capsys)
    assert code == 0, err
    assert records(cut) == reference


# -- a kill at every write -------------------------------------------------------------------------
class Writes:
    """Counts the durable writes (atomic replaces and log appends); at write ``crash_at`` a log append
    is torn halfway, or an atomic file is left replaced, and the process 'dies'."""

    def __init__(self, monkeypatch, crash_at: int | None = None, error: OSError | None = None):
        self.count, self.crash_at, self.error = 0, crash_at, error
        real_replace, real_append = os.replace, JsonlLog.append
        writes = self

        def replace(src, dst):
            if writes._hit() and writes.error is not None:
                raise writes.error
            real_replace(src, dst)
            if writes.count == writes.crash_at and writes.error is None:
                raise Crash

        def append(log, obj):
            if writes._hit():
                line = (json.dumps(obj, sort_keys=True) + "\n").encode()
                with open(log.path, "ab") as f:
                    f.write(line[: len(line) // 2])
                raise writes.error or Crash
            return real_append(log, obj)

        monkeypatch.setattr(os, "replace", replace)
        monkeypatch.setattr(JsonlLog, "append", append)

    def _hit(self) -> bool:
        self.count += 1
        return self.count == self.crash_at


def _write_count(tmp_path) -> int:
    with pytest.MonkeyPatch.context() as mp:
        w = Writes(mp)
        run(CFG, tmp_path / "count")
    return w.count


def test_a_kill_at_every_write_resumes_to_identical_records(tmp_path, reference):
    n = _write_count(tmp_path)
    assert n >= 15  # manifest, 4 x (log line, manifest, checkpoint), the first confirmation, 4 results
    for k in range(1, n + 1):
        out = tmp_path / f"kill{k}"
        with pytest.MonkeyPatch.context() as mp:
            Writes(mp, crash_at=k)
            with pytest.raises(Crash):
                run(CFG, out)
        run(CFG, out, resume=True)
        assert records(out) == reference, f"kill at write {k}"


@pytest.mark.parametrize("at", [2, 4, 16])  # the first log line, a checkpoint, finalize
def test_disk_full_is_one_line_exit_1_and_resume_completes_identically(at, tmp_path, reference, capsys,
                                                                       monkeypatch):
    out = tmp_path / "full"
    with pytest.MonkeyPatch.context() as mp:
        Writes(mp, crash_at=at, error=OSError(errno.ENOSPC, "No space left on device", str(out / "x")))
        code, _, err = cli([*ARGS, "--out", out], capsys)
    line = one_line(err)
    assert code == 1 and "No space left on device" in line and "--resume" in line
    logged = (out / "log.jsonl").read_bytes() if (out / "log.jsonl").exists() else b""
    complete = logged[: logged.rfind(b"\n") + 1]
    assert reference["log.jsonl"].startswith(complete)  # no earlier record changed
    code, _, err = resume(out, capsys)
    assert code == 0, err
    assert records(out) == reference


def test_an_unwritable_out_is_one_line_exit_1(tmp_path, capsys, monkeypatch):
    blocker = tmp_path / "a-file"
    blocker.write_text("x")
    code, _, err = cli([*ARGS, "--out", blocker / "run"], capsys)
    assert code == 1 and "Not a directory" in one_line(err)

    def denied(self, *a, **k):
        raise PermissionError(errno.EACCES, "Permission denied", str(self))

    monkeypatch.setattr(pathlib.Path, "mkdir", denied)
    code, _, err = cli([*ARGS, "--out", tmp_path / "ro" / "run"], capsys)
    line = one_line(err)
    assert code == 1 and "Permission denied" in line and "writable" in line
    assert not (tmp_path / "ro").exists()


# -- what the user sees around it -------------------------------------------------------------------
def test_debug_shows_the_traceback(tmp_path, capsys, monkeypatch):
    (tmp_path / "r").mkdir()
    (tmp_path / "r" / "x").write_text("x")
    with pytest.raises(Exception, match="not empty"):
        main([*ARGS, "--out", str(tmp_path / "r"), "--debug"])
    with pytest.raises(Exception, match="not empty"):
        main(["--debug", *ARGS, "--out", str(tmp_path / "r")])
    monkeypatch.setenv("DEVLEARN_DEBUG", "1")
    with pytest.raises(Exception, match="not empty"):
        main([*ARGS, "--out", str(tmp_path / "r")])


def test_an_internal_error_is_one_line_that_asks_for_debug(tmp_path, capsys, monkeypatch):
    import devlearn.cli.run_cmd as run_cmd

    def broken(*a, **k):
        raise ZeroDivisionError("division by zero\nsecond line")

    monkeypatch.setattr(run_cmd, "run", broken)
    code, _, err = cli([*ARGS, "--out", tmp_path / "r"], capsys)
    line = one_line(err)
    assert code == 1 and "internal error" in line and "ZeroDivisionError" in line and "--debug" in line


def test_a_rerun_of_a_finished_run_says_so(tmp_path, capsys):
    out = tmp_path / "r"
    assert cli([*ARGS, "--out", out], capsys)[0] == 0
    before = files(out)
    code, stdout, err = resume(out, capsys)
    assert code == 0 and "already complete" in err and json.loads(stdout)["iterations"] == 3
    assert files(out) == before


def test_iterations_are_reported_as_asked(tmp_path, capsys):
    code, out, _ = cli([*ARGS, "--out", tmp_path / "r"], capsys)
    summary = json.loads(out)
    assert code == 0 and summary["iterations"] == 3 and summary["batches"] == 4
    assert summary["evaluations"] == 6 + 3 * 3


# -- two processes on one run directory -------------------------------------------------------------
HOLD = """
import sys
from devlearn.rundir import RunDirectory
with RunDirectory(sys.argv[1]).lock():
    print("held", flush=True)
    sys.stdin.read()  # until the test closes it
"""


@pytest.fixture
def held(cut):
    """The ``cut`` run directory with its lock held by another process (the test reads its pid)."""
    import subprocess
    import sys

    proc = subprocess.Popen([sys.executable, "-c", HOLD, str(cut)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            cwd=pathlib.Path(__file__).resolve().parent.parent)
    assert proc.stdout.readline().strip() == b"held"
    yield proc
    proc.stdin.close()
    proc.wait(timeout=30)


def test_a_run_directory_in_use_is_refused_naming_the_holder_and_nothing_is_written(cut, held, reference, capsys):
    before = files(cut)
    code, _, err = resume(cut, capsys)
    line = one_line(err)
    assert code == 1 and f"in use by another devlearn run (pid {held.pid})" in line and "--out" in line
    assert files(cut) == before  # not a byte appended to the log, nor a temp file cleared
    code, _, err = cli(["evaluate", "--oracle", "synthetic", "--params", cut], capsys)
    assert code == 0, err  # reading a run's best takes no lock
    held.stdin.close()
    held.wait(timeout=30)
    code, _, err = resume(cut, capsys)  # released with its holder
    assert code == 0, err
    assert records(cut) == reference


def test_a_new_run_into_a_directory_in_use_is_refused(tmp_path, capsys):
    from devlearn.errors import InUseError
    from devlearn.rundir import RunDirectory

    out = tmp_path / "r"
    with RunDirectory(out).lock():  # held by this thread: run() in another thread is refused
        import threading

        caught = []
        t = threading.Thread(target=lambda: caught.append(_raises(lambda: run(CFG, out))))
        t.start()
        t.join()
        assert isinstance(caught[0], InUseError) and f"pid {os.getpid()}" in str(caught[0])
        assert sorted(f.name for f in out.iterdir()) == [".run.lock"]
    run(CFG, out)  # a directory holding only the lock file of a dead or finished holder is empty


def _raises(fn):
    try:
        fn()
    except Exception as exc:  # noqa: BLE001 - the test inspects it
        return exc
    return None


def test_the_lock_is_reentrant_only_in_its_own_thread(tmp_path):
    import threading

    from devlearn.errors import InUseError
    from devlearn.locks import directory_lock

    with directory_lock(tmp_path, ".x.lock", "run", reentrant=True):
        with directory_lock(tmp_path, ".x.lock", "run", reentrant=True):
            pass
        other = []
        t = threading.Thread(target=lambda: other.append(
            _raises(lambda: directory_lock(tmp_path, ".x.lock", "run", reentrant=True).__enter__())))
        t.start()
        t.join()
        assert isinstance(other[0], InUseError)
        with pytest.raises(InUseError, match=rf"pid {os.getpid()}"):  # not reentrant: refused even here
            with directory_lock(tmp_path, ".x.lock", "run"):
                pass
    with directory_lock(tmp_path, ".x.lock", "campaign"):  # released by the outermost holder
        pass


def test_a_campaign_holds_the_lock_of_the_run_it_drives(tmp_path, monkeypatch):
    import threading

    import devlearn.campaign.engine as engine
    from devlearn.campaign import parse_campaign, run_campaign
    from devlearn.errors import InUseError
    from devlearn.rundir import RunDirectory

    refused = []
    real_run = engine.run

    def run_and_try_the_lock(config, out, **kw):
        check = kw["on_iteration"]

        def on_iteration(rec):
            if rec.iteration == 1:  # another thread (as another process would) is refused meanwhile
                t = threading.Thread(target=lambda: refused.append(_raises(lambda: RunDirectory(out).lock().__enter__())))
                t.start()
                t.join()
            check(rec)

        return real_run(config, out, **{**kw, "on_iteration": on_iteration})

    monkeypatch.setattr(engine, "run", run_and_try_the_lock)
    c = parse_campaign({"grid": {"oracle": "synthetic", "cases": ["case1"], "seeds": 2, "iterations": 2,
                                 "optimizers": [{"name": "hill-climber", "options": {"initial_samples": 3,
                                                                                      "batch_size": 2}}]}})
    res = run_campaign(c, tmp_path / "c")
    assert res.complete and len(refused) == 2 and all(isinstance(e, InUseError) for e in refused)


# -- a finished run is checked against its seal ------------------------------------------------------
@pytest.fixture
def finished(tmp_path, capsys):
    out = tmp_path / "done"
    assert cli([*ARGS, "--out", out], capsys)[0] == 0
    assert (out / "seal.json").is_file()
    return out


def _replace_line(path: pathlib.Path, k: int, new: bytes) -> None:
    lines = path.read_bytes().splitlines(keepends=True)
    lines[k] = new
    path.write_bytes(b"".join(lines))


def _edited(path: pathlib.Path, k: int, longer: bool) -> bytes:
    """Line ``k`` of the log as other valid JSON of the same iteration, longer or shorter."""
    row = json.loads(path.read_bytes().splitlines()[k])
    if longer:
        row["note"] = "x" * 40
    else:
        row["candidates"] = row["candidates"][:1]
    return (json.dumps(row, sort_keys=True) + "\n").encode()


@pytest.mark.parametrize("damage, expect", [
    ("garbage", "log.jsonl: line 2 is damaged (not the record of iteration 1)"),
    ("edited", "log.jsonl: line 2 was changed after its checkpoint was written"),
    ("appended", "log.jsonl: holds 2 bytes after the last iteration the run finished with"),
    ("checkpoint deleted", "checkpoint.pkl: is missing, but the run finished with it (see seal.json)"),
    ("log deleted", "log.jsonl: is missing, but the run finished with it (see seal.json)"),
    ("manifest edited", "manifest.json: is not the file the run finished with (its size or SHA-256 differs"),
])
def test_a_finished_run_with_a_damaged_log_checkpoint_or_manifest_is_refused(finished, damage, expect, capsys):
    log = finished / "log.jsonl"
    if damage == "garbage":
        _replace_line(log, 1, b"garbage\n")
    elif damage == "edited":
        _replace_line(log, 1, _edited(log, 1, longer=True))
    elif damage == "appended":
        with open(log, "ab") as f:
            f.write(b"{}")
    elif damage == "checkpoint deleted":
        (finished / "checkpoint.pkl").unlink()
    elif damage == "log deleted":
        log.unlink()
    else:
        manifest = json.loads((finished / "manifest.json").read_text())
        manifest["created"] = "2001-01-01T00:00:00+0000"
        (finished / "manifest.json").write_text(json.dumps(manifest))
    before = files(finished)
    code, _, err = resume(finished, capsys)
    line = one_line(err)
    assert code == 1 and expect in line and "already complete" not in line, line
    assert files(finished) == before
    code, _, err = cli(["evaluate", "--oracle", "synthetic", "--params", finished], capsys)
    assert code == 1 and one_line(err) == line  # its best is not read from a damaged run either


def test_an_edited_but_readable_result_of_a_finished_run_is_rewritten(finished, reference, capsys):
    best = json.loads((finished / "best.json").read_text())
    best["fitness"] = 99.0  # still valid JSON with params: only the seal finds it
    (finished / "best.json").write_text(json.dumps(best))
    code, _, err = resume(finished, capsys)
    assert code == 0 and "best.json differed from the run's seal; rewritten from the checkpoint" in one_line(err)
    assert records(finished) == reference


def _unseal(path: pathlib.Path) -> None:
    """Make a finished run look like one written before seals (layout 2: no seal.json, no line hashes)."""
    (path / "seal.json").unlink()
    manifest = json.loads((path / "manifest.json").read_text())
    manifest["layout"] = 2
    (path / "manifest.json").write_text(json.dumps(manifest))


def test_a_finished_run_without_a_seal_is_checked_as_far_as_it_can_be(finished, reference, capsys):
    _unseal(finished)
    before = files(finished)
    code, stdout, err = resume(finished, capsys)
    line = one_line(err)
    assert code == 0 and "already complete" in line and "no seal.json" in line and "were checked instead" in line
    assert json.loads(stdout)["iterations"] == 3 and files(finished) == before
    _replace_line(finished / "log.jsonl", 1, b"garbage\n")  # its log is still checked against its checkpoint
    code, _, err = resume(finished, capsys)
    assert code == 1 and "log.jsonl: line 2 is damaged" in one_line(err)


def test_an_unreadable_result_of_an_unsealed_finished_run_is_rewritten(finished, reference, capsys):
    _unseal(finished)
    (finished / "best.json").write_bytes(b"{")
    code, _, err = resume(finished, capsys)
    assert code == 0 and "best.json did not read back; rewritten from the checkpoint" in one_line(err)
    assert records(finished) == reference and (finished / "seal.json").is_file()  # sealed on the way


def test_a_deleted_seal_of_a_sealing_layout_is_damage(finished, capsys):
    """A layout that seals every finished run: a missing seal is damage, never a run to trust unchecked."""
    (finished / "seal.json").unlink()
    best = json.loads((finished / "best.json").read_text())
    best["params"] = [0.5] * len(best["params"])
    (finished / "best.json").write_text(json.dumps(best))
    before = files(finished)
    for args in (["evaluate", "--oracle", "synthetic", "--params", finished], [*ARGS, "--out", finished, "--resume"]):
        code, _, err = cli(args, capsys)
        line = one_line(err)
        assert code == 1 and "seal.json: is missing, but every finished run of layout 3 has one" in line, line
        assert files(finished) == before


@pytest.mark.parametrize("finish", [True, False])
def test_a_run_directory_of_a_newer_layout_is_refused(tmp_path, cut, finish, capsys):
    path = cut
    if finish:
        path = tmp_path / "done"
        assert cli([*ARGS, "--out", path], capsys)[0] == 0
    manifest = json.loads((path / "manifest.json").read_text())
    manifest["layout"] = 99
    manifest["provenance"]["devlearn"] = "9.9.0"
    (path / "manifest.json").write_text(json.dumps(manifest))
    if finish:  # sealed as that version would have sealed it
        seal = json.loads((path / "seal.json").read_text())
        seal["files"]["manifest.json"] = file_seal(path / "manifest.json")
        (path / "seal.json").write_text(json.dumps(seal))
    before = files(path)
    for args in ([*ARGS, "--out", path, "--resume"], ["evaluate", "--oracle", "synthetic", "--params", path]):
        code, _, err = cli(args, capsys)
        line = one_line(err)
        assert code == 1 and "manifest.json: was written by devlearn 9.9.0 in run directory layout 99" in line, line
        assert files(path) == before


# -- sizes checked against memory before anything is written -----------------------------------------
def test_a_batch_too_large_for_memory_is_refused_before_anything_is_written(tmp_path, capsys):
    out = tmp_path / "r"
    code, _, err = cli([*ARGS, "--optimizer-opt", "batch_size=100000000000", "--out", out], capsys)
    line = one_line(err)
    assert code == 2 and "optimizer 'hill-climber' option 'batch_size'" in line and "batch_size=100000000000" in line
    assert "accepted: batches of at most" in line
    assert not out.exists()
    code, _, err = cli([*ARGS, "--out", out], capsys)  # the corrected command runs: nothing blocks it
    assert code == 0, err


def test_the_memory_rule_is_half_the_available_memory(tmp_path, monkeypatch):
    import devlearn.memory as memory
    from devlearn.errors import ConfigError

    monkeypatch.setattr(memory, "available_memory", lambda: 100_000_000)
    per = memory.BYTES_PER_CANDIDATE + memory.BYTES_PER_PARAMETER * 153  # the synthetic oracle's 153 parameters
    most = 50_000_000 // per
    ok = RunConfig(oracle="synthetic", optimizer_options={"initial_samples": "6", "batch_size": str(most)}, iterations=1)
    from devlearn.run import build

    build(ok)
    with pytest.raises(ConfigError, match=rf"at most {most:,} candidates"):
        build(RunConfig(oracle="synthetic", optimizer_options={"initial_samples": str(most + 1)}, iterations=1))
    with pytest.raises(ConfigError, match="option 'pairs'"):  # an optimizer's batch by the option that sets it
        build(RunConfig(oracle="synthetic", optimizer="pgpe", optimizer_options={"pairs": str(most)}, iterations=1))
    with pytest.raises(ConfigError, match="batch_size"):
        run(RunConfig(oracle="synthetic", optimizer_options={"batch_size": str(10 * most)}, iterations=1), tmp_path / "x")
    assert not (tmp_path / "x").exists()


def test_available_memory_is_known_here():
    from devlearn.memory import available_memory

    avail = available_memory()
    assert avail is None or avail > 0


# -- minor faults ------------------------------------------------------------------------------------
@pytest.mark.skipif(not os.path.isdir("/proc/self/fd"), reason="names the fsynced file through /proc")
@pytest.mark.parametrize("target", ["log.jsonl", "checkpoint.pkl", "manifest.json"])
def test_a_full_disk_names_the_file_it_could_not_write(target, tmp_path, capsys, monkeypatch):
    import stat

    real_fsync = os.fsync

    def fsync(fd):  # a full disk: fsync fails, and its OSError names no file
        name = os.readlink(f"/proc/self/fd/{fd}")
        if stat.S_ISREG(os.fstat(fd).st_mode) and os.path.basename(name).startswith((target, f".{target}.")):
            raise OSError(errno.ENOSPC, "No space left on device")
        real_fsync(fd)

    monkeypatch.setattr(os, "fsync", fsync)
    out = tmp_path / "r"
    code, _, err = cli([*ARGS, "--out", out], capsys)
    line = one_line(err)
    assert code == 1 and line.startswith(f"devlearn: error: {out / target}: No space left on device"), line
    assert "(no file)" not in line


@pytest.mark.parametrize("new, expect", [
    ("longer", "line 2 was changed after its checkpoint was written"),
    ("shorter", "line 2 was changed after its checkpoint was written"),
    ("garbage", "line 2 is damaged (not the record of iteration 1)"),
    ("long garbage", "line 2 is damaged (not the record of iteration 1)"),
])
@pytest.mark.parametrize("tail", [b"", b'{"iteration": 3}\n'])
def test_the_damaged_line_is_named_whatever_the_length_of_its_replacement(cut, new, expect, tail, capsys):
    log = cut / "log.jsonl"
    replacement = {"longer": _edited(log, 1, longer=True), "shorter": _edited(log, 1, longer=False),
                   "garbage": b"x\n", "long garbage": b"x" * 100_000 + b"\n"}[new]
    _replace_line(log, 1, replacement)
    with open(log, "ab") as f:
        f.write(tail)  # a line after the checkpoint, as a kill mid-iteration leaves
    before = files(cut)
    code, _, err = resume(cut, capsys)
    assert code == 1 and f"log.jsonl: {expect}" in one_line(err)
    assert files(cut) == before


def test_a_log_cut_short_still_says_so(cut, capsys):
    data = (cut / "log.jsonl").read_bytes()
    (cut / "log.jsonl").write_bytes(data[: data.index(b"\n") + 5])  # one line and a torn one
    code, _, err = resume(cut, capsys)
    assert code == 1 and "is shorter than its checkpoint (1 of 3 lines)" in one_line(err)


@pytest.mark.parametrize("state", ["unfinished", "finished"])
def test_a_missing_manifest_is_a_damaged_run_exit_1(state, cut, tmp_path, capsys):
    path = cut
    if state == "finished":
        path = tmp_path / "done"
        assert cli([*ARGS, "--out", path], capsys)[0] == 0
    (path / "manifest.json").unlink()
    before = files(path)
    code, _, err = resume(path, capsys)
    line = one_line(err)
    assert code == 1 and "manifest.json: is missing, but the directory holds a run's log.jsonl" in line
    assert files(path) == before
    code, _, err = cli(["evaluate", "--oracle", "synthetic", "--params", path], capsys)
    assert code == 1 and one_line(err) == line
    empty = tmp_path / "not-a-run"  # a directory that holds no run's file is still bad input
    empty.mkdir()
    (empty / "notes.txt").write_text("x")
    code, _, err = cli(["evaluate", "--oracle", "synthetic", "--params", empty], capsys)
    assert code == 2 and "not a devlearn run directory" in one_line(err)


@pytest.mark.parametrize("key", ["state", "optimizer", "log_lines"])
def test_a_forged_checkpoint_lacking_a_key_is_one_line_naming_it(cut, key, capsys):
    import hashlib

    ck = pickle.loads((cut / "checkpoint.pkl").read_bytes())
    del ck[key]
    data = pickle.dumps(ck)
    (cut / "checkpoint.pkl").write_bytes(data)
    manifest = json.loads((cut / "manifest.json").read_text())  # its hash recorded: it passes that check
    manifest["checkpoint"] = {"sha256": hashlib.sha256(data).hexdigest(), "pending": None}
    (cut / "manifest.json").write_text(json.dumps(manifest))
    before = files(cut)
    code, _, err = resume(cut, capsys)
    line = one_line(err)
    assert code == 1 and f"checkpoint.pkl: lacks the key {key!r} of a devlearn checkpoint" in line
    assert "internal error" not in line and files(cut) == before
    code, _, err = cli(["evaluate", "--oracle", "synthetic", "--params", cut], capsys)
    assert code == 1 and one_line(err) == line


@pytest.mark.parametrize("key, value, expect", [
    ("optimizer", None, "holds a NoneType under 'optimizer', not an optimizer"),
    ("schedule", 3, "holds an int under 'schedule', not a schedule"),
    ("curriculum", "fixed", "holds a str under 'curriculum', not a curriculum"),
])
def test_a_forged_checkpoint_with_a_value_of_another_kind_is_one_line(cut, key, value, expect, capsys):
    import hashlib

    ck = pickle.loads((cut / "checkpoint.pkl").read_bytes())
    ck[key] = value
    data = pickle.dumps(ck)
    (cut / "checkpoint.pkl").write_bytes(data)
    manifest = json.loads((cut / "manifest.json").read_text())
    manifest["checkpoint"] = {"sha256": hashlib.sha256(data).hexdigest(), "pending": None}
    (cut / "manifest.json").write_text(json.dumps(manifest))
    before = files(cut)
    code, _, err = resume(cut, capsys)
    line = one_line(err)
    assert code == 1 and f"checkpoint.pkl: {expect}" in line and "internal error" not in line, line
    assert files(cut) == before


def test_an_edited_config_in_a_sealed_manifest_is_damage_to_resume_as_to_evaluate(finished, capsys):
    manifest = json.loads((finished / "manifest.json").read_text())
    manifest["config"]["iterations"] = 5  # another config: it used to be "another config", exit 2
    (finished / "manifest.json").write_text(json.dumps(manifest))
    before = files(finished)
    code, _, err = resume(finished, capsys)
    line = one_line(err)
    assert code == 1 and "manifest.json: is not the file the run finished with" in line and "another config" not in line
    code, _, err = cli(["evaluate", "--oracle", "synthetic", "--params", finished], capsys)
    assert code == 1 and one_line(err) == line
    assert files(finished) == before


# -- an optimizer that cannot be checkpointed --------------------------------------------------------
@pytest.mark.parametrize("method", ["ng:NGOpt", "ng:Cobyla", "ng:NelderMead"])
def test_an_optimizer_that_does_not_pickle_is_refused_before_anything_is_written(method, tmp_path, capsys):
    pytest.importorskip("nevergrad")
    out = tmp_path / "r"
    code, _, err = cli(["run", "--oracle", "synthetic", "--optimizer", method, "--optimizer-opt", "batch_size=1",
                        "--optimizer-opt", "budget=40", "--iterations", "3", "--no-progress", "--out", out], capsys)
    line = one_line(err)
    assert code == 2 and f"optimizer '{method}': cannot be checkpointed" in line and "internal error" not in line, line
    assert "NGOpt, which chose" in line or method != "ng:NGOpt"
    assert not out.exists()
