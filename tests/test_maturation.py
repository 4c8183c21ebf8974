import math

import numpy as np
import pytest

from devlearn import CASES, ConfigError, MotorSpace, motor_space_fraction
from devlearn.joints import acroban_joints
from devlearn.maturation import ParameterLayout, get_case
from devlearn.primitives import KEYPOINTS, PERIOD, PHASE, build_primitive


def test_case1_at_psi0_opens_only_group1_at_tan_tan():
    f = motor_space_fraction(0.0, 0.5, 0.17, 2, np.arange(1, 12))
    assert f[0] == pytest.approx(math.tan(0.5) * math.tan(0.17))
    assert f[0] == pytest.approx(0.0938, abs=5e-5)
    assert np.all(f[1:] == 0.0)


@pytest.mark.parametrize("alpha, beta, D", [(0.5, 0.17, 2), (0.4, 0.2, 6), (0.01, 1.49, 17), (1.2, 0.5, 1)])
def test_the_motor_space_opens_group_by_group_and_only_grows(alpha, beta, D):
    """Paper IV-A2: a fraction in [0, 1] that only grows with psi, each group behind the one before
    it by tan(alpha) in psi (the staggered release), and that ends fully open."""
    i = np.arange(1, 12)
    psis = np.linspace(0.0, 40.0, 801)
    f = np.array([motor_space_fraction(p, alpha, beta, D, i) for p in psis])  # (psi, group)
    assert np.all((0.0 <= f) & (f <= 1.0))
    assert np.all(np.diff(f, axis=0) >= 0.0)  # never closes as psi grows
    assert np.all(np.diff(f, axis=1) <= 0.0)  # a later group is never more open than an earlier one
    assert np.all(f[-1] == 1.0)
    delay = math.tan(alpha)
    for p in (0.3, 1.7, 6.0):
        assert np.allclose(motor_space_fraction(p + delay, alpha, beta, D, i[1:]),
                           motor_space_fraction(p, alpha, beta, D, i[:-1]))


# The paper's statements on its cases (Fig. 5 caption, V-A), checked on the shipped release order.

def _fractions(case, psi=0.0, order="paper"):
    table = acroban_joints(order)
    return table, dict(zip(table.names, MotorSpace(ParameterLayout(table), CASES[case]).fractions(psi)))


def test_paper_fig5_case1_opens_joints_1_and_2_at_about_10_percent():
    table, f = _fractions("case1")
    opened = [n for n in table.names if f[n] > 0]
    assert opened == ["pelvis_pitch", "pelvis_roll"]  # Fig. 3's joints 1 and 2: the pelvis
    assert all(0.08 < f[n] < 0.12 for n in opened)  # "around 10% of their motor space"


def test_paper_case2_has_all_motor_space_at_the_beginning():
    _, f = _fractions("case2")
    assert all(v == 1.0 for v in f.values())


def test_paper_case3_releases_all_joints_from_the_beginning_in_a_small_space():
    _, f = _fractions("case3")
    assert all(0.0 < v < 0.2 for v in f.values())


def test_paper_case4_begins_with_half_of_the_leg_articulation():
    table, f = _fractions("case4")
    legs = [n for n in table.names if n[:2] in ("l_", "r_")]
    trunk = [n for n in table.names if n not in legs]
    assert all(f[n] > 0 for n in trunk)
    opened = [n for n in legs if f[n] > 0]
    assert len(opened) == len(legs) // 2
    assert {n[2:] for n in opened} == {"hip_roll", "hip_yaw", "hip_pitch"}  # the proximal half


def test_case1_at_psi_4_where_the_paper_ended_has_every_joint_open():
    _, f = _fractions("case1", 4.0)
    assert all(v > 0 for v in f.values())
    assert f["l_ankle_roll"] == pytest.approx(0.124, abs=0.001)


def test_the_eleven_group_order_is_the_named_variant_the_paper_contradicts():
    table, f = _fractions("case1", order="eleven-groups")
    assert table.n_groups == 11 and [n for n in table.names if f[n] > 0] == ["pelvis_pitch"]
    table4, f4 = _fractions("case4", order="eleven-groups")
    assert not any(f4[n] > 0 for n in table4.names if n[:2] in ("l_", "r_"))  # no leg joint, against the text
    _, f2 = _fractions("case2", order="eleven-groups")
    assert all(v == 1.0 for v in f2.values())  # D = G + 9 opens every group wholly on 11 groups too
    assert set(acroban_joints("eleven-groups").names) == set(acroban_joints().names)


def test_the_tip_first_order_reverses_the_paper_groups_and_nothing_else():
    paper, tip = acroban_joints(), acroban_joints("tip-first")
    assert tip.names == paper.names  # same rows: a parameter vector means the same joints
    assert [j.group for j in tip.joints] == [paper.n_groups + 1 - j.group for j in paper.joints]
    assert [(j.neutral, j.low, j.high) for j in tip.joints] == [(j.neutral, j.low, j.high) for j in paper.joints]
    _, f = _fractions("case1", order="tip-first")
    assert [n for n in tip.names if f[n] > 0] == ["l_ankle_roll", "r_ankle_roll"]  # as the pelvis pair in paper order
    _, f1 = _fractions("case1", order="paper")
    assert sorted(f.values()) == sorted(f1.values())  # the same fractions, given to other joints


def test_unknown_release_order_is_one_clear_error():
    with pytest.raises(ConfigError, match="release_order.*eleven-groups"):
        acroban_joints("alphabetical")


def test_case3_releases_every_joint_with_small_ranges(acroban_layout):
    f = MotorSpace(acroban_layout, CASES["case3"]).fractions(0.0)
    assert np.all(f > 0) and np.all(f < 0.2)


def test_fraction_is_monotone_in_psi_and_clipped():
    psis = np.linspace(0, 20, 201)
    for case in ("case1", "case2", "case3", "case4"):
        c = CASES[case]
        f = np.array([motor_space_fraction(p, c.alpha, c.beta, c.depth(11), np.arange(1, 12)) for p in psis])
        assert np.all(np.diff(f, axis=0) >= 0)
        assert f.min() >= 0 and f.max() <= 1
        assert np.all(f[-1] == 1.0)  # psi = 20 opens everything


def test_trunk_to_tip_order():
    f = motor_space_fraction(1.0, 0.5, 0.17, 2, np.arange(1, 12))
    assert np.all(np.diff(f) <= 0)


@pytest.mark.parametrize("alpha,beta,D,field", [(0.0, 0.1, 2, "alpha"), (1.6, 0.1, 2, "alpha"),
                                                (0.5, -0.1, 2, "beta"), (0.5, math.pi / 2, 2, "beta"),
                                                (0.5, 0.1, -1, "D")])
def test_bad_case_parameters_name_the_field(alpha, beta, D, field):
    with pytest.raises(ConfigError, match=field):
        motor_space_fraction(0.0, alpha, beta, D, 1)
    with pytest.raises(ConfigError, match=field):
        get_case(f"alpha={alpha},beta={beta},D={D}")


def test_unknown_case_lists_the_valid_ones():
    with pytest.raises(ConfigError) as e:
        get_case("case9")
    assert "case1" in str(e.value) and "none" in str(e.value) and "\n" not in str(e.value)


def test_custom_case_string():
    c = get_case("alpha=0.3,beta=0.2,D=4")
    assert (c.alpha, c.beta, c.D) == (0.3, 0.2, 4.0)


def test_box_freezes_closed_joints_at_neutral_and_gates_only_keypoints(acroban_layout):
    ms = MotorSpace(acroban_layout, CASES["case1"])
    box = ms.box(0.0)
    lo = acroban_layout.reshape(box.low)
    up = acroban_layout.reshape(box.up)
    j = acroban_layout.joints
    # group 1 open a little, every other joint frozen at neutral
    closed = j.groups > 1
    assert np.all(lo[closed][:, KEYPOINTS] == j.neutral[closed, None])
    assert np.all(up[closed][:, KEYPOINTS] == j.neutral[closed, None])
    assert np.all(up[~closed][:, KEYPOINTS] > lo[~closed][:, KEYPOINTS])
    # period and phase keep their fixed ranges whatever psi
    cpg = acroban_layout.motor_primitive.options
    assert np.all(lo[:, PERIOD] == cpg.period_range[0]) and np.all(up[:, PHASE] == cpg.phase_range[1])


def test_box_grows_with_psi(acroban_layout):
    ms = MotorSpace(acroban_layout, CASES["case4"])
    boxes = [ms.box(p) for p in np.linspace(0, 10, 21)]
    for small, big in zip(boxes, boxes[1:]):
        assert np.all(big.low <= small.low) and np.all(big.up >= small.up)


@pytest.mark.parametrize("mode", ["scaled", "symmetric"])
def test_full_fraction_modes(acroban_layout, mode):
    ms = MotorSpace(acroban_layout, CASES["none"], mode)
    lo, hi = ms.joint_intervals(0.0)
    j = acroban_layout.joints
    if mode == "scaled":  # the whole range, also for an off-centre neutral
        assert np.allclose(lo, j.low) and np.allclose(hi, j.high)
    else:  # symmetric about neutral, clipped
        assert np.all(lo >= j.low) and np.all(hi <= j.high)
        assert np.allclose(np.minimum(j.neutral - lo, hi - j.neutral)[lo > j.low], (hi - j.neutral)[lo > j.low])


def test_fraction_scales_towards_neutral(acroban_layout):
    ms = MotorSpace(acroban_layout, CASES["case4"])
    lo, hi = ms.joint_intervals(0.0)
    f = ms.fractions(0.0)
    j = acroban_layout.joints
    assert np.allclose(hi - j.neutral, f * (j.high - j.neutral))
    assert np.allclose(j.neutral - lo, f * (j.neutral - j.low))


def test_layout_validation(acroban_layout):
    assert acroban_layout.dim == 153
    with pytest.raises(ConfigError, match="shape"):
        acroban_layout.validate(np.zeros(152))
    x = acroban_layout.neutral()
    x[3] = np.nan
    with pytest.raises(ConfigError, match="NaN"):
        acroban_layout.validate(x)
    with pytest.raises(ConfigError, match=r"primitive 'bezier-cpg' options: period_range must be \[low, high\] with 0 < low"):
        build_primitive("bezier-cpg", acroban_layout.joints, {"period_range": (0.0, 1.0)})


def test_case2_and_case3_open_every_group_of_any_table():
    from devlearn.joints import JointSpec, JointTable

    many = ParameterLayout(JointTable(tuple(JointSpec(f"j{i}", i, 0.0, -1.0, 1.0) for i in range(1, 25))))
    for name in ("case2", "case3"):
        assert np.all(MotorSpace(many, CASES[name]).fractions(0.0) > 0)  # 24 groups, beyond the paper's D = 17
    assert np.all(MotorSpace(many, CASES["case2"]).fractions(0.0) == 1.0)  # "all motor space available"
    assert CASES["case3"].depth(8) == 17  # Acroban's 8 groups: the paper's D
    custom = get_case("alpha=0.05,beta=0.18,D=G+9")
    assert custom.depth(24) == 33 and np.array_equal(MotorSpace(many, custom).box(1.0).up,
                                                     MotorSpace(many, CASES["case3"]).box(1.0).up)
    with pytest.raises(ConfigError, match="D"):
        MotorSpace(many, get_case("alpha=0.05,beta=0.18,D=G-30")).fractions(0.0)
