"""Pure conversions between sensor_msgs/LaserScan, PointCloud2 and numpy arrays."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from sensor_msgs.msg import LaserScan, PointCloud2, PointField


class ScanError(ValueError):
    """A LaserScan whose geometry cannot be interpreted (the node logs it and goes on)."""


@dataclass(frozen=True)
class ScanArrays:
    """A LaserScan as arrays: ``ranges`` float32 [N] (m), beam ``i`` at ``angle_min + i * angle_increment`` (rad)."""

    ranges: np.ndarray
    angle_min: float
    angle_increment: float
    range_min: float
    range_max: float
    length_mismatch: bool  # len(ranges) disagrees with (angle_max - angle_min) / angle_increment + 1

    @property
    def angles(self) -> np.ndarray:
        return self.angle_min + self.angle_increment * np.arange(len(self.ranges), dtype=np.float64)


def scan_to_arrays(msg: LaserScan) -> ScanArrays:
    """Validate the scan geometry and return its ranges as float32. Raises ScanError on unusable geometry.

    Non-physical ranges (NaN, inf, 0, outside [range_min, range_max]) are kept: the core drops them.
    A ranges length that disagrees with the angles is only flagged: the beams are defined by
    ``angle_min + i * angle_increment`` as every LaserScan consumer does.
    """
    for name in ("angle_min", "angle_max", "angle_increment", "range_min", "range_max"):
        if not math.isfinite(getattr(msg, name)):
            raise ScanError("%s is not finite (%r)" % (name, getattr(msg, name)))
    if msg.angle_increment == 0.0:
        raise ScanError("angle_increment is 0")
    if msg.range_max <= 0 or msg.range_min > msg.range_max:
        raise ScanError("bad range limits [%r, %r]" % (msg.range_min, msg.range_max))
    ranges = np.asarray(msg.ranges, dtype=np.float32).reshape(-1)
    expected = int(round((msg.angle_max - msg.angle_min) / msg.angle_increment)) + 1
    return ScanArrays(
        ranges=ranges,
        angle_min=float(msg.angle_min),
        angle_increment=float(msg.angle_increment),
        range_min=float(msg.range_min),
        range_max=float(msg.range_max),
        length_mismatch=abs(expected - len(ranges)) > 1,
    )


def scan_with_ranges(template: LaserScan, ranges: np.ndarray) -> LaserScan:
    """A copy of ``template`` (header, geometry, intensities) with new ``ranges`` (thesis Alg 10-11)."""
    out = LaserScan()
    out.header = template.header
    out.angle_min = template.angle_min
    out.angle_max = template.angle_max
    out.angle_increment = template.angle_increment
    out.time_increment = template.time_increment
    out.scan_time = template.scan_time
    out.range_min = template.range_min
    out.range_max = template.range_max
    out.ranges = np.asarray(ranges, dtype=np.float32).tolist()
    out.intensities = template.intensities
    return out


_XYZ_FIELDS = [
    PointField(name="x", offset=0, datatype=PointField.FLOAT32, count=1),
    PointField(name="y", offset=4, datatype=PointField.FLOAT32, count=1),
    PointField(name="z", offset=8, datatype=PointField.FLOAT32, count=1),
]


def xy_to_pointcloud2(header, xy: np.ndarray, z: float = 0.0) -> PointCloud2:
    """Unordered PointCloud2 (x, y, z float32) of [K,2] points in ``header.frame_id``."""
    xy = np.asarray(xy, dtype=np.float32).reshape(-1, 2)
    xyz = np.empty((len(xy), 3), dtype=np.float32)
    xyz[:, :2] = xy
    xyz[:, 2] = z
    msg = PointCloud2()
    msg.header = header
    msg.height = 1
    msg.width = len(xy)
    msg.fields = list(_XYZ_FIELDS)
    msg.is_bigendian = False
    msg.point_step = 12
    msg.row_step = 12 * len(xy)
    msg.is_dense = True
    msg.data = xyz.tobytes()
    return msg


def pointcloud2_to_xy(msg: PointCloud2) -> np.ndarray:
    """[K,2] x, y of a PointCloud2 made by :func:`xy_to_pointcloud2` (float32 x, y, z fields)."""
    offsets = {f.name: f.offset for f in msg.fields}
    if msg.point_step == 0 or "x" not in offsets or "y" not in offsets:
        raise ScanError("PointCloud2 without x/y fields")
    raw = np.frombuffer(bytes(msg.data), dtype=np.uint8).reshape(-1, msg.point_step)
    x = raw[:, offsets["x"] : offsets["x"] + 4].copy().view(np.float32).reshape(-1)
    y = raw[:, offsets["y"] : offsets["y"] + 4].copy().view(np.float32).reshape(-1)
    return np.stack([x, y], axis=1)
