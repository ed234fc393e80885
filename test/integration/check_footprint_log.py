#!/usr/bin/env python3
"""rostest: in a scene where the footprint must be measurable (a still robot, a person 2.5 m ahead in
clear view), every policy step logs that person's outline: a circle-fit RMS in metres and its radius."""
from __future__ import annotations

import json
import math
import os
import sys
import time
import unittest

import rospy
import rostest

PKG = "social_active_perception"
PERSON = (3.4, 1.275)  # the first person of lab_queue's queue (map frame), 2.5 m ahead of the laser


def log_records(path):
    """Complete JSON lines of the step log (a line being written is left out)."""
    if not os.path.exists(path):
        return []
    with open(path) as f:
        return [json.loads(line) for line in f.read().splitlines(True) if line.endswith("\n")]


class TestFootprintLog(unittest.TestCase):
    def test_every_step_measures_the_person_in_view(self):
        rospy.init_node("check_footprint_log")
        path = rospy.get_param(rospy.get_param("~policy_node") + "/log_file")
        n_steps = int(rospy.get_param(rospy.get_param("~policy_node") + "/max_actions"))
        deadline = time.time() + float(rospy.get_param("~wall_timeout", 150.0))
        while len(log_records(path)) < n_steps and time.time() < deadline and not rospy.is_shutdown():
            time.sleep(0.2)  # wait for the dry run's steps, with a bound
        records = log_records(path)
        self.assertEqual(len(records), n_steps, "%d of %d steps logged" % (len(records), n_steps))
        for rec in records:
            state = rec["state_after"]
            self.assertEqual(rec["outcome"], "DRY_RUN")
            self.assertEqual(len(state["footprint"]), len(state["people"]))
            self.assertEqual(len(state["outline_radius"]), len(state["people"]))
            near = [i for i, (x, y) in enumerate(state["people"]) if math.hypot(x - PERSON[0], y - PERSON[1]) <= 0.5]
            self.assertEqual(len(near), 1, "the person 2.5 m ahead is not among %s" % state["people"])
            rms, radius = state["footprint"][near[0]], state["outline_radius"][near[0]]
            self.assertIsInstance(rms, float, "step %d: the person's outline was not measured (%r)" % (rec["step"], rms))
            self.assertTrue(0.0 <= rms < 0.1, rms)  # metres of circle-fit RMS of two legs (a wall would be "inf")
            self.assertTrue(0.02 < radius < 0.5, radius)  # one leg (r 0.0666 m) or two legs' bulge


if __name__ == "__main__":
    rostest.rosrun(PKG, "check_footprint_log", TestFootprintLog, sys.argv)
