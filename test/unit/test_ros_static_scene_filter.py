"""dr_spaam_node's static-scene helpers (ros/static_scene_filter.py): tf -> pose, fixed-frame points,
rescoring, settings. Pure: needs only the message classes, no ROS master."""
from __future__ import annotations

import math
from dataclasses import fields

import numpy as np
import pytest

pytest.importorskip("geometry_msgs.msg")

from geometry_msgs.msg import Quaternion, Transform, Vector3

from social_active_perception.io_utils import load_yaml
from social_active_perception.perception.dr_spaam import evaluation
from social_active_perception.perception.dr_spaam.detector import DEFAULT_CONFIG_PATH
from social_active_perception.perception.static_scene import StaticSceneConfig, scan_points_fixed
from social_active_perception.ros.static_scene_filter import (
    NODE_KEYS,
    StaticSceneFilter,
    StaticSceneSettings,
    laser_pose_from_transform,
    read_settings,
)
from social_active_perception.sim.geometry.raycast import wall_and_circles_ranges

ANGLE_MIN, ANGLE_INC, N = -1.80437970161, 0.00577401509508, 626
ANGLES = ANGLE_MIN + ANGLE_INC * np.arange(N)


def _tf(x, y, z, qx, qy, qz, qw):
    return Transform(translation=Vector3(x=x, y=y, z=z), rotation=Quaternion(x=qx, y=qy, z=qz, w=qw))


# ---------------------------------------------------------------------------------- transform -> pose
def test_laser_pose_from_transform_exact_values():
    np.testing.assert_array_equal(laser_pose_from_transform(_tf(0, 0, 0, 0, 0, 0, 1)), [0.0, 0.0, 0.0])
    h = math.sqrt(0.5)
    pose = laser_pose_from_transform(_tf(1.5, -2.0, 0.3, 0.0, 0.0, h, h))  # z dropped, yaw +90 deg
    assert pose[0] == 1.5 and pose[1] == -2.0
    assert pose[2] == pytest.approx(math.pi / 2, abs=1e-12)
    yaw = 0.5
    pose = laser_pose_from_transform(_tf(0.202, 0.0, 0.0, 0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)))
    np.testing.assert_allclose(pose, [0.202, 0.0, 0.5], atol=1e-12)
    # not normalised (as tf may deliver after interpolation): same yaw
    assert laser_pose_from_transform(_tf(0, 0, 0, 0, 0, 2.0, 2.0))[2] == pytest.approx(math.pi / 2, abs=1e-12)
    # negative yaw and the half turn
    assert laser_pose_from_transform(_tf(0, 0, 0, 0, 0, -h, h))[2] == pytest.approx(-math.pi / 2, abs=1e-12)
    assert abs(laser_pose_from_transform(_tf(0, 0, 0, 0, 0, 1.0, 0.0))[2]) == pytest.approx(math.pi, abs=1e-12)


def test_laser_pose_from_transform_rejects_broken_transforms():
    with pytest.raises(ValueError):
        laser_pose_from_transform(_tf(0, 0, 0, 0, 0, 0, 0))  # zero quaternion
    with pytest.raises(ValueError):
        laser_pose_from_transform(_tf(math.nan, 0, 0, 0, 0, 0, 1))
    with pytest.raises(ValueError):
        laser_pose_from_transform(_tf(0, math.inf, 0, 0, 0, 0, 1))
    with pytest.raises(ValueError):
        laser_pose_from_transform(_tf(0, 0, 0, 0, 0, math.nan, 1))


# ---------------------------------------------------------------------------------- fixed-frame points
def test_scan_points_fixed_keeps_valid_returns_and_transforms_them():
    ranges = np.array([1.0, np.inf, np.nan, 0.0, 2.0, 10.0, 0.01, -1.0, 3.0], dtype=np.float32)
    angles = np.array([0.0, 0.1, 0.2, 0.3, math.pi / 2, 0.5, 0.6, 0.7, -math.pi / 2])
    # range_max (10) itself is "no return", below range_min (0.05) and <= 0 are dropped
    pts = scan_points_fixed(ranges, angles, 0.05, 10.0, (1.0, 2.0, math.pi / 2))
    # laser (1, 0) -> (1, 3); laser (0, 2) -> (-1, 2); laser (0, -3) -> (4, 2)
    np.testing.assert_allclose(pts, [[1.0, 3.0], [-1.0, 2.0], [4.0, 2.0]], atol=1e-12)
    # identity pose: the laser-frame points
    np.testing.assert_allclose(scan_points_fixed([2.0], [0.0], 0.05, 10.0, (0.0, 0.0, 0.0)), [[2.0, 0.0]])
    assert scan_points_fixed([], [], 0.05, 10.0, (0.0, 0.0, 0.0)).shape == (0, 2)
    assert scan_points_fixed([np.inf] * 3, [0.0, 0.1, 0.2], 0.05, 10.0, (0.0, 0.0, 0.0)).shape == (0, 2)
    # more ranges than angles (a scan flagged length_mismatch never gets here, but never crash)
    assert scan_points_fixed([1.0, 1.0, 1.0], [0.0, 0.1], 0.05, 10.0, (0.0, 0.0, 0.0)).shape == (2, 2)


# ---------------------------------------------------------------------------------- rescoring
def _ranges(circles_laser, wall_x=None):
    """Ranges of circles (cx, cy, r) in the laser frame over the TIAGo geometry (+ an optional wall x = wall_x)."""
    return wall_and_circles_ranges(ANGLES, wall_x, circles_laser, max_range=25.0)


def _to_laser(p_fixed, pose):
    x, y, yaw = pose
    dx, dy = p_fixed[0] - x, p_fixed[1] - y
    c, s = math.cos(yaw), math.sin(yaw)
    return (c * dx + s * dy, -s * dx + c * dy)


def test_filter_suppresses_an_object_static_in_the_fixed_frame_while_the_laser_moves():
    """The laser drives 0.05 m per scan and turns; a leg pair static in odom goes to 0 after min_age,
    a leg pair that moves with the laser (static in the laser frame, moving in odom) keeps its confidence."""
    f = StaticSceneFilter(StaticSceneConfig(min_age=1.0))
    static_fixed = [(4.0, 2.15), (4.0, 1.85)]
    out = []
    for k in range(21):  # 2 s at 10 Hz
        pose = (1.0 + 0.05 * k, 2.0, -0.3 + 0.01 * k)
        legs = [_to_laser(p, pose) for p in static_fixed]
        walker = [(1.5, -0.85), (1.5, -1.15)]  # in the laser frame: moves in odom with the laser
        ranges = _ranges([(x, y, 0.06) for x, y in legs + walker], wall_x=6.0)
        dets = np.array([np.mean(legs, axis=0), np.mean(walker, axis=0)])
        out.append(f.rescore(ranges, ANGLES, 0.05, 25.0, dets, [0.9, 0.8], pose, 100.0 + 0.1 * k))
    np.testing.assert_allclose(out[0], [0.9, 0.8])  # a new scene: nothing static yet
    np.testing.assert_allclose(out[5], [0.9, 0.8])  # 0.5 s < min_age
    # static in odom for 2 s > min_age: most points static (the moving laser sees a few new cells of the legs)
    assert out[-1][0] < 0.2 * 0.9, out[-1]
    assert out[-1][1] == pytest.approx(0.8)  # moving in odom
    # no detections: the grid is still updated, nothing to rescore
    assert f.rescore(ranges, ANGLES, 0.05, 25.0, np.zeros((0, 2)), [], pose, 102.1).shape == (0,)


def test_filter_starts_again_after_a_gap_longer_than_min_age():
    """Scans skipped (nobody listening, no tf) for > min_age: what was occupied before is not static at once."""
    f = StaticSceneFilter(StaticSceneConfig(min_age=1.0))
    ranges = _ranges([(1.5, 0.15, 0.06), (1.5, -0.15, 0.06)], wall_x=4.0)
    det = [[1.5, 0.0]]
    pose = (0.0, 0.0, 0.0)
    c = [f.rescore(ranges, ANGLES, 0.05, 25.0, det, [0.9], pose, 0.1 * k)[0] for k in range(16)]
    assert c[0] == pytest.approx(0.9) and c[-1] == pytest.approx(0.0)
    # 0.9 s without scans (< min_age): the scene is kept
    assert f.rescore(ranges, ANGLES, 0.05, 25.0, det, [0.9], pose, 2.4)[0] == pytest.approx(0.0)
    # 3 s without scans: a new scene
    assert f.rescore(ranges, ANGLES, 0.05, 25.0, det, [0.9], pose, 5.4)[0] == pytest.approx(0.9)
    assert f.rescore(ranges, ANGLES, 0.05, 25.0, det, [0.9], pose, 6.0)[0] == pytest.approx(0.9)
    assert f.rescore(ranges, ANGLES, 0.05, 25.0, det, [0.9], pose, 6.5)[0] == pytest.approx(0.0)  # 1.1 s old


def test_filter_matches_the_offline_static_scene_pipeline():
    """Same points, same grid, same confidences as evaluation.StaticScenePipeline (the AP 0.275 run)."""

    class Fixed:
        def __init__(self, xy, conf):
            self.xy, self.conf = np.asarray(xy, float), np.asarray(conf, float)

        def detect(self, r, a, rmin=None, rmax=None):
            return self.xy, self.conf

        def reset(self):
            pass

    rng = np.random.default_rng(0)
    dets = np.array([[2.0, 0.3], [3.0, -0.5], [1.2, 0.0]])
    conf = np.array([0.9, 0.6, 0.4])
    pipe = evaluation.StaticScenePipeline(evaluation.Pipeline("dr_spaam", Fixed(dets, conf)), StaticSceneConfig(min_age=0.5))
    f = StaticSceneFilter(StaticSceneConfig(min_age=0.5))
    base = _ranges([(2.0, 0.3, 0.08), (3.0, -0.5, 0.1)], wall_x=5.0)
    for k in range(15):
        r = base + rng.normal(0.0, 0.01, N).astype(np.float32)
        r[rng.random(N) < 0.05] = 25.0  # "no return" beams at range_max
        pose = (0.5 + 0.02 * k, -1.0, 0.4)
        pipe.set_pose(pose, 0.1 * k)
        _, c_pipe = pipe(r, ANGLES, 0.05, 25.0)
        c_node = f.rescore(r, ANGLES, 0.05, 25.0, dets, conf, pose, 0.1 * k)
        np.testing.assert_allclose(c_node, c_pipe)
    assert c_node[0] < 0.9 and c_node[2] == pytest.approx(0.4)  # the free-standing third detection has no points


# ---------------------------------------------------------------------------------- settings
def _getter(values):
    return lambda name, default: values.get(name, default)


def test_shipped_section_mirrors_static_scene_config_and_is_off():
    section = load_yaml(DEFAULT_CONFIG_PATH)["static_scene"]
    names = [f.name for f in fields(StaticSceneConfig)]
    assert set(section) == set(NODE_KEYS) | set(names)
    for f in fields(StaticSceneConfig):
        assert section[f.name] == f.default, f.name
    s = read_settings(section, _getter({}))
    assert s == StaticSceneSettings(enabled=False, fixed_frame="odom", tf_timeout=0.1, scene=StaticSceneConfig())
    assert s.as_dict() == section


def test_node_parameters_override_the_section():
    section = load_yaml(DEFAULT_CONFIG_PATH)["static_scene"]
    s = read_settings(section, _getter({"static_scene": True, "fixed_frame": "/map", "tf_timeout": 0.0,
                                        "static_scene_min_age": 1, "static_scene_free_margin": 0.0}))
    assert s.enabled and s.fixed_frame == "map" and s.tf_timeout == 0.0
    assert s.scene.min_age == 1.0 and isinstance(s.scene.min_age, float) and s.scene.free_margin == 0.0
    assert s.scene.resolution == 0.1
    assert read_settings(None, _getter({"static_scene": "true"})).enabled  # a string from a launch file
    assert not read_settings({"enabled": True}, _getter({"static_scene": "False"})).enabled
    assert read_settings({"enabled": True, "min_age": 3.0}, _getter({})).scene.min_age == 3.0


@pytest.mark.parametrize("section, values", [
    ({"min_agee": 2.0}, {}),  # typo in the yaml
    ({}, {"static_scene": "yes please"}),
    ({}, {"static_scene_min_age": 0.0}),
    ({}, {"static_scene_resolution": -0.1}),
    ({}, {"static_scene_size": 0.2}),  # fewer than 4 cells
    ({}, {"static_scene_support_radius": "wide"}),
    ({}, {"static_scene_max_free_range": math.inf}),
    ({}, {"static_scene_free_margin": -0.1}),
    ({}, {"tf_timeout": -1.0}),
    ({}, {"fixed_frame": ""}),
    ({}, {"static_scene_min_age": True}),
])
def test_bad_settings_raise_value_error(section, values):
    with pytest.raises(ValueError):
        read_settings(section, _getter(values))
