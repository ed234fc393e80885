"""Synthetic scan source (demo fallback and tests): publishes a fixed synthetic TIAGo scan (Listing 5.1 geometry) on ``scan_raw``.

The scene (frame base_laser_link): a leg (r = 0.06 m) at (1.0, 0.0), a thin pole (r = 0.02 m) at
(1.0, 0.5), a wall at x = 4 m. Rate ~rate (Hz, default 10; a bad value ends the node with one line, exit 2).
"""
from __future__ import annotations

import numpy as np
import rospy
from sensor_msgs.msg import LaserScan

from social_active_perception.ros.params import ParamReader, build_node
from social_active_perception.sim.geometry.raycast import wall_and_circles_ranges

ANGLE_MIN, ANGLE_INC, N = -1.80437970161, 0.00577401509508, 626
LEG = (1.0, 0.0, 0.06)
POLE = (1.0, 0.5, 0.02)
WALL_X = 4.0


def synthetic_ranges() -> np.ndarray:
    """The fixed scene's ranges (N,) over the Listing 5.1 beams (inf beyond 25 m)."""
    a = ANGLE_MIN + ANGLE_INC * np.arange(N)
    return wall_and_circles_ranges(a, WALL_X, (LEG, POLE), max_range=25.0)


def make_scan(ranges=None, frame: str = "base_laser_link") -> LaserScan:
    msg = LaserScan()
    msg.header.stamp = rospy.Time.now()
    msg.header.frame_id = frame
    msg.angle_min = ANGLE_MIN
    msg.angle_max = ANGLE_MIN + ANGLE_INC * (N - 1)
    msg.angle_increment = ANGLE_INC
    msg.range_min = 0.05
    msg.range_max = 25.0
    msg.ranges = (synthetic_ranges() if ranges is None else ranges).tolist()
    return msg


class SyntheticScanNode:
    """Publishes :func:`make_scan` at ``~rate`` Hz (a finite number in (0, 1000])."""

    def __init__(self) -> None:
        p = ParamReader()
        self.rate_hz = p.get_float("rate", 10.0, gt=0, le=1000.0)
        p.log(rospy.get_name())
        self.pub = rospy.Publisher("scan_raw", LaserScan, queue_size=1)

    def spin(self) -> None:
        rate = rospy.Rate(self.rate_hz)
        while not rospy.is_shutdown():
            self.pub.publish(make_scan())
            try:
                rate.sleep()
            except rospy.ROSInterruptException:
                break


def main() -> None:
    build_node("synthetic_scan_publisher", SyntheticScanNode).spin()
