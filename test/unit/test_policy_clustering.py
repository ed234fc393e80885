"""Ward agglomerative clustering with a 2.4 m threshold (thesis 5.5), both backends."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from social_active_perception.policy.clustering import DISTANCE_THRESHOLD, cluster_points

BACKENDS = ("sklearn", "scipy")
coord = st.floats(min_value=-50.0, max_value=50.0, allow_nan=False, allow_infinity=False)


def _same_partition(a, b) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return bool((np.equal.outer(a, a) == np.equal.outer(b, b)).all())


@pytest.mark.parametrize("backend", BACKENDS)
def test_empty_and_single_point(backend):
    r0 = cluster_points(np.empty((0, 2)), backend=backend)
    assert r0.n_clusters == 0 and r0.labels.shape == (0,) and r0.centroids.shape == (0, 2)
    r0b = cluster_points([], backend=backend)
    assert r0b.n_clusters == 0
    r1 = cluster_points([[3.0, -1.0]], backend=backend)
    assert r1.labels.tolist() == [0] and r1.sizes.tolist() == [1]
    np.testing.assert_allclose(r1.centroids, [[3.0, -1.0]])


@pytest.mark.parametrize("backend", BACKENDS)
def test_threshold_is_2_4_m_and_strict(backend):
    """Two points at >= 2.4 m are in different groups (thesis 5.5), closer ones in one group."""
    assert DISTANCE_THRESHOLD == 2.4
    assert cluster_points([[0, 0], [2.39, 0]], backend=backend).n_clusters == 1
    assert cluster_points([[0, 0], [2.4, 0]], backend=backend).n_clusters == 2
    assert cluster_points([[0, 0], [0, 2.41]], backend=backend).n_clusters == 2


@pytest.mark.parametrize("backend", BACKENDS)
@given(p=arrays(np.float64, (2,), elements=coord), angle=st.floats(0, 2 * np.pi), dist=st.floats(0.0, 10.0))
@settings(max_examples=60, deadline=None)
def test_two_points_property(backend, p, angle, dist):
    q = p + dist * np.array([np.cos(angle), np.sin(angle)])
    r = cluster_points(np.stack([p, q]), backend=backend)
    true_dist = float(np.hypot(*(q - p)))
    if true_dist < 2.4 - 1e-9:
        assert r.n_clusters == 1
    elif true_dist > 2.4 + 1e-9:
        assert r.n_clusters == 2


@pytest.mark.parametrize("backend", BACKENDS)
@given(n=st.integers(1, 20), seed=st.integers(0, 2 ** 31 - 1), centre=arrays(np.float64, (2,), elements=coord))
@settings(max_examples=40, deadline=None)
def test_tight_group_is_one_cluster(backend, n, seed, centre):
    """n <= 20 points in a 0.35 m disc: every Ward merge distance <= sqrt(n/2) * 0.7 < 2.4."""
    rng = np.random.default_rng(seed)
    r = 0.35 * np.sqrt(rng.uniform(size=n))
    t = rng.uniform(0, 2 * np.pi, size=n)
    pts = centre + np.stack([r * np.cos(t), r * np.sin(t)], axis=1)
    res = cluster_points(pts, backend=backend)
    assert res.n_clusters == 1
    np.testing.assert_allclose(res.centroids[0], pts.mean(axis=0), atol=1e-9)


@pytest.mark.parametrize("backend", BACKENDS)
@given(sizes=st.lists(st.integers(1, 6), min_size=1, max_size=6), seed=st.integers(0, 2 ** 31 - 1))
@settings(max_examples=40, deadline=None)
def test_far_apart_groups_separate(backend, sizes, seed):
    """Groups inside 0.5 m discs whose centres are >= 3.5 m apart (3.5 - 2 * 0.5 > 2.4) never merge."""
    rng = np.random.default_rng(seed)
    centres = 3.5 * np.stack([np.arange(len(sizes)), rng.integers(-3, 3, size=len(sizes))], axis=1).astype(float)
    pts, truth = [], []
    for k, (c, n) in enumerate(zip(centres, sizes)):
        r = 0.5 * np.sqrt(rng.uniform(size=n))
        t = rng.uniform(0, 2 * np.pi, size=n)
        pts.append(c + np.stack([r * np.cos(t), r * np.sin(t)], axis=1))
        truth += [k] * n
    res = cluster_points(np.concatenate(pts), backend=backend)
    # Tight groups (<= 6 points in 0.5 m: Ward distance <= sqrt(3) * 1.0 < 2.4) stay whole, too.
    assert _same_partition(res.labels, truth)
    assert res.n_clusters == len(sizes)


@given(pts=arrays(np.float64, st.tuples(st.integers(0, 40), st.just(2)), elements=coord))
@settings(max_examples=60, deadline=None)
def test_labels_centroids_sizes_are_consistent(pts):
    res = cluster_points(pts)
    assert res.labels.shape == (len(pts),)
    assert res.sizes.sum() == len(pts)
    if len(pts):
        # Renumbered by first appearance: 0, then each new label is the next integer.
        firsts = [int(res.labels[np.flatnonzero(res.labels == k)[0]]) for k in range(res.n_clusters)]
        assert firsts == list(range(res.n_clusters))
        assert res.labels[0] == 0
        for k in range(res.n_clusters):
            np.testing.assert_allclose(res.centroids[k], pts[res.labels == k].mean(axis=0), atol=1e-9)


def test_sklearn_and_scipy_give_the_same_partition():
    rng = np.random.default_rng(7)
    for n in (2, 5, 30, 106):
        pts = rng.uniform(0, 15, size=(n, 2))
        a = cluster_points(pts, backend="sklearn")
        b = cluster_points(pts, backend="scipy")
        assert np.array_equal(a.labels, b.labels)
        np.testing.assert_allclose(a.centroids, b.centroids)


def test_ward_is_not_single_linkage():
    """A chain 0-2-4 m: B-C are 2 m apart but {A, B} and {C} have Ward distance 3.46 m."""
    res = cluster_points([[0.0, 0.0], [2.0, 0.0], [4.0, 0.0]])
    assert res.labels.tolist() == [0, 0, 1]


@pytest.mark.parametrize("bad", [np.zeros((3, 3)), np.zeros(5), [[0.0, np.nan], [1.0, 1.0]], [[np.inf, 0.0]]])
def test_bad_input_is_rejected(bad):
    with pytest.raises(ValueError):
        cluster_points(bad)


def test_bad_parameters_are_rejected():
    with pytest.raises(ValueError):
        cluster_points([[0, 0], [1, 1]], backend="dbscan")
    with pytest.raises(ValueError):
        cluster_points([[0, 0], [1, 1]], distance_threshold=0.0)
