"""The update rules as the papers write them: PGPE's natural step (Sehnke et al. 2010) and PI-BB
(Stulp & Sigaud 2012), checked against closed forms; and every optimizer through the real loop,
interrupted and resumed, on the 153-parameter synthetic robot in case 1 (most joints frozen)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from devlearn.box import Box
from devlearn.optimizers.pgpe import pgpe_natural_step
from devlearn.optimizers.pi_bb import _limit_covar, pi_bb_update, pi_bb_weights
from devlearn.run import RunConfig, run


# -- PGPE ----------------------------------------------------------------------------------------
def sehnke_symmetric(eps, sigma, r_plus, r_minus, b, m, normalise=True, positive=True):
    """Sehnke et al. 2010 symmetric sampling, with reward normalisation as in PyBrain's pgpe.py."""
    if normalise:
        fakt = (r_plus - r_minus) / (2 * m - r_plus - r_minus)
        fakt2 = ((r_plus + r_minus) / 2 - b) / (m - b)
    else:
        fakt = (r_plus - r_minus) / 2
        fakt2 = (r_plus + r_minus) / 2 - b
    if positive:
        fakt2 = np.maximum(fakt2, 0)
    d_mean = np.mean(fakt[:, None] * eps, axis=0)
    d_std = np.mean(fakt2[:, None] * (eps**2 - sigma**2) / sigma, axis=0)
    return d_mean, d_std


@pytest.mark.parametrize("normalise,positive", [(True, True), (True, False), (False, False)])
def test_pgpe_natural_gradient_by_autograd_is_sehnkes_symmetric_update(normalise, positive):
    rng = np.random.default_rng(7)
    P, d = 6, 5
    mu, sigma = rng.normal(size=d), rng.uniform(0.1, 2.0, d)
    eps = rng.normal(size=(P, d)) * sigma
    r_plus, r_minus = rng.normal(size=P), rng.normal(size=P)
    m = max(r_plus.max(), r_minus.max()) + 0.3
    b = 0.1
    step = pgpe_natural_step(mu, sigma, mu + eps, mu - eps, r_plus, r_minus, b, m,
                             normalization="sehnke" if normalise else "none", positive_sigma=positive)
    d_mean, d_std = sehnke_symmetric(eps, sigma, r_plus, r_minus, b, m, normalise, positive)
    assert np.allclose(step.d_mean, d_mean, rtol=1e-10, atol=1e-12)
    assert np.allclose(step.d_std, d_std, rtol=1e-10, atol=1e-12)


def test_pgpe_frozen_parameters_get_no_step_and_no_nan():
    mu, sigma = np.zeros(3), np.array([1.0, 0.0, 1e-300])
    eps = np.array([[0.5, 0.0, 0.0]])
    step = pgpe_natural_step(mu, sigma, mu + eps, mu - eps, np.array([1.0]), np.array([0.0]), 0.0, 2.0)
    assert np.all(np.isfinite(step.d_mean)) and np.all(np.isfinite(step.d_std))
    assert step.d_mean[1] == step.d_std[1] == step.d_mean[2] == 0.0 and step.d_mean[0] > 0


# -- PI-BB ---------------------------------------------------------------------------------------
def test_pi_bb_weights_are_pi2s_exponentiated_normalised_costs():
    w = pi_bb_weights(np.array([3.0, 1.0, 2.0]), eliteness=10)
    e = np.exp(-10 * np.array([1.0, 0.0, 0.5]))
    assert np.allclose(w, e / e.sum())
    assert np.allclose(pi_bb_weights(np.full(4, 5.0), 10), 0.25)  # equal costs: equal weights
    assert pi_bb_weights(np.array([0.0, 1.0]), 1e3)[0] == pytest.approx(1.0)


def test_pi_bb_mean_and_covariance_updates():
    rng = np.random.default_rng(3)
    mean, covar = np.array([0.0, 1.0]), np.diag([1.0, 4.0])
    samples, costs = rng.normal(size=(10, 2)) + mean, rng.normal(size=10)
    w = pi_bb_weights(costs, 10)
    upd = pi_bb_update(mean, covar, samples, costs, eliteness=10, learning_rate=0.3)
    assert np.allclose(upd.mean, w @ samples)
    expected = 0.7 * np.diag(covar) + 0.3 * (w @ (samples - mean) ** 2)  # around the *old* mean
    assert np.allclose(upd.covar, np.diag(expected))
    decayed = pi_bb_update(mean, covar, samples, costs, covariance="decay", decay=0.9)
    assert np.allclose(decayed.covar, 0.81 * covar) and np.allclose(decayed.mean, upd.mean)


def test_a_full_covariance_from_k_samples_has_rank_at_most_k():
    """Why ``pi2`` is diagonal by default: 30 samples in 153-D give a rank-30 update."""
    rng = np.random.default_rng(0)
    d, K = 153, 30
    samples = rng.normal(size=(K, d))
    full = pi_bb_update(np.zeros(d), np.eye(d), samples, rng.normal(size=K), learning_rate=1.0, diagonal=False)
    assert np.linalg.matrix_rank(full.covar) <= K
    diag = pi_bb_update(np.zeros(d), np.eye(d), samples, rng.normal(size=K), learning_rate=1.0)
    assert np.linalg.matrix_rank(diag.covar) == d


def test_covariance_limits_keep_correlations_and_use_the_current_width():
    box = Box(np.zeros(3), np.array([1.0, 3.0, 0.0]))
    covar = np.array([[4.0, 1.0, 0.0], [1.0, 1e-8, 0.0], [0.0, 0.0, 0.0]])
    out = _limit_covar(covar, box, 0.01, 1 / 3)
    std = np.sqrt(np.diag(out))
    assert np.allclose(std, [1 / 3, 0.03, 0.0])
    assert np.isclose(out[0, 1] / (std[0] * std[1]), covar[0, 1] / np.sqrt(covar[0, 0] * covar[1, 1]))


# -- through the loop ----------------------------------------------------------------------------
LOOP_VARIANTS = [
    ("cma", {}), ("pso", {"batch_size": 10}), ("ng:TwoPointsDE", {"batch_size": 10}),
    ("pi2", {"batch_size": 10}), ("pgpe", {"pairs": 5}), ("random-search", {"batch_size": 10}),
    ("nsga2", {"pop_size": 10}),
]


@pytest.mark.parametrize("name,options", LOOP_VARIANTS, ids=[n for n, _ in LOOP_VARIANTS])
def test_interrupted_run_resumes_to_identical_records(run_interrupted, tmp_path, name, options):
    cfg = RunConfig(oracle="synthetic", optimizer=name, optimizer_options=options, iterations=8, seed=3, case="case1",
                    schedule="linear", schedule_options={"rate": 0.5})
    ref = run(cfg, tmp_path / "ref")

    run_interrupted(cfg, tmp_path / "cut", at=4)
    run(cfg, tmp_path / "cut", resume=True)
    ref_log = (ref.path / "log.jsonl").read_bytes()
    assert ref_log == (tmp_path / "cut" / "log.jsonl").read_bytes()
    psis = [json.loads(line)["psi"] for line in ref_log.splitlines()]
    assert psis[-1] > psis[0]  # the box really grew during the run
