#!/usr/bin/env python3
"""rostest check: a simulated bag through leg classifier + DR-SPAAM, malformed scans and a huge scan.

The bag is written at test start under a temporary folder (removed at the end) with the simulator
core (world lab_group_vs_single, held out from training; the robot stands still, so the ground truth
in base_laser_link is fixed) and played with ``rosbag play --loop``.
"""
from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
import unittest

import numpy as np
import rospy
import rostest
from rosgraph_msgs.msg import Log
from sensor_msgs.msg import LaserScan

from social_active_perception.msg import DetectedPeople
from social_active_perception.perception.dr_spaam import sim_scans
from social_active_perception.sim.bag_writer import simulate_to_bag
from social_active_perception.sim.simulator import Simulator

PKG = "social_active_perception"
WORLD = "lab_group_vs_single"
CONF_THRESH = 0.35


class Collector:
    def __init__(self):
        self.lock = threading.Lock()
        self.msgs = []
        rospy.Subscriber("detections", DetectedPeople, self.cb, queue_size=50)

    def cb(self, msg):
        with self.lock:
            self.msgs.append(msg)

    def wait(self, pred, n, timeout):
        deadline = time.time() + timeout
        while time.time() < deadline and not rospy.is_shutdown():
            with self.lock:
                got = [m for m in self.msgs if pred(m)]
            if len(got) >= n:
                return got
            time.sleep(0.05)
        with self.lock:
            got = [m for m in self.msgs if pred(m)]
        raise AssertionError("only %d of %d expected detection messages within %.0f s" % (len(got), n, timeout))


class TestDrSpaamNode(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("check_dr_spaam_node")
        cls.tmp = tempfile.mkdtemp(prefix="sap-dr-spaam-test-")
        sim = Simulator.from_world(WORLD, seed=sim_scans.EVAL_SEED_BASE + 3)
        cls.gt = sim_scans.to_laser_frame(sim.people().positions, sim.laser_pose())
        cls.bag = os.path.join(cls.tmp, "lab_group_vs_single.bag")
        simulate_to_bag(sim, cls.bag, duration=6.0, controller=lambda r, a: (0.0, 0.0))
        cls.collector = Collector()
        cls.bad_pub = rospy.Publisher("scan_raw", LaserScan, queue_size=20)
        time.sleep(1.0)
        cls.player = subprocess.Popen(["rosbag", "play", "-q", "--loop", cls.bag, "--topics", "/scan_raw"],
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

    @classmethod
    def tearDownClass(cls):
        cls.player.terminate()
        try:
            cls.player.wait(timeout=10)
        except subprocess.TimeoutExpired:
            cls.player.kill()
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def test_1_detections_near_ground_truth(self):
        msgs = self.collector.wait(lambda m: m.header.frame_id == "base_laser_link", 30, timeout=60.0)
        hits = 0
        n_dets = 0
        for m in msgs:
            self.assertEqual(len(m.poses), len(m.confidences))
            xy = np.array([[p.position.x, p.position.y] for p in m.poses]).reshape(-1, 2)
            for c in m.confidences:
                self.assertGreaterEqual(c, CONF_THRESH - 1e-6)
                self.assertLessEqual(c, 1.0)
            n_dets += len(xy)
            if len(xy):
                d = np.hypot(self.gt[:, None, 0] - xy[None, :, 0], self.gt[:, None, 1] - xy[None, :, 1])
                hits += int(np.sum(d.min(axis=1) <= 0.5))
        # three people, all in view: on average at least one found per scan, and most detections are people
        self.assertGreaterEqual(hits / len(msgs), 1.0, "people found per scan: %.2f" % (hits / len(msgs)))
        self.assertGreater(n_dets, 0)
        self.assertLessEqual(n_dets - hits, 0.5 * n_dets, "too many detections away from the people")

    def _bad_scan(self, tag, ranges, angle_increment=None):
        msg = LaserScan()
        msg.header.stamp = rospy.Time.now()
        msg.header.frame_id = tag
        msg.angle_min = -1.80437970161
        msg.angle_max = 1.80437970161
        msg.angle_increment = 0.00577401509508 if angle_increment is None else angle_increment
        msg.range_min = 0.05
        msg.range_max = 25.0
        msg.ranges = list(ranges)
        return msg

    def test_2_malformed_scans_give_empty_detections(self):
        n = 626
        bad = {
            "bad_inf": [math.inf] * n,
            "bad_nan": [math.nan] * n,
            "bad_zero": [0.0] * n,
            "bad_empty": [],
            "bad_length": [2.0] * 100,
            "bad_increment": [2.0] * n,
        }
        for tag, ranges in sorted(bad.items()):
            self.bad_pub.publish(self._bad_scan(tag, ranges, 0.0 if tag == "bad_increment" else None))
            time.sleep(0.3)
        for tag in sorted(bad):
            got = self.collector.wait(lambda m, t=tag: m.header.frame_id == t, 1, timeout=20.0)
            self.assertEqual(len(got[0].poses), 0, tag)
            self.assertEqual(len(got[0].confidences), 0, tag)
        # still alive: good scans keep being detected after the bad ones
        with self.collector.lock:
            before = len(self.collector.msgs)
        self.collector.wait(lambda m: True, before + 10, timeout=20.0)

    def test_3_a_huge_scan_is_skipped_quickly_with_one_warning(self):
        # issue 16: one 100,000-beam scan stalled the node for 43.5 s at 15 GB
        warnings = []
        sub = rospy.Subscriber("/rosout", Log, lambda m: warnings.append(m.msg)
                               if m.name == "/dr_spaam" and "max_beams" in m.msg else None, queue_size=100)
        n = 100000
        msg = self._bad_scan("bad_huge", [3.0] * n, 2.0 * math.pi / n)
        msg.angle_min = -math.pi
        msg.angle_max = -math.pi + msg.angle_increment * (n - 1)
        for _ in range(3):
            self.bad_pub.publish(msg)
            time.sleep(0.3)
        got = self.collector.wait(lambda m: m.header.frame_id == "bad_huge", 1, timeout=20.0)
        self.assertEqual(len(got[0].poses), 0)
        deadline = time.time() + 10.0
        while not warnings and time.time() < deadline:
            time.sleep(0.1)
        sub.unregister()
        self.assertEqual(len(warnings), 1, warnings)  # three such scans, one throttled line
        self.assertIn("scan has 100000 beams > max_beams 4096: skipped", warnings[0])
        with self.collector.lock:
            before = len(self.collector.msgs)
        self.collector.wait(lambda m: True, before + 10, timeout=20.0)  # and good scans go on


if __name__ == "__main__":
    rostest.rosrun(PKG, "check_dr_spaam_node", TestDrSpaamNode, sys.argv)
