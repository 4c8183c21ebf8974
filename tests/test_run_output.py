"""What a person sees after ``devlearn run``: progress that shows in a log, and the outcome in words."""

import io
import json
import math
import subprocess
import sys

import pytest

from devlearn.narrative import PROGRESS_SCALES, describe, format_value, verdict
from devlearn.progress import FALLBACK_COLUMNS, Progress, auto_mode
from devlearn.run import RunConfig, build
from devlearn.score import ScoreReading

WALK = ScoreReading("distance walked", "m")


class _Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def test_lines_mode_prints_at_the_interval_and_always_the_last_iteration():
    clock, out = _Clock(), io.StringIO()
    p = Progress(11, 0, mode="lines", desc="hc/case3", reading=WALK, failure="fell", interval=30.0, stream=out,
                 clock=clock)
    for it in range(11):
        clock.t = it * 10.0  # one iteration every 10 s: a line every third
        p.update(it, best=0.01 * it, psi=0.1 * it, falls=0.25)
    p.close()
    lines = out.getvalue().splitlines()
    assert [ln.split(",")[0] for ln in lines] == ["hc/case3: iteration 3/10", "hc/case3: iteration 6/10",
                                                  "hc/case3: iteration 9/10", "hc/case3: iteration 10/10"]
    assert lines[-1] == "hc/case3: iteration 10/10, best distance walked 0.100 m, psi 1.00, fell 25%"


def test_auto_mode_is_a_bar_only_on_a_terminal():
    class Tty(io.StringIO):
        def isatty(self):
            return True

    assert auto_mode(Tty()) == "bar" and auto_mode(io.StringIO()) == "lines"


def test_a_piped_run_prints_progress_and_its_outcome_in_words(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "devlearn", "run", "--oracle", "synthetic", "--iterations", "3",
         "--optimizer-opt", "initial_samples=10", "--optimizer-opt", "batch_size=5", "--out", str(tmp_path / "r")],
        capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["complete"]
    err = proc.stderr.splitlines()
    assert any(ln.startswith("hill-climber/case1: iteration 3/3, best distance walked ") for ln in err), proc.stderr
    assert any("the neutral posture scores 0.0 cm" in ln for ln in err), proc.stderr
    assert any(ln.startswith("devlearn: outcome: psi ended at ") and "release groups open" in ln for ln in err)
    assert any(ln.startswith("devlearn: outcome: learned: ") or ln.startswith("devlearn: outcome: no progress") for ln in err)


def test_no_progress_silences_the_progress_but_not_the_outcome(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "devlearn", "run", "--oracle", "synthetic", "--iterations", "2", "--no-progress",
         "--optimizer-opt", "initial_samples=10", "--optimizer-opt", "batch_size=5", "--out", str(tmp_path / "r")],
        capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "iteration 2/2" not in proc.stderr and "devlearn: outcome: psi ended at" in proc.stderr


def test_a_run_that_stays_at_the_neutral_score_says_no_progress_and_why():
    comps = build(RunConfig(oracle="synthetic", case="case1"))
    summary = {"best_fitness": 0.0148, "psi_final": 0.0, "status_counts": {"ok": 1100},
               "best_note": "the best candidate that did not fall"}
    lines = describe(summary, comps.oracle, comps.motor_space, neutral=0.014)
    assert lines[0] == "best distance walked 1.5 cm; the neutral posture scores 1.4 cm"
    assert lines[1] == "psi ended at 0.00: 1 of 8 release groups open at 9% of their ranges, 15 of 17 joints still frozen"
    assert lines[2] == "of 1,100 evaluations: none failed"
    assert lines[3].startswith("no progress beyond the neutral posture") and "1 of 8 release groups" in lines[3]


def test_verdict_names_failures_and_learning():
    assert verdict(0.30, 0.015, 0.38, WALK, 8, 8, []) == "learned: the best distance walked is 20.0 times the neutral posture's"
    margin = PROGRESS_SCALES * 0.38
    assert verdict(0.015 + 0.9 * margin, 0.015, 0.38, WALK, 8, 8, []).endswith("although every joint was released")
    plain = ScoreReading("fitness")
    assert verdict(math.nan, 0.0, 1.0, plain, 0, 1, [], "no best.json: every one failed").startswith("nothing to show")


@pytest.mark.parametrize("value,unit,text", [(0.0148, "m", "1.5 cm"), (1.23, "m", "1.23 m"), (0.5, "", "0.5"),
                                             (2.0, "N", "2 N"), (math.nan, "m", "none")])
def test_values_read_in_the_oracle_unit(value, unit, text):
    assert format_value(value, unit) == text


def test_a_cost_is_named_and_read_the_right_way_round():
    """The arm's fitness is minus its reach cost: its lines print the cost under its name, lower
    being better, where they printed a bare negative number (``best -6.41``)."""
    comps = build(RunConfig(oracle="arm", case="none", schedule="linear"))
    summary = {"best_fitness": -6.41, "psi_final": 0.0, "status_counts": {"ok": 100}}
    lines = describe(summary, comps.oracle, comps.motor_space, neutral=-50.0)
    assert lines[0] == "best reach cost 6.41; the neutral posture scores 50"
    assert lines[-1] == "learned: the best reach cost is 0.13 times the neutral posture's"
    cost = comps.oracle.reading
    below_zero = ScoreReading("f value", negated=True)  # a function whose neutral value is negative
    assert verdict(4.0, 1.0, 1.0, below_zero, 1, 1, []) == "learned: the best f value is 3 lower than the neutral posture's"
    assert verdict(-6.41, math.nan, 1.0, cost, 1, 1, []).startswith("the best reach cost 6.41; the neutral posture could not")
    out = io.StringIO()
    p = Progress(2, 0, mode="lines", desc="pi2/none", reading=cost, failure=comps.oracle.failure, stream=out)
    p.update(1, best=-6.41, psi=0.0, falls=0.05)
    assert out.getvalue() == "pi2/none: iteration 1/1, best reach cost 6.410, psi 0.00, left its range 5%\n"


@pytest.mark.parametrize("oracle,name,unit,negated,failure", [
    ("synthetic", "distance walked", "m", False, "fell"),
    ("acroban", "distance walked", "m", False, "fell"),
    ("arm", "reach cost", "", True, "left its range"),
    ("function", "sphere value", "", True, "failed"),
])
def test_every_oracle_declares_how_its_score_reads(oracle, name, unit, negated, failure):
    """The printers read the oracle's declaration (a MuJoCo robot's from its task), no special case."""
    from devlearn import registry

    o = registry.oracles.get(oracle)()
    assert (o.reading.name, o.reading.unit, o.reading.negated, o.failure) == (name, unit, negated, failure)


def test_the_bar_shows_on_a_terminal_that_reports_no_width():
    """A pty never sized reports 0 columns, on which tqdm's own width rule draws nothing at all."""
    import os
    import pty

    master, slave = pty.openpty()
    assert os.get_terminal_size(slave).columns == 0
    with os.fdopen(slave, "w") as stream:
        p = Progress(3, 0, mode="bar", desc="hc/case1", reading=WALK, failure="fell", stream=stream)
        for it in range(3):
            p.update(it, best=0.25, psi=0.5, falls=0.0)
        p.close()
    os.set_blocking(master, False)
    shown = os.read(master, 1 << 16).decode(errors="replace").replace("\r", "\n").splitlines()
    os.close(master)
    last = [ln for ln in shown if "hc/case1" in ln][-1]
    assert "3/3" in last and "best distance walked" in last  # tqdm cuts what passes the width
    assert len(last.rstrip()) <= FALLBACK_COLUMNS


def _piped_run(out, *extra, timeout=120):
    return subprocess.Popen(
        [sys.executable, "-m", "devlearn", "run", "--oracle", "synthetic", "--workers", "1", "--optimizer-opt",
         "initial_samples=10", "--optimizer-opt", "batch_size=5", "--out", str(out), *extra],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_sigterm_says_so_and_how_to_resume_and_the_resumed_run_says_where(tmp_path):
    """``kill`` exits 143 with one line, as Ctrl-C exits 130 with its own; the resumed run says
    where it goes on, so a person sees that the work done is kept."""
    import signal
    import time

    out = tmp_path / "r"
    proc = _piped_run(out, "--iterations", "100000")
    deadline = time.monotonic() + 60
    while not (out / "checkpoint.pkl").exists() and time.monotonic() < deadline:  # a checkpoint to resume from
        time.sleep(0.1)
    time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    assert err.splitlines()[-1] == "devlearn: terminated (SIGTERM); rerun the same command with --resume to continue"
    assert "Traceback" not in err
    resumed = _piped_run(out, "--iterations", "100000", "--resume", "--no-progress")
    time.sleep(0.1)
    line = ""
    while not line.startswith("devlearn: "):
        line = resumed.stderr.readline()
        assert line, "the resumed run ended without a line"
    resumed.send_signal(signal.SIGTERM)
    resumed.communicate(timeout=60)
    assert line.startswith(f"devlearn: {out}: resumed at iteration ") and "/100000, after " in line, line
    iteration = int(line.split("resumed at iteration ")[1].split("/")[0])
    evaluations = int(line.split(", after ")[1].split(" evaluations")[0].replace(",", ""))
    assert iteration >= 1 and evaluations == 10 + 5 * (iteration - 1)


def test_a_progress_line_before_any_best_says_none():
    """An iteration in which nothing ended ok yet has no best: the line says so, not "nan m"."""
    out = io.StringIO()
    p = Progress(1, 0, mode="lines", desc="hc/none", reading=WALK, failure="fell", stream=out)
    p.update(0, best=math.nan, psi=0.0, falls=1.0)
    assert out.getvalue() == "hc/none: iteration 0/0, best distance walked none, psi 0.00, fell 100%\n"
