"""What every task's records share is done once, by TaskMonitor: end reasons to statuses, one count
of scored steps for every hook, the hooks' metrics after the task's, MuJoCo's messages kept."""

import math

import numpy as np
import pytest

from devlearn.evaluation import Status
from devlearn.oracles.hooks import DIVERGED, RAN_OUT, Hook, Scored, Stepped, TaskMonitor


class Counting(TaskMonitor):
    """A task scoring each simulation by its steps; its failure word is "tripped"."""

    failure = "tripped"

    def __init__(self, end_step: int):
        self.end_step = end_step

    def scores(self, stepped, dt, statuses):
        return [Scored(float(s), float(s) * dt, {"own": float(s)}) for s in stepped.steps]


class Seen(Hook):
    """An attachment's hook that reports the scored steps it was given."""

    def metrics(self, scored_steps):
        self.scored = scored_steps
        return {"scored": scored_steps.astype(float)}


def test_the_default_maps_ends_merges_hooks_over_the_scored_steps_and_keeps_errors():
    # ran out through a settle time (12 > end_step 10), tripped at 4, diverged at once, tripped in the settle time
    stepped = Stepped(np.array([RAN_OUT, "tripped", DIVERGED, "tripped"], dtype=object),
                      np.array([12, 4, 0, 11]), {2: "MuJoCo: bad qacc"})
    hook = Seen()
    recs = Counting(end_step=10).evaluations(stepped, 0.5, [hook])
    assert [r.status for r in recs] == [Status.OK, Status.FAILED, Status.DIVERGED, Status.FAILED]
    assert [r.failure for r in recs] == ["", "tripped", "", "tripped"]
    # the steps before t_end, at least one: a settle time is not scored, a metric never divides by 0
    assert hook.scored.tolist() == [10, 4, 1, 10]
    assert [list(r.metrics) for r in recs][:2] == [["own", "scored"]] * 2  # the task's metrics first
    assert recs[2].metrics["error"] == "MuJoCo: bad qacc" and "error" not in recs[0].metrics
    assert math.isnan(recs[2].fitness) and recs[1].fitness == 4.0 and recs[1].sim_time == 2.0


def test_an_end_reason_the_task_does_not_know_is_refused():
    stepped = Stepped(np.array([RAN_OUT, "fell"], dtype=object), np.array([10, 3]), {})
    with pytest.raises(ValueError, match=r"Counting cannot score simulations ended for \['fell'\]"):
        Counting(end_step=10).evaluations(stepped, 0.5, [])


def test_walk_and_reach_hand_their_hooks_the_same_scored_steps():
    """Once the walk passed min(steps, end_step) and the reach the raw steps: the same for a reach,
    which simulates nothing after t_end, but not for any task that does. Both now take the default."""
    from devlearn.tasks.reach import ReachMonitor
    from devlearn.tasks.walk_forward import WalkMonitor

    assert WalkMonitor.scored_steps is ReachMonitor.scored_steps is TaskMonitor.scored_steps
    assert WalkMonitor.evaluations is ReachMonitor.evaluations is TaskMonitor.evaluations
