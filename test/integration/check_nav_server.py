#!/usr/bin/env python3
"""rostest: nav_server_node against fake_diffdrive_robot.py (map with a wall from y = 0 to 4 m at x = 4 m).

Runs in order on one robot: a goal behind the wall SUCCEEDS within tolerance and its plan avoids
the wall; goals inside an obstacle / off the map / in an unknown frame are ABORTED; a goal in the
odom frame is transformed; a cancel PREEMPTS and stops the robot; a new goal preempts the old
one; a scan-only obstacle on the path is replanned round (the new plan is published) and the goal
reached; one at the goal stops the robot, which aborts after the blocked timeout;
MoveBaseClient returns TIMEOUT for a goal that cannot finish in time (and cancels it); bad maps
(NaN origin, zero resolution, data of the wrong size) are ignored, one error line per fault kind,
and the next goal still plans on the last good map.
"""
from __future__ import annotations

import math
import sys
import threading
import time
import unittest

import actionlib
import numpy as np
import rospy
import rostest
from actionlib_msgs.msg import GoalStatus
from geometry_msgs.msg import Pose, PoseArray, Twist
from move_base_msgs.msg import MoveBaseAction, MoveBaseGoal
from nav_msgs.msg import OccupancyGrid, Odometry, Path
from rosgraph_msgs.msg import Log

from social_active_perception.navigation.grid import OccupancyGrid as GridData
from social_active_perception.ros.grid_msgs import (
    grid_to_msg,
    path_from_msg,
    pose2d_from_pose,
    quaternion_from_yaw,
)
from social_active_perception.ros.move_base_client import ABORTED, SUCCEEDED, TIMEOUT, MoveBaseClient

PKG = "social_active_perception"
XY_TOL, YAW_TOL = 0.1, 0.1
MAP_ODOM = np.array([0.3, -0.2, 0.1])  # fake robot's map -> odom


def wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


class Latest:
    def __init__(self, topic, cls):
        self.msg = None
        self.msgs = []
        self.lock = threading.Lock()
        rospy.Subscriber(topic, cls, self.cb, queue_size=50)

    def cb(self, msg):
        with self.lock:
            self.msg = msg
            self.msgs.append((time.time(), msg))
            del self.msgs[:-2000]

    def since(self, t0):
        with self.lock:
            return [m for t, m in self.msgs if t >= t0]

    def wait(self, timeout=10.0):
        deadline = time.time() + timeout
        while time.time() < deadline and not rospy.is_shutdown():
            with self.lock:
                if self.msg is not None:
                    return self.msg
            time.sleep(0.05)
        raise AssertionError("no message within %.1f s" % timeout)


def make_goal(x, y, yaw, frame="map"):
    g = MoveBaseGoal()
    g.target_pose.header.frame_id = frame
    g.target_pose.header.stamp = rospy.Time.now()
    g.target_pose.pose.position.x, g.target_pose.pose.position.y = x, y
    g.target_pose.pose.orientation = quaternion_from_yaw(yaw)
    return g


class TestNavServer(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("check_nav_server", anonymous=True)
        cls.truth = Latest("fake/ground_truth", Odometry)
        cls.cmd = Latest("mobile_base_controller/cmd_vel", Twist)
        cls.plan = Latest("move_base/plan", Path)
        cls.feedback = Latest("move_base/feedback", rospy.AnyMsg)
        cls.obstacles = rospy.Publisher("fake/obstacles", PoseArray, queue_size=1, latch=True)
        cls.client = MoveBaseClient("move_base", server_timeout=30.0, result_timeout=90.0)
        assert cls.client.wait_for_server(30.0), "move_base server did not come up"
        cls.truth.wait(20.0)

    def pose(self):
        return pose2d_from_pose(self.truth.wait().pose.pose)

    def assert_stopped(self, t_end):
        time.sleep(0.6)
        after = self.cmd.since(t_end - 0.05)
        self.assertTrue(after, "no cmd_vel after the end of the goal")
        last = after[-1]
        self.assertEqual((last.linear.x, last.angular.z), (0.0, 0.0))
        tw = self.truth.wait().twist.twist
        self.assertEqual((tw.linear.x, tw.angular.z), (0.0, 0.0))

    def test_1_goal_behind_the_wall_succeeds_and_plan_avoids_the_wall(self):
        t0 = time.time()
        outcome = self.client.go_to(6.5, 1.0, math.pi / 2)
        self.assertEqual(outcome, SUCCEEDED, self.client.last_text)
        p = self.pose()
        self.assertLessEqual(math.hypot(p[0] - 6.5, p[1] - 1.0), XY_TOL)
        self.assertLessEqual(abs(wrap(p[2] - math.pi / 2)), YAW_TOL)
        self.assert_stopped(time.time())
        plan = path_from_msg(self.plan.wait())
        self.assertEqual(self.plan.msg.header.frame_id, "map")
        self.assertLess(math.hypot(*(plan[0, :2] - [1.0, 1.0])), 0.05)
        self.assertLess(math.hypot(*(plan[-1, :2] - [6.5, 1.0])), 1e-6)
        # Densify the polyline: no point within the robot radius of the wall (x 3.95-4.05, y <= 4).
        t = np.linspace(0, 1, 40)[:, None]
        pts = np.concatenate([a + t * (b - a) for a, b in zip(plan[:-1, :2], plan[1:, :2])])
        dx = np.maximum(np.abs(pts[:, 0] - 4.0) - 0.05, 0.0)
        dy = np.maximum(pts[:, 1] - 4.0, 0.0)
        self.assertGreaterEqual(np.hypot(dx, dy).min(), 0.275 - 1e-6)
        self.assertGreater(pts[:, 1].max(), 4.275)
        self.assertTrue(self.feedback.since(t0), "no feedback published")

    def test_2_goal_inside_an_obstacle_is_aborted_quickly(self):
        t0 = time.time()
        self.assertEqual(self.client.go_to(6.5, 3.5, 0.0), ABORTED)  # inside the box
        self.assertLess(time.time() - t0, 3.0)
        self.assertIn("obstacle", self.client.last_text)
        self.assertEqual(self.client.go_to(6.5, 2.85, 0.0), ABORTED)  # in the box's inflation
        self.assertEqual(self.client.go_to(20.0, 1.0, 0.0), ABORTED)  # off the map
        self.assertIn("outside the map", self.client.last_text)

    def test_3_unknown_frame_is_aborted_with_a_message(self):
        self.assertEqual(self.client.go_to(1.0, 1.0, 0.0, frame="nowhere"), ABORTED)
        self.assertIn("transform", self.client.last_text)

    def test_4_goal_in_the_odom_frame_is_transformed(self):
        target_map = np.array([5.5, 1.0, 0.0])
        c, s = math.cos(MAP_ODOM[2]), math.sin(MAP_ODOM[2])
        d = target_map[:2] - MAP_ODOM[:2]
        in_odom = (c * d[0] + s * d[1], -s * d[0] + c * d[1], target_map[2] - MAP_ODOM[2])
        self.assertEqual(self.client.go_to(*in_odom, frame="odom"), SUCCEEDED, self.client.last_text)
        p = self.pose()
        self.assertLessEqual(math.hypot(*(p[:2] - target_map[:2])), XY_TOL)
        self.assertLessEqual(abs(wrap(p[2] - target_map[2])), YAW_TOL)

    def wait_moving(self, timeout=15.0):
        deadline = time.time() + timeout
        while time.time() < deadline:
            if abs(self.truth.wait().twist.twist.linear.x) > 0.1:
                return
            time.sleep(0.05)
        self.fail("the robot did not start moving")

    def test_5_cancel_preempts_and_stops_the_robot(self):
        ac = actionlib.SimpleActionClient("move_base", MoveBaseAction)
        self.assertTrue(ac.wait_for_server(rospy.Duration(5.0)))
        ac.send_goal(make_goal(1.0, 1.0, 0.0))
        self.wait_moving()
        ac.cancel_goal()
        self.assertTrue(ac.wait_for_result(rospy.Duration(3.0)))
        self.assertEqual(ac.get_state(), GoalStatus.PREEMPTED)
        self.assert_stopped(time.time())

    def test_6_new_goal_preempts_the_old_one(self):
        first = actionlib.SimpleActionClient("move_base", MoveBaseAction)
        second = actionlib.SimpleActionClient("move_base", MoveBaseAction)
        self.assertTrue(first.wait_for_server(rospy.Duration(5.0)) and second.wait_for_server(rospy.Duration(5.0)))
        first.send_goal(make_goal(1.0, 5.0, 0.0))
        self.wait_moving()
        second.send_goal(make_goal(6.0, 5.0, 0.0))
        self.assertTrue(first.wait_for_result(rospy.Duration(5.0)))
        self.assertEqual(first.get_state(), GoalStatus.PREEMPTED)
        self.assertTrue(second.wait_for_result(rospy.Duration(90.0)))
        self.assertEqual(second.get_state(), GoalStatus.SUCCEEDED, second.get_goal_status_text())

    def _min_distance_to(self, t0, x, y):
        poses = [pose2d_from_pose(m.pose.pose) for m in self.truth.since(t0)]
        return min(math.hypot(p[0] - x, p[1] - y) for p in poses)

    def test_7_obstacle_on_the_path_is_replanned_round(self):
        p0 = self.pose()  # (6, 5) from the previous test
        disc = Pose()
        disc.position.x, disc.position.y, disc.position.z = 4.0, 5.0, 0.1  # scan-only, on the way back
        self.obstacles.publish(PoseArray(poses=[disc]))
        try:
            t0 = time.time()
            outcome = self.client.go_to(2.0, 5.0, math.pi)
            self.assertEqual(outcome, SUCCEEDED, self.client.last_text)
            p = self.pose()
            self.assertLess(math.hypot(p[0] - 2.0, p[1] - 5.0), XY_TOL + 0.02)
            self.assertLess(p[0], p0[0])
            plans = self.plan.since(t0)
            self.assertGreaterEqual(len(plans), 2, "the replan round the obstacle was not published")
            last = path_from_msg(plans[-1])
            # The new plan keeps the replan's clearance (0.45 m) from the disc's surface, up to the grid
            # (a point blocks the cells within 0.45 m of its cell's centre: up to 0.035 m, half a 0.05 m
            # cell's diagonal) and to where the scan sampled the disc (the side a path passes is seen at
            # grazing beams, 1-2 cm short of the true outline, and from a moving robot): 0.09 m in all.
            # Except where it starts: the path begins at the robot, which stopped wherever the obstacle
            # stop left it (0.09 m instead of 0.15 m ahead under load: a start 0.35 m from the surface
            # failed the old whole-path check in issue 16's 5-run check). So: the path never gets closer
            # to the disc than its start (up to the tolerance), and once it has the clearance it keeps it.
            t = np.linspace(0, 1, 20)[:, None]
            pts = np.concatenate([a + t * (b - a) for a, b in zip(last[:-1, :2], last[1:, :2])] + [last[-1:, :2]])
            clear = np.hypot(pts[:, 0] - 4.0, pts[:, 1] - 5.0) - 0.1
            need = 0.45 - 0.09
            msg = "clearance along the replanned path %s (start %.3f m)" % (np.round(clear[::10], 3), clear[0])
            self.assertGreaterEqual(clear.min(), min(clear[0], need) - 0.035, msg)  # half a cell diagonal
            reached = np.flatnonzero(clear >= need)
            self.assertTrue(reached.size, msg)
            self.assertGreater(clear[reached[0]:].min(), need - 1e-9, msg)
            # ... and the robot never touched it
            self.assertGreater(self._min_distance_to(t0, 4.0, 5.0) - 0.1, 0.275 + 0.05)
            self.assert_stopped(time.time())
        finally:
            self.obstacles.publish(PoseArray(poses=[]))

    def test_7b_obstacle_at_the_goal_stops_the_robot_and_aborts(self):
        disc = Pose()  # scan-only, so close to the goal that the robot cannot stand there
        disc.position.x, disc.position.y, disc.position.z = 4.6, 5.0, 0.1
        self.obstacles.publish(PoseArray(poses=[disc]))
        try:
            t0 = time.time()
            outcome = self.client.go_to(4.85, 5.0, 0.0)
            self.assertEqual(outcome, ABORTED)
            self.assertIn("blocked", self.client.last_text)
            p = self.pose()
            self.assertGreater(p[0], 2.1)  # it did move towards the goal first
            self.assertGreater(self._min_distance_to(t0, 4.6, 5.0) - 0.1, 0.275 + 0.05)  # no contact
            self.assert_stopped(time.time())
        finally:
            self.obstacles.publish(PoseArray(poses=[]))

    def test_8_client_timeout_cancels_the_goal(self):
        t0 = time.time()
        outcome = self.client.go_to(1.0, 1.0, 0.0, timeout=1.5)
        self.assertEqual(outcome, TIMEOUT)
        self.assertLess(time.time() - t0, 6.0)
        self.assertIn(self.client.last_state, (GoalStatus.PREEMPTED, GoalStatus.PREEMPTING))
        self.assert_stopped(time.time())

    def test_9_bad_maps_keep_the_last_good_map_and_are_logged_once_per_kind(self):
        # issue 16: a NaN-origin map was accepted silently and every later goal aborted "outside the map"
        errors = []
        sub = rospy.Subscriber("/rosout", Log, lambda m: errors.append(m.msg)
                               if m.name == "/nav_server" and m.level >= Log.ERROR else None, queue_size=100)
        pub = rospy.Publisher("map", OccupancyGrid, queue_size=10)
        deadline = time.time() + 10.0
        while pub.get_num_connections() < 1 and time.time() < deadline:  # nav_server's subscriber
            time.sleep(0.05)
        self.assertGreaterEqual(pub.get_num_connections(), 1, "nav_server does not subscribe to map")
        bad = {"non-finite map origin": [], "bad map resolution": [], "map data has": []}
        for kind in bad:
            for _ in range(3):
                msg = grid_to_msg(GridData(np.zeros((20, 20), dtype=np.int8), 0.5, (0.0, 0.0)))
                if kind.startswith("non-finite"):
                    msg.info.origin.position.x = float("nan")
                elif kind.startswith("bad map"):
                    msg.info.resolution = 0.0
                else:
                    msg.data = [0] * 7
                pub.publish(msg)
                time.sleep(0.3)
        deadline = time.time() + 10.0
        while time.time() < deadline and not all(any(k in e for e in errors) for k in bad):
            time.sleep(0.1)
        time.sleep(1.0)
        sub.unregister()
        for kind in bad:
            lines = [e for e in errors if kind in e]
            self.assertEqual(len(lines), 1, (kind, errors))  # 3 maps of each kind: one throttled line
            self.assertIn("keeping the last good map", lines[0])
        self.assertEqual(self.client.go_to(2.0, 1.0, 0.0), SUCCEEDED, self.client.last_text)


if __name__ == "__main__":
    rostest.rosrun(PKG, "check_nav_server", TestNavServer, sys.argv)
