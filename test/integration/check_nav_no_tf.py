#!/usr/bin/env python3
"""rostest: nav_server_node without a map -> odom transform: goals are aborted after tf_timeout
with a clear message, the node keeps running and serving, and the robot is never commanded."""
from __future__ import annotations

import sys
import threading
import time
import unittest

import rosnode
import rospy
import rostest
from geometry_msgs.msg import Twist

from social_active_perception.ros.move_base_client import ABORTED, MoveBaseClient

PKG = "social_active_perception"


class TestNoTf(unittest.TestCase):
    def test_goals_abort_without_tf_and_the_node_survives(self):
        rospy.init_node("check_nav_no_tf", anonymous=True)
        moving = []
        lock = threading.Lock()

        def on_cmd(msg):
            if msg.linear.x != 0.0 or msg.angular.z != 0.0:
                with lock:
                    moving.append(msg)

        rospy.Subscriber("mobile_base_controller/cmd_vel", Twist, on_cmd)
        client = MoveBaseClient("move_base", server_timeout=30.0, result_timeout=30.0)
        self.assertTrue(client.wait_for_server())
        for _ in range(2):
            t0 = time.time()
            self.assertEqual(client.go_to(2.0, 1.0, 0.0), ABORTED)
            self.assertIn("no robot pose", client.last_text)
            self.assertIn("tf map -> base_footprint", client.last_text)
            self.assertLess(time.time() - t0, 1.5 + 3.0)  # tf_timeout 1.5 s + slack
        self.assertTrue(rosnode.rosnode_ping("/nav_server", max_count=1))
        with lock:
            self.assertEqual(moving, [])


if __name__ == "__main__":
    rostest.rosrun(PKG, "check_nav_no_tf", TestNoTf, sys.argv)
