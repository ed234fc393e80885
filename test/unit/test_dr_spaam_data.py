"""Readers of the real leg_tracker bags (skipped when ../shared/data is absent) + leg pairing."""
from __future__ import annotations

import functools
import glob
import os
import tempfile

import numpy as np
import pytest

from social_active_perception.perception.dr_spaam import data
from social_active_perception.perception.dr_spaam.cutouts import sanitize_ranges
from social_active_perception.perception.dr_spaam.metrics import bearing_mask


@functools.lru_cache(maxsize=None)
def _evaluation(root: str):
    return data.read_evaluation(root=root)


@functools.lru_cache(maxsize=None)
def _positive(path: str):
    return data.read_positive(path)


def test_legs_to_people():
    legs = np.array([[1.0, 0.0], [1.0, 0.2], [3.0, 3.0], [5.0, 0.0]])
    people = data.legs_to_people(legs)
    assert people.shape == (3, 2)
    assert np.allclose(people[0], [1.0, 0.1])  # the close pair -> midpoint
    assert {tuple(p) for p in people[1:].tolist()} == {(3.0, 3.0), (5.0, 0.0)}  # lone legs stay
    assert data.legs_to_people(np.zeros((0, 2))).shape == (0, 2)
    assert np.allclose(data.legs_to_people(legs[:1]), legs[:1])


def test_training_bags_never_list_the_evaluation_bag(shared_data):
    bags = data.training_bags(root=shared_data)
    assert len(bags["positive"]) == 6 and len(bags["negative"]) == 1 and len(bags["unlabelled"]) == 1
    every = sum(bags.values(), [])
    assert not any("general_tracking" in p or "benchmarks" in p for p in every)


def test_evaluation_bag(shared_data):
    scans = _evaluation(shared_data)
    assert len(scans) == 873
    s0 = scans[0].scan
    assert s0.frame_id == "left_laser" and len(s0.ranges) == 768
    assert s0.angle_min == pytest.approx(-2.356194496, abs=1e-6)
    assert s0.angle_increment == pytest.approx(np.radians(270.0 / 768), abs=1e-6)
    assert (s0.range_min, s0.range_max) == (pytest.approx(0.03), pytest.approx(11.0))
    assert np.isinf(s0.ranges).sum() > 0 and np.isnan(s0.ranges).sum() > 0 and (s0.ranges == 0).sum() > 0
    n_gt = np.array([len(s.xy) for s in scans])
    assert n_gt.sum() == 153 and (n_gt > 0).sum() == 123
    xy = np.concatenate([s.xy for s in scans])
    r = np.hypot(xy[:, 0], xy[:, 1])
    assert r.min() == pytest.approx(1.05, abs=0.01) and r.max() == pytest.approx(7.27, abs=0.01)
    ids = set(np.concatenate([s.ids for s in scans]).tolist())
    assert ids == {1, 2, 3, 4, 5, 6, 1000, 1001, 1003, 1004, 1005, 1006}
    # annotation written between its scan and the next -> assigned to the scan just before it
    bag_t = np.array([s.scan.bag_time for s in scans])
    assert np.all(np.diff(bag_t) > 0)
    # the protocol's bearing window -80 .. +12 deg keeps 133 of the 153 people, in 109 scans
    assert bearing_mask(xy, data.EVAL_FOV_DEG).sum() == 133
    assert sum(bool(bearing_mask(s.xy, data.EVAL_FOV_DEG).any()) for s in scans) == 109


def test_evaluation_people_are_on_scan_points(shared_data):
    """Each annotated person has laser points within 0.5 m in its own scan (correct assignment)."""
    scans = _evaluation(shared_data)
    near = []
    for s in scans:
        if len(s.xy) == 0:
            continue
        r = s.scan.ranges.astype(np.float64)
        ok = np.isfinite(r) & (r > 0.03)
        a = s.scan.angles[ok]
        pts = np.stack([r[ok] * np.cos(a), r[ok] * np.sin(a)], 1)
        d = np.hypot(pts[:, None, 0] - s.xy[None, :, 0], pts[:, None, 1] - s.xy[None, :, 1]).min(axis=0)
        near.extend((d < 0.5).tolist())
    assert np.mean(near) > 0.95


@pytest.mark.parametrize("name,count,frame", [
    ("positive_1_extracted.bag", 197, "right_laser"), ("positive_2_extracted.bag", 83, "right_laser"),
    ("positive_3_extracted.bag", 175, "right_laser"), ("positive_4_extracted.bag", 295, "right_laser"),
    ("positive_6_extracted.bag", 187, "rear_laser"), ("positive_7_extracted.bag", 267, "rear_laser")])
def test_positive_bags(shared_data, name, count, frame):
    scans = _positive(os.path.join(shared_data, "real", data.TRAINING_DIR, name))
    assert len(scans) == count
    n_legs = np.array([len(s.xy) for s in scans])
    assert n_legs.min() >= 1 and n_legs.max() <= 4
    for s in scans[:: max(1, count // 20)]:
        assert len(s.scan.ranges) == 768 and s.scan.frame_id == frame
        r = s.scan.ranges.astype(np.float64)
        ok = np.isfinite(r) & (r > 0)
        a = s.scan.angles[ok]
        pts = np.stack([r[ok] * np.cos(a), r[ok] * np.sin(a)], 1)
        d = np.hypot(pts[:, None, 0] - s.xy[None, :, 0], pts[:, None, 1] - s.xy[None, :, 1]).min(axis=0)
        assert np.all(d < 0.1)  # the label is a leg-cluster centroid of *this* scan (order pairing)
        assert np.all(np.hypot(s.xy[:, 0], s.xy[:, 1]) <= 5.01)


def test_negative_and_unlabelled_bags(shared_data):
    bags = data.training_bags(root=shared_data)
    neg = data.read_negative(bags["negative"][0])
    assert len(neg) == 1304 and all(len(s.xy) == 0 for s in neg)
    assert {s.scan.topic for s in neg} == set(data.NEGATIVE_SCAN_TOPICS)
    assert {s.scan.frame_id for s in neg} == {"left_laser", "right_laser", "rear_laser"}
    demo = data.read_scans(bags["unlabelled"][0], data.UNLABELLED_SCAN_TOPIC)
    assert len(demo) == 1265 and len(demo[0].ranges) == 512
    assert demo[0].range_max == pytest.approx(5.6)
    assert demo[0].angles[0] == pytest.approx(-np.pi / 2) and demo[0].angles[-1] == pytest.approx(1.5646604, abs=1e-5)
    # every real scan sanitises to finite ranges
    assert np.all(np.isfinite(sanitize_ranges(demo[0].ranges, demo[0].range_min, demo[0].range_max)))


def test_zip_is_extracted_to_a_temporary_folder_and_removed(shared_data):
    before = set(glob.glob(os.path.join(tempfile.gettempdir(), "sap-bag-*")))
    path = data.real_path(data.EVAL_BAG, root=shared_data)
    with data.bag_file(path) as bag:
        assert bag.endswith("general_tracking_moving_1.bag") and os.path.getsize(bag) > 30_000_000
        folder = os.path.dirname(bag)
    assert not os.path.exists(folder)
    assert set(glob.glob(os.path.join(tempfile.gettempdir(), "sap-bag-*"))) == before
    topics = data.bag_topics(path)
    assert topics["/scan"] == ("sensor_msgs/msg/LaserScan", 873)
    assert topics["/ground_truth_people_tracks"][1] == 153


def test_missing_topic_raises(shared_data):
    with pytest.raises(KeyError):
        data.read_scans(data.training_bags(root=shared_data)["unlabelled"][0], "/nope")


def test_detector_and_metrics_on_real_scans(shared_data):
    """Glue: real 768-beam scans (raw inf/NaN/0) -> Detector -> AP against leg-derived people."""
    import torch

    from social_active_perception.perception.dr_spaam.detector import Detector
    from social_active_perception.perception.dr_spaam.metrics import evaluate_ap

    torch.set_num_threads(1)
    path = os.path.join(shared_data, "real", data.TRAINING_DIR, "positive_1_extracted.bag")
    scans = _positive(path)[:8]
    det = Detector(network={"model": "dr_spaam", "width": 0.25}, stride=2)
    dets, confs, gts = [], [], []
    for s in scans:
        xy, conf = det.detect(s.scan.ranges, s.scan.angles, s.scan.range_min, s.scan.range_max)
        assert det.last_error is None and np.all(np.isfinite(xy))
        dets.append(xy)
        confs.append(conf)
        gts.append(data.legs_to_people(s.xy))
    out = evaluate_ap(dets, confs, gts)
    assert out["num_gt"] >= 8 and out["num_scans"] == 8
    assert 0.0 <= out["ap_0.3"] <= 1.0 and 0.0 <= out["ap_0.5"] <= 1.0


def _scan(ranges):
    return data.Scan(0.0, 0.0, "laser", -1.0, 0.01, 0.05, 20.0, np.asarray(ranges, dtype=np.float64))


def test_static_background_finds_the_wall_and_not_the_walker():
    t, n = 40, 100
    r = np.full((t, n), 5.0)
    r[:, 90:] = np.inf  # no return there: never background
    for k in range(t):  # a walker crossing beams 10..50, one beam per scan
        r[k, 10 + k] = 2.0
    r[::3, 60] = np.nan  # dropouts do not make a beam unstable
    bg = data.static_background([_scan(x) for x in r])
    assert bg.shape == (t, n)
    assert not bg[:, 90:].any()
    for k in range(t):
        assert not bg[k, 10 + k]  # the walker's point
    assert bg[:, 0:10].all() and bg[:, 51:60].all()
    assert bg[1::3, 60].all() and not bg[::3, 60].any()


def test_static_background_rejects_a_moving_scanner():
    rng = np.random.default_rng(0)
    scans = [_scan(rng.uniform(1.0, 8.0, 50)) for _ in range(20)]
    with pytest.raises(ValueError, match="not stationary"):
        data.static_background(scans)
    with pytest.raises(ValueError, match="one beam count"):
        data.static_background([_scan(np.ones(5)), _scan(np.ones(6))])


def test_scan_poses_of_the_evaluation_bag(shared_data):
    """left_laser in odom = odom->base_link (tf, ~100 Hz) composed with the static base_link->left_laser."""
    scans = [s.scan for s in _evaluation(shared_data)]
    with data.bag_file(data.real_path(data.EVAL_BAG, root=shared_data)) as path:
        poses = data.scan_poses(path, scans)
        with pytest.raises(KeyError, match="no tf chain"):
            data.scan_poses(path, scans[:1], fixed_frame="map")
    assert poses.shape == (873, 3)
    # laser mounted at (0.850, 0.235) m, yaw 0.735 rad on the base; base at (37.74, 0.11, 0.924) at start
    np.testing.assert_allclose(poses[0], [38.066, 0.931, 1.659], atol=2e-3)
    steps = np.hypot(*np.diff(poses[:, :2], axis=0).T)
    assert steps.max() < 0.3  # 7.5 Hz, the robot drives < 2.25 m/s
    assert steps.sum() > 50.0  # the robot drives a loop of the building
