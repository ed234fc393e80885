#!/usr/bin/env python3
"""rostest end to end: in a lab world the policy decides, sends move_base goals, the robot moves,
and every decision carries the thesis' priorities and a navigation outcome."""
from __future__ import annotations

import math
import sys
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry

from social_active_perception.msg import PolicyDecision

PKG = "social_active_perception"
OUTCOMES = {"SUCCEEDED", "ABORTED", "PREEMPTED", "REJECTED", "TIMEOUT", "NO_SERVER", "NO_GOAL"}


class TestActivePerception(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("check_active_perception")
        cls.decisions = []
        cls.goals = []
        cls.odom = []
        rospy.Subscriber("policy/decision", PolicyDecision, cls.decisions.append, queue_size=50)
        rospy.Subscriber("policy/goal", PoseStamped, cls.goals.append, queue_size=50)
        rospy.Subscriber("mobile_base_controller/odom", Odometry,
                         lambda m: cls.odom.append((m.pose.pose.position.x, m.pose.pose.position.y)), queue_size=50)

    def test_policy_loop_drives_the_robot(self):
        deadline = time.time() + float(rospy.get_param("~wall_timeout", 150.0))
        while len(self.decisions) < 2 and time.time() < deadline and not rospy.is_shutdown():
            time.sleep(0.2)
        self.assertGreaterEqual(len(self.decisions), 2, "fewer than 2 policy decisions")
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
            self.assertEqual(max(range(3), key=lambda k: d.weighted_utilities[k]), d.action)
            self.assertEqual(d.goal.header.frame_id, "map")
        xs = [p[0] for p in self.odom]
        ys = [p[1] for p in self.odom]
        travelled = max(math.hypot(x - xs[0], y - ys[0]) for x, y in zip(xs, ys))
        self.assertGreater(travelled, 0.3, "the robot did not move")


if __name__ == "__main__":
    rostest.rosrun(PKG, "check_active_perception", TestActivePerception, sys.argv)
