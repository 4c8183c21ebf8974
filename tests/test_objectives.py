"""Objectives as data and their combinations (devlearn.objectives), through the loop and the run."""

from __future__ import annotations

import math

import numpy as np
import pytest

from devlearn.errors import ConfigError
from devlearn.evaluation import Evaluation, Status
from devlearn.objectives import OBJECTIVES, Goal, ObjectiveOptions, get_objective
from devlearn.outcome import LossPolicy
from devlearn.run import RunConfig, build

POLICY = LossPolicy(1.9)


def ev(d, status="ok", **metrics):
    return Evaluation(d, Status(status), 9.0, metrics)


BATCH = [ev(0.30, energy=80.0, head_oscillation=0.02), ev(0.10, energy=10.0, head_oscillation=0.01),
         ev(0.20, "fell", energy=5.0, head_oscillation=0.05), ev(math.nan, "diverged")]


def test_the_default_goal_is_the_loss_policy_bit_for_bit():
    goal = Goal(ObjectiveOptions(), POLICY)
    assert goal.is_default
    np.testing.assert_array_equal(goal.scalar(BATCH), POLICY.losses(BATCH))


def test_weighted_adds_each_objective_in_primary_units_and_the_fall_penalty_once():
    goal = Goal(ObjectiveOptions(("distance", "energy"), weights=(1.0, 0.005)), POLICY)
    loss = goal.scalar(BATCH)
    assert loss[0] == pytest.approx(-0.30 + 0.005 * 80)
    assert loss[1] == pytest.approx(-0.10 + 0.005 * 10)
    assert loss[2] == pytest.approx(1.9 - 0.20 + 0.005 * 5)  # a fall: the penalty on the primary
    assert loss[3] == pytest.approx(POLICY.worst + 0.005 * OBJECTIVES["energy"].reference)  # no value: its reference
    assert loss[1] < loss[0]  # the energy weight makes the cheap gait better


def test_lexicographic_bins_the_first_objective_and_lets_the_next_decide_inside_a_bin():
    goal = Goal(ObjectiveOptions(("distance", "energy"), combine="lexicographic", tolerances=(0.05,)), POLICY)
    a, b, c = ev(0.31, energy=90.0), ev(0.32, energy=20.0), ev(0.36, energy=200.0)
    la, lb, lc = goal.scalar([a, b, c])
    assert lb < la  # same 5 cm bin: the cheaper wins
    assert lc < lb  # a further bin wins whatever the energy
    # a total order: the same candidate scores the same in any batch
    assert goal.scalar([b])[0] == lb
    fell = goal.scalar([ev(0.5, "fell", energy=1.0)])[0]
    assert fell > max(la, lb, lc)


def test_pareto_gives_every_objective_and_the_violation():
    goal = Goal(ObjectiveOptions(("distance", "head_stability"), combine="pareto"), POLICY)
    ls, v = goal.losses(BATCH), goal.violation(BATCH)
    assert np.all(np.isfinite(ls))
    np.testing.assert_allclose(ls[:2, 0], [-0.30, -0.10])
    np.testing.assert_allclose(ls[:3, 1], [0.02, 0.01, 0.05])
    assert ls[3, 1] == OBJECTIVES["head_stability"].reference
    assert v[0] == v[1] == 0 and v[2] > 0 and v[3] >= v[2]
    np.testing.assert_array_equal(goal.scalar(BATCH), POLICY.losses(BATCH))  # what the loop records
    np.testing.assert_allclose(goal.reference, [-0.0, 0.062])


def test_any_metric_is_an_objective():
    o = get_objective("min:lateral")
    assert o.metric == "lateral" and not o.maximize
    assert o.loss(o.value(ev(0.1, lateral=0.03))) == pytest.approx(0.03)


@pytest.mark.parametrize("options, message", [
    ({"names": ["distance", "walk_fast"]}, "unknown objective 'walk_fast'"),
    ({"names": ["distance", "energy"]}, "needed for 2 weighted objectives"),
    ({"names": ["distance", "energy"], "weights": [2, 1]}, "primary objective's weight is 1"),
    ({"names": ["distance", "energy"], "weights": [1]}, "1 values for 2 objectives"),
    ({"names": ["distance", "energy"], "combine": "lexicographic"}, "needs 1 values"),
    ({"names": ["distance", "min:lateral"], "combine": "pareto"}, "needed for ['min:lateral']"),
    ({"names": ["distance", "distance"], "weights": [1, 1]}, "twice"),
    ({"names": ["distance"], "combine": "best"}, "invalid value 'best'"),
])
def test_bad_objectives_are_one_clear_error(options, message):
    with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace("]", r"\]")):
        build(RunConfig(oracle="synthetic", objectives=options, iterations=2))


def test_pareto_needs_a_multi_objective_optimizer():
    with pytest.raises(ConfigError, match="'pareto' needs a multi-objective optimizer"):
        build(RunConfig(oracle="synthetic", optimizer="cma", iterations=2,
                        objectives={"names": ["distance", "energy"], "combine": "pareto"}))


def test_a_primary_objective_that_is_not_a_distance_needs_its_own_fall_penalty():
    with pytest.raises(ConfigError, match="fall_penalty"):
        build(RunConfig(oracle="synthetic", iterations=2, objectives={"names": ["energy"]}))
    build(RunConfig(oracle="synthetic", iterations=2, objectives={"names": ["energy"]}, fall_penalty=500.0))


def test_default_configs_keep_their_json_and_hash():
    d = RunConfig().to_json()
    assert not {"objectives", "curriculum", "curriculum_options"} & set(d)
    assert RunConfig.from_json(d) == RunConfig()
    w = RunConfig(objectives={"names": ["distance", "energy"], "weights": [1, 0.01]})
    assert RunConfig.from_json(w.to_json()) == w


def test_weighted_objectives_steer_the_search_and_the_best(tmp_path):
    """On the synthetic oracle, an energy weight makes the run's best a gait that spends less."""
    import json

    from devlearn.run import run

    base = dict(oracle="synthetic", iterations=8, case="none", optimizer_options={"initial_samples": 30, "batch_size": 15})
    run(RunConfig(**base), tmp_path / "a")
    run(RunConfig(**base, objectives={"names": ["distance", "energy"], "weights": [1, 10.0]}), tmp_path / "b")
    a = json.loads((tmp_path / "a" / "best.json").read_text())
    b = json.loads((tmp_path / "b" / "best.json").read_text())
    assert b["metrics"]["energy"] < a["metrics"]["energy"]
    assert a["fitness"] > b["fitness"]
    manifest = json.loads((tmp_path / "b" / "manifest.json").read_text())
    assert manifest["resolved_options"]["objectives"]["weights"] == [1.0, 10.0]


# -- metrics an oracle reports ---------------------------------------------------------------------
SYNTHETIC_METRICS = "instability, energy, time_to_fall"


@pytest.mark.parametrize("objectives,fall_penalty", [
    ({"names": ["max:enrgy"]}, 1.0),  # primary: every loss would be constant
    ({"names": ["distance", "min:enrgy"], "weights": [1, 0.1]}, None),  # secondary: it would be ignored
    ({"names": ["distance", "head_stability"], "weights": [1, 0.1]}, None),  # a built-in the oracle lacks
])
def test_an_objective_reading_a_metric_the_oracle_does_not_report_is_refused(objectives, fall_penalty):
    with pytest.raises(ConfigError) as exc:
        build(RunConfig(oracle="synthetic", iterations=2, objectives=objectives, fall_penalty=fall_penalty))
    line = str(exc.value)
    assert "oracle 'synthetic' does not report" in line and SYNTHETIC_METRICS in line, line


def test_the_cli_refuses_a_misspelled_metric_before_the_run_directory_exists(tmp_path, capsys):
    from devlearn.cli import main

    assert main(["run", "--oracle", "function", "--oracle-opt", "dim=2", "--objective", "min:valeu",
                 "--fall-penalty", "10", "--iterations", "1", "--out", str(tmp_path / "r"), "--no-progress"]) == 2
    line = capsys.readouterr().err.strip()
    assert "\n" not in line and "'valeu'" in line and line.endswith("accepted: max: or min: one of value"), line
    assert not (tmp_path / "r").exists()
    assert main(["run", "--oracle", "function", "--oracle-opt", "dim=2", "--objective", "min:value",
                 "--fall-penalty", "10", "--iterations", "1", "--out", str(tmp_path / "r"), "--no-progress"]) == 0


def test_each_oracle_declares_the_metrics_its_records_report():
    from devlearn.registry import oracles

    for name, options in [("synthetic", {}), ("function", {"dim": 2}), ("acroban", {"t_end": 0.1}),
                          ("acroban", {"t_end": 0.1, "trolley_mode": "absent"})]:
        oracle = oracles.get(name)(options)
        x = oracle.layout.neutral()
        rec = oracle.evaluate(np.stack([x, x]), [None, None])
        assert all(set(r.metrics) - {"error"} == set(oracle.metric_names) for r in rec), (name, rec[0].metrics)


def test_an_oracle_that_declares_no_metrics_is_checked_at_its_first_batch(tmp_path):
    from devlearn.oracles.synthetic import SyntheticOracle
    from devlearn.registry import oracles
    from devlearn.run import run

    class Undeclared(SyntheticOracle):
        name = "test-undeclared"

        @property
        def metric_names(self):
            return None

    oracles.add("test-undeclared", Undeclared)
    try:
        base = dict(oracle="test-undeclared", iterations=1, optimizer_options={"initial_samples": 4, "batch_size": 2})
        with pytest.raises(ConfigError) as exc:
            run(RunConfig(**base, objectives={"names": ["distance", "min:enrgy"], "weights": [1, 0.1]}), tmp_path / "a")
        assert "the first batch of oracle 'test-undeclared' does not report" in str(exc.value)
        assert SYNTHETIC_METRICS in str(exc.value)
        run(RunConfig(**base, objectives={"names": ["distance", "min:energy"], "weights": [1, 0.1]}), tmp_path / "b")
    finally:
        oracles._entries.pop("test-undeclared", None)
