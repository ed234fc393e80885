"""Pure conversions for navigation: nav_msgs/OccupancyGrid <-> OccupancyGrid, nav_msgs/Path,
2D poses (``[x, y, yaw]``) <-> geometry_msgs Pose / Quaternion / Transform, scan -> points.

No rospy calls here (only message classes), so everything is unit-testable without a master.
"""
from __future__ import annotations

import math
from typing import Optional

import numpy as np
from geometry_msgs.msg import Pose, PoseStamped, Quaternion
from nav_msgs.msg import OccupancyGrid as OccupancyGridMsg
from nav_msgs.msg import Path

from social_active_perception.navigation.grid import OccupancyGrid
from social_active_perception.ros.laser import ScanArrays

MAX_MAP_CELLS = 4096 * 4096
"""Default bound on the cells of a map (``nav_server_node ~max_map_cells``): gmapping's default
4000 x 4000 fits (200 m at 5 cm); a bigger one costs the planner GBs."""


class GridMsgError(ValueError):
    """A message that cannot be converted (the node logs it and keeps the previous map).

    ``kind`` names the fault for per-kind throttling: ``empty``, ``too_large``, ``resolution``,
    ``origin``, ``rotated``, ``size``, ``values`` (maps) or ``pose`` (quaternions, poses).
    """

    def __init__(self, message: str, kind: str = "pose") -> None:
        super().__init__(message)
        self.kind = kind


def wrap_angle(a: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def yaw_from_quaternion(q) -> float:
    """Yaw (rad, about z) of a quaternion (normalised first). Raises GridMsgError on a zero or
    non-finite quaternion (move_base rejects those too)."""
    x, y, z, w = float(q.x), float(q.y), float(q.z), float(q.w)
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if not math.isfinite(n) or n < 1e-9:
        raise GridMsgError("invalid quaternion (%r, %r, %r, %r)" % (x, y, z, w), "pose")
    x, y, z, w = x / n, y / n, z / n, w / n
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quaternion_from_yaw(yaw: float) -> Quaternion:
    """Quaternion of a rotation by ``yaw`` about z."""
    return Quaternion(x=0.0, y=0.0, z=math.sin(0.5 * yaw), w=math.cos(0.5 * yaw))


def pose2d_from_pose(pose: Pose) -> np.ndarray:
    """``[x, y, yaw]`` of a geometry_msgs/Pose (roll/pitch dropped)."""
    p = pose.position
    return np.array([float(p.x), float(p.y), yaw_from_quaternion(pose.orientation)])


def pose_from_pose2d(p) -> Pose:
    out = Pose()
    out.position.x, out.position.y, out.position.z = float(p[0]), float(p[1]), 0.0
    out.orientation = quaternion_from_yaw(float(p[2]))
    return out


def pose2d_from_transform(transform) -> np.ndarray:
    """``[x, y, yaw]`` of a geometry_msgs/Transform (e.g. ``TransformStamped.transform``)."""
    t = transform.translation
    return np.array([float(t.x), float(t.y), yaw_from_quaternion(transform.rotation)])


def compose2d(a, b) -> np.ndarray:
    """SE(2) composition ``a (+) b`` of ``[x, y, yaw]`` poses (frame chain a -> b)."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return np.array([a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], wrap_angle(a[2] + b[2])])


def grid_from_msg(msg: OccupancyGridMsg, yaw_tolerance: float = 1e-3, max_cells: int = MAX_MAP_CELLS) -> OccupancyGrid:
    """nav_msgs/OccupancyGrid -> OccupancyGrid (frame = ``msg.header.frame_id``).

    Only axis-aligned maps (origin yaw 0, what map_server and gmapping publish) are supported.
    Raises GridMsgError (one line, with its ``kind``) unless: 0 < width x height <= ``max_cells``,
    the resolution is a positive finite number, the origin (position and far corner) is finite and
    its quaternion valid, ``len(data) == width x height`` and every value is -1 (unknown) or 0..100.
    """
    info = msg.info
    width, height = int(info.width), int(info.height)
    if width <= 0 or height <= 0:
        raise GridMsgError("empty map (%d x %d)" % (width, height), "empty")
    if width * height > max_cells:
        raise GridMsgError("map of %d x %d cells > max_map_cells %d" % (width, height, max_cells), "too_large")
    res = float(info.resolution)
    if not (math.isfinite(res) and res > 0):
        raise GridMsgError("bad map resolution %r (must be finite and > 0)" % (info.resolution,), "resolution")
    pos = info.origin.position
    corner = (pos.x + width * res, pos.y + height * res)
    if not all(math.isfinite(v) for v in (pos.x, pos.y, pos.z) + corner):
        raise GridMsgError("non-finite map origin (%r, %r, %r) or extent" % (pos.x, pos.y, pos.z), "origin")
    try:
        yaw = yaw_from_quaternion(info.origin.orientation)
    except GridMsgError as e:
        raise GridMsgError("map origin: %s" % e, "origin") from None
    if abs(yaw) > yaw_tolerance:
        raise GridMsgError("rotated map origin (yaw %.4f rad) is not supported" % yaw, "rotated")
    data = msg.data
    n = len(data)
    if n != width * height:
        raise GridMsgError("map data has %d cells, width x height = %d x %d = %d" % (n, width, height, width * height),
                           "size")
    if isinstance(data, (bytes, bytearray)):
        arr = np.frombuffer(data, dtype=np.int8)
    else:
        wide = np.asarray(data, dtype=np.int64).reshape(-1)
        arr = wide.astype(np.int8) if ((wide >= -128) & (wide <= 127)).all() else wide
    bad = (arr < -1) | (arr > 100)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise GridMsgError("map has %d cells outside {-1, 0..100} (cell %d is %d)" % (int(bad.sum()), i, int(arr[i])),
                           "values")
    return OccupancyGrid.from_flat(arr.astype(np.int8), width, height, res, pos.x, pos.y)


def grid_to_msg(grid: OccupancyGrid, frame_id: str = "map", stamp=None) -> OccupancyGridMsg:
    """OccupancyGrid -> nav_msgs/OccupancyGrid (row-major data, origin yaw 0)."""
    msg = OccupancyGridMsg()
    msg.header.frame_id = frame_id
    if stamp is not None:
        msg.header.stamp = stamp
        msg.info.map_load_time = stamp
    h, w = grid.shape
    msg.info.resolution = float(grid.resolution)
    msg.info.width, msg.info.height = w, h
    msg.info.origin.position.x, msg.info.origin.position.y = grid.origin
    msg.info.origin.orientation.w = 1.0
    msg.data = grid.data.astype(np.int8).ravel().tolist()
    return msg


def path_to_msg(path_xy, frame_id: str = "map", stamp=None, final_yaw: Optional[float] = None) -> Path:
    """(K, 2) polyline -> nav_msgs/Path; each pose faces the next point, the last ``final_yaw``
    (or the last segment's direction)."""
    p = np.asarray(path_xy, dtype=float).reshape(-1, 2)
    msg = Path()
    msg.header.frame_id = frame_id
    if stamp is not None:
        msg.header.stamp = stamp
    if not len(p):
        return msg
    d = np.diff(p, axis=0)
    yaws = np.arctan2(d[:, 1], d[:, 0]) if len(d) else np.zeros(0)
    last = float(final_yaw) if final_yaw is not None else (float(yaws[-1]) if len(yaws) else 0.0)
    yaws = np.append(yaws, last)
    for (x, y), yaw in zip(p, yaws):
        ps = PoseStamped()
        ps.header = msg.header
        ps.pose = pose_from_pose2d((x, y, yaw))
        msg.poses.append(ps)
    return msg


def path_from_msg(msg: Path) -> np.ndarray:
    """nav_msgs/Path -> (K, 3) ``[x, y, yaw]``."""
    if not msg.poses:
        return np.empty((0, 3))
    return np.array([pose2d_from_pose(ps.pose) for ps in msg.poses])


def scan_points_in_base(scan: ScanArrays, laser_pose) -> np.ndarray:
    """Valid scan returns as (N, 2) points in the robot frame (``base_footprint``).

    ``laser_pose`` ``[x, y, yaw]`` of the scan frame in the robot frame (TIAGo: ``base_laser_link``
    at x = 0.202 m). Returns outside ``[range_min, range_max]`` and non-finite ones are dropped.
    """
    r = scan.ranges.astype(np.float64)
    a = scan.angles
    ok = np.isfinite(r) & (r >= scan.range_min) & (r <= scan.range_max)
    r, a = r[ok], a[ok] + float(laser_pose[2])
    return np.stack([laser_pose[0] + r * np.cos(a), laser_pose[1] + r * np.sin(a)], axis=1)
