#!/usr/bin/env python3
"""rostest (policy_map_localisation.test): the map and the localisation rule of safe goal sending.

The fake TIAGo publishes no /map and an /amcl_pose with a 0.5 m position std. Three policy_nodes
(namespaces needs_map, poor_loc, good_loc) run on the same inputs; the fake move_base's events name
the sender in the goal id (``/<ns>/active_perception_policy-<n>-<stamp>``). Once good_loc has had
goals succeed (so the inputs were fresh and the policies decided), needs_map and poor_loc must have
sent none and their latched policy/status must name their rule. Every wait is bounded.
"""
from __future__ import annotations

import json
import sys
import threading
import unittest

import rospy
import rostest
from fake_tiago_watch import Watch
from std_msgs.msg import String

PKG = "social_active_perception"
NAMESPACES = ("needs_map", "poor_loc", "good_loc")


class TestPolicyMapLocalisation(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("check_policy_map_localisation")
        cls.w = Watch()
        cls.lock = threading.Lock()
        cls.status = {ns: [] for ns in NAMESPACES}
        for ns in NAMESPACES:
            rospy.Subscriber("/%s/policy/status" % ns, String, cls.on_status, callback_args=ns, queue_size=50)

    @classmethod
    def on_status(cls, msg, ns):
        with cls.lock:
            cls.status[ns].append(json.loads(msg.data))

    def goals_of(self, ns, kind="goal", outcome=None):
        return [e for e in self.w.of_kind(kind, outcome=outcome) if e["id"].startswith("/%s/" % ns)]

    def said(self, ns, code):
        with self.lock:
            return [s for s in self.status[ns] if s["code"] == code]

    def test_only_the_policy_whose_rules_hold_sends_goals(self):
        w = self.w
        ok = w.wait(lambda: len(self.goals_of("good_loc", "result", "SUCCEEDED")) >= 2, 90.0)
        self.assertTrue(ok, "good_loc (require_map false, max_position_std 1.0 > 0.5) had fewer than 2 goals "
                            "succeed; events %s" % w.of_kind("goal"))
        for ns, code in (("needs_map", "no_map"), ("poor_loc", "poor_localisation")):
            self.assertTrue(w.wait(lambda ns=ns, code=code: self.said(ns, code), 30.0),
                            "%s never said %s; its statuses %s" % (ns, code, self.status[ns][-3:]))
            self.assertEqual(self.goals_of(ns), [], "%s sent goals" % ns)
            with self.lock:
                last = self.status[ns][-1]
            self.assertEqual(last["code"], code, last)
            self.assertFalse(last["allowed"], last)
            self.assertEqual(last["goals_sent"], 0, last)
        with self.lock:
            needs_map_last = self.status["needs_map"][-1]
        self.assertFalse(needs_map_last["map"], needs_map_last)
        self.assertIn("std 0.500 m > 0.300 m", self.said("poor_loc", "poor_localisation")[-1]["reason"])


if __name__ == "__main__":
    rostest.rosrun(PKG, "check_policy_map_localisation", TestPolicyMapLocalisation, sys.argv)
