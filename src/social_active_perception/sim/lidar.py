"""Simulated TIAGo base laser (``base_laser_link``), thesis Listing 5.1 by default.

The ranges are produced by :func:`..geometry.raycast.raycast` and then turned into what a real
``sensor_msgs/LaserScan`` of the TIAGo holds: Gaussian range noise, optional random dropouts, and
``inf`` for every beam without a return between ``range_min`` and ``range_max`` (thesis 4.2, note 3).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, Dict, Optional, Sequence

import numpy as np

from social_active_perception.sim.geometry.raycast import raycast

LISTING_5_1: Dict[str, float] = {
    "angle_min": -1.80437970161,
    "angle_max": 1.80437970161,
    "angle_increment": 0.00577401509508,
    "range_min": 0.0500000007451,
    "range_max": 25.0,
}
"""The base laser scan of thesis Listing 5.1 (626 beams, frame ``base_laser_link``)."""


@dataclass
class LaserConfig:
    """Geometry and noise of the base laser; defaults = thesis Listing 5.1 + PAL's Gazebo model.

    Beam ``i`` points at ``angle_min + i * angle_increment`` in ``base_laser_link`` with
    ``angle_increment = (angle_max - angle_min) / (n_beams - 1)``. ``mount_x/y/yaw`` place
    ``base_laser_link`` in ``base_footprint`` (PAL's PMB-2: x = 0.202 m). ``noise_sigma`` (m) is the
    per-beam Gaussian noise (PAL's ``sick_tim571_laser.gazebo.xacro``: ``gaussianNoise`` 0.06);
    ``dropout_prob`` the chance a return is lost (-> inf).
    """

    n_beams: int = 626
    angle_min: float = LISTING_5_1["angle_min"]
    angle_max: float = LISTING_5_1["angle_max"]
    range_min: float = LISTING_5_1["range_min"]
    range_max: float = LISTING_5_1["range_max"]
    rate_hz: float = 10.0
    noise_sigma: float = 0.06
    dropout_prob: float = 0.0
    mount_x: float = 0.202
    mount_y: float = 0.0
    mount_yaw: float = 0.0
    frame_id: str = "base_laser_link"

    def __post_init__(self) -> None:
        if int(self.n_beams) < 2:
            raise ValueError("laser n_beams must be >= 2, got %r" % (self.n_beams,))
        self.n_beams = int(self.n_beams)
        if not self.angle_max > self.angle_min:
            raise ValueError("laser angle_max must be > angle_min, got %r, %r" % (self.angle_min, self.angle_max))
        if not 0 <= self.range_min < self.range_max:
            raise ValueError("laser needs 0 <= range_min < range_max, got %r, %r" % (self.range_min, self.range_max))
        if self.noise_sigma < 0 or not 0 <= self.dropout_prob <= 1 or self.rate_hz <= 0:
            raise ValueError("laser noise_sigma >= 0, 0 <= dropout_prob <= 1 and rate_hz > 0 required")

    @property
    def angle_increment(self) -> float:
        return (self.angle_max - self.angle_min) / (self.n_beams - 1)

    @property
    def scan_time(self) -> float:
        return 1.0 / self.rate_hz

    def angles(self) -> np.ndarray:
        """Beam angles (n_beams,) in ``base_laser_link``."""
        return self.angle_min + self.angle_increment * np.arange(self.n_beams)

    @classmethod
    def from_dict(cls, d: Optional[Dict[str, Any]]) -> LaserConfig:
        d = dict(d or {})
        names = {f.name for f in fields(cls)}
        bad = sorted(set(d) - names)
        if bad:
            raise ValueError("unknown laser parameter(s) %s (allowed: %s)" % (bad, sorted(names)))
        return cls(**d)


class Laser:
    """Turns world geometry into LaserScan ranges (float32, ``base_laser_link``)."""

    def __init__(self, config: Optional[LaserConfig] = None):
        self.config = config or LaserConfig()

    def sensor_pose(self, base_pose: Sequence[float]) -> np.ndarray:
        """Pose of ``base_laser_link`` in ``map`` from the ``base_footprint`` pose in ``map``."""
        c = self.config
        x, y, th = float(base_pose[0]), float(base_pose[1]), float(base_pose[2])
        ct, st = math.cos(th), math.sin(th)
        return np.array([x + ct * c.mount_x - st * c.mount_y, y + st * c.mount_x + ct * c.mount_y, th + c.mount_yaw])

    def true_ranges(self, sensor_pose: Sequence[float], segments: np.ndarray, circles: np.ndarray) -> np.ndarray:
        """Noise-free distances along each beam (float64, inf = nothing within ``range_max``)."""
        c = self.config
        return raycast(sensor_pose[:2], float(sensor_pose[2]) + c.angle_min, c.angle_increment, c.n_beams,
                       segments, circles, c.range_max)

    def measure(self, true_ranges: np.ndarray, rng: Optional[np.random.Generator]) -> np.ndarray:
        """Apply noise, dropouts and the ``inf`` convention: ranges outside [range_min, range_max] -> inf."""
        c = self.config
        r = np.array(true_ranges, dtype=np.float64)
        hit = np.isfinite(r) & (r >= c.range_min)
        if rng is not None and c.noise_sigma > 0:
            r = r + rng.normal(0.0, c.noise_sigma, size=r.shape)
            r = np.clip(r, c.range_min, c.range_max)  # as Gazebo: noisy returns stay in range
        if rng is not None and c.dropout_prob > 0:
            hit &= rng.random(r.shape) >= c.dropout_prob
        out = np.where(hit, r, np.inf).astype(np.float32)
        return out

    def scan(self, base_pose: Sequence[float], segments: np.ndarray, circles: np.ndarray,
             rng: Optional[np.random.Generator] = None) -> np.ndarray:
        """Ranges (n_beams,) float32 in ``base_laser_link`` for the robot at ``base_pose`` in ``map``."""
        return self.measure(self.true_ranges(self.sensor_pose(base_pose), segments, circles), rng)
