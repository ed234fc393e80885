"""Utilities and action choice against the thesis' worked examples (Tables 5.5-5.13, Eq 5.8-5.18)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from social_active_perception.policy.utility import (
    EPSILON,
    PRIORITIES,
    Action,
    choose_action,
    group_utility,
    group_utility_piecewise,
    group_utility_terms,
    max_utility,
    priorities_for,
    scanning_utility,
    weighted_utilities,
)

TOL = 1e-4

# (table, cluster, x, d, e^x/d^2, ln(x + eps), U) exactly as printed in the thesis.
GROUP_ROWS = [
    ("5.5", 1, 2, 1.26025, 4.65240, 0.69315, 5.34555),
    ("5.5", 2, 2, 1.21748, 4.98503, 0.69315, 5.67818),
    ("5.5", 3, 6, 2.37010, 71.81796, 1.79176, 73.60972),
    ("5.6", 1, 7, 6.02892, 30.17053, 1.94591, 32.11644),
    ("5.6", 2, 2, 5.35222, 0.25794, 0.69315, 0.95109),
    ("5.6", 3, 1, 6.11658, 0.07266, 1.11022e-15, 0.07266),
    ("5.8", 1, 0, 1.11831, 0.79956, -34.53878, -33.73922),
    ("5.8", 2, 2, 0.86812, 9.80462, 0.69315, 10.49777),
    ("5.9", 1, 2, 1.71627, 2.50852, 0.69315, 3.20167),
    ("5.9", 2, 3, 1.28990, 12.07175, 1.09861, 13.17036),
    ("5.9", 3, 7, 5.21914, 40.25900, 1.94591, 42.20491),
    ("5.9", 4, 2, 4.24306, 0.41042, 0.69315, 1.10357),
    ("5.9", 5, 1, 5.07776, 0.10543, 1.11022e-15, 0.10543),
    ("5.11", 1, 0, 1.19928, 0.69528, -34.53878, -33.84350),
    ("5.12", 1, 0, 2.00785, 0.24805, -34.53878, -34.29073),
    ("5.12", 2, 0, 2.53165, 0.15602, -34.53878, -34.38276),
    ("5.12", 3, 0, 1.47941, 0.45690, -34.53878, -34.08188),
    ("5.12", 4, 1, 3.98007, 0.17160, 1.11022e-15, 0.17160),
    ("5.12", 5, 1, 3.86569, 0.18190, 1.11022e-15, 0.18190),
    ("5.12", 6, 1, 4.37350, 0.14211, 1.11022e-15, 0.14211),
]

# (table, |L|, |U|, [max_L, max_U, max_S], [final utilities], chosen action); scenario DISCOVER.
ACTION_TABLES = [
    ("5.7", 10, 10, [73.60972, 32.11644, 4.00000], [36.80486, 32.11644, 0.40000], Action.GO_LIKELY),
    ("5.10", 5, 15, [10.49777, 42.20491, 5.33333], [5.24888, 42.20491, 0.53333], Action.GO_UNDEFINED),
    ("5.13", 1, 19, [-33.84350, 0.18190, 21.05263], [-16.92175, 0.18190, 2.10526], Action.SCANNING),
]
TABLE_GROUPS = {"5.7": ("5.5", "5.6"), "5.10": ("5.8", "5.9"), "5.13": ("5.11", "5.12")}


@pytest.mark.parametrize("table,cluster,x,d,exp_t,log_t,u", GROUP_ROWS,
                         ids=["table_%s_cluster_%d" % (r[0], r[1]) for r in GROUP_ROWS])
def test_group_utility_eq_5_12_matches_thesis_tables(table, cluster, x, d, exp_t, log_t, u):
    e, lg, total = group_utility_terms(x, d, EPSILON)
    assert float(e) == pytest.approx(exp_t, abs=TOL)
    assert float(lg) == pytest.approx(log_t, abs=TOL)
    assert float(total) == pytest.approx(u, abs=TOL)
    assert float(group_utility(x, d)) == pytest.approx(u, abs=TOL)


def test_log_term_of_a_single_point_is_float64_epsilon_as_printed_tables_5_6_5_9_5_12():
    # ln(1 + 1e-15) in float64 is 1.11022e-15 (the thesis prints exactly this value).
    assert float(group_utility_terms(1, 1.0)[1]) == pytest.approx(1.11022e-15, rel=1e-4)


def test_group_utility_is_vectorised_over_groups():
    x = np.array([r[2] for r in GROUP_ROWS])
    d = np.array([r[3] for r in GROUP_ROWS])
    np.testing.assert_allclose(group_utility(x, d), [r[6] for r in GROUP_ROWS], atol=TOL)


@pytest.mark.parametrize("n_l,n_u,expected", [(10, 10, 4.0), (5, 15, 5.33333), (1, 19, 21.05263)])
def test_scanning_utility_eq_5_14_tables_5_7_5_10_5_13(n_l, n_u, expected):
    assert scanning_utility(n_l, n_u, EPSILON) == pytest.approx(expected, abs=TOL)


def test_scanning_utility_eq_5_14_is_huge_when_a_set_is_empty_and_zero_without_points():
    assert scanning_utility(0, 10) == pytest.approx(10 / EPSILON, rel=1e-9)
    assert scanning_utility(7, 0) == pytest.approx(7 / EPSILON, rel=1e-9)
    assert scanning_utility(0, 0) == 0.0
    with pytest.raises(ValueError):
        scanning_utility(-1, 3)


def test_priorities_eq_5_8():
    assert priorities_for("DANGER") == (1.0, 0.5, 0.1)
    assert priorities_for("discover") == (0.5, 1.0, 0.1)
    assert set(PRIORITIES) == {"DANGER", "DISCOVER"}
    with pytest.raises(ValueError):
        priorities_for("RESCUE")


@pytest.mark.parametrize("table,n_l,n_u,maxima,final,action", ACTION_TABLES, ids=[t[0] for t in ACTION_TABLES])
def test_action_tables_eq_5_15_to_5_18(table, n_l, n_u, maxima, final, action):
    """Max of each group table (Eq 5.15/5.16), Eq 5.17, weights (DISCOVER) and argmax (Eq 5.18)."""
    t_l, t_u = TABLE_GROUPS[table]
    rows_l = [r for r in GROUP_ROWS if r[0] == t_l]
    rows_u = [r for r in GROUP_ROWS if r[0] == t_u]
    max_l = max_utility(group_utility([r[2] for r in rows_l], [r[3] for r in rows_l]))
    max_u = max_utility(group_utility([r[2] for r in rows_u], [r[3] for r in rows_u]))
    max_s = scanning_utility(n_l, n_u)
    np.testing.assert_allclose([max_l, max_u, max_s], maxima, atol=TOL)
    chosen, weighted = choose_action(max_l, max_u, max_s, priorities_for("DISCOVER"))
    np.testing.assert_allclose(weighted, final, atol=TOL)
    assert chosen == action
    # The table's own numbers give the same choice.
    assert choose_action(*maxima, PRIORITIES["DISCOVER"])[0] == action


def test_max_over_no_group_is_minus_inf_and_never_wins():
    assert max_utility([]) == -math.inf
    action, weighted = choose_action(-math.inf, -math.inf, 0.0, (0.5, 1.0, 0.1))
    assert action == Action.SCANNING
    assert weighted[0] == -math.inf and weighted[1] == -math.inf
    # 0 * -inf would be NaN; it stays -inf.
    assert weighted_utilities([-math.inf, 1.0, 2.0], (0.0, 1.0, 0.1))[0] == -math.inf


def test_ties_go_to_the_first_action():
    assert choose_action(1.0, 0.5, 5.0, (1.0, 2.0, 0.2))[0] == Action.GO_LIKELY


def test_piecewise_eq_5_11():
    assert float(group_utility_piecewise(0, 2.0)) == pytest.approx(math.log(EPSILON), abs=1e-12)
    assert float(group_utility_piecewise(6, 2.37010)) == pytest.approx(71.81796, abs=TOL)
    # Joined minus piecewise = ln(x + eps) for x >= 1 and e^0/d^2 at x = 0 (thesis Fig 5.19:
    # "about 4 units" over the plotted range, ln(55) = 4.007).
    x = np.arange(0, 21)
    for d in (1.0, 3.0, 5.0, 6.0):
        diff = group_utility(x, d) - group_utility_piecewise(x, d)
        assert diff[0] == pytest.approx(1.0 / d ** 2, abs=1e-9)
        np.testing.assert_allclose(diff[1:], np.log(x[1:]), atol=1e-6)


@given(st.integers(min_value=0, max_value=200), st.floats(min_value=0.05, max_value=50.0))
def test_group_utility_is_finite_and_grows_with_x(x, d):
    u0 = float(group_utility(x, d))
    u1 = float(group_utility(x + 1, d))
    assert math.isfinite(u0) and u1 > u0


def test_action_codes_are_0_1_2():
    assert [int(a) for a in Action] == [0, 1, 2]
    assert Action.GO_UNDEFINED.label == "GO UNDEFINED"


def test_saturating_utility_by_hand_and_its_effect_on_the_scenario_priorities():
    from social_active_perception.policy.utility import group_utility_saturating

    # x = 8 = x_s: e^8 (1 - e^-1) / 2^2 + ln 8
    u = group_utility_saturating([8.0], [2.0], 8.0)
    assert u[0] == pytest.approx(math.exp(8.0) * (1.0 - math.exp(-1.0)) / 4.0 + math.log(8.0), rel=1e-12)
    # a 56-point wall group vs a 9-point leg pair at the same distance: Eq 5.12 ratio ~e^47
    wall, legs = group_utility_saturating([56.0, 9.0], [3.0, 3.0], 8.0)
    assert 1.0 < wall / legs < 1.6  # (1 - e^-7) / (1 - e^-1.125) = 1.48
    from social_active_perception.policy.utility import group_utility as eq_5_12

    thesis_wall, thesis_legs = eq_5_12(np.array([56.0, 9.0]), np.array([3.0, 3.0]))
    assert thesis_wall / thesis_legs > 1e20  # Eq 5.12: no factor-2 priority can change that choice
    # DANGER (1.0 LIKELY vs 0.5 UNDEFINED) now prefers the legs; DISCOVER still the wall
    assert 1.0 * legs > 0.5 * wall and 0.5 * legs < 1.0 * wall
    with pytest.raises(ValueError):
        group_utility_saturating([1.0], [1.0], 0.0)
