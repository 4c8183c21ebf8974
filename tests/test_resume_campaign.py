"""kill -9 a real ``devlearn campaign`` process mid-run, several times, rerun the same command,
and end with records byte for byte those of an uninterrupted campaign."""

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from devlearn.campaign import load_campaign, run_campaign

CAMPAIGN = """
[campaign]
name = "resume-test"

[grid]
oracle = "synthetic"
oracle_options = { noise = 0.005 }
cases = ["case1", "case2"]
seeds = 2
iterations = 40

[[grid.optimizers]]
name = "hill-climber"
options = { initial_samples = 16, batch_size = 8 }

[execution]
workers = 1
"""


def _cmd(toml: Path, out: Path) -> list[str]:
    exe = Path(sys.executable).with_name("devlearn")
    return [str(exe), "campaign", str(toml), "--out", str(out), "--no-progress"]


def _log_lines(out: Path) -> int:
    return sum(p.read_bytes().count(b"\n") for p in (out / "runs").glob("*/log.jsonl")) if (out / "runs").exists() else 0


def _files(root: Path) -> dict[str, bytes]:
    keep = ("log.jsonl", "evaluations.parquet", "iterations.parquet", "best.json")
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file() and (p.name in keep or "dataset" in p.parts)}


@pytest.mark.slow
def test_sigkill_mid_run_then_rerun_gives_identical_records(tmp_path):
    toml = tmp_path / "c.toml"
    toml.write_text(CAMPAIGN)
    out = tmp_path / "killed"
    total_lines = 4 * 41
    kills = []
    for target in (15, 60, 110):  # kill once at least `target` log lines exist (first run, third run, ...)
        proc = subprocess.Popen(_cmd(toml, out), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                start_new_session=True)
        deadline = time.monotonic() + 60
        while _log_lines(out) < target and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.002)
        os.killpg(proc.pid, signal.SIGKILL)  # the campaign process (and anything it started), no cleanup
        proc.wait()
        kills.append((proc.returncode, _log_lines(out)))
    assert all(rc == -signal.SIGKILL for rc, _ in kills), kills
    assert all(0 < n < total_lines for _, n in kills), kills  # every kill landed mid-campaign
    done_before = len(list(out.glob("runs/*/summary.json")))
    assert done_before < 4
    # a kill during a write leaves a torn last line: simulate the worst case on an unfinished run
    unfinished = next(p for p in sorted((out / "runs").iterdir()) if not (p / "summary.json").exists())
    with open(unfinished / "log.jsonl", "ab") as f:
        f.write(b'{"iteration": 99, "candid')

    result = subprocess.run(_cmd(toml, out), capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert f'"skipped": {done_before}' in result.stdout

    reference = tmp_path / "reference"
    run_campaign(load_campaign(toml), reference)
    got, want = _files(out), _files(reference)
    assert set(got) == set(want) and len(want) == 4 * 4 + 3 * 4
    for name in want:
        assert got[name] == want[name], f"{name} differs after kill -9 and resume"


def test_kill_while_writing_the_first_files_leaves_a_restartable_directory(tmp_path):
    """Killed inside the atomic write of campaign.json or of a run's manifest: only a temp file is left."""
    toml = tmp_path / "c.toml"
    toml.write_text(CAMPAIGN.replace("iterations = 40", "iterations = 2"))
    c = load_campaign(toml)
    out = tmp_path / "out"
    out.mkdir()
    (out / ".campaign.json.abc123.tmp").write_bytes(b'{"name": "resu')
    res = run_campaign(c, out)
    assert res.complete and not list(out.glob(".*.tmp"))
    victim = c.runs()[0]
    run_dir = out / "runs" / victim.run_id
    shutil.rmtree(run_dir)
    for p in (out / "dataset").rglob(f"{victim.run_id}.parquet"):
        p.unlink()
    run_dir.mkdir()
    (run_dir / ".manifest.json.xyz.tmp").write_bytes(b"{")
    res = run_campaign(c, out)
    assert res.completed == [victim.run_id] and not list(run_dir.glob(".*.tmp"))
    reference = tmp_path / "reference"
    run_campaign(c, reference)
    assert _files(out) == _files(reference)
