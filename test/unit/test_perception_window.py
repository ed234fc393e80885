"""Perception window: frame transforms, voxel merge of points, detection merge (analytic cases)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from social_active_perception.perception import window as pw


def test_laser_to_map_rotation_and_translation():
    pts = np.array([[1.0, 0.0], [0.0, 2.0]])
    out = pw.laser_to_map(pts, [3.0, -1.0, math.pi / 2])
    np.testing.assert_allclose(out, [[3.0, 0.0], [1.0, -1.0]], atol=1e-12)


def test_ranges_to_points_skips_inf():
    r = np.array([1.0, np.inf, 2.0, np.nan])
    a = np.array([0.0, 0.1, math.pi / 2, 0.3])
    np.testing.assert_allclose(pw.ranges_to_points(r, a), [[1.0, 0.0], [0.0, 2.0]], atol=1e-12)


def test_voxel_downsample_means_per_cell():
    pts = np.array([[0.01, 0.01], [0.05, 0.09], [0.31, 0.0], [0.02, 0.03]])
    out = pw.voxel_downsample(pts, 0.15)
    np.testing.assert_allclose(out, [[(0.01 + 0.05 + 0.02) / 3, (0.01 + 0.09 + 0.03) / 3], [0.31, 0.0]])
    assert pw.voxel_downsample(np.zeros((0, 2)), 0.15).shape == (0, 2)


def test_merge_detections_keeps_best_and_counts_support():
    xy = np.array([[0.0, 0.0], [0.2, 0.0], [3.0, 0.0], [0.1, 0.1]])
    conf = np.array([0.5, 0.9, 0.4, 0.1])
    c, best, support = pw.merge_detections(xy, conf, 0.5)
    assert best.tolist() == [0.9, 0.4]
    assert support.tolist() == [3, 1]
    w = np.array([0.9, 0.5, 0.1])
    np.testing.assert_allclose(c[0], (np.array([[0.2, 0.0], [0.0, 0.0], [0.1, 0.1]]) * w[:, None]).sum(0) / w.sum())


def test_snapshot_same_person_seen_from_two_poses_is_one_person():
    win = pw.PerceptionWindow(point_resolution=0.15, merge_radius=0.5, conf_thresh=0.35)
    # A person at (2, 1) in map seen from two robot poses.
    for pose in ([0.0, 0.0, 0.0], [1.0, 1.0, math.pi / 2]):
        local = np.array([[2.0 - pose[0], 1.0 - pose[1]]])
        if pose[2]:
            local = np.array([[1.0 - pose[1], -(2.0 - pose[0])]])  # rotate map->laser by -pi/2
        win.add_points(pose, likely_laser=local, undefined_laser=np.zeros((0, 2)))
        win.add_detections(pose, local, [0.8])
    win.add_detections([0.0, 0.0, 0.0], np.array([[5.0, 5.0]]), [0.2])  # below threshold
    snap = win.snapshot()
    assert snap.n_scans == 2
    np.testing.assert_allclose(snap.people, [[2.0, 1.0]], atol=1e-9)
    assert snap.people_support.tolist() == [2]
    assert len(snap.all_detections) == 2
    np.testing.assert_allclose(snap.likely, [[2.0, 1.0]], atol=1e-9)
    win.clear()
    assert win.snapshot().people.shape == (0, 2)


def test_bad_inputs_fail_loudly():
    win = pw.PerceptionWindow()
    with pytest.raises(ValueError):
        win.add_points([np.nan, 0.0, 0.0])
    with pytest.raises(ValueError):
        win.add_detections([0.0, 0.0, 0.0], np.zeros((2, 2)), [0.5])
    with pytest.raises(ValueError):
        pw.PerceptionWindow(conf_thresh=2.0)


@settings(max_examples=40, deadline=None)
@given(arrays(np.float64, st.tuples(st.integers(0, 60), st.just(2)), elements=st.floats(-20, 20)),
       st.floats(0.01, 1.0))
def test_voxel_downsample_never_more_points_and_stays_in_hull(points, res):
    out = pw.voxel_downsample(points, res)
    assert out.shape[0] <= points.shape[0]
    if points.shape[0]:
        assert np.all(out.min(axis=0) >= points.min(axis=0) - 1e-9)
        assert np.all(out.max(axis=0) <= points.max(axis=0) + 1e-9)


# ---------------------------------------------------------------- leg footprint (perception/footprint.py)
FP_ANGLES = np.linspace(-1.80437970161, 1.80437970161, 626)


def _legs_and_cone_scan():
    from social_active_perception.sim.geometry.raycast import wall_and_circles_ranges

    legs = [[2.0, 0.4, 0.0666], [2.0, 0.6, 0.0666]]  # side by side as seen from the laser
    cone = [[2.0, -0.8, 0.11]]
    return wall_and_circles_ranges(FP_ANGLES, wall_x=6.0, circles=legs + cone).astype(float)


def _window_with(poses, ranges, detections_laser):
    w = pw.PerceptionWindow(0.15, 0.5, 0.35)
    for pose in poses:
        w.add_ranges(pose, ranges, FP_ANGLES)
        w.add_detections(pose, detections_laser, np.full(len(detections_laser), 0.9))
    return w


def test_snapshot_footprint_of_still_window_tells_legs_from_a_cone():
    pose = np.array([1.0, 2.0, 0.5])  # the laser frame is not the map frame: the window converts back
    det = np.array([[2.0, 0.5], [2.0, -0.8]])
    snap = _window_with([pose] * 5, _legs_and_cone_scan(), det).snapshot()
    fp = snap.footprint()
    assert fp.shape == (2,)
    # people are sorted by confidence (equal here, so in input order): legs, then the cone
    assert 0.03 <= fp[0] <= 0.045
    assert fp[1] < 1e-6
    radius = snap.outline_radius()
    assert radius.shape == (2,) and radius[1] == pytest.approx(0.11, abs=1e-6)  # the cone's own radius


def test_snapshot_footprint_unknown_when_the_laser_moved_or_too_few_scans():
    det = np.array([[2.0, 0.5]])
    ranges = _legs_and_cone_scan()
    moved = _window_with([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.2, 0.0, 0.0]], ranges, det).snapshot()
    assert np.isnan(moved.footprint()).all()
    two = _window_with([[0.0, 0.0, 0.0]] * 2, ranges, det).snapshot()  # min_scans 3
    assert np.isnan(two.footprint()).all()


def test_snapshot_view_is_the_median_scan_of_a_still_window():
    pose = np.array([1.0, 2.0, 0.5])
    ranges = _legs_and_cone_scan()
    snap = _window_with([pose] * 5, ranges, np.array([[2.0, 0.5]])).snapshot()
    assert snap.view is not None
    np.testing.assert_allclose(snap.view.pose, pose)
    np.testing.assert_allclose(snap.view.ranges, ranges)
    # the wall 6 m ahead of the laser is hidden behind the legs (2 m) on their bearing, not beside them
    behind = pw.laser_to_map(np.array([[5.9, 0.4 * 5.9 / 2.0], [5.9, 0.0]]), pose)  # behind one leg
    assert snap.view.occluded(behind, 0.3).tolist() == [True, False]
    moved = _window_with([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0]], ranges, np.array([[2.0, 0.5]])).snapshot()
    assert moved.view is None


def test_snapshot_without_raw_scans_has_no_footprint():
    w = pw.PerceptionWindow(0.15, 0.5, 0.35)
    w.add_detections([0.0, 0.0, 0.0], np.array([[2.0, 0.5]]), np.array([0.9]))
    snap = w.snapshot()
    assert snap.people_footprint is None and snap.people_outline_radius is None and snap.view is None
    assert np.isnan(snap.footprint()).all() and snap.footprint().shape == (1,)
    assert np.isnan(snap.outline_radius()).all() and snap.outline_radius().shape == (1,)


def test_add_ranges_rejects_bad_input():
    w = pw.PerceptionWindow()
    with pytest.raises(ValueError):
        w.add_ranges([0.0, 0.0, 0.0], np.ones(10), np.ones(9))
    with pytest.raises(ValueError):
        w.add_ranges([np.nan, 0.0, 0.0], np.ones(10), np.ones(10))


def test_moving_flags_merge_with_their_detections():
    from social_active_perception.perception.window import PerceptionWindow, merge_flagged_detections

    c, b, s, m = merge_flagged_detections([[0, 0], [0.1, 0], [3, 0]], [0.9, 0.5, 0.8], [False, True, False], 0.5)
    assert m.tolist() == [True, False] and s.tolist() == [2, 1]  # the moving weak one merged into the first
    w = PerceptionWindow(conf_thresh=0.35)
    w.add_detections((0.0, 0.0, 0.0), [[1.0, 0.0]], [0.9])
    assert w.snapshot().people_moving is None  # unknown: no tracker
    w.add_detections((0.0, 0.0, 0.0), [[1.0, 0.05], [4.0, 0.0]], [0.8, 0.7], moving=[True, False])
    snap = w.snapshot()
    assert snap.moving().tolist() == [True, False]
    import pytest

    with pytest.raises(ValueError):
        w.add_detections((0.0, 0.0, 0.0), [[1.0, 0.0]], [0.9], moving=[True, False])


def _walker_scans(speed=1.3, n=15, dt=1.0 / 15, y=0.0):
    """A walker along +x at ``speed`` m/s seen in ``n`` scans of one window: (xy (n, 2), scan index (n,))."""
    t = np.arange(n) * dt
    return np.stack([1.0 + speed * t, np.full(n, y)], axis=1), np.arange(n)


def test_radius_merge_splits_a_walker_track_merge_keeps_one_person_at_its_last_detection():
    xy, scan = _walker_scans()  # 1.3 m/s over 14/15 s: 1.21 m from the first to the last detection
    conf = np.full(len(xy), 0.8)
    moving = np.ones(len(xy), dtype=bool)
    ids = np.full(len(xy), 7)
    c_r, _, s_r, _ = pw.merge_window(xy, conf, moving, ids, scan, pw.WindowConfig("radius"))
    assert len(c_r) == 3 and s_r.sum() == 15  # greedy 0.5 m merge from the first scan: three "people" on the path
    c_l, b_l, s_l, m_l = pw.merge_window(xy, conf, moving, ids, scan, pw.WindowConfig("track", 0.5, "last"))
    np.testing.assert_allclose(c_l, [xy[-1]])  # where the walker is at the end of the window
    assert b_l.tolist() == [0.8] and s_l.tolist() == [15] and m_l.tolist() == [True]
    c_m, _, _, _ = pw.merge_window(xy, conf, moving, ids, scan, pw.WindowConfig("track", 0.5, "mean"))
    np.testing.assert_allclose(c_m, [xy.mean(axis=0)])  # the mean lies 0.61 m behind the walker
    assert abs(float(np.hypot(*(c_m[0] - xy[-1]))) - 1.3 * 7 / 15) < 1e-9
    # without track ids (no tracker) the track merge is the radius merge
    c_n, _, _, _ = pw.merge_window(xy, conf, moving, None, scan, pw.WindowConfig("track", 0.5, "last"))
    np.testing.assert_allclose(c_n, c_r)


def test_track_merge_keeps_standing_people_as_the_radius_merge_and_absorbs_untracked_detections():
    rng = np.random.default_rng(3)
    a = np.array([2.0, 1.0]) + 0.02 * rng.standard_normal((15, 2))  # a standing person, track 1
    b = np.array([2.3, 1.0]) + 0.02 * rng.standard_normal((15, 2))  # someone 0.3 m beside, track 2
    loose = np.array([[2.05, 1.1]])  # a detection no track took
    xy = np.vstack([a, b, loose])
    conf = np.concatenate([np.full(15, 0.9), np.full(15, 0.8), [0.76]])
    ids = np.concatenate([np.full(15, 1), np.full(15, 2), [-1]])
    scan = np.concatenate([np.arange(15), np.arange(15), [3]])
    flags = np.zeros(len(conf), dtype=bool)
    c_t, b_t, s_t, _ = pw.merge_window(xy, conf, flags, ids, scan, pw.WindowConfig("track", 0.5, "last"))
    c_r, b_r, s_r, _ = pw.merge_window(xy, conf, flags, ids, scan, pw.WindowConfig("radius"))
    assert len(c_t) == len(c_r) == 1 and s_t.tolist() == s_r.tolist() == [31] and b_t.tolist() == [0.9]
    w = conf.copy()
    np.testing.assert_allclose(c_r, [(xy * w[:, None]).sum(axis=0) / w.sum()])
    # the track merge weighs each track's mean by its best confidence: between the two people, nearer the first
    assert 2.0 < c_t[0, 0] < 2.15


def test_walker_is_not_pulled_towards_a_standing_person_it_passes():
    xy, scan = _walker_scans(y=0.0)
    still = np.array([[1.9, 0.3]] * 15)  # 0.3 m beside the walker's end point (x = 2.21)
    conf = np.concatenate([np.full(15, 0.8), np.full(15, 0.9)])
    ids = np.concatenate([np.full(15, 4), np.full(15, 5)])
    flags = np.concatenate([np.ones(15, dtype=bool), np.zeros(15, dtype=bool)])
    c, best, _, moving = pw.merge_window(np.vstack([xy, still]), conf, flags, ids, np.concatenate([scan, scan]),
                                         pw.WindowConfig("track", 0.5, "last"))
    # the standing person (more confident) keeps its place; the walker's entry merges into it (0.43 m apart)
    np.testing.assert_allclose(c[0], [2.2133, 0.0], atol=1e-3)  # anchored on the walker's last detection
    assert moving.tolist() == [True] and best.tolist() == [0.9]


def test_window_with_track_ids_merges_per_track_and_exposes_its_detections():
    xy, scan = _walker_scans()
    w = pw.PerceptionWindow(conf_thresh=0.35, merge="track", moving_position="last")
    for k in range(len(xy)):
        w.add_points((0.0, 0.0, 0.0))
        w.add_detections((0.0, 0.0, 0.0), xy[k:k + 1], [0.8], moving=[k >= 3], track_ids=[9])
    snap = w.snapshot()
    np.testing.assert_allclose(snap.people, [xy[-1]])
    assert snap.moving().tolist() == [True] and snap.people_support.tolist() == [15]
    d_xy, d_conf, d_mv, d_id, d_scan = w.detections()
    np.testing.assert_allclose(d_xy, xy)
    assert d_id.tolist() == [9] * 15 and d_scan.tolist() == list(range(15)) and d_mv.sum() == 12
    radius = pw.PerceptionWindow(conf_thresh=0.35)
    for k in range(len(xy)):
        radius.add_detections((0.0, 0.0, 0.0), xy[k:k + 1], [0.8], moving=[True], track_ids=[9])
    assert len(radius.snapshot().people) == 3  # the thesis merge (default) ignores the ids
    with pytest.raises(ValueError, match="track ids"):
        w.add_detections((0.0, 0.0, 0.0), [[1.0, 0.0]], [0.9], track_ids=[1, 2])


@pytest.mark.parametrize("bad", [{"merge": "nearest"}, {"moving_position": "first"}, {"merge_radius": 0},
                                 {"radius": 0.5}])
def test_window_config_rejects_bad_values(bad):
    with pytest.raises(ValueError):
        pw.WindowConfig.from_mapping(bad)


def test_a_track_that_spread_is_at_its_last_detection_even_without_the_moving_flag():
    xy, scan = _walker_scans(speed=0.9)  # the tracker has not flagged it (yet)
    conf = np.full(len(xy), 0.8)
    still = np.zeros(len(xy), dtype=bool)
    ids = np.full(len(xy), 2)
    cfg = pw.WindowConfig("track", 0.5, "last", moving_spread=0.2)
    c, _, _, m = pw.merge_window(xy, conf, still, ids, scan, cfg)
    np.testing.assert_allclose(c, [xy[-1]])
    assert m.tolist() == [False]  # positioned as moved, not flagged (flag_spread inf)
    c, _, _, m = pw.merge_window(xy, conf, still, ids, scan, pw.WindowConfig("track", 0.5, "last", 0.2, 0.5))
    assert m.tolist() == [True]  # 0.84 m spread > flag_spread 0.5: carries the moving flag
    jitter = np.array([3.0, 1.0]) + np.array([[0.05, 0.0], [-0.05, 0.03], [0.0, -0.05]])  # 0.13 m spread: standing
    c, _, _, _ = pw.merge_window(jitter, [0.9, 0.8, 0.7], [False] * 3, [5] * 3, [0, 1, 2], cfg)
    w = np.array([0.9, 0.8, 0.7])
    np.testing.assert_allclose(c, [(jitter * w[:, None]).sum(axis=0) / w.sum()])


def test_fragments_of_a_lost_walker_are_joined_and_the_entry_is_where_it_ended():
    xy, scan = _walker_scans()  # 15 scans along +x
    ids = np.where(scan < 6, 3, 8)  # the tracker lost it after scan 5 and started track 8 at scan 6
    far = np.array([[1.5, 3.0]])  # someone else, 3 m away, in scan 7: track 5
    all_xy = np.vstack([xy, far])
    all_ids = np.concatenate([ids, [5]])
    all_scan = np.concatenate([scan, [7]])
    joined = pw.chain_tracks(all_xy, all_ids, all_scan, 0.7)
    assert joined[:15].tolist() == [8] * 15 and joined[15] == 5
    assert pw.chain_tracks(all_xy, all_ids, all_scan, 0.0).tolist() == all_ids.tolist()
    cfg = pw.WindowConfig("track", 0.5, "last", 0.2, chain_radius=0.7)
    c, _, s, _ = pw.merge_window(all_xy, np.full(16, 0.8), np.zeros(16, dtype=bool), all_ids, all_scan, cfg)
    order = np.argsort(c[:, 1])
    np.testing.assert_allclose(c[order], [xy[-1], far[0]])
    assert s[order].tolist() == [15, 1]
    # without the chain the lost fragment stays a second person, 0.52 m behind at its own last detection
    c0, _, _, _ = pw.merge_window(all_xy, np.full(16, 0.8), np.zeros(16, dtype=bool), all_ids, all_scan,
                                  pw.WindowConfig("track", 0.5, "last", 0.2))
    assert len(c0) == 3
    # a track that began before another ended (both seen at once) is not joined to it
    both = pw.chain_tracks(np.array([[0.0, 0.0], [0.3, 0.0], [0.1, 0.0], [0.4, 0.0]]), np.array([1, 2, 1, 2]),
                           np.array([0, 0, 1, 1]), 0.7)
    assert both.tolist() == [1, 2, 1, 2]
