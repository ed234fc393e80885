"""Synthetic scan source (demo fallback and tests): publishes a fixed synthetic TIAGo scan (Listing 5.1 geometry) on ``scan_raw``.

The scene (frame base_laser_link): a leg (r = 0.06 m) at (1.0, 0.0), a thin pole (r = 0.02 m) at
(1.0, 0.5), a wall at x = 4 m. Rate ~rate (Hz, default 10).
"""
from __future__ import annotations

import numpy as np
import rospy
from sensor_msgs.msg import LaserScan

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


def main() -> None:
    rospy.init_node("synthetic_scan_publisher")
    rate = rospy.Rate(rospy.get_param("~rate", 10.0))
    pub = rospy.Publisher("scan_raw", LaserScan, queue_size=1)
    while not rospy.is_shutdown():
        pub.publish(make_scan())
        try:
            rate.sleep()
        except rospy.ROSInterruptException:
            break


