"""ID assignment and memory list (thesis 5.6.1)."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.distance import cdist

from social_active_perception.policy.memory import PointMemory, gated_assignment

coord = st.floats(min_value=-30.0, max_value=30.0, allow_nan=False, allow_infinity=False)
frames = st.lists(arrays(np.float64, st.tuples(st.integers(0, 15), st.just(2)), elements=coord), min_size=1,
                  max_size=6)


def test_new_points_get_the_first_unused_integers_in_order():
    m = PointMemory(association_radius=0.45)
    assert m.next_id == 0
    assert m.assign_ids([[0, 0], [5, 5], [10, 0]]).tolist() == [0, 1, 2]
    assert m.next_id == 3
    # Seen again (moved by < 0.45 m) -> same IDs; a new one -> 3.
    assert m.assign_ids([[10.2, 0.1], [20, 20], [0.1, -0.1]]).tolist() == [2, 3, 0]
    assert m.assign_ids(np.empty((0, 2))).tolist() == []
    assert m.next_id == 4


def test_ids_are_never_reused_after_points_disappear():
    m = PointMemory()
    m.assign_ids([[0, 0], [3, 0]])
    m.assign_ids([[40, 40]])
    assert m.assign_ids([[-9, -9]]).tolist() == [3]


def test_association_radius_is_a_parameter():
    assert PointMemory(association_radius=0.2).assign_ids([[0, 0]]).tolist() == [0]
    m = PointMemory(association_radius=0.2)
    m.assign_ids([[0, 0]])
    assert m.assign_ids([[0.3, 0]]).tolist() == [1]
    m2 = PointMemory(association_radius=0.5)
    m2.assign_ids([[0, 0]])
    assert m2.assign_ids([[0.3, 0]]).tolist() == [0]
    with pytest.raises(ValueError):
        PointMemory(association_radius=-1)


def test_one_to_one_two_close_points_never_share_an_id():
    m = PointMemory(association_radius=0.45)
    m.assign_ids([[0, 0]])
    ids = m.assign_ids([[0.1, 0], [-0.1, 0]])
    assert sorted(ids.tolist()) == [0, 1]


def test_visited_points_are_remembered_and_x_counts_the_others():
    m = PointMemory()
    ids = m.assign_ids([[0, 0], [0.5, 0], [1.0, 0], [8, 8]])
    assert m.mark_visited(ids[:2]) == 2
    assert m.mark_visited(ids[:1]) == 0  # already in the memory list
    assert len(m) == 2
    assert m.memory_list == {0: (0.0, 0.0), 1: (0.5, 0.0)}
    labels = np.array([0, 0, 0, 1])
    assert m.count_unvisited(ids, labels).tolist() == [1, 1]
    # Seen again from elsewhere: the same IDs, still visited.
    again = m.assign_ids([[0.05, 0.02], [0.52, 0.0], [1.01, 0.0], [8, 8.1]])
    assert again.tolist() == ids.tolist()
    assert m.is_visited(again).tolist() == [True, True, False, False]
    assert m.count_unvisited(again, labels, n_clusters=3).tolist() == [1, 1, 0]
    with pytest.raises(KeyError):
        m.mark_visited([99])


@given(frames)
@settings(max_examples=60, deadline=None)
def test_ids_are_monotonic_and_unique_per_frame(frames):
    m = PointMemory()
    seen_max = -1
    for pts in frames:
        before = m.next_id
        ids = m.assign_ids(pts)
        assert len(set(ids.tolist())) == len(ids)
        new = ids[ids >= before]
        # New IDs are exactly the next integers, handed out in input order.
        assert new.tolist() == list(range(before, before + len(new)))
        assert m.next_id == before + len(new) >= before
        assert (ids <= m.next_id - 1).all() if len(ids) else True
        seen_max = max(seen_max, int(ids.max()) if len(ids) else -1)
        assert seen_max == m.next_id - 1
        # The same frame again creates no new ID: every point is at distance 0 from a stored ID.
        # Which of several IDs stored at one position a point gets is a tie (hypothesis found
        # [(0,1),(1,1),(1,1)] then [(0,1),(0,1),(1,1)]): only the positions must agree.
        next_before = m.next_id
        again = m.assign_ids(pts)
        assert m.next_id == next_before
        assert len(set(again.tolist())) == len(again)
        np.testing.assert_array_equal(m.positions[np.searchsorted(m.ids, again)], pts.reshape(-1, 2))


@given(a=arrays(np.float64, st.tuples(st.integers(0, 12), st.just(2)), elements=coord),
       b=arrays(np.float64, st.tuples(st.integers(0, 12), st.just(2)), elements=coord),
       radius=st.floats(0.0, 5.0))
@settings(max_examples=80, deadline=None)
def test_gated_assignment_is_one_to_one_within_the_gate_and_maximal(a, b, radius):
    ia, ib = gated_assignment(a, b, radius)
    assert len(set(ia.tolist())) == len(ia) and len(set(ib.tolist())) == len(ib)
    if len(ia):
        assert (cdist(a[ia], b[ib]).diagonal() <= radius).all()
    # Maximal: no unmatched pair is within the gate (otherwise it could be added).
    ra = np.setdiff1d(np.arange(len(a)), ia)
    rb = np.setdiff1d(np.arange(len(b)), ib)
    if len(ra) and len(rb):
        assert (cdist(a[ra], b[rb]) > radius).all()


@pytest.mark.parametrize("bad", [np.zeros((2, 3)), [[np.nan, 0.0]], [[0.0, np.inf]]])
def test_bad_points_are_rejected(bad):
    with pytest.raises(ValueError):
        PointMemory().assign_ids(bad)
