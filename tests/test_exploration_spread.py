"""The exploration spread per release group and its proximo-distal statistic (devlearn.report.exploration,
which benchmarks/exploration.py applies to a campaign) on synthetic batches."""

import math

import numpy as np
import pytest

from devlearn.report import exploration

GROUPS = np.array([1, 2, 2])  # three joints, two release groups
DIM = 9 * len(GROUPS)


def test_uniform_batch_has_spread_one_over_sqrt12_and_a_constant_joint_none():
    rng = np.random.default_rng(0)
    low, up = -np.ones(DIM), 3 * np.ones(DIM)  # width 4
    x = low + rng.random((20000, DIM)) * (up - low)
    x[:, 9:18] = 0.5  # the second joint does not move: group 2 is the mean of 0 and the third joint's spread
    s = exploration.group_spread(x, low, up, GROUPS)
    assert s.shape == (2,)
    assert s[0] == pytest.approx(1 / math.sqrt(12), rel=0.02)
    assert s[1] == pytest.approx(0.5 / math.sqrt(12), rel=0.02)


def test_keypoints_only_ignore_period_and_phase():
    rng = np.random.default_rng(1)
    low, up = np.zeros(DIM), np.ones(DIM)
    x = np.full((500, DIM), 0.5)
    x.reshape(500, 3, 9)[:, :, [0, 8]] = rng.random((500, 3, 2))  # only period and phase vary
    assert np.allclose(exploration.group_spread(x, low, up, GROUPS, "keypoints"), 0.0)
    assert np.all(exploration.group_spread(x, low, up, GROUPS, "all") > 0.05)


def test_distal_groups_shrinking_first_give_negative_rho():
    ev = np.arange(10) * 30.0 + 30
    G = 8
    rate = np.linspace(0.05, 0.4, G)  # group 8 (tip) shrinks fastest
    spread = 0.3 * np.exp(-np.outer(np.arange(10), rate))
    st = exploration.order_statistics(ev, spread)
    assert st["rho_end"] == pytest.approx(-1.0)
    assert st["p_end"] < 0.05
    assert st["rho_half"] < 0
    flat = exploration.order_statistics(ev, np.full((10, G), 0.289))
    assert math.isnan(flat["rho_end"]) and math.isnan(flat["rho_half"])
