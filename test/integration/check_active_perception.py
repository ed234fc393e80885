#!/usr/bin/env python3
"""rostest end to end: in a lab world the policy decides, sends move_base goals, the robot moves,
the hidden person is confirmed (a detection within 0.5 m of the ground truth, in map) within a
bounded time, the step log holds a leg-footprint entry per person, and the loop survives a
detector restart."""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import threading
import time
import unittest

import numpy as np
import rospy
import rostest
import tf2_ros
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry

from social_active_perception.msg import DetectedPeople, PolicyDecision, SimPeople
from social_active_perception.perception.window import laser_to_map
from social_active_perception.ros.grid_msgs import pose2d_from_transform

PKG = "social_active_perception"
OUTCOMES = {"SUCCEEDED", "ABORTED", "PREEMPTED", "REJECTED", "TIMEOUT", "NO_SERVER", "NO_GOAL"}


class TestActivePerception(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("check_active_perception")
        cls.lock = threading.Lock()
        cls.decisions, cls.goals, cls.odom = [], [], []
        cls.truth = None
        cls.confirmed_at = None
        cls.n_detection_msgs = 0
        cls.tf = tf2_ros.Buffer(rospy.Duration(30.0))
        cls.tf_listener = tf2_ros.TransformListener(cls.tf)
        rospy.Subscriber("policy/decision", PolicyDecision, cls.decisions.append, queue_size=50)
        rospy.Subscriber("policy/goal", PoseStamped, cls.goals.append, queue_size=50)
        rospy.Subscriber("mobile_base_controller/odom", Odometry,
                         lambda m: cls.odom.append((m.pose.pose.position.x, m.pose.pose.position.y)), queue_size=50)
        rospy.Subscriber("sim/people", SimPeople, cls.on_people, queue_size=1)
        rospy.Subscriber("detections", DetectedPeople, cls.on_detections, queue_size=5)

    @classmethod
    def on_people(cls, msg):
        with cls.lock:
            cls.truth = np.array([[p.pose.position.x, p.pose.position.y] for p in msg.people]).reshape(-1, 2)

    @classmethod
    def on_detections(cls, msg):
        cls.n_detection_msgs += 1
        if not msg.poses or cls.truth is None:
            return
        try:
            t = cls.tf.lookup_transform("map", msg.header.frame_id, msg.header.stamp, rospy.Duration(0.5))
        except (tf2_ros.LookupException, tf2_ros.ConnectivityException, tf2_ros.ExtrapolationException):
            return
        xy = laser_to_map(np.array([[p.position.x, p.position.y] for p in msg.poses]),
                          pose2d_from_transform(t.transform))
        conf = np.asarray(msg.confidences)
        with cls.lock:
            d = np.hypot(xy[:, None, 0] - cls.truth[None, :, 0], xy[:, None, 1] - cls.truth[None, :, 1])
            if cls.confirmed_at is None and np.any((d.min(axis=1) <= 0.5) & (conf >= 0.35)):
                cls.confirmed_at = rospy.get_time()

    def wait(self, cond, timeout):
        deadline = time.time() + timeout
        while not cond() and time.time() < deadline and not rospy.is_shutdown():
            time.sleep(0.2)
        return cond()

    def test_1_policy_loop_drives_the_robot_and_confirms_the_person(self):
        wall = float(rospy.get_param("~wall_timeout", 150.0))
        self.assertTrue(self.wait(lambda: len(self.decisions) >= 2, wall), "fewer than 2 policy decisions")
        self.assertGreaterEqual(len(self.goals), 2)
        for i, d in enumerate(self.decisions):
            self.assertEqual(d.step, i)
            self.assertEqual(d.scenario, "DANGER")
            self.assertEqual(list(d.priorities), [1.0, 0.5, 0.1])  # Eq 5.8, DANGER
            self.assertIn(d.action, (PolicyDecision.GO_LIKELY, PolicyDecision.GO_UNDEFINED, PolicyDecision.SCANNING))
            self.assertIn(d.outcome, OUTCOMES)
            for u, w, p in zip(d.utilities, d.weighted_utilities, d.priorities):
                if abs(u) < 1e300:
                    self.assertAlmostEqual(w, u * p, places=6)
            self.assert_eq_5_18(d)
            self.assertEqual(d.goal.header.frame_id, "map")
        xs = [p[0] for p in self.odom]
        ys = [p[1] for p in self.odom]
        travelled = max(math.hypot(x - xs[0], y - ys[0]) for x, y in zip(xs, ys))
        self.assertGreater(travelled, 0.3, "the robot did not move")
        # The person (behind the desk) is confirmed within a bounded sim time.
        self.assertTrue(self.wait(lambda: self.confirmed_at is not None, wall),
                        "no detection within 0.5 m of the ground-truth person")
        self.assertLess(self.confirmed_at, float(rospy.get_param("~confirm_within", 60.0)))
        self.assertTrue(self.wait(lambda: any(d.people_detected >= 1 for d in self.decisions), wall),
                        "no policy step counted a detected person")

    def assert_eq_5_18(self, d):
        """The action is Eq 5.18's argmax of the weighted utilities, unless the preset's map-aware goals
        (``social``: feasible_goals) found no feasible goal for the argmax group and took the next best
        action that has one; the step log says so (``thesis_action`` = the argmax, ``fallback`` why)."""
        argmax = max(range(3), key=lambda k: d.weighted_utilities[k])
        if d.action == argmax:
            return
        path = rospy.get_param(rospy.get_param("~policy_node", "/active_perception_policy") + "/log_file")
        self.assertTrue(self.wait(lambda: any(r["step"] == d.step for r in self._log_records(path)), 30.0),
                        "step %d: action %d is not the argmax %d and was not logged" % (d.step, d.action, argmax))
        rec = next(r for r in self._log_records(path) if r["step"] == d.step)["decision"]
        self.assertEqual(rec["thesis_action"], argmax, rec)
        self.assertEqual(rec["action"], d.action, rec)
        self.assertTrue(rec["fallback"].startswith("no feasible goal"), rec)
        self.assertGreater(d.weighted_utilities[d.action], -1e300, "the fallback chose an action without a group")

    def test_2_loop_survives_a_detector_restart(self):
        n_dec = len(self.decisions)
        subprocess.run(["rosnode", "kill", "/dr_spaam"], check=False, capture_output=True, timeout=30)
        n_det = self.n_detection_msgs
        self.assertTrue(self.wait(lambda: self.n_detection_msgs > n_det + 5, 60.0), "detector did not come back")
        self.assertTrue(self.wait(lambda: len(self.decisions) > n_dec, 90.0), "policy stopped deciding")

    def test_3_step_log_has_a_leg_footprint_per_person(self):
        # The policy node's own parameter (a unique file per run: $(anon) in the .test file). Every
        # step's state holds one footprint and one outline radius per person, measured or not. Whether
        # an outline gets *measured* depends on where the moving robot happens to stop (it failed 1 in
        # 2 runs when asserted here, issue 16); footprint_log.test checks that in a scene where it must be.
        path = rospy.get_param(rospy.get_param("~policy_node", "/active_perception_policy") + "/log_file")
        self.assertTrue(self.wait(lambda: len(self._log_records(path)) >= 2, 90.0), "fewer than 2 logged steps")
        records = self._log_records(path)
        for rec in records:
            state = rec["state_after"]
            self.assertEqual(len(state["footprint"]), len(state["people"]))
            self.assertEqual(len(state["outline_radius"]), len(state["people"]))
            self.assertEqual(len(state["confidences"]), len(state["people"]))
            for v, r in zip(state["footprint"], state["outline_radius"]):
                # metres of circle-fit RMS, None = not measured, "inf" = on a wall or desk side
                self.assertTrue(v is None or v == "inf" or 0.0 <= float(v) < 1.0, v)
                # the fitted circle's radius exists exactly when the RMS is a number
                self.assertEqual(isinstance(v, float), isinstance(r, float), (v, r))

    @staticmethod
    def _log_records(path):
        if not os.path.exists(path):
            return []
        with open(path) as f:
            return [json.loads(line) for line in f.read().splitlines(True) if line.endswith("\n")]


if __name__ == "__main__":
    rostest.rosrun(PKG, "check_active_perception", TestActivePerception, sys.argv)
