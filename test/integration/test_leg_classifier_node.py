#!/usr/bin/env python3
"""rostest: the leg classifier node's outputs on the synthetic scene, and its survival of bad scans."""
from __future__ import annotations

import math
import sys
import threading
import time
import unittest

import numpy as np
import rospy
import rostest
from sensor_msgs.msg import LaserScan, PointCloud2

from social_active_perception.ros.laser import pointcloud2_to_xy
from social_active_perception.ros.synthetic_scan import (
    ANGLE_INC,
    ANGLE_MIN,
    LEG,
    POLE,
    N,
    make_scan,
    synthetic_ranges,
)

PKG = "social_active_perception"


def beams_of(circle):
    """Beam indices whose ray hits the circle (cx, cy, r)."""
    cx, cy, r = circle
    a = ANGLE_MIN + ANGLE_INC * np.arange(N)
    centre = math.atan2(cy, cx)
    half = math.asin(r / math.hypot(cx, cy))
    return np.flatnonzero(np.abs(a - centre) <= half)


class Latest:
    def __init__(self, topic, cls):
        self.msg = None
        self.count = 0
        self.lock = threading.Lock()
        rospy.Subscriber(topic, cls, self.cb, queue_size=1)

    def cb(self, msg):
        with self.lock:
            self.msg = msg
            self.count += 1

    def wait(self, n_new=1, timeout=10.0):
        with self.lock:
            start = self.count
        deadline = time.time() + timeout
        while time.time() < deadline and not rospy.is_shutdown():
            with self.lock:
                if self.count >= start + n_new:
                    return self.msg
            time.sleep(0.02)
        raise AssertionError("no message within %.1f s" % timeout)


class TestLegClassifierNode(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_leg_classifier_node")
        cls.likely = Latest("scan_likely", LaserScan)
        cls.undefined = Latest("scan_undefined", LaserScan)
        cls.points_likely = Latest("points_likely", PointCloud2)
        cls.points_undefined = Latest("points_undefined", PointCloud2)
        cls.bad_pub = rospy.Publisher("scan_raw", LaserScan, queue_size=10)

    def test_1_likely_points_are_the_leg(self):
        msg = self.likely.wait(timeout=20.0)
        r = np.asarray(msg.ranges)
        self.assertEqual(len(r), N)
        self.assertEqual(msg.header.frame_id, "base_laser_link")
        self.assertAlmostEqual(msg.angle_increment, ANGLE_INC, places=9)
        likely_beams = np.flatnonzero(np.isfinite(r))
        leg_beams = beams_of(LEG)
        self.assertGreater(len(likely_beams), 0.8 * len(leg_beams))
        self.assertTrue(set(likely_beams.tolist()) <= set(leg_beams.tolist()))
        # Ranges are copied unchanged from the input (Alg 11).
        np.testing.assert_allclose(r[likely_beams], synthetic_ranges()[likely_beams], rtol=0, atol=1e-6)

    def test_2_thin_pole_is_undefined_wall_is_neither(self):
        msg = self.undefined.wait(timeout=20.0)
        r = np.asarray(msg.ranges)
        und = np.flatnonzero(np.isfinite(r))
        pole = beams_of(POLE)
        self.assertGreater(len(und), 0)
        self.assertTrue(set(und.tolist()) <= set(pole.tolist()))
        likely = np.asarray(self.likely.wait().ranges)
        wall = np.setdiff1d(np.arange(N), np.concatenate([beams_of(LEG), pole]))
        self.assertFalse(np.isfinite(likely[wall]).any() or np.isfinite(r[wall]).any())

    def test_3_point_clouds_match_the_scans(self):
        cloud = self.points_likely.wait(timeout=20.0)
        xy = pointcloud2_to_xy(cloud)
        self.assertEqual(cloud.header.frame_id, "base_laser_link")
        self.assertGreater(len(xy), 5)
        dist = np.hypot(xy[:, 0] - LEG[0], xy[:, 1] - LEG[1])
        np.testing.assert_allclose(dist, LEG[2], atol=1e-4)  # every point lies on the leg circle
        und = pointcloud2_to_xy(self.points_undefined.wait(timeout=20.0))
        np.testing.assert_allclose(np.hypot(und[:, 0] - POLE[0], und[:, 1] - POLE[1]), POLE[2], atol=1e-4)

    def test_4_survives_malformed_scans(self):
        bad = []
        m = make_scan(np.full(N, np.nan, dtype=np.float32)); bad.append(m)  # noqa: E702
        m = make_scan(np.zeros(0, dtype=np.float32)); bad.append(m)  # noqa: E702
        m = make_scan(synthetic_ranges()[:100]); bad.append(m)  # noqa: E702  mismatched length
        m = make_scan(); m.angle_increment = 0.0; bad.append(m)  # noqa: E702
        m = make_scan(); m.angle_min = float("nan"); bad.append(m)  # noqa: E702
        m = make_scan(np.full(N, np.inf, dtype=np.float32)); bad.append(m)  # noqa: E702
        m = make_scan(np.full(N, -1.0, dtype=np.float32)); bad.append(m)  # noqa: E702
        for _ in range(3):
            for m in bad:
                m.header.stamp = rospy.Time.now()
                self.bad_pub.publish(m)
                time.sleep(0.01)
        # Still alive and still right on the good scans that follow.
        time.sleep(0.5)
        msg = self.likely.wait(n_new=3, timeout=10.0)
        r = np.asarray(msg.ranges)
        self.assertEqual(len(r), N)
        self.assertTrue(set(np.flatnonzero(np.isfinite(r)).tolist()) <= set(beams_of(LEG).tolist()))


if __name__ == "__main__":
    rostest.rosrun(PKG, "test_leg_classifier_node", TestLegClassifierNode, sys.argv)
