"""What a person sees after ``devlearn run``: progress that shows in a log, and the outcome in words."""

import io
import json
import math
import subprocess
import sys

import pytest

from devlearn.narrative import PROGRESS_SCALES, describe, format_value, verdict
from devlearn.progress import Progress, auto_mode
from devlearn.run import RunConfig, build


class _Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def test_lines_mode_prints_at_the_interval_and_always_the_last_iteration():
    clock, out = _Clock(), io.StringIO()
    p = Progress(11, 0, mode="lines", desc="hc/case3", unit="m", interval=30.0, stream=out, clock=clock)
    for it in range(11):
        clock.t = it * 10.0  # one iteration every 10 s: a line every third
        p.update(it, best=0.01 * it, psi=0.1 * it, falls=0.25)
    p.close()
    lines = out.getvalue().splitlines()
    assert [ln.split(",")[0] for ln in lines] == ["hc/case3: iteration 3/10", "hc/case3: iteration 6/10",
                                                  "hc/case3: iteration 9/10", "hc/case3: iteration 10/10"]
    assert lines[-1] == "hc/case3: iteration 10/10, best 0.100 m, psi 1.00, falls 25%"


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
    assert any(ln.startswith("hill-climber/case1: iteration 3/3, best ") for ln in err), proc.stderr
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
    assert lines[0] == "best 1.5 cm; the neutral posture scores 1.4 cm"
    assert lines[1] == "psi ended at 0.00: 1 of 8 release groups open at 9% of their ranges, 15 of 17 joints still frozen"
    assert lines[2] == "of 1,100 evaluations: none failed"
    assert lines[3].startswith("no progress beyond the neutral posture") and "1 of 8 release groups" in lines[3]


def test_verdict_names_failures_and_learning():
    assert verdict(0.30, 0.015, 0.38, "m", 8, 8, []).startswith("learned: the best scores 20.0 times")
    margin = PROGRESS_SCALES * 0.38
    assert verdict(0.015 + 0.9 * margin, 0.015, 0.38, "m", 8, 8, []).endswith("although every joint was released")
    assert verdict(math.nan, 0.0, 1.0, "", 0, 1, [], "no best.json: every one failed").startswith("nothing to show")


@pytest.mark.parametrize("value,unit,text", [(0.0148, "m", "1.5 cm"), (1.23, "m", "1.23 m"), (0.5, "", "0.5"),
                                             (2.0, "N", "2 N"), (math.nan, "m", "none")])
def test_values_read_in_the_oracle_unit(value, unit, text):
    assert format_value(value, unit) == text
