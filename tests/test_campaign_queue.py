"""benchmarks/campaign_queue.sh runs declared campaigns in order from one source tree, refuses a
queue it cannot run before starting any, and goes on past a failed campaign: a long queue left in
the background must not stop at its first failure or start on a typo."""

import os
import stat
import subprocess
from pathlib import Path

QUEUE = Path(__file__).resolve().parents[1] / "benchmarks" / "campaign_queue.sh"


def fake_devlearn(tmp_path: Path, fail_on: str = "") -> Path:
    """A stand-in `devlearn` that records its arguments and PYTHONPATH, failing for one campaign."""
    exe = tmp_path / "devlearn"
    exe.write_text(
        "#!/usr/bin/env bash\n"
        f'echo "$PYTHONPATH $*" >> {tmp_path}/calls\n'
        f'case "$2" in *{fail_on or "@none@"}*) exit 3;; esac\n'
    )
    exe.chmod(exe.stat().st_mode | stat.S_IEXEC)
    return exe


def source(tmp_path: Path, *names: str) -> Path:
    src = tmp_path / "src"
    (src / "benchmarks").mkdir(parents=True)
    for n in names:
        (src / "benchmarks" / f"{n}.toml").write_text("")
    return src


def queue(*args: str, devlearn: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "DEVLEARN": str(devlearn)}
    return subprocess.run(["bash", str(QUEUE), *args], capture_output=True, text=True, env=env, timeout=60)


def test_campaigns_run_in_order_from_the_source_tree(tmp_path):
    src = source(tmp_path, "a", "b")
    done = queue(str(src), str(tmp_path / "out"), "a:dir-a", "b:dir-b", devlearn=fake_devlearn(tmp_path))
    assert done.returncode == 0, done.stderr
    calls = (tmp_path / "calls").read_text().splitlines()
    assert calls == [
        f"{src} campaign benchmarks/a.toml --out {tmp_path}/out/dir-a --parallel-runs 2 --no-progress",
        f"{src} campaign benchmarks/b.toml --out {tmp_path}/out/dir-b --parallel-runs 2 --no-progress",
    ]
    assert "start a" in done.stdout and "end b rc=0" in done.stdout


def test_a_failed_campaign_does_not_stop_the_queue(tmp_path):
    src = source(tmp_path, "a", "b")
    done = queue(str(src), str(tmp_path / "out"), "a:x", "b:y", devlearn=fake_devlearn(tmp_path, fail_on="a.toml"))
    assert done.returncode == 3
    assert len((tmp_path / "calls").read_text().splitlines()) == 2
    assert "end a rc=3" in done.stdout and "end b rc=0" in done.stdout


def test_a_queue_it_cannot_run_is_refused_before_any_campaign_starts(tmp_path):
    src = source(tmp_path, "a")
    exe = fake_devlearn(tmp_path)
    for args, word in [
        ((str(src), str(tmp_path / "out"), "a:x", "missing:y"), "missing:y"),
        ((str(src), str(tmp_path / "out"), "a"), "give NAME:DIR"),
        ((str(tmp_path / "nowhere"), str(tmp_path / "out"), "a:x"), "no source tree"),
        ((str(src), str(tmp_path / "out")), "usage"),
    ]:
        done = queue(*args, devlearn=exe)
        assert done.returncode == 2 and word in done.stderr, (args, done.stderr)
    assert not (tmp_path / "calls").exists()


def test_a_profile_after_the_directory_is_passed_to_its_campaign_only(tmp_path):
    src = source(tmp_path, "a", "b")
    done = queue(str(src), str(tmp_path / "out"), "a:x:three-seeds", "b:y", devlearn=fake_devlearn(tmp_path))
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "calls").read_text().splitlines() == [
        f"{src} campaign benchmarks/a.toml --profile three-seeds --out {tmp_path}/out/x --parallel-runs 2 --no-progress",
        f"{src} campaign benchmarks/b.toml --out {tmp_path}/out/y --parallel-runs 2 --no-progress",
    ]
    assert "start a (profile three-seeds)" in done.stdout


def test_an_empty_profile_is_refused(tmp_path):
    src = source(tmp_path, "a")
    done = queue(str(src), str(tmp_path / "out"), "a:x:", devlearn=fake_devlearn(tmp_path))
    assert done.returncode == 2 and "a:x:" in done.stderr
    assert not (tmp_path / "calls").exists()
