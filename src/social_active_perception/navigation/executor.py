"""One navigation goal end to end: global plan, path following, replanning round what the scan shows.

Shared by the simulator's episodes (:func:`social_active_perception.evaluation.episode.navigate`)
and ``nav_server_node``, so learning, the experiments and the ROS simulation drive alike.

PAL's ``move_base`` on the TIAGo marks laser obstacles in its costmaps and replans round them; the
map-only planner here does not see people or a gap the obstacle stop will not pass. So when the
follower has been BLOCKED for ``PlannerConfig.replan_after`` s, :class:`GoalExecution` plans again
with the current scan points the map does not explain (``base_footprint`` -> ``map`` with the
robot pose; :meth:`~social_active_perception.navigation.planner.GlobalPlanner.off_map`) as
temporary obstacles (:meth:`~social_active_perception.navigation.planner.GlobalPlanner.plan_around`)
and follows the new path; at most ``max_replans`` times per goal. Every step the scan points near the
robot that the map does not explain are also the follower's ``people`` (slowing near people,
:func:`~social_active_perception.navigation.follower.people_speed_cap`). Blocked by mapped obstacles
only, or a replan that finds no path, leaves the follower waiting as before (it aborts after
``blocked_timeout``).
"""
from __future__ import annotations

import math
from typing import Optional

import numpy as np

from social_active_perception.navigation.follower import (
    BLOCKED,
    TIAGO_LIMITS,
    FollowerCommand,
    FollowerConfig,
    PathFollower,
    VelocityLimits,
)
from social_active_perception.navigation.planner import GlobalPlanner, PlanResult


def base_to_map(points, pose) -> np.ndarray:
    """(N, 2) points in ``base_footprint`` -> ``map`` with the robot pose ``[x, y, yaw]``."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return np.column_stack([pose[0] + c * p[:, 0] - s * p[:, 1], pose[1] + s * p[:, 0] + c * p[:, 1]])


class GoalExecution:
    """Drive to one goal ``[x, y, yaw]`` (``map``): :meth:`start` plans, :meth:`step` per control period.

    After each :meth:`step`, ``new_path`` is the path of a replan made in that step (else ``None``),
    for the caller to publish; ``replans`` counts the replans tried, ``replanned`` the ones that
    found a path; ``plan`` is the path being followed.
    """

    def __init__(self, planner: GlobalPlanner, goal, follower_config: Optional[FollowerConfig] = None,
                 limits: VelocityLimits = TIAGO_LIMITS) -> None:
        self.planner = planner
        self.goal = np.asarray(goal, dtype=float).reshape(3)
        self.follower_config = follower_config if follower_config is not None else FollowerConfig()
        self.limits = limits
        self.follower: Optional[PathFollower] = None
        self.plan: Optional[PlanResult] = None
        self.new_path: Optional[np.ndarray] = None
        self.replans = 0
        self.replanned = 0

    def start(self, pose) -> PlanResult:
        """Plan from the robot pose; on success the follower is ready for :meth:`step`."""
        pose = np.asarray(pose, dtype=float).reshape(3)
        self.plan = self.planner.plan(pose[:2], self.goal[:2])
        if self.plan.ok:
            self.follower = PathFollower(self.plan.path, self.goal, self.follower_config, self.limits)
        return self.plan

    def _people(self, pose, obstacles) -> Optional[np.ndarray]:
        """The scan points (``base_footprint``) close enough to cap the speed near people
        (:func:`~social_active_perception.navigation.follower.people_speed_cap` cannot bind beyond
        the clearance at which it allows ``max_vel_x``) that the map does not explain."""
        fc = self.follower_config
        if obstacles is None or fc.people_speed <= 0:
            return None
        pts = np.asarray(obstacles, dtype=float).reshape(-1, 2)
        pts = pts[np.isfinite(pts).all(axis=1)]
        decel = self.limits.a_max * fc.decel_fraction
        reach = fc.footprint_radius + max(fc.max_vel_x - fc.people_creep_speed, 0.0) * fc.people_speed / decel
        pts = pts[np.hypot(pts[:, 0], pts[:, 1]) <= reach]
        if not len(pts):
            return pts
        return pts[self.planner.off_map_mask(base_to_map(pts, pose))]

    def step(self, pose, t: float, last_cmd=(0.0, 0.0), obstacles=None) -> FollowerCommand:
        """One control step (as :meth:`PathFollower.step`; ``obstacles`` in ``base_footprint``)."""
        if self.follower is None:
            raise RuntimeError("GoalExecution.step before a successful start()")
        self.new_path = None
        cmd = self.follower.step(pose, t, last_cmd, obstacles, self._people(pose, obstacles))
        cfg = self.planner.config
        if (cmd.status == BLOCKED and obstacles is not None and cfg.replan_after > 0
                and self.replans < cfg.max_replans and self.follower.blocked_for(t) >= cfg.replan_after):
            pose = np.asarray(pose, dtype=float).reshape(3)
            pts = np.asarray(obstacles, dtype=float).reshape(-1, 2)
            pts = pts[np.isfinite(pts).all(axis=1)]
            pts = pts[np.hypot(pts[:, 0], pts[:, 1]) <= cfg.scan_obstacle_range]
            unmapped = self.planner.off_map(base_to_map(pts, pose))
            if not len(unmapped):  # blocked by the map alone: a replan would give the same path
                return cmd
            self.replans += 1
            plan = self.planner.plan_around(pose[:2], self.goal[:2], unmapped)
            if plan.ok:
                self.replanned += 1
                self.plan = plan
                self.follower.replace_path(plan.path)
                self.new_path = plan.path
        return cmd
