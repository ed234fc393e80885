"""Reward of thesis 5.6.4-5.6.5: Eq 5.10, 5.20, 5.23, 5.24; Tables 5.15 and 5.16."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from social_active_perception.policy.reward import (
    REWARD_WEIGHTS,
    RewardTracker,
    match_detections,
    reward_rows,
    reward_weights_for,
    step_reward,
)

DISCOVER = reward_weights_for("DISCOVER")
DANGER = reward_weights_for("DANGER")


def test_weight_matrices_eq_5_23_5_24():
    np.testing.assert_array_equal(DISCOVER, [[1, 0.5, 2], [1, 0.5, -0.5]])
    np.testing.assert_array_equal(DANGER, [[1, 1, 2], [1, 1, -2]])
    np.testing.assert_array_equal(REWARD_WEIGHTS["UNWEIGHTED"], [[1, 1, 1], [1, 1, -1]])  # Eq 5.19


def test_table_5_15_gain_in_detection_discover():
    # p_{t-1} = 3, p_t = 5, dp = +2, common 3, new 2, lost 0 -> 1*2 + 0.5*3 + 2*2 = +7.5
    assert step_reward(2, 3, 2, 0, DISCOVER) == pytest.approx(7.5, abs=1e-4)


def test_table_5_16_loss_in_detection_discover():
    # p_{t-1} = 6, p_t = 4, dp = -2, common 3, new 1, lost 3 -> 1*(-2) + 0.5*3 + (-0.5)*3 = -2
    assert step_reward(-2, 3, 1, 3, DISCOVER) == pytest.approx(-2.0, abs=1e-4)


def test_eq_5_25_literal_would_not_give_table_5_16():
    """Eq 5.25 multiplies both rows by [dp, common, new]; Table 5.16 needs p_lost in row 2."""
    literal = DISCOVER @ np.array([-2.0, 3.0, 1.0])
    assert literal[1] == pytest.approx(-1.0)  # not the -2 of Table 5.16
    np.testing.assert_allclose(reward_rows(-2, 3, 1, 3, DISCOVER), [1.5, -2.0])
    np.testing.assert_allclose(reward_rows(2, 3, 2, 0, DISCOVER), [7.5, 3.5])


def test_danger_weights_on_the_same_counts():
    assert step_reward(2, 3, 2, 0, DANGER) == pytest.approx(2 + 3 + 4)
    assert step_reward(-2, 3, 1, 3, DANGER) == pytest.approx(-2 + 3 - 6)
    # dp = 0 uses the loss row (Eq 5.20 "dp <= 0").
    assert step_reward(0, 4, 1, 1, DANGER) == pytest.approx(0 + 4 - 2)


def _table_5_15_points():
    before = np.array([[1.0, 1.0], [3.0, 1.0], [5.0, 2.0]])
    after = np.concatenate([before + [[0.1, -0.1], [0.0, 0.2], [-0.2, 0.0]], [[8.0, 8.0], [9.0, 3.0]]])
    return before, after


def test_table_5_15_components_from_matched_detections():
    before, after = _table_5_15_points()
    ch = match_detections(before, after, match_radius=0.5)
    assert (ch.previous, ch.current, ch.delta, ch.common, ch.new, ch.lost) == (3, 5, 2, 3, 2, 0)
    tracker = RewardTracker(DISCOVER, match_radius=0.5)
    terms = tracker.step(before, after)
    assert terms.delta_reward == pytest.approx(7.5, abs=1e-4)
    assert terms.cumulative_reward == pytest.approx(7.5, abs=1e-4)


def test_table_5_16_components_from_matched_detections():
    before = np.array([[0.0, 0.0], [2.0, 0.0], [4.0, 0.0], [6.0, 0.0], [8.0, 0.0], [10.0, 0.0]])
    after = np.array([[0.1, 0.1], [2.0, -0.2], [4.3, 0.0], [0.0, 5.0]])  # 3 common, 1 new, 3 lost
    ch = match_detections(before, after, match_radius=0.5)
    assert (ch.previous, ch.current, ch.delta, ch.common, ch.new, ch.lost) == (6, 4, -2, 3, 1, 3)
    assert RewardTracker(DISCOVER, 0.5).step(before, after).delta_reward == pytest.approx(-2.0, abs=1e-4)


def test_cumulative_reward_eq_5_10():
    before, after = _table_5_15_points()
    tracker = RewardTracker(DISCOVER, 0.5)
    r1 = tracker.step(before, after)            # +7.5
    r2 = tracker.step(after, after)             # dp 0, common 5 -> 0 + 2.5 - 0 = 2.5
    r3 = tracker.step(after, np.empty((0, 2)))  # dp -5, lost 5 -> -5 + 0 - 2.5 = -7.5
    assert [r1.delta_reward, r2.delta_reward, r3.delta_reward] == pytest.approx([7.5, 2.5, -7.5])
    assert [r1.cumulative_reward, r2.cumulative_reward, r3.cumulative_reward] == pytest.approx([7.5, 10.0, 2.5])
    tracker.reset()
    assert tracker.total == 0.0 and tracker.steps == 0


def test_matching_is_one_to_one_and_uses_the_radius():
    # Two people close together before, one after: only one is common.
    ch = match_detections([[0, 0], [0.3, 0]], [[0.15, 0]], match_radius=0.5)
    assert (ch.common, ch.new, ch.lost) == (1, 0, 1)
    assert match_detections([[0, 0]], [[0.6, 0]], match_radius=0.5).common == 0
    assert match_detections([[0, 0]], [[0.6, 0]], match_radius=0.7).common == 1
    # Hungarian, not greedy: greedy nearest would pair (0.45) with b0 and leave a0 unmatched.
    ch = match_detections([[0.0, 0.0], [0.9, 0.0]], [[0.45, 0.0], [1.35, 0.0]], match_radius=0.46)
    assert ch.common == 2


@given(a=arrays(np.float64, st.tuples(st.integers(0, 10), st.just(2)), elements=st.floats(-10, 10)),
       b=arrays(np.float64, st.tuples(st.integers(0, 10), st.just(2)), elements=st.floats(-10, 10)))
@settings(max_examples=60, deadline=None)
def test_count_identities(a, b):
    ch = match_detections(a, b, 0.5)
    assert ch.common + ch.new == len(b)
    assert ch.common + ch.lost == len(a)
    assert ch.delta == ch.new - ch.lost
    assert min(ch.common, ch.new, ch.lost) >= 0
