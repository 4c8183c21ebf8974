"""The published code's set-up of the proximo-distal studies as options (Stulp's dmp_bbo_matlab at
bb8357c): the limit term of the reach cost, the 2017 arms and targets, the covariance bounds and
the mean as first sample; and that earlier runs are unchanged when the options are off."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from devlearn.box import Box
from devlearn.loop import DevelopmentalLoop
from devlearn.optimizers.base import Feedback
from devlearn.optimizers.cma_es import CMAES
from devlearn.optimizers.pi_bb import PIBB, bound_covar
from devlearn.oracles.arm import HUMAN6, ArmOracle, arm_of, target_grid
from devlearn.oracles.reach_cost import reach_cost
from devlearn.run import RunConfig, build


def test_the_limit_term_is_the_hand_joints_largest_excursion(rng):
    q = rng.normal(size=(3, 31, 6))
    ee = rng.normal(size=(3, 31, 2))
    off = reach_cost(ee, q, 0.02, np.array([0.5, 0.5]))
    on = reach_cost(ee, q, 0.02, np.array([0.5, 0.5]), limit_weight=1.0)
    assert off.limit is None
    assert np.allclose(on.limit, np.abs(q[:, :, -1]).max(axis=1))
    assert np.array_equal(on.cost, off.cost + on.limit)


def test_the_limit_term_off_leaves_the_arms_records_as_they_were(rng):
    plain, charged = ArmOracle({"primitive": "accel-rbf"}), ArmOracle({"primitive": "accel-rbf", "limit_weight": 1.0})
    assert plain.metric_names == ("cost", "distance", "acceleration", "failure_joint")
    assert charged.metric_names == ("cost", "distance", "acceleration", "limit", "failure_joint")
    x = 0.01 * plain.layout.box(plain.table.low, plain.table.high).width * rng.normal(size=(4, plain.layout.dim))
    seeds = [np.random.SeedSequence(i) for i in range(4)]
    a, b = plain.evaluate(x, seeds), charged.evaluate(x, seeds)
    q, ee = plain.trajectories(x)
    expected = reach_cost(ee, q, 0.02, np.array([0.5, 0.5])).cost  # the formula without the term
    assert [r.fitness for r in a] == [-float(c) for c in expected]
    assert set(a[0].metrics) == {"cost", "distance", "acceleration", "failure_joint"}
    assert [rb.fitness for rb in b] == pytest.approx([ra.fitness - rb.metrics["limit"] for ra, rb in zip(a, b)])


def test_the_2017_arms_and_any_joint_count():
    six = ArmOracle({"n_joints": 6, "link_lengths": list(arm_of("human6")), "primitive": "accel-rbf"})
    assert six.table.names == ("shoulder", "joint02", "joint03", "joint04", "joint05", "joint06")
    assert np.allclose(six.lengths, np.array(HUMAN6) / sum(HUMAN6)) and six.layout.dim == 30
    assert np.allclose(ArmOracle({"n_joints": 6, "link_lengths": list(arm_of("inverted6"))}).lengths,
                       six.lengths[::-1])
    twelve = ArmOracle({"n_joints": 12, "morphology": "uniform"})
    assert len(twelve.table) == 12 and list(twelve.table.groups) == list(range(1, 13))
    assert twelve.table.low[-1] == twelve.table.low[9] and np.allclose(twelve.lengths, 1 / 12)


def test_the_target_grid_is_the_codes_twenty_points_within_reach():
    g = target_grid()
    assert g.shape == (20, 2)
    assert np.all(np.hypot(g[:, 0], g[:, 1]) <= 1 + 1e-12) and np.all(g[:, 1] >= 0.2 - 1e-12)
    for on_circle in ([0.0, 1.0], [0.6, 0.8], [0.8, 0.6]):
        assert np.any(np.all(np.isclose(g, on_circle), axis=1))


def test_covariance_bounds_cap_then_floor_each_block():
    covar = np.diag([20.0, 1.0, 0.001, 0.3, 0.3, 0.0])
    free = np.array([True, True, True, True, True, False])
    out = bound_covar(covar, (0.05, 0.05, 10.0), 3, free)
    # block 1: capped at 10, the relative floor 0.05 * 10 = 0.5; block 2: the absolute floor 0.05 is
    # below 0.3, the relative floor 0.015 too; the frozen parameter keeps 0
    assert np.allclose(np.diag(out), [10.0, 1.0, 0.5, 0.3, 0.3, 0.0]) and not np.any(out - np.diag(np.diag(out)))
    rng = np.random.default_rng(0)
    a = rng.normal(size=(3, 3))
    full = np.zeros((6, 6))
    full[:3, :3] = a @ a.T * 30
    full[3:, 3:] = np.eye(3) * 1e-4
    full[0, 4] = full[4, 0] = 0.1  # between blocks: dropped (one distribution per joint)
    out = bound_covar(full, (0.05, 0.05, 10.0), 3, np.ones(6, dtype=bool))
    vals = np.linalg.eigvalsh(out[:3, :3])
    assert vals.max() <= 10 + 1e-9 and vals.min() >= 0.5 - 1e-9 and out[0, 4] == 0.0
    assert np.allclose(out[3:, 3:], 0.05 * np.eye(3))


def test_pi2_with_the_codes_rules_samples_the_mean_first_and_keeps_its_bounds():
    box = Box(-50 * np.ones(10), 50 * np.ones(10))
    opt = PIBB(10, np.random.default_rng(1), {"batch_size": 8, "covar_bounds": [0.05, 0.05, 10.0], "covar_block": 5,
                                              "covar_init": 0.05, "first_is_mean": True, "learning_rate": 1.0})
    for k in range(40):
        x = opt.ask(box)
        assert np.array_equal(x[0], opt.search_mean())
        assert k or np.all(x[0] == 0.0)  # the first batch's mean: the box's neutral point
        opt.tell(Feedback.from_loss(x, np.sum((x - 20.0) ** 2, axis=1)))
        var = opt.exploration_variances().reshape(2, 5)
        assert np.all(var <= 10.0) and np.all(var >= 0.05)
        assert np.all(var >= 0.05 * var.max(axis=1, keepdims=True) - 1e-12)


def test_cma_with_the_codes_floor_and_mean_first():
    box = Box(-2 * np.ones(6), 2 * np.ones(6))
    opt = CMAES(6, np.random.default_rng(1), {"popsize": 8, "first_is_mean": True, "min_std": 0.01, "diagonal": True})
    for _ in range(30):
        x = opt.ask(box)
        assert np.allclose(x[0], opt.search_mean(), atol=1e-12)
        opt.tell(Feedback.from_loss(x, np.sum((x - 0.3) ** 2, axis=1)))
    assert np.all(np.sqrt(opt.exploration_variances()) >= 0.01 * 4 * (1 - 1e-9))


def _fingerprint(optimizer: str, options: dict, case: str) -> str:
    """A hash of every update's exploration and best of a 5-iteration arm run."""
    c = build(RunConfig(oracle="arm", optimizer=optimizer, schedule="fixed" if case == "none" else "linear", case=case,
                        iterations=5, seed=3, oracle_options={"primitive": "accel-rbf", "joint_limits": "ignore"},
                        optimizer_options=options))
    loop = DevelopmentalLoop(c.oracle, c.optimizer, c.schedule, c.motor_space, c.budget, 3,
                             loss_policy=c.loss_policy, goal=c.goal, curriculum=c.curriculum)
    h = hashlib.sha256()
    for _ in loop.iterate():
        h.update(np.asarray(c.optimizer.exploration_variances(), dtype=float).tobytes())
        h.update(np.float64(loop.state.best_fitness).tobytes())
    return h.hexdigest()[:16]


PI2 = {"batch_size": 20, "eliteness": 10.0, "learning_rate": 1.0, "sigma0": 0.0024, "min_std": 0.0024}
CMA = {"popsize": 20, "sigma0": 0.0024}


@pytest.mark.parametrize("case,expected", [("none", "7c6a67cacd7f8688"), ("case4", "678c9a7ceaa521a2")])
def test_pi2_on_the_arm_runs_as_before_the_codes_rules(case, expected):
    """The hashes were written by the code before these options existed (elementwise numpy only,
    so they travel across machines); the options at their defaults give the same run."""
    assert _fingerprint("pi2", PI2, case) == expected
    off = {**PI2, "covar_bounds": None, "covar_block": None, "covar_init": None, "first_is_mean": False}
    assert _fingerprint("pi2", off, case) == expected


@pytest.mark.parametrize("case", ["none", "case4"])
def test_cma_with_the_new_options_off_runs_as_without_them(case):
    assert _fingerprint("cma", {**CMA, "min_std": 0.0, "first_is_mean": False}, case) == _fingerprint("cma", CMA, case)
