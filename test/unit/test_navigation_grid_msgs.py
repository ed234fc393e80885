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


# ----------------------------------------------------------------- map validation (issue 16)
def _map_msg(w=4, h=3, res=0.05, ox=-1.0, oy=2.0):
    return grid_to_msg(OccupancyGrid(np.zeros((h, w), dtype=np.int8), res, (ox, oy)))


@pytest.mark.parametrize("field,value,kind", [
    ("origin_x", float("nan"), "origin"), ("origin_y", float("inf"), "origin"), ("origin_z", float("nan"), "origin"),
    ("resolution", 0.0, "resolution"), ("resolution", -0.05, "resolution"), ("resolution", float("nan"), "resolution"),
    ("resolution", float("inf"), "resolution"), ("resolution", 1e308, "origin"),  # the far corner overflows
    ("width", 0, "empty"), ("height", 0, "empty"), ("width", 5, "size"), ("data", [0] * 11, "size"),
    ("data", [0] * 11 + [101], "values"), ("data", [-2] + [0] * 11, "values"), ("data", [0] * 11 + [127], "values"),
    ("quat", (0.0, 0.0, 0.0, 0.0), "origin"), ("quat", (0.0, 0.0, 0.5, 0.8660254), "rotated"),
])
def test_bad_maps_raise_one_line_with_their_kind(field, value, kind):
    msg = _map_msg()
    info = msg.info
    if field == "origin_x":
        info.origin.position.x = value
    elif field == "origin_y":
        info.origin.position.y = value
    elif field == "origin_z":
        info.origin.position.z = value
    elif field in ("resolution", "width", "height"):
        setattr(info, field, value)
    elif field == "data":
        msg.data = value
    else:
        info.origin.orientation = Quaternion(*value)
    with pytest.raises(GridMsgError) as err:
        grid_from_msg(msg)
    assert err.value.kind == kind and "\n" not in str(err.value)


def test_map_size_bound_and_bytes_data():
    msg = _map_msg(w=100, h=100)
    with pytest.raises(GridMsgError) as err:
        grid_from_msg(msg, max_cells=9999)
    assert err.value.kind == "too_large" and "max_map_cells 9999" in str(err.value)
    assert grid_from_msg(msg, max_cells=10000).shape == (100, 100)
    msg = _map_msg(w=2, h=2)
    msg.data = bytes([0, 100, 255, 50])  # 255 = int8 -1 (unknown)
    np.testing.assert_array_equal(grid_from_msg(msg).data, [[0, 100], [-1, 50]])


MAP_FIELDS = st.fixed_dictionaries({
    "w": st.integers(-1, 6), "h": st.integers(-1, 6),
    "res": st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0.05, 1.0])),
    "ox": st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.just(0.0)),
    "oy": st.floats(-1e3, 1e3),
    "yaw": st.one_of(st.just(0.0), st.floats(-4, 4)),
    "data": st.lists(st.integers(-128, 127), max_size=40),
})


@settings(max_examples=300, deadline=None)
@given(f=MAP_FIELDS)
def test_property_a_map_is_valid_or_raises_grid_msg_error(f):
    msg = _map_msg()
    msg.info.width, msg.info.height = max(f["w"], 0), max(f["h"], 0)
    msg.info.resolution = f["res"]
    msg.info.origin.position.x, msg.info.origin.position.y = f["ox"], f["oy"]
    msg.info.origin.orientation = quaternion_from_yaw(f["yaw"])
    msg.data = f["data"]
    try:
        grid = grid_from_msg(msg)
    except GridMsgError as e:  # never another exception, never a silently accepted bad map
        assert e.kind in ("empty", "too_large", "resolution", "origin", "rotated", "size", "values")
        return
    assert grid.shape == (f["h"], f["w"]) and math.isfinite(grid.resolution) and grid.resolution > 0
    assert all(math.isfinite(v) for v in grid.origin)
    assert np.all((grid.data >= -1) & (grid.data <= 100))
    np.testing.assert_array_equal(grid.data.ravel(), f["data"])
