"""The kinematic reaching arm: kinematics, the reach cost, the oracle's records and a CLI run."""

import json

import numpy as np
import pytest

from devlearn.cli import main
from devlearn.errors import ConfigError
from devlearn.evaluation import Status
from devlearn.maturation import CASES, MotorSpace
from devlearn.oracles.arm import ArmOracle, forward_kinematics, link_lengths
from devlearn.oracles.reach_cost import proximal_weights, reach_cost


@pytest.mark.parametrize("morphology", ["human", "uniform", "reversed"])
def test_a_straight_arm_reaches_one_arm_length(morphology):
    lengths = link_lengths(10, morphology)
    assert lengths.sum() == pytest.approx(1.0)
    pts = forward_kinematics(np.zeros(10), lengths)
    assert pts.shape == (11, 2) and np.allclose(pts[-1], [1.0, 0.0])
    up = np.zeros(10)
    up[0] = np.pi / 2  # the shoulder turns the whole straight arm
    assert np.allclose(forward_kinematics(up, lengths)[-1], [0.0, 1.0])


def test_morphologies_order_their_links():
    human, reversed_ = link_lengths(6, "human"), link_lengths(6, "reversed")
    assert np.all(np.diff(human) < 0) and np.allclose(reversed_, human[::-1])
    assert np.allclose(link_lengths(4, "uniform"), 0.25)
    with pytest.raises(ConfigError, match="uniform"):
        link_lengths(4, "octopus")


def test_reach_cost_is_zero_at_the_target_at_rest():
    q = np.zeros((1, 31, 3))
    ee = np.broadcast_to(np.array([0.3, 0.4]), (1, 31, 2))
    c = reach_cost(ee, q, 0.02, np.array([0.3, 0.4]))
    assert c.cost[0] == 0.0 and c.distance[0] == 0.0 and c.acceleration[0] == 0.0
    off = reach_cost(ee, q, 0.02, np.array([0.3, 0.5]))
    assert off.cost[0] == pytest.approx(100 * 0.1**2)
    assert proximal_weights(4).sum() == pytest.approx(1.0) and np.all(np.diff(proximal_weights(4)) < 0)


def test_oracle_batch_shape_determinism_and_speed(rng):
    oracle = ArmOracle()
    box = MotorSpace(oracle.layout, CASES["none"]).box(0.0)
    x = np.clip(box.neutral + 0.1 * box.width * rng.standard_normal((1000, oracle.layout.dim)), box.low, box.up)
    seeds = [np.random.SeedSequence(i) for i in range(1000)]
    q, ee = oracle.trajectories(x)
    assert q.shape == (1000, 31, 10) and ee.shape == (1000, 31, 2)
    records = oracle.evaluate(x, seeds)
    assert len(records) == 1000 and set(records[0].metrics) == set(oracle.metric_names)
    again = oracle.evaluate(x[7:8], seeds[7:8])[0]  # a record does not depend on its batch
    assert again == records[7]
    for r in records:
        assert r.fitness == pytest.approx(-r.metrics["cost"])
        assert (r.status is Status.FAILED) == bool(r.metrics["failure_joint"])
        assert r.outcome in ("ok", "left its range")


def test_cost_zero_when_the_resting_arm_is_on_the_target():
    oracle = ArmOracle({"target": [1.0, 0.0]})
    rec = oracle.evaluate(oracle.layout.neutral()[None, :], [np.random.SeedSequence(0)])[0]
    assert rec.status is Status.OK and rec.metrics["cost"] == pytest.approx(0.0, abs=1e-20)
    assert ArmOracle().fitness_scale == pytest.approx(100 * 0.5)  # (1, 0) to (0.5, 0.5) at rest


def test_joint_limit_failure_and_its_opt_out():
    oracle = ArmOracle({"primitive": "accel-rbf"})
    x = oracle.layout.neutral()[None, :].copy()
    x[0, :5] = oracle.primitive.weight_bound()[0] * 3  # the shoulder past a quarter turn
    rec = oracle.evaluate(x, [np.random.SeedSequence(0)])[0]
    assert rec.status is Status.FAILED and rec.failure == "left its range" and rec.metrics["failure_joint"] == "shoulder"
    free = ArmOracle({"primitive": "accel-rbf", "joint_limits": "ignore"}).evaluate(x, [np.random.SeedSequence(0)])[0]
    assert free.status is Status.OK and free.fitness == rec.fitness


def test_options_are_checked():
    with pytest.raises(ConfigError, match="morphology"):
        ArmOracle({"morphology": "octopus"})
    with pytest.raises(ConfigError, match="link_lengths"):
        ArmOracle({"link_lengths": [1.0, 2.0]})
    with pytest.raises(ConfigError, match="unknown option"):
        ArmOracle({"targett": [0.0, 1.0]})
    six = ArmOracle({"link_lengths": [3, 1, 1, 1, 1, 1, 1, 1, 1, 1]})
    assert six.lengths[0] == pytest.approx(0.25)


def test_devlearn_run_with_the_arm(tmp_path, capsys):
    out_dir = tmp_path / "run"
    code = main(["run", "--oracle", "arm", "--optimizer", "pi2", "--schedule", "fixed", "--case", "none",
                 "--iterations", "3", "--seed", "2", "--oracle-opt", "morphology=uniform", "--out", str(out_dir),
                 "--no-progress"])
    out, err = capsys.readouterr()
    assert code == 0, err
    summary = json.loads(out)
    assert summary["complete"] and summary["iterations"] == 3
    assert (out_dir / "evaluations.parquet").exists()


def test_the_oracle_pickles_to_the_same_records(rng):
    import pickle

    oracle = ArmOracle({"morphology": "reversed", "via_time": 0.3})
    box = MotorSpace(oracle.layout, CASES["none"]).box(0.0)
    x = rng.uniform(box.low, box.up, (4, oracle.layout.dim))
    seeds = [np.random.SeedSequence(i) for i in range(4)]
    assert pickle.loads(pickle.dumps(oracle)).evaluate(x, seeds) == oracle.evaluate(x, seeds)


def test_the_linearised_end_effector_variance_matches_sampling(rng):
    """trace(J_j Sigma_jj J_j^T) summed over joints is the hand's variance for a small diagonal Sigma."""
    oracle = ArmOracle({"primitive": "accel-rbf", "joint_limits": "ignore"})
    box = MotorSpace(oracle.layout, CASES["none"]).box(0.0)
    mean = box.neutral + 0.05 * box.width * rng.standard_normal(oracle.layout.dim)
    var = (1e-3 * box.width) ** 2 * rng.uniform(0.5, 2.0, oracle.layout.dim)
    per_joint = oracle.end_effector_variance(mean, var)
    assert per_joint.shape == (10,) and np.all(per_joint >= 0)
    x = mean + np.sqrt(var) * rng.standard_normal((20_000, oracle.layout.dim))
    hand = oracle.trajectories(x)[1][:, oracle.via_index, :]
    assert per_joint.sum() == pytest.approx(hand.var(axis=0).sum(), rel=0.05)
    only_hand = np.where(oracle.layout.joint_of_parameter() == 9, var, 0.0)
    contributions = oracle.end_effector_variance(mean, only_hand)
    assert np.all(contributions[:9] == 0) and contributions[9] > 0


def test_the_arm_cases_campaign_is_the_studys_grid():
    """benchmarks/arm_cases.toml: four cases and none, four optimizers, 20 seeds, one rollout budget."""
    from pathlib import Path

    from devlearn.campaign import load_campaign

    c = load_campaign(Path(__file__).resolve().parent.parent / "benchmarks" / "arm_cases.toml")
    assert c.oracle == "arm" and set(c.cases) == {"case1", "case2", "case3", "case4", "none"}
    assert len(c.seeds) >= 20 and c.evaluations == 2020 and c.iterations is None
    assert {o.name for o in c.optimizers} == {"hill-climber", "cma", "pi2", "ng:DiagonalCMA"}
    batches = {o.name: o.options.get("batch_size", o.options.get("popsize")) for o in c.optimizers}
    assert set(batches.values()) == {20}  # equal batches as well as equal budgets
    assert [s.name for s in c.schedules] == ["linear"] and c.schedules[0].options["rate"] * 100 == pytest.approx(4.0)


@pytest.mark.parametrize("name", ["arm_cases.toml", "arm_cases_2017.toml"])
def test_the_quick_profile_runs_the_real_arm_at_a_tiny_budget(name, tmp_path):
    """``--profile quick`` is the study's smallest real run: its grid on the arm oracle itself (the
    smoke profile's synthetic stand-in says nothing of the arm), one seed, 420 rollouts, the clock
    paced so that psi still reaches 4 at the last of the 20 learning iterations."""
    from pathlib import Path

    from devlearn.campaign import load_campaign
    from devlearn.run import run

    path = Path(__file__).resolve().parent.parent / "benchmarks" / name
    full, quick = load_campaign(path), load_campaign(path, profile="quick")
    assert quick.oracle == "arm" and quick.oracle_options == full.oracle_options
    assert quick.cases == full.cases and [o.label for o in quick.optimizers] == [o.label for o in full.optimizers]
    assert quick.seeds == (0,) and quick.evaluations == 420 and quick.n_runs == 20
    spec = next(s for s in quick.runs() if s.optimizer == "pi2" and s.case == "case1")
    summary = run(spec.config, tmp_path / "run").summary()
    assert summary["complete"] and summary["evaluations"] == 420 and summary["psi_final"] == pytest.approx(4.0)
