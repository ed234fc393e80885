"""The "robot env" layer of openai_ros (thesis 3.1.5; there e.g. ``TiagoEnv``): the TIAGo base.

Sensors: the base laser (``scan_raw``, Listing 5.1 geometry) and wheel odometry
(``mobile_base_controller/odom``); actuator: velocity commands (``mobile_base_controller/cmd_vel``)
clipped to TIAGo's base limits (:data:`navigation.follower.TIAGO_LIMITS`: v in [-0.2, 1.0] m/s,
|w| <= 120 deg/s; the simulator additionally limits the accelerations); collision check: the
simulator's contact flag of the footprint (radius 0.275 m) with walls, obstacles and legs.
"""
from __future__ import annotations

from typing import Tuple

import numpy as np

from social_active_perception.learning.sim_env import SimBackend, SimEnv
from social_active_perception.navigation.follower import TIAGO_LIMITS, VelocityLimits


def clip_to_limits(v: float, w: float, limits: VelocityLimits = TIAGO_LIMITS) -> Tuple[float, float]:
    """Velocity command clipped to the base limits (non-finite -> 0)."""
    v = float(v) if np.isfinite(v) else 0.0
    w = float(w) if np.isfinite(w) else 0.0
    return float(np.clip(v, limits.v_min, limits.v_max)), float(np.clip(w, -limits.w_max, limits.w_max))


class TiagoRobotEnv(SimEnv):
    """Scan, odometry, velocity commands and the collision check of the TIAGo base."""

    def __init__(self, backend: SimBackend, limits: VelocityLimits = TIAGO_LIMITS) -> None:
        super().__init__(backend)
        self.limits = limits
        self._crashed = False
        self.last_cmd = (0.0, 0.0)

    def get_scan(self) -> np.ndarray:
        """Ranges (n_beams,) in ``base_laser_link``."""
        return self.backend.scan()

    def get_odom(self):
        """(x, y, yaw) in ``odom`` and measured (v, w)."""
        return self.backend.odometry()

    def move_base(self, v: float, w: float, duration: float) -> Tuple[float, float]:
        """Send ``(v, w)`` (clipped to the limits) for ``duration`` s; returns the command sent."""
        cmd = clip_to_limits(v, w, self.limits)
        self.last_cmd = cmd
        self._crashed = self.backend.advance(duration, cmd[0], cmd[1])
        return cmd

    def has_crashed(self) -> bool:
        """Whether the last :meth:`move_base` touched or was blocked by an obstacle or a person."""
        return self._crashed

    def _init_env_variables(self) -> None:
        self._crashed = False
        self.last_cmd = (0.0, 0.0)
