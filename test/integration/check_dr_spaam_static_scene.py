#!/usr/bin/env python3
"""rostest check: dr_spaam_node with ~static_scene against a control without it (dr_spaam_static_scene.test).

Publishes tf_static odom -> laser (translated and turned, so the fixed-frame conversion is used) and a
synthetic TIAGo scan in ``laser`` at 10 Hz: a leg pair standing still at (1.5, 0) m and a wall at 4 m.
Then the same scan in ``laser_no_tf`` (no transform): the static node must publish unscaled detections.
"""
from __future__ import annotations

import math
import sys
import threading
import time
import unittest

import numpy as np
import rospy
import rostest
import tf2_ros
from geometry_msgs.msg import TransformStamped
from sensor_msgs.msg import LaserScan

from social_active_perception.msg import DetectedPeople
from social_active_perception.ros.grid_msgs import quaternion_from_yaw
from social_active_perception.ros.synthetic_scan import ANGLE_INC, ANGLE_MIN, N
from social_active_perception.sim.geometry.raycast import wall_and_circles_ranges

PKG = "social_active_perception"
LEGS = ((1.5, 0.15, 0.06), (1.5, -0.15, 0.06))
PERSON = np.array([1.5, 0.0])
WALL_X = 4.0
MIN_AGE = 1.0  # dr_spaam_static_scene.test sets ~static_scene_min_age
RATE = 10.0


def leg_ranges() -> np.ndarray:
    return wall_and_circles_ranges(ANGLE_MIN + ANGLE_INC * np.arange(N), WALL_X, LEGS, max_range=25.0)


class Collector:
    """Per node: {(frame, stamp in s): confidence of the detection at the leg pair (0 when none)}."""

    def __init__(self, topic):
        self.lock = threading.Lock()
        self.by_stamp = {}
        self.sub = rospy.Subscriber(topic, DetectedPeople, self.cb, queue_size=100)

    def cb(self, msg):
        c = 0.0
        for p, conf in zip(msg.poses, msg.confidences):
            if math.hypot(p.position.x - PERSON[0], p.position.y - PERSON[1]) <= 0.5:
                c = max(c, float(conf))
        with self.lock:
            self.by_stamp[(msg.header.frame_id, msg.header.stamp.to_sec())] = c

    def get(self, frame):
        with self.lock:
            return {t: c for (f, t), c in self.by_stamp.items() if f == frame}


class TestStaticScene(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("check_dr_spaam_static_scene")
        cls.tf = tf2_ros.StaticTransformBroadcaster()
        t = TransformStamped()
        t.header.stamp = rospy.Time.now()
        t.header.frame_id = "odom"
        t.child_frame_id = "laser"
        t.transform.translation.x, t.transform.translation.y = 1.0, 2.0
        t.transform.rotation = quaternion_from_yaw(0.5)
        cls.tf.sendTransform(t)
        cls.static = Collector("/with_static/detections")
        cls.plain = Collector("/plain/detections")
        cls.pub = rospy.Publisher("/scan", LaserScan, queue_size=5)
        cls.ranges = leg_ranges().tolist()
        deadline = time.time() + 45.0  # both detectors load torch and the checkpoint
        while time.time() < deadline and not (cls.pub.get_num_connections() >= 4 and cls.static.sub.get_num_connections()
                                              and cls.plain.sub.get_num_connections()):
            time.sleep(0.1)
        assert cls.pub.get_num_connections() >= 4, "detectors / classifiers did not subscribe to /scan"
        time.sleep(0.5)  # the nodes' tf listeners get the latched tf_static

    def _publish(self, frame, duration):
        msg = LaserScan()
        msg.header.frame_id = frame
        msg.angle_min = ANGLE_MIN
        msg.angle_max = ANGLE_MIN + ANGLE_INC * (N - 1)
        msg.angle_increment = ANGLE_INC
        msg.range_min, msg.range_max = 0.05, 25.0
        msg.ranges = self.ranges
        rate = rospy.Rate(RATE)
        t0 = rospy.Time.now()
        while (rospy.Time.now() - t0).to_sec() < duration and not rospy.is_shutdown():
            msg.header.stamp = rospy.Time.now()
            self.pub.publish(msg)
            rate.sleep()
        time.sleep(0.5)  # the last detections arrive
        return t0.to_sec()

    def test_1_static_leg_pair_fades_after_min_age_control_keeps_it(self):
        t0 = self._publish("laser", MIN_AGE + 2.0)
        static, plain = self.static.get("laser"), self.plain.get("laser")
        seen = "control %s; static %s" % ([(round(t - t0, 1), round(c, 2)) for t, c in sorted(plain.items())],
                                           [(round(t - t0, 1), round(c, 2)) for t, c in sorted(static.items())])
        # a loaded machine may drop scans (queue_size 1): only a few are needed per phase
        self.assertGreaterEqual(len(plain), 5, seen)
        self.assertGreaterEqual(len(static), 5, seen)
        # the control finds the leg pair, confidently, on every scan it published, also late
        late = [c for t, c in plain.items() if t > t0 + MIN_AGE + 0.5]
        self.assertGreaterEqual(len(late), 2, seen)
        self.assertGreater(min(late), 0.5, "control lost the person: " + seen)
        # the static node sees it at first, as the control does (same scans, same model) ...
        first = t0 + 0.7 * MIN_AGE
        early = [(c, plain[t]) for t, c in static.items() if t < first and t in plain]
        self.assertTrue(early, "no early scans in both nodes: " + seen)
        for c, c_plain in early:
            self.assertGreater(c, 0.5, seen)
            self.assertAlmostEqual(c, c_plain, delta=0.05, msg=seen)
        # ... and drops it (or scales it far down) once the leg pair has been occupied for min_age
        late_static = [c for t, c in static.items() if t > t0 + MIN_AGE + 0.5]
        self.assertGreaterEqual(len(late_static), 2, seen)
        self.assertLess(max(late_static), 0.2, "static node still detects: " + seen)

    def test_2_no_transform_gives_unscaled_detections(self):
        self._publish("laser_no_tf", 2.0)
        static, plain = self.static.get("laser_no_tf"), self.plain.get("laser_no_tf")
        both = sorted(set(static) & set(plain))
        self.assertGreaterEqual(len(both), 2, "static %d, plain %d messages" % (len(static), len(plain)))
        for t in both:
            self.assertGreater(static[t], 0.5)
            self.assertAlmostEqual(static[t], plain[t], delta=0.05)


if __name__ == "__main__":
    rostest.rosrun(PKG, "check_dr_spaam_static_scene", TestStaticScene, sys.argv)
