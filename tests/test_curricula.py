"""Objective schedules (devlearn.curricula): stages, success, the loop's hand-over, resume."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np
import pytest

from devlearn import registry
from devlearn.curricula.base import Curriculum, Stage, StageSummary, Success, SuccessOptions
from devlearn.errors import ConfigError
from devlearn.evaluation import Evaluation, Status
from devlearn.run import RunConfig, build, run


@dataclass(frozen=True)
class _HarderOptions(SuccessOptions):
    max_distance: float = 0.1


class _Harder(Curriculum):
    """Test curriculum: the synthetic oracle's reachable distance shrinks after a success."""

    Options = _HarderOptions
    name = "test-harder"

    def __init__(self, options=None):
        super().__init__(options)
        self.success = Success(self.options)

    def stages(self):
        return Stage("easy"), Stage("hard", {"max_distance": self.options.max_distance}, level=1.0)

    @property
    def stage(self):
        return self.stages()[self.index]

    def _update(self, summary):
        if self.index == 0 and self.success.update(summary):
            self.index = 1


if "test-harder" not in registry.curricula:
    registry.curricula.add("test-harder", _Harder)

BASE = dict(oracle="synthetic", iterations=12, case="case3",
            optimizer_options={"initial_samples": 20, "batch_size": 10})


def summary(*distances, status="ok", scale=0.381):
    """What the loop hands a curriculum: the records, and the furthest among those that ended ok."""
    results = tuple(Evaluation(d, Status(status), 9.0) for d in distances)
    stood = [r.fitness for r in results if r.status is Status.OK]
    return StageSummary(0, 10, results, scale, max(stood) if stood else math.nan)


def test_success_needs_patience_iterations_in_a_row_and_falls_never_count():
    s = Success(SuccessOptions(patience=2))
    assert s.threshold(0.381) == 0.381  # one fitness scale by default
    assert not s.update(summary(0.5))
    assert not s.update(summary(0.1))  # the streak breaks
    assert not s.update(summary(0.5))
    assert not s.update(summary(0.9, status="fell"))  # a fall is not a success
    assert not s.update(summary(0.5))
    assert s.update(summary(0.4))
    with pytest.raises(ConfigError, match="success_distance"):
        Success(SuccessOptions()).threshold(math.nan)


def test_a_stage_ends_after_max_stage_iterations_success_or_not():
    c = registry.curricula.get("trolley-withdrawal")({"max_stage_iterations": 3})
    assert not c.update(summary(0.1)) and not c.update(summary(0.9, status="fell"))
    assert c.update(summary(0.1)) and c.stage.name == "without-trolley"  # the third iteration of the stage
    f = registry.curricula.get("trolley-fading")({"step": 0.5, "patience": 1, "success_distance": 0.2,
                                                  "max_stage_iterations": 2})
    assert f.update(summary(0.3)) and f.stage.name == "pull-0.50"  # success first: the count restarts
    assert not f.update(summary(0.1))
    assert f.update(summary(0.1)) and f.stage.name == "without-trolley"


def test_trolley_withdrawal_hands_the_robot_from_the_trolley_to_walking_alone():
    """The paper's example, on Acroban: held by the trolley until a success, then without it."""
    from devlearn.seeding import evaluation_seeds

    acroban = registry.oracles.get("acroban")({"t_end": 0.5, "settle_time": 0.0, "threads": 1})
    stand, seeds = acroban.layout.neutral()[None], evaluation_seeds(0, 0, 1)

    def faced(curriculum):
        return acroban.with_options(curriculum.stage.oracle_options).evaluate(stand, seeds)[0].metrics

    for options, free_from in (({}, (0.0, 0.0)), ({"without": "release", "withdraw_time": 0.2}, (0.2, 0.25))):
        c = registry.curricula.get("trolley-withdrawal")({"patience": 1, "success_distance": 0.2, **options})
        held = faced(c)
        assert held["hand_support"] > 0 and math.isnan(held["trolley_free_at"])  # guided to the end
        assert c.update(summary(0.3))
        alone = faced(c)
        assert free_from[0] <= alone["trolley_free_at"] <= free_from[1]
        if not options:  # absent: the hands never hold
            assert alone["hand_support"] == 0.0


def test_trolley_fading_lowers_the_pull_and_the_support_by_steps_then_removes_it():
    c = registry.curricula.get("trolley-fading")({"step": 0.5, "patience": 1, "success_distance": 0.2})
    assert [s.name for s in c.stages()] == ["with-trolley", "pull-0.50", "without-trolley"]
    assert c.stages()[1].oracle_options == {"trolley_pull": 0.5, "support_limit": 0.075}
    assert c.update(summary(0.3)) and c.stage.name == "pull-0.50"
    assert "after iteration 0" in c.note
    assert not c.update(summary(0.1))
    assert c.update(summary(0.3)) and c.stage.name == "without-trolley"
    assert not c.update(summary(0.3)) and c.stage.level == 1.0  # the last stage stays


@pytest.mark.parametrize("name, options, message", [
    ("trolley-fading", {"step": 0}, r"option .step.: must be in \(0, 1\]"),
    ("trolley-withdrawal", {"without": "away"}, "invalid value 'away'"),
    ("trolley-withdrawal", {"patience": 0}, "option .patience.: must be >= 1"),
    ("trolley-withdrawal", {"max_stage_iterations": 0}, "option .max_stage_iterations.: must be >= 1"),
    ("trolley-withdrawal", {"succes_distance": 1}, "succes_distance"),
])
def test_bad_curriculum_options_are_one_clear_error(name, options, message):
    with pytest.raises(ConfigError, match=message):
        build(RunConfig(**BASE, curriculum=name, curriculum_options=options))


def test_a_robot_without_a_trolley_cannot_withdraw_it_and_says_so_before_the_run(tmp_path):
    with pytest.raises(ConfigError, match="stage 'without-trolley'.*trolley_mode"):
        run(RunConfig(**BASE, curriculum="trolley-withdrawal"), tmp_path / "r")
    assert not (tmp_path / "r").exists()


def test_unknown_curriculum_lists_the_registered_ones():
    with pytest.raises(ConfigError, match="trolley-withdrawal"):
        build(RunConfig(**BASE, curriculum="trolley-away"))


def _rows(path):
    return [json.loads(line) for line in (path / "log.jsonl").read_text().splitlines()]


def test_the_loop_moves_on_tells_the_optimizer_and_restarts_the_best(tmp_path):
    cfg = RunConfig(**BASE, curriculum="test-harder", curriculum_options={"success_distance": 0.01, "patience": 2})
    run(cfg, tmp_path / "r")
    rows = _rows(tmp_path / "r")
    stages = [r["stage"]["name"] for r in rows]
    k = stages.index("hard")
    assert 2 <= k < len(rows) - 1 and set(stages[k:]) == {"hard"}
    assert "stage 'easy' -> 'hard'" in rows[k - 1]["stage_note"]
    hard_best = max(c["fitness"] for r in rows[k:] for c in r["candidates"] if c["status"] == "ok")
    best = json.loads((tmp_path / "r" / "best.json").read_text())
    assert best["stage"]["name"] == "hard" and best["fitness"] == pytest.approx(hard_best)
    assert best["oracle_options"] == {"max_distance": 0.1}  # a replay runs the stage's task
    assert max(c["fitness"] for r in rows[:k] for c in r["candidates"] if c["status"] == "ok") > hard_best
    from devlearn.results import load_run

    ev, its = load_run(tmp_path / "r")
    assert list(its["stage"]) == stages and set(ev["stage"]) == {"easy", "hard"}


def test_a_fixed_curriculum_leaves_the_records_as_they_were(tmp_path):
    run(RunConfig(**BASE), tmp_path / "a")
    run(RunConfig(**BASE, curriculum="fixed"), tmp_path / "b")
    assert (tmp_path / "a" / "log.jsonl").read_bytes() == (tmp_path / "b" / "log.jsonl").read_bytes()
    assert "stage" not in _rows(tmp_path / "a")[0]


def test_a_resumed_run_continues_in_its_stage_to_the_same_records(tmp_path, run_interrupted):
    cfg = RunConfig(**BASE, curriculum="test-harder", curriculum_options={"success_distance": 0.01, "patience": 2})
    run(cfg, tmp_path / "whole")
    k = [r["stage"]["name"] for r in _rows(tmp_path / "whole")].index("hard")
    run_interrupted(cfg, tmp_path / "cut", k + 1)  # stopped in the second stage
    run(cfg, tmp_path / "cut", resume=True)
    assert (tmp_path / "whole" / "log.jsonl").read_bytes() == (tmp_path / "cut" / "log.jsonl").read_bytes()
    assert (tmp_path / "whole" / "best.json").read_bytes() == (tmp_path / "cut" / "best.json").read_bytes()


def test_objectives_changed_resets_what_each_optimizer_keeps_across_batches():
    from devlearn.box import Box

    box = Box(np.zeros(3), np.ones(3))
    for name in ("hill-climber", "pgpe"):
        opt = registry.optimizers.get(name)(3, np.random.default_rng(0), {})
        x = opt.ask(box)
        from devlearn.optimizers.base import Feedback

        loss = np.linspace(-1, 0, len(x))
        opt.tell(Feedback(x, -loss, tuple([Status.OK] * len(x)), loss))
        opt.objectives_changed()
        if name == "hill-climber":
            assert opt.fit_best == -np.inf and opt.x_best is not None  # the centre stays
        else:
            assert opt.baseline is None and opt.best_reward == -np.inf
