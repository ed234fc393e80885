"""Pure message conversions of the navigation node (ros/grid_msgs.py); needs only the message classes."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

pytest.importorskip("nav_msgs.msg")

from geometry_msgs.msg import Quaternion
from sensor_msgs.msg import LaserScan

from social_active_perception.navigation.grid import OccupancyGrid
from social_active_perception.ros.grid_msgs import (
    GridMsgError,
    compose2d,
    grid_from_msg,
    grid_to_msg,
    path_from_msg,
    path_to_msg,
    pose2d_from_pose,
    pose_from_pose2d,
    quaternion_from_yaw,
    scan_points_in_base,
    yaw_from_quaternion,
)
from social_active_perception.ros.laser import scan_to_arrays


def test_grid_round_trip_keeps_row_major_layout_and_origin():
    data = np.zeros((3, 4), dtype=np.int8)
    data[0, 3] = 100  # row 0 = lowest y, col 3 = largest x
    data[2, 0] = -1
    grid = OccupancyGrid(data, 0.05, (-1.0, 2.0))
    msg = grid_to_msg(grid, "map")
    assert (msg.info.width, msg.info.height) == (4, 3)
    assert msg.data[3] == 100 and msg.data[8] == -1
    back = grid_from_msg(msg)
    np.testing.assert_array_equal(back.data, data)
    assert back.origin == (-1.0, 2.0) and back.resolution == pytest.approx(0.05)
    # the occupied cell is at x in [-0.85, -0.8), y in [2.0, 2.05)
    rows, cols = back.world_to_cell([[-0.82, 2.01]])
    assert back.data[rows[0], cols[0]] == 100


def test_grid_from_msg_rejects_bad_maps():
    msg = grid_to_msg(OccupancyGrid(np.zeros((2, 2), dtype=np.int8), 0.1))
    msg.info.origin.orientation = quaternion_from_yaw(0.5)
    with pytest.raises(GridMsgError):
        grid_from_msg(msg)
    msg = grid_to_msg(OccupancyGrid(np.zeros((2, 2), dtype=np.int8), 0.1))
    msg.data = [0, 0, 0]
    with pytest.raises(GridMsgError):
        grid_from_msg(msg)
    msg.info.width = 0
    with pytest.raises(GridMsgError):
        grid_from_msg(msg)


@settings(max_examples=50, deadline=None)
@given(yaw=st.floats(-math.pi, math.pi, exclude_max=True), scale=st.floats(0.1, 10.0))
def test_yaw_quaternion_round_trip_and_normalisation(yaw, scale):
    q = quaternion_from_yaw(yaw)
    q2 = Quaternion(q.x * scale, q.y * scale, q.z * scale, q.w * scale)
    assert math.cos(yaw_from_quaternion(q2) - yaw) == pytest.approx(1.0, abs=1e-9)


def test_invalid_quaternion_raises():
    with pytest.raises(GridMsgError):
        yaw_from_quaternion(Quaternion(0.0, 0.0, 0.0, 0.0))
    with pytest.raises(GridMsgError):
        yaw_from_quaternion(Quaternion(float("nan"), 0.0, 0.0, 1.0))


def test_pose_and_compose():
    p = pose2d_from_pose(pose_from_pose2d([1.0, 2.0, 0.5]))
    np.testing.assert_allclose(p, [1.0, 2.0, 0.5], atol=1e-12)
    c = compose2d([1.0, 0.0, math.pi / 2], [1.0, 0.0, 0.0])
    np.testing.assert_allclose(c, [1.0, 1.0, math.pi / 2], atol=1e-12)


def test_path_round_trip_faces_the_next_point():
    xy = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 2.0]])
    msg = path_to_msg(xy, "map", final_yaw=-1.0)
    assert msg.header.frame_id == "map" and len(msg.poses) == 3
    back = path_from_msg(msg)
    np.testing.assert_allclose(back[:, :2], xy, atol=1e-12)
    np.testing.assert_allclose(back[:, 2], [0.0, math.pi / 2, -1.0], atol=1e-12)
    assert path_from_msg(path_to_msg(np.empty((0, 2)))).shape == (0, 3)


def test_scan_points_in_base_frame():
    msg = LaserScan()
    msg.angle_min, msg.angle_increment = -math.pi / 2, math.pi / 2
    msg.angle_max = math.pi / 2
    msg.range_min, msg.range_max = 0.05, 25.0
    msg.ranges = [1.0, 2.0, float("inf")]
    pts = scan_points_in_base(scan_to_arrays(msg), [0.202, 0.0, 0.0])
    np.testing.assert_allclose(pts, [[0.202, -1.0], [2.202, 0.0]], atol=1e-12)
