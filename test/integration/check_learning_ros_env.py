#!/usr/bin/env python3
"""rostest: the learning task env on the ROS back-end (RosBackend) drives stage_sim_node in lock-step:
reset with a seed, forward moves advance the robot in map by the clipped speed, the state has the
Table 5.4 shape and the ground truth of the world (3 people) is seen."""
from __future__ import annotations

import sys
import unittest

import numpy as np
import rospy
import rostest

from social_active_perception.learning.task_env import Move, SocialActivePerceptionEnv
from social_active_perception.ros.learning_backend import RosBackend

PKG = "social_active_perception"


class TestLearningRosEnv(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("check_learning_ros_env")
        cls.backend = RosBackend("/stage_sim", timeout=20.0)
        cls.env = SocialActivePerceptionEnv({"world": "lab_group_vs_single", "start": "world",
                                             "max_episode_steps": 6, "stop_when_all_found": False},
                                            backend=cls.backend)

    def test_1_reset_and_forward_steps(self):
        obs, info = self.env.reset(seed=3)
        self.assertEqual(obs.shape, (212, 3))
        self.assertTrue(self.env.observation_space.contains(obs))
        x0 = self.backend.robot_pose()[0]
        t0 = self.backend.time()
        for _ in range(6):
            obs, r, terminated, truncated, info = self.env.step(int(Move.FORWARD))
            self.assertFalse(terminated, info)  # 6 x 0.1 s forward from the start: no crash in this world
        self.assertGreater(self.backend.time(), t0 + 0.45)  # 6 lock-step moves of 0.1 s
        self.assertGreater(self.backend.robot_pose()[0], x0 + 0.05)  # moved forward (accel-limited)
        self.assertTrue(truncated)
        self.assertEqual(info["done_reason"], "max_steps")
        self.assertEqual(info["n_true_people"], 3)

    def test_2_reset_is_seeded(self):
        o1, _ = self.env.reset(seed=5)
        o2, _ = self.env.reset(seed=5)
        np.testing.assert_allclose(o1[:, 2], o2[:, 2])


if __name__ == "__main__":
    rostest.rosrun(PKG, "learning_ros_env", TestLearningRosEnv, sys.argv)
