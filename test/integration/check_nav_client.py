#!/usr/bin/env python3
"""rostest: MoveBaseClient outcomes against no server and against a scripted fake action server.

The fake server (an actionlib.ActionServer in this process, on ``fake_move_base``) acts on the
goal's x: 1 succeed, 2 abort, 3 reject, 4 never finish (until cancelled). No ``move_base``
server exists in this test, so the client on that name must report NO_SERVER.
"""
from __future__ import annotations

import sys
import threading
import time
import unittest

import actionlib
import rospy
import rostest
from move_base_msgs.msg import MoveBaseAction, MoveBaseResult

from social_active_perception.ros.move_base_client import (
    ABORTED,
    NO_SERVER,
    OUTCOMES,
    PREEMPTED,
    REJECTED,
    SUCCEEDED,
    TIMEOUT,
    MoveBaseClient,
)

PKG = "social_active_perception"


class ScriptedServer:
    def __init__(self, name):
        self.cancelled = []
        self.goals = []
        self.lock = threading.Lock()
        self.server = actionlib.ActionServer(name, MoveBaseAction, self.on_goal, self.on_cancel, auto_start=False)
        self.server.start()

    def on_goal(self, gh):
        goal = gh.get_goal()
        x = round(goal.target_pose.pose.position.x)
        with self.lock:
            self.goals.append((x, goal.target_pose.header.frame_id))
        if x == 3:
            gh.set_rejected(MoveBaseResult(), "scripted reject")
            return
        gh.set_accepted()
        if x == 1:
            gh.set_succeeded(MoveBaseResult(), "scripted success")
        elif x == 2:
            gh.set_aborted(MoveBaseResult(), "scripted abort")
        # x == 4: never finishes on its own

    def on_cancel(self, gh):
        with self.lock:
            self.cancelled.append(round(gh.get_goal().target_pose.pose.position.x))
        gh.set_canceled(MoveBaseResult(), "scripted cancel")


class TestMoveBaseClient(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("check_nav_client", anonymous=True)
        cls.fake = ScriptedServer("fake_move_base")

    def test_no_server(self):
        client = MoveBaseClient("move_base", server_timeout=1.0, result_timeout=5.0)
        t0 = time.time()
        self.assertFalse(client.wait_for_server())
        self.assertLess(time.time() - t0, 4.0)
        self.assertEqual(client.go_to(1.0, 2.0, 0.0), NO_SERVER)
        self.assertIn("no", client.last_text)

    def test_outcomes_of_the_scripted_server(self):
        client = MoveBaseClient("fake_move_base", server_timeout=10.0, result_timeout=10.0)
        self.assertTrue(client.wait_for_server())
        self.assertEqual(client.go_to(1.0, 0.0, 0.0), SUCCEEDED)
        self.assertEqual(client.last_text, "scripted success")
        self.assertEqual(client.go_to(2.0, 0.0, 0.0), ABORTED)
        self.assertEqual(client.last_text, "scripted abort")
        self.assertEqual(client.go_to(3.0, 0.0, 0.0, frame="odom"), REJECTED)
        with self.fake.lock:
            self.assertEqual(self.fake.goals[-1], (3, "odom"))

    def test_never_finishing_goal_times_out_and_is_cancelled(self):
        client = MoveBaseClient("fake_move_base", server_timeout=10.0, result_timeout=1.0)
        t0 = time.time()
        self.assertEqual(client.go_to(4.0, 0.0, 0.0), TIMEOUT)
        self.assertLess(time.time() - t0, 5.0)
        deadline = time.time() + 3.0
        while time.time() < deadline and 4 not in self.fake.cancelled:
            time.sleep(0.05)
        self.assertIn(4, self.fake.cancelled)
        # The client is usable again after a timeout.
        self.assertEqual(client.go_to(1.0, 0.0, 0.0), SUCCEEDED)

    def test_cancel_from_another_thread_preempts_the_goal(self):
        client = MoveBaseClient("fake_move_base", server_timeout=10.0, result_timeout=30.0)
        self.assertFalse(client.cancel("nothing active"))  # no goal: nothing to cancel
        with self.fake.lock:
            before = self.fake.cancelled.count(4)
        timer = threading.Timer(0.5, lambda: client.cancel("paused"))
        timer.start()
        self.assertEqual(client.go_to(4.0, 0.0, 0.0), PREEMPTED)
        timer.join()
        self.assertEqual(client.last_text, "cancelled: paused")
        self.assertFalse(client.active)
        deadline = time.time() + 3.0
        while time.time() < deadline and self.fake.cancelled.count(4) == before:
            time.sleep(0.05)
        self.assertGreater(self.fake.cancelled.count(4), before)
        self.assertEqual(client.go_to(1.0, 0.0, 0.0), SUCCEEDED)  # usable again

    def test_watch_reason_preempts_and_a_watch_error_cancels(self):
        client = MoveBaseClient("fake_move_base", server_timeout=10.0, result_timeout=30.0)
        calls = []

        def watch():
            calls.append(1)
            return "sensor lost" if len(calls) >= 3 else None

        self.assertEqual(client.go_to(4.0, 0.0, 0.0, watch=watch), PREEMPTED)
        self.assertEqual(client.last_text, "cancelled: sensor lost")
        self.assertEqual(len(calls), 3)
        with self.fake.lock:
            before = self.fake.cancelled.count(4)
            seen = len(self.fake.goals)

        def broken():
            # fail once the fake server has the goal (accepted): a cancel sent before the goal arrives
            # is stored by actionlib and recalls the goal without the server's cancel callback, so the
            # count below never moved (flaked in the 5-run check under load)
            with self.fake.lock:
                if len(self.fake.goals) <= seen:
                    return None
            raise RuntimeError("watch failed")

        with self.assertRaises(RuntimeError):
            client.go_to(4.0, 0.0, 0.0, watch=broken)
        self.assertFalse(client.active)
        deadline = time.time() + 3.0
        while time.time() < deadline and self.fake.cancelled.count(4) == before:
            time.sleep(0.05)
        self.assertGreater(self.fake.cancelled.count(4), before, "the goal of a failed watch is still active")

    def test_outcome_names(self):
        self.assertEqual(set(OUTCOMES), {SUCCEEDED, ABORTED, PREEMPTED, REJECTED, TIMEOUT, NO_SERVER})


if __name__ == "__main__":
    rostest.rosrun(PKG, "check_nav_client", TestMoveBaseClient, sys.argv)
