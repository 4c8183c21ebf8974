"""The inference statistics against hand-worked values, brute-force enumeration and scipy's own."""

import itertools
import math

import numpy as np
import pytest
from scipy import stats

from devlearn.report import inference as inf
from devlearn.report.inference import mann_whitney, planner, power, ranks
from devlearn.report.stats import holm

INF = math.inf


def _enumerated_p(x, y) -> float:
    """Two-sided p by listing every split of the pooled values: 2 min(P(R <= r), P(R >= r)), at most 1."""
    pooled = np.concatenate([np.asarray(x, float), np.asarray(y, float)])
    ranks = stats.rankdata(pooled)
    n, total = len(x), len(pooled)
    obs = ranks[:n].sum()
    sums = np.array([ranks[list(c)].sum() for c in itertools.combinations(range(total), n)])
    return min(1.0, 2 * min(np.mean(sums <= obs + 1e-9), np.mean(sums >= obs - 1e-9)))


def test_complete_separation_5_vs_5_is_2_over_252():
    res = mann_whitney([1, 2, 3, 4, 5], [6, 7, 8, 9, 10])
    assert res.method == inf.EXACT and res.U == 0.0
    assert res.p == pytest.approx(2 / 252) and res.p == pytest.approx(0.00794, abs=1e-5)


def test_ties_never_go_below_the_exact_minimum_and_equal_the_enumeration():
    # one group all -inf (runs that all fell): scipy's default falls back to the normal form, p 0.0075
    fell, walked = [-INF] * 5, [0.1, 0.2, 0.3, 0.4, 0.5]
    assert stats.mannwhitneyu(fell, walked).pvalue < 2 / 252  # the bug this module exists for
    res = mann_whitney(fell, walked)
    assert res.method == inf.EXACT_TIES and res.U == 0.0
    assert res.p >= 2 / 252 and res.p == pytest.approx(_enumerated_p(fell, walked)) == pytest.approx(2 / 252)
    rng = np.random.default_rng(4)
    for _ in range(30):  # heavy ties, unequal sizes, infinities: the counted p is the listed one
        n, m = rng.integers(2, 7, 2)
        x = rng.choice([-INF, 0.0, 1.0, 2.0, INF], n)
        y = rng.choice([-INF, 0.0, 1.0, 3.0], m)
        res = mann_whitney(x, y)
        assert res.p == pytest.approx(_enumerated_p(x, y), abs=1e-12)
        assert res.p >= 2 / math.comb(n + m, n) - 1e-12
        assert res.U == pytest.approx(stats.mannwhitneyu(x, y).statistic)
    same = mann_whitney([2.0] * 4, [2.0] * 3)
    assert same.p == 1.0 and same.U == 6.0


def test_no_ties_agrees_with_scipy_exact():
    rng = np.random.default_rng(5)
    for n, m in [(3, 9), (5, 5), (8, 7), (12, 10)]:
        x, y = rng.normal(0.8, 1, n), rng.normal(0, 1, m)
        x[0] = -INF  # infinities without ties still go the exact way
        res = mann_whitney(x, y)
        ref = stats.mannwhitneyu(x, y, method="exact")
        assert res.method == inf.EXACT
        assert (res.U, res.p) == pytest.approx((ref.statistic, ref.pvalue))
        # the counted distribution (used by the power functions) gives the same p as scipy
        sizes = (1,) * (n + m)
        obs2 = int(np.rint(2 * stats.rankdata(np.concatenate([x, y]))[:n].sum()))
        assert ranks._exact_p(sizes, n, obs2) == pytest.approx(ref.pvalue)


def test_monte_carlo_floor_and_reproducibility():
    x, y = np.arange(30.0), np.arange(30.0) + 100  # complete separation, too many splits to count here
    res = mann_whitney(x, y, rng=np.random.default_rng(0), max_splits=10, n_resamples=199)
    # each side never below 1/(R+1): the two-sided p is twice that
    assert res.method == inf.MONTE_CARLO and res.p == pytest.approx(2 / 200)
    a = mann_whitney(x[:8], y[:6] - 96, rng=np.random.default_rng(1), max_splits=10, n_resamples=999)
    b = mann_whitney(x[:8], y[:6] - 96, rng=np.random.default_rng(1), max_splits=10, n_resamples=999)
    assert a == b
    exact = mann_whitney(x[:8], y[:6] - 96)
    assert a.p == pytest.approx(exact.p, abs=0.03) and a.U == exact.U
    with pytest.raises(ValueError, match="rng"):
        mann_whitney(x, y, max_splits=10)


def test_nan_is_refused():
    with pytest.raises(ValueError, match="NaN"):
        mann_whitney([1.0, math.nan, 2.0], [3.0, 4.0])
    with pytest.raises(ValueError, match="at least one"):
        mann_whitney([], [1.0])


def test_a12_ci_brackets_the_estimate_is_reproducible_and_covers():
    rng = np.random.default_rng(6)
    x, y = rng.normal(0.5, 1, 12), rng.normal(0, 1, 9)
    res = inf.a12_ci(x, y, rng=np.random.default_rng(0), n_resamples=2000)
    assert res == inf.a12_ci(x, y, rng=np.random.default_rng(0), n_resamples=2000)
    assert res.a12 == pytest.approx(stats.mannwhitneyu(x, y).statistic / (12 * 9))
    assert 0 <= res.low <= res.a12 <= res.high <= 1 and res.high - res.low > 0.2
    # coverage of the true A12 = Phi(delta / sqrt 2) over repeated samples, near the nominal 95 %
    delta, hits = 1.0, 0
    for _ in range(200):
        r = inf.a12_ci(rng.normal(delta, 1, 10), rng.normal(0, 1, 10), rng=rng, n_resamples=999)
        hits += r.low <= stats.norm.cdf(delta / math.sqrt(2)) <= r.high
    assert 0.85 <= hits / 200 <= 0.99
    few = inf.a12_ci([1, 2, 3, 4], [0, 1, 2, 3, 4], rng=rng)
    assert math.isnan(few.low) and math.isnan(few.high) and few.a12 == pytest.approx(0.6)
    sep = inf.a12_ci([5.0, 6, 7, 8, 9], [-INF] * 5, rng=rng, n_resamples=500)
    assert (sep.a12, sep.low, sep.high) == (1.0, 1.0, 1.0)


def test_tost_equivalent_different_and_too_small():
    rng = np.random.default_rng(7)
    same_big = inf.tost_a12(rng.normal(0, 1, 200), rng.normal(0, 1, 200), margin=0.14, rng=rng, n_resamples=2000)
    assert same_big.equivalent and same_big.p < 0.05
    assert 0.36 < same_big.low <= same_big.high < 0.64  # the 90 % interval inside the margin
    apart = inf.tost_a12(rng.normal(2, 1, 30), rng.normal(0, 1, 30), margin=0.14, rng=rng, n_resamples=2000)
    assert not apart.equivalent and apart.p_upper > 0.5 and apart.p_lower < 0.01
    # perfectly interleaved groups (A12 near 0.5): 60 runs each show equivalence, 6 each cannot
    odd, even = np.arange(1.0, 121, 2), np.arange(2.0, 122, 2)
    many = inf.tost_a12(odd, even, margin=0.14, rng=rng, n_resamples=2000)
    assert many.equivalent and 0.36 < many.low and many.high < 0.64
    small = inf.tost_a12(odd[:6], even[:6], margin=0.14, rng=rng, n_resamples=2000)
    assert inf.a12_ci(odd[:6], even[:6], rng=rng).a12 == pytest.approx(15 / 36)
    assert not small.equivalent and small.p > 0.05 and small.low < 0.36  # too wide to fit in the margin
    tiny = inf.tost_a12([1.0, 1.1, 0.9], [1.0, 1.05, 0.95], margin=0.14, rng=rng)
    assert tiny.p == 1.0 and not tiny.equivalent  # under 5 runs: no interval, nothing shown
    const = inf.tost_a12([-INF] * 5, [-INF] * 5, margin=0.14, rng=rng, n_resamples=200)
    assert const.p == 1.0 and not const.equivalent  # all fell in both: a point is not an interval
    with pytest.raises(ValueError, match="margin"):
        inf.tost_a12([1.0] * 5, [2.0] * 5, margin=0.6, rng=rng)


def test_power_matches_the_verified_facts_at_5_vs_5():
    # verified-facts.md: 5 vs 5, Holm over 3: about 18 % power at A12 0.8, 44 % at 0.9
    assert inf.power_at(0.8, 5, 5, family_size=3, rng=np.random.default_rng(0), n_sim=20000) == pytest.approx(0.18, abs=0.015)
    assert inf.power_at(0.9, 5, 5, family_size=3, rng=np.random.default_rng(1), n_sim=20000) == pytest.approx(0.44, abs=0.015)
    assert inf.min_detectable_a12(5, 5, family_size=3, rng=np.random.default_rng(2)) > 0.95
    # the smallest p, 2/252 = 0.0079, never passes Holm over 7 (0.05 / 7 = 0.0071): nothing is detectable
    assert math.isnan(inf.min_detectable_a12(5, 5, family_size=7, rng=np.random.default_rng(3)))
    assert inf.power_at(0.999, 5, 5, family_size=7, rng=np.random.default_rng(3)) == 0.0
    assert inf.power_at(1.0, 5, 5, family_size=6, rng=np.random.default_rng(3)) == 1.0


def test_power_is_that_of_the_very_test():
    # the rejection region used by the power functions decides as mann_whitney itself does
    n_a, n_b, level = 6, 7, 0.05 / 2
    u_crit = power._critical_u(n_a, n_b, level)
    rng = np.random.default_rng(8)
    for _ in range(100):
        x, y = rng.normal(1.2, 1, n_a), rng.normal(0, 1, n_b)
        res = mann_whitney(x, y)
        assert (res.U >= u_crit) == (res.p < level and res.U > n_a * n_b / 2)
    # power_at against a plain simulation that calls the test on each campaign
    delta = math.sqrt(2) * stats.norm.ppf(0.85)
    hits = sum(mann_whitney(rng.normal(delta, 1, n_a), rng.normal(0, 1, n_b)).p < level for _ in range(400))
    assert inf.power_at(0.85, n_a, n_b, family_size=2, rng=rng) == pytest.approx(hits / 400, abs=0.07)


def test_power_is_monotone_in_n_and_in_a12_and_fast():
    def curve(a12s, n):
        return [inf.power_at(a, n, n, rng=np.random.default_rng(9), n_sim=2000) for a in a12s]

    by_a12 = curve([0.55, 0.65, 0.75, 0.85, 0.95], 8)  # one set of draws: exactly monotone
    assert by_a12 == sorted(by_a12) and by_a12[-1] > by_a12[0] + 0.5
    by_n = [inf.power_at(0.75, n, n, rng=np.random.default_rng(n), n_sim=4000) for n in (5, 8, 12, 20, 30)]
    assert all(b > a for a, b in zip(by_n, by_n[1:]))
    mdes = [inf.min_detectable_a12(n, n, family_size=3, rng=np.random.default_rng(n)) for n in (6, 10, 20, 40)]
    assert all(b < a for a, b in zip(mdes, mdes[1:])) and mdes[-1] < 0.72
    # and the min detectable A12 is where power_at reaches 80 % on the same draws
    mde = inf.min_detectable_a12(12, 12, rng=np.random.default_rng(10))
    assert inf.power_at(mde + 0.005, 12, 12, rng=np.random.default_rng(10)) >= 0.8
    assert inf.power_at(mde - 0.005, 12, 12, rng=np.random.default_rng(10)) < 0.8
    import time

    t = time.perf_counter()
    inf.min_detectable_a12(30, 30, family_size=7, rng=np.random.default_rng(11))
    assert time.perf_counter() - t < 1.0


def test_verdict_words():
    assert inf.verdict(0.024, 0.05, 0.96, (0.80, 1.0), 0.97) == "A > B (Holm p 0.024, A12 0.96 [0.80, 1.00])"
    assert inf.verdict(0.024, 0.05, 0.04, (0.0, 0.2), 0.97, labels=("cma", "pgpe"), direction=inf.LOWER) == (
        "cma < pgpe: cma better (Holm p 0.024, A12 0.04 [0.00, 0.20])")
    quiet = inf.verdict(0.42, 0.05, 0.62, (0.30, 0.88), 0.9503)
    assert quiet == "not detected (Holm p 0.42, A12 0.62 [0.30, 0.88]; 80 % power only from A12 >= 0.96 or <= 0.04)"
    assert "no A12 reaches 80 % power" in inf.verdict(0.056, 0.05, 1.0, (1.0, 1.0), math.nan)
    eq = inf.verdict(0.9, 0.05, 0.51, (0.42, 0.60), 0.65, margin=0.14, tost=0.012)
    assert eq == "equivalent within A12 [0.36, 0.64] (TOST p 0.012, A12 0.51 [0.42, 0.60])"
    neither = inf.verdict(0.5, 0.05, 0.55, (0.2, 0.9), 0.97, margin=0.14, tost=0.4)
    assert neither.startswith("not detected (") and "equivalence within A12 [0.36, 0.64] not shown (TOST p 0.4)" in neither
    both = inf.verdict(0.001, 0.05, 0.58, (0.55, 0.61), 0.55, margin=0.14, tost=0.001)
    assert both.startswith("A > B (") and "equivalent within A12 [0.36, 0.64]" in both
    assert inf.verdict(math.nan, 0.05, 0.5, (math.nan, math.nan), math.nan).startswith("no test")
    assert inf.verdict(0.3, 0.05, 0.6, (math.nan, math.nan), 0.9).startswith("not detected (Holm p 0.3, A12 0.60;")


def test_declared_tests_holm_within_families_tost_power_and_verdicts():
    rng = np.random.default_rng(11)
    sep_hi, low = [5.0, 6, 7, 8, 9], [0.0, 1, 2, 3, 4]
    rows = [
        ("final", "distance", "cma", "pgpe", sep_hi, low, inf.HIGHER),
        ("final", "distance", "cma", "hill", rng.normal(0.2, 1, 5), rng.normal(0, 1, 5), inf.HIGHER),
        inf.Comparison("final", "distance", "pgpe", "hill", [-INF] * 5, low, inf.HIGHER, margin=0.14),
        {"family": "falls", "metric": "fall share", "a": "cma", "b": "pgpe", "sample_a": np.arange(1.0, 121, 2),
         "sample_b": np.arange(2.0, 122, 2), "direction": inf.LOWER, "margin": 0.14},
        {"family": "falls", "metric": "fall share", "a": "cma", "b": "none", "sample_a": [0.1],
         "sample_b": [0.2, 0.3], "direction": "lower"},
    ]
    t = inf.declared_tests(rows, rng=np.random.default_rng(0), n_resamples=999, n_sim=2000)
    assert list(t.columns) == inf.DECLARED_COLUMNS and len(t) == 5
    again = inf.declared_tests(rows, rng=np.random.default_rng(0), n_resamples=999, n_sim=2000)
    assert t.equals(again)
    final = t[t["family"] == "final"]
    np.testing.assert_allclose(final["p_holm"], holm(final["p"]))  # Holm over the family's 3, not all 4
    assert (final["family_size"] == 3).all() and (t.loc[3, "family_size"] == 1)
    assert t.loc[0, "p"] == pytest.approx(2 / 252) and t.loc[0, "p_holm"] == pytest.approx(3 * 2 / 252)
    assert t.loc[0, "better"] == "cma" and t.loc[0, "verdict"].startswith("cma > pgpe: cma better (Holm p 0.024")
    assert t.loc[2, "method"] == inf.EXACT_TIES and t.loc[2, "better"] == "hill" and t.loc[2, "p"] >= 2 / 252
    assert t.loc[2, "tost_p"] == 1.0 and not t.loc[2, "equivalent"]
    assert t.loc[0, "mde_a12"] > 0.95 and t.loc[0, "mde_a12"] == t.loc[1, "mde_a12"]  # one power line per n and m
    assert t.loc[3, "equivalent"] and t.loc[3, "verdict"].startswith("equivalent within A12 [0.36, 0.64]")
    assert t.loc[3, "mde_a12"] < 0.7 and t.loc[3, "better"] == ""
    assert math.isnan(t.loc[4, "p"]) and t.loc[4, "verdict"].startswith("no test")
    if not t.loc[1, "significant"]:
        assert t.loc[1, "verdict"].startswith("not detected (Holm p ")
    assert not t["verdict"].str.contains("no difference").any()
    # a family of 7 at 5 vs 5: even complete separation (p 2/252) fails Holm, and the power line says so
    seven = inf.declared_tests([("f", "m", "a", f"b{k}", sep_hi, low, inf.HIGHER) for k in range(7)],
                               rng=np.random.default_rng(1), n_resamples=200)
    assert not seven["significant"].any() and seven["mde_a12"].isna().all()
    assert seven.loc[0, "verdict"] == ("not detected (Holm p 0.056, A12 1.00 [1.00, 1.00]; "
                                       "no A12 reaches 80 % power at this n and family size)")
    with pytest.raises(ValueError, match="NaN"):
        inf.declared_tests([("f", "m", "a", "b", [1.0, math.nan], [2.0, 3.0], inf.HIGHER)], rng=rng)
    assert list(inf.declared_tests([], rng=rng).columns) == inf.DECLARED_COLUMNS


def _cells(rng, n_blocks=20):
    """Blocks (case, seed) x optimizers: a shared block effect, 'cma' ahead of everyone by a lot."""
    import pandas as pd

    base = rng.normal(0, 2, (n_blocks, 1))
    shift = np.array([3.0, 0.6, 0.5, 0.0, -0.2])
    values = base + rng.normal(0, 0.5, (n_blocks, 5)) + shift
    return pd.DataFrame(values, columns=["cma", "pgpe", "pibb", "hill", "random"])


def test_friedman_one_treatment_dominates():
    table = _cells(np.random.default_rng(12))
    res = inf.friedman_cd(table)
    assert res.mean_ranks.index[0] == "cma" and res.mean_ranks.iloc[0] == 1.0  # best in every block
    ref = stats.friedmanchisquare(*(-table.to_numpy()).T)
    assert (res.statistic, res.p) == pytest.approx((ref.statistic, ref.pvalue)) and res.p < 1e-6
    assert res.mean_ranks.sum() == pytest.approx(15.0)  # 1 + ... + 5 per block
    assert (res.pairwise_p.loc["cma", ["hill", "random"]] < 0.05).all()
    assert res.pairwise_p.loc["pgpe", "pibb"] > 0.05 and res.pairwise_p.loc["cma", "cma"] == 1.0
    np.testing.assert_allclose(res.pairwise_p, res.pairwise_p.T)
    # Demsar's table: k = 5, alpha 0.05, q = 2.728; CD = q sqrt(k (k + 1) / (6 N))
    assert res.cd == pytest.approx(2.728 * math.sqrt(5 * 6 / (6 * 20)), rel=1e-3)
    low = inf.friedman_cd(-table, higher_is_better=False)  # the same order when lower is better
    assert list(low.mean_ranks.index) == list(res.mean_ranks.index)
    holed = table.copy()
    holed.iloc[0, 1] = math.nan
    holed.iloc[3, 0] = -INF  # a run that fell: last in its block
    res2 = inf.friedman_cd(holed, posthoc="conover")
    assert res2.dropped == 1 and res2.n_blocks == 19 and res2.cd is None and res2.mean_ranks["cma"] > 1.0
    assert (res2.pairwise_p.loc["cma", ["hill", "random"]] < 0.05).all()
    with pytest.raises(ValueError, match="3 treatments"):
        inf.friedman_cd(table[["cma", "hill"]])
    tied = inf.friedman_cd(table * 0)
    assert (tied.statistic, tied.p) == (0.0, 1.0)


def test_cd_diagram_writes_a_png(tmp_path):
    res = inf.friedman_cd(_cells(np.random.default_rng(13)))
    out = inf.cd_diagram(res, tmp_path / "figs" / "cd.png", title="final distance")
    data = out.read_bytes()
    assert out == tmp_path / "figs" / "cd.png" and data[:8] == b"\x89PNG\r\n\x1a\n"
    import matplotlib.image

    h, w = matplotlib.image.imread(out).shape[:2]
    assert w >= 800 and h >= 300


def test_planner_simulates_the_very_test():
    rng = np.random.default_rng(14)
    xs, ys = rng.choice([-INF, 0.1, 0.2, 0.3], (150, 6)), rng.choice([-INF, 0.0, 0.15], (150, 6))
    ours = planner._batch_significant(xs, ys, 0.05, +1, inf.PLANNER_EXACT_SPLITS)
    ref = [(r.p < 0.05 and r.U > 18) for r in (mann_whitney(x, y) for x, y in zip(xs, ys))]
    assert list(ours) == ref and 0 < ours.mean() < 1


def test_planner_needs_more_seeds_for_a_smaller_effect():
    rng = np.random.default_rng(15)
    pa, pb = rng.normal(0.5, 1, 8), rng.normal(0, 1, 8)
    big = inf.plan_seeds(pa, pb, target_a12=0.9, rng=np.random.default_rng(0), n_sim=400)
    small = inf.plan_seeds(pa, pb, target_a12=0.75, rng=np.random.default_rng(0), n_sim=400)
    assert big.model == "location shift" and big.a12 == pytest.approx(0.9, abs=0.01)
    assert big.n is not None and small.n is not None and small.n > big.n + 4
    for plan in (big, small):  # the answer is the first n of the curve at the power
        c = plan.curve
        assert list(c["n"]) == sorted(c["n"]) and c.loc[c["n"] == plan.n, "power"].item() >= 0.8
        assert (c.loc[c["n"] < plan.n, "power"] < 0.8).all()
    assert "seeds per cell reach 80 % power" in str(big)
    again = inf.plan_seeds(pa, pb, target_a12=0.9, rng=np.random.default_rng(0), n_sim=400)
    assert again.n == big.n and again.curve.equals(big.curve)
    down = inf.plan_seeds(pa, pb, target_a12=0.1, rng=np.random.default_rng(0), n_sim=400)
    assert down.n == pytest.approx(big.n, abs=2) and down.a12 == pytest.approx(0.1, abs=0.01)
    none = inf.plan_seeds(pa, pb, target_a12=0.55, n_max=12, rng=np.random.default_rng(0), n_sim=300)
    assert none.n is None and str(none).startswith("not reached by n_max = 12")


def test_planner_from_the_pilots_own_distributions():
    # separated pilots: every resampled campaign separates completely, so n is where 2 / C(2n, n) first
    # passes the level: 4 (2/70 = 0.029 < 0.05; 3 gives 2/20), 5 under Holm over 3 (2/252 < 0.0167)
    walked, fell = [0.3, 0.25, 0.4, 0.35, 0.31], [-INF, -INF, 0.1, 0.05, -INF]
    plan = inf.plan_seeds(walked, fell, rng=np.random.default_rng(0), n_sim=200)
    assert plan.model == "empirical" and plan.a12 == 1.0 and plan.n == 4
    assert inf.plan_seeds(walked, fell, family_size=3, rng=np.random.default_rng(0), n_sim=200).n == 5
    reversed_ = inf.plan_seeds(fell, walked, family_size=3, rng=np.random.default_rng(0), n_sim=200)
    assert reversed_.n == 5 and reversed_.a12 == 0.0
    with pytest.raises(ValueError, match="cannot be reached"):  # -inf ties cap a shifted A12
        inf.plan_seeds([-INF, -INF, -INF, 0.1], [-INF, -INF, 0.2, 0.3], target_a12=0.95, rng=np.random.default_rng(0))
