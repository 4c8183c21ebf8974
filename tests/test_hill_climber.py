import numpy as np
import pytest

from devlearn import CASES, ConfigError, MotorSpace, Status
from devlearn.box import Box
from devlearn.evaluation import Evaluation
from devlearn.optimizers.base import Feedback
from devlearn.optimizers.hill_climber import HillClimber, hill_climber_batch
from devlearn.outcome import LossPolicy


def _feedback(x, fitness, status):
    evs = [Evaluation(f, s, 9.0 if s == "ok" else 1.0) for f, s in zip(fitness, status)]
    return Feedback(x, np.array([e.fitness for e in evs]), tuple(e.status for e in evs), LossPolicy(2.0).losses(evs))


def test_initialisation_is_200_uniform_samples_in_the_psi0_box(acroban_layout, rng):
    box = MotorSpace(acroban_layout, CASES["case1"]).box(0.0)
    hc = HillClimber(box.dim, rng)
    x = hc.ask(box)
    assert x.shape == (200, 153)
    assert box.contains(x)
    free = box.free
    # uniform: mean near the centre, spread over the free width
    assert np.allclose(x[:, free].mean(0), box.center[free], atol=0.12 * box.width[free].max())
    assert np.all(x[:, ~free] == box.low[~free])


def test_keeps_best_that_did_not_fall(rng):
    box = Box(np.zeros(3), np.ones(3))
    hc = HillClimber(3, rng, {"initial_samples": 4, "batch_size": 10})
    x = hc.ask(box)
    hc.tell(_feedback(x, [0.1, 0.9, 0.5, 0.3], ["ok", "fell", "ok", "ok"]))
    assert np.array_equal(hc.x_best, x[2])  # 0.9 fell: discarded from selection
    y = hc.ask(box)
    hc.tell(_feedback(y, [0.4] * 9 + [0.45], ["ok"] * 9 + ["fell"]))
    assert np.array_equal(hc.x_best, x[2])  # no iteration best beat 0.5
    z = hc.ask(box)
    hc.tell(_feedback(z, [0.6] + [0.0] * 9, ["ok"] * 10))
    assert np.array_equal(hc.x_best, z[0])


def test_60_40_split_and_15_percent_moves():
    rng = np.random.default_rng(3)
    box = Box(np.array([0.0, -2.0, 5.0, 1.0]), np.array([1.0, 2.0, 5.0, 1.5]))
    best = np.array([0.5, 0.0, 5.0, 1.2])
    batch, n_local = hill_climber_batch(best, box, rng, 30, 0.6, 0.15)
    assert n_local == 18 and batch.shape == (30, 4)
    local, uniform = batch[:18], batch[18:]
    assert np.all(np.abs(local - best) <= 0.15 * box.width + 1e-12)
    assert box.contains(batch)
    # the uniform part spreads over the whole box, far beyond +/-15 %
    assert np.any(np.abs(uniform[:, 1] - best[1]) > 0.15 * 4)
    # frozen dimension stays frozen
    assert np.all(batch[:, 2] == 5.0)


def test_local_moves_are_clipped_at_the_box_edge():
    rng = np.random.default_rng(0)
    box = Box(np.zeros(2), np.ones(2))
    batch, _ = hill_climber_batch(np.array([1.0, 0.0]), box, rng, 1000, 1.0, 0.15)
    assert box.contains(batch)
    assert np.any(batch[:, 0] == 1.0) and np.any(batch[:, 1] == 0.0)


def test_moves_scale_with_the_current_box_width(rng):
    hc = HillClimber(2, rng, {"initial_samples": 2, "batch_size": 30})
    small = Box(np.array([0.4, 0.4]), np.array([0.6, 0.6]))
    x = hc.ask(small)
    hc.tell(_feedback(x, [0.2, 0.1], ["ok", "ok"]))
    big = Box(np.zeros(2), np.ones(2) * 10)
    y = hc.ask(big)
    assert big.contains(y)
    assert np.max(np.abs(y[:18] - x[0])) > 0.2  # moves follow the widened box (15 % of 10)
    assert np.all(np.abs(y[:18] - x[0]) <= 1.5 + 1e-12)


def test_all_fallen_initialisation_falls_back_to_best_loss(rng):
    box = Box(np.zeros(2), np.ones(2))
    hc = HillClimber(2, rng, {"initial_samples": 3})
    x = hc.ask(box)
    hc.tell(_feedback(x, [0.1, 0.3, 0.2], ["fell"] * 3))
    assert np.array_equal(hc.x_best, x[1])


def test_bad_options_name_the_field_and_accepted_values(rng):
    with pytest.raises(ConfigError, match="batch_sise.*accepted: batch_size"):
        HillClimber(3, rng, {"batch_sise": 3})
    with pytest.raises(ConfigError, match="local_fraction"):
        HillClimber(3, rng, {"local_fraction": 1.5})
    with pytest.raises(TypeError, match="Generator"):
        HillClimber(3, 42)


def test_box_containment_over_a_growing_run(acroban_layout):
    from devlearn.oracles.synthetic import SyntheticOracle

    oracle = SyntheticOracle()
    ms = MotorSpace(acroban_layout, CASES["case1"])
    hc = HillClimber(153, np.random.default_rng(1), {"initial_samples": 20, "batch_size": 10})
    for psi in np.linspace(0, 6, 15):
        box = ms.box(psi)
        x = hc.ask(box)
        assert box.contains(x)
        evs = oracle.evaluate(x, [None] * len(x))
        fb = Feedback(x, np.array([e.fitness for e in evs]), tuple(e.status for e in evs), LossPolicy(2.0).losses(evs))
        hc.tell(fb)
    assert Status.OK in fb.status
