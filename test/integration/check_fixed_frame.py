#!/usr/bin/env python3
"""rostest (fixed_frame.test): ``rviz_fixed_frame --print`` answers map when localised, odom when not.

The command runs as RViz would be started by tiago.launch (``fixed_frame:=auto``), in its own process
with a fresh tf buffer, so only the tf that is being published now counts.
"""
from __future__ import annotations

import os
import subprocess
import sys
import time
import unittest

import rospy
import rostest
import tf2_ros
from std_msgs.msg import Bool

PKG = "social_active_perception"
SCRIPT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scripts", "rviz_fixed_frame")


def choose(*args: str) -> str:
    out = subprocess.run([sys.executable, SCRIPT, "--print"] + list(args), capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip().splitlines()[-1]


class TestFixedFrame(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("check_fixed_frame")
        cls.buffer = tf2_ros.Buffer()
        cls.listener = tf2_ros.TransformListener(cls.buffer)
        cls.localised = rospy.Publisher("fake_tiago/localised", Bool, queue_size=1, latch=True)

    def map_age(self) -> float:
        """s since the last map -> base_footprint transform (inf: none yet)."""
        try:
            t = self.buffer.lookup_transform("map", "base_footprint", rospy.Time(0))
        except (tf2_ros.LookupException, tf2_ros.ConnectivityException, tf2_ros.ExtrapolationException):
            return float("inf")
        return (rospy.Time.now() - t.header.stamp).to_sec()

    def wait_for(self, condition, timeout: float, what: str) -> None:
        deadline = time.monotonic() + timeout
        while not condition():
            self.assertLess(time.monotonic(), deadline, "timed out waiting for " + what)
            rospy.sleep(0.1)

    def test_map_when_localised_then_odom(self):
        self.wait_for(lambda: self.map_age() < 0.5, 30.0, "the fake TIAGo's tf map -> base_footprint")
        self.assertEqual(choose("--wait", "20"), "map")
        self.assertEqual(choose("--frame", "base_laser_link"), "base_laser_link")  # passed through, no wait
        self.localised.publish(Bool(data=False))
        self.wait_for(lambda: self.map_age() > 2.0, 30.0, "map -> odom to stop")
        self.assertEqual(choose("--wait", "1.5"), "odom")
        self.localised.publish(Bool(data=True))
        self.wait_for(lambda: self.map_age() < 0.5, 30.0, "map -> odom to come back")
        self.assertEqual(choose("--wait", "20"), "map")


if __name__ == "__main__":
    rostest.rosrun(PKG, "fixed_frame", TestFixedFrame, sys.argv)
