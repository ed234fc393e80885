"""Votes -> detections: canonical-frame geometry, confidence-sorted NMS, training targets."""
from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from social_active_perception.perception.dr_spaam.postprocess import (
    NMS_RADIUS,
    nms,
    votes_to_detections,
    votes_to_xy,
    xy_to_offsets,
)
from social_active_perception.perception.dr_spaam.targets import point_targets


def test_canonical_frame_by_hand():
    # beam straight left (phi = 90 deg) at 2 m: dy along the beam (+y), dx towards increasing angle (-x)
    xy = votes_to_xy([2.0], [math.pi / 2], [[0.1, 0.3]])
    assert np.allclose(xy, [[-0.1, 2.3]])
    xy0 = votes_to_xy([1.0], [0.0], [[0.2, -0.5]])
    assert np.allclose(xy0, [[0.5, 0.2]])


def test_matches_published_polar_form():
    rng = np.random.default_rng(0)
    r = rng.uniform(0.5, 10, 50)
    phi = rng.uniform(-2, 2, 50)
    off = rng.uniform(-0.5, 0.5, (50, 2))
    # published canonical_to_global: phi + atan2(dx, r + dy), range (r + dy) / cos(that angle)
    tmp_phi = np.arctan2(off[:, 0], r + off[:, 1])
    rr = (r + off[:, 1]) / np.cos(tmp_phi)
    ref = np.stack([rr * np.cos(phi + tmp_phi), rr * np.sin(phi + tmp_phi)], 1)
    assert np.allclose(votes_to_xy(r, phi, off), ref)
    assert np.allclose(xy_to_offsets(r, phi, ref), off)


def test_nms_hand_made_votes():
    xy = np.array([[0.0, 0.0], [0.3, 0.0], [0.6, 0.0], [0.0, 0.5], [0.6, 0.1]])
    conf = np.array([0.9, 0.8, 0.7, 0.6, 0.65])
    # A(0.9) kept; B 0.3 from A suppressed; C 0.6 from A kept (B, suppressed, does not count);
    # E 0.1 from C suppressed; D exactly 0.5 from A kept (suppression is strictly closer than 0.5)
    assert NMS_RADIUS == 0.5
    assert nms(xy, conf, 0.5).tolist() == [0, 2, 3]


def test_votes_to_detections_end_to_end():
    # two beams vote for the same person at (2, 0), one for a person at (0, 3)
    r = np.array([2.1, 1.9, 3.2])
    phi = np.array([0.0, 0.0, math.pi / 2])
    off = np.array([[0.0, -0.1], [0.0, 0.1], [0.0, -0.2]])
    conf = np.array([0.4, 0.8, 0.6])
    xy, c = votes_to_detections(r, phi, conf, off)
    assert np.allclose(xy, [[2.0, 0.0], [0.0, 3.0]])
    assert np.allclose(c, [0.8, 0.6])
    xy2, c2 = votes_to_detections(r, phi, conf, off, min_confidence=0.7)
    assert np.allclose(xy2, [[2.0, 0.0]]) and np.allclose(c2, [0.8])


def test_nms_ties_and_non_finite():
    xy = np.array([[0.0, 0.0], [0.1, 0.0], [np.nan, 0.0], [5.0, 5.0]])
    conf = np.array([0.5, 0.5, 0.9, np.nan])
    assert nms(xy, conf).tolist() == [0]  # tie -> lower index; NaN vote / NaN confidence dropped
    assert nms(np.zeros((0, 2)), np.zeros(0)).tolist() == []


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(-5, 5), st.floats(-5, 5), st.floats(0, 1)), min_size=0, max_size=40))
def test_nms_properties(votes):
    xy = np.array([(x, y) for x, y, _ in votes]).reshape(-1, 2)
    conf = np.array([c for _, _, c in votes])
    keep = nms(xy, conf, 0.5)
    kept = xy[keep]
    # survivors are pairwise >= 0.5 apart, sorted by confidence, and every vote is covered
    d = np.hypot(kept[:, None, 0] - kept[None, :, 0], kept[:, None, 1] - kept[None, :, 1])
    assert np.all(d[~np.eye(len(keep), dtype=bool)] >= 0.5)
    assert np.all(np.diff(conf[keep]) <= 0)
    if len(xy):
        cover = np.hypot(xy[:, None, 0] - kept[None, :, 0], xy[:, None, 1] - kept[None, :, 1]).min(axis=1)
        assert np.all(cover < 0.5 + 1e-12)


def test_point_targets_published_rule():
    angles = np.radians(np.arange(-30.0, 30.0 + 1e-9, 0.5))
    r = np.full(angles.size, 6.0)
    person = np.array([[2.0, 0.0]])
    near = np.abs(angles) < math.radians(5.0)  # beams hitting a 'person' at ~2 m
    r[near] = 2.0 / np.cos(angles[near])  # a flat front at x = 2: y within +-0.175 m
    cls, reg, supported = point_targets(r, angles, person)
    assert supported.tolist() == [True]  # 19 beams within 0.4 m > 5
    assert np.all(cls[near] == 1)
    assert np.all(cls[~near] == 0)  # the wall at 6 m is > 0.8 m away
    # regression target: the person centre in each beam's canonical frame
    assert np.allclose(votes_to_xy(r[near], angles[near], reg[near]), person, atol=1e-5)
    # ignore band between 0.4 and 0.8 m, and unsupported people
    r2 = np.full(angles.size, 6.0)
    band = np.abs(angles - math.radians(10.0)) < math.radians(0.6)
    r2[band] = 2.0 / np.cos(angles[band])  # ~0.35 m off the person's bearing at 2 m
    cls2, _, sup2 = point_targets(r2, angles, np.array([[2.0, -0.25]]))
    assert sup2.tolist() == [False] and set(cls2[band].tolist()) <= {-1, 0}
    assert np.all(cls2[~band] == 0)
    # stride keeps every k-th beam; no people -> all background
    c3, g3, _ = point_targets(r, angles, np.zeros((0, 2)), stride=4)
    assert c3.shape == (31,) and np.all(c3 == 0) and g3.shape == (31, 2)
