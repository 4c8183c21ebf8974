"""The report's statistics against hand-worked values and scipy's own."""

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from devlearn.report.stats import a12, a12_magnitude, bootstrap_median_ci, ecdf_of_hits, ert, first_hits, holm, pairwise_tests


def test_holm_by_hand():
    # sorted: 0.005*4 = 0.02, 0.01*3 = 0.03, 0.03*2 = 0.06, max(0.04*1, 0.06) = 0.06
    np.testing.assert_allclose(holm([0.01, 0.04, 0.03, 0.005]), [0.03, 0.06, 0.06, 0.02])
    np.testing.assert_allclose(holm([0.5, 0.9]), [1.0, 1.0])
    out = holm([0.01, math.nan, 0.02])  # NaN is not a test: m = 2
    np.testing.assert_allclose(out[[0, 2]], [0.02, 0.02])
    assert math.isnan(out[1])


def test_a12_is_u_over_n1n2_and_magnitudes():
    rng = np.random.default_rng(1)
    x, y = rng.normal(0.3, 1, 9), np.round(rng.normal(0, 1, 7), 1)
    u = stats.mannwhitneyu(x, y, alternative="two-sided").statistic
    assert a12(x, y) == pytest.approx(u / (9 * 7))
    assert a12([1, 1], [1, 1]) == 0.5 and a12([2, 3], [1, 1]) == 1.0 and a12([0], [1]) == 0.0
    assert [a12_magnitude(v) for v in (0.5, 0.58, 0.66, 0.75, 0.2)] == ["negligible", "small", "medium", "large", "large"]


def test_pairwise_tests_match_scipy_and_holm():
    rng = np.random.default_rng(2)
    samples = {"a": rng.normal(0, 1, 8), "b": rng.normal(1, 1, 8), "c": rng.normal(3, 1, 8)}
    t = pairwise_tests(samples)
    assert list(zip(t["A"], t["B"])) == [("a", "b"), ("a", "c"), ("b", "c")]
    ps = [stats.mannwhitneyu(samples[a], samples[b], alternative="two-sided").pvalue for a, b in zip(t["A"], t["B"])]
    np.testing.assert_allclose(t["p"], ps)
    np.testing.assert_allclose(t["p_holm"], holm(ps))
    assert t.loc[1, "significant"] and t.loc[1, "A12"] == 0.0  # a vs c: every c larger
    same = pairwise_tests({"a": np.ones(4), "b": np.ones(4), "c": np.array([1.0])})
    assert same.loc[0, "p"] == 1.0 and same.loc[0, "A12"] == 0.5 and math.isnan(same.loc[1, "p"])


def test_bootstrap_median_ci_is_reproducible_and_brackets_the_median():
    data = np.random.default_rng(3).normal(size=(12, 4))
    data[:, 3] = 7.0
    m1 = bootstrap_median_ci(data, np.random.default_rng(0), n_resamples=500)
    m2 = bootstrap_median_ci(data, np.random.default_rng(0), n_resamples=500)
    for a, b in zip(m1, m2):
        np.testing.assert_array_equal(a, b)
    med, lo, hi = m1
    np.testing.assert_array_equal(med, np.median(data, axis=0))
    assert (lo <= med).all() and (med <= hi).all() and (lo < hi)[:3].all()
    assert lo[3] == hi[3] == 7.0
    ref = stats.bootstrap((data[:, 0],), np.median, n_resamples=500, method="percentile",
                          rng=np.random.default_rng(9)).confidence_interval
    _, lo0, hi0 = bootstrap_median_ci(data[:, :1], np.random.default_rng(9), n_resamples=500)
    assert (lo0[0], hi0[0]) == pytest.approx((ref.low, ref.high))
    _, lo1, _ = bootstrap_median_ci(data[:1], np.random.default_rng(0))
    assert np.isnan(lo1).all()  # one run: no interval


def test_first_hits_count_only_rollouts_that_stayed_up():
    ev = pd.DataFrame({
        "run_id": ["r"] * 5 + ["s"] * 3,
        "evaluation": [0, 1, 2, 3, 4, 0, 1, 2],
        "status": ["ok", "fell", "ok", "ok", "ok", "ok", "ok", "ok"],
        "fitness": [0.01, 0.50, 0.06, 0.12, 0.30, 0.0, 0.0, 0.0],
    })
    h = first_hits(ev, [0.05, 0.1, 0.4])
    r = h[h["run_id"] == "r"].set_index("target")["rollouts"]
    assert r[0.05] == 3 and r[0.1] == 4 and math.isnan(r[0.4])  # the fall at 0.5 m never counts
    assert (h["budget"] == [5, 5, 5, 3, 3, 3]).all()
    # ERT: successes at 3 (r) and never (s, budget 3) for 5 cm: (3 + 3) / 1
    s5 = h[h["target"] == 0.05]
    assert ert(s5["rollouts"], s5["budget"]) == 6.0
    assert ert([math.nan], [10]) == math.inf
    np.testing.assert_allclose(ecdf_of_hits(h, np.array([1, 3, 4, 100])), [0, 1 / 6, 2 / 6, 2 / 6])


def test_runs_that_never_stood_rank_below_every_distance():
    data = np.array([[-np.inf, 0.1], [-np.inf, 0.2], [0.3, -np.inf], [0.5, 0.4], [0.6, 0.5]])
    med, lo, hi = bootstrap_median_ci(data, np.random.default_rng(0), n_resamples=500)
    np.testing.assert_array_equal(med, [0.3, 0.2])  # the median with -inf ranked lowest
    assert np.isneginf(lo).all() and list(hi) == [0.6, 0.5]  # resamples may be mostly never-stood runs
    med, lo, hi = bootstrap_median_ci(np.array([[-np.inf], [-np.inf], [0.2]]), np.random.default_rng(0))
    assert np.isneginf(med[0]) and np.isneginf(lo[0]) and hi[0] == 0.2
    t = pairwise_tests({"walks back": np.array([-0.2, -0.1, -0.3]), "never stood": np.full(3, -np.inf)})
    assert t.loc[0, "A12"] == 1.0 and t.loc[0, "U"] == 9
