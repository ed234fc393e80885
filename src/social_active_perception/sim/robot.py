"""Differential drive base of the TIAGo (PMB-2), odometry with optional drift, localisation error.

Frames: the true pose is ``base_footprint`` in ``map``; odometry is ``base_footprint`` in ``odom``
(``odom`` starts at the robot's start pose, as on the real robot at boot); ``map -> odom`` is exact
(so ``map -> odom -> base_footprint`` equals the true pose) or carries a localisation error.
Velocities ``(v, w)`` are in ``base_footprint`` (m/s, rad/s).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np


def wrap_angle(a: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def compose(a: Sequence[float], b: Sequence[float]) -> np.ndarray:
    """SE(2) composition ``a (+) b`` of poses ``[x, y, yaw]``."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return np.array([a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], wrap_angle(a[2] + b[2])])


def inverse(a: Sequence[float]) -> np.ndarray:
    """SE(2) inverse of a pose ``[x, y, yaw]``."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return np.array([-c * a[0] - s * a[1], s * a[0] - c * a[1], wrap_angle(-a[2])])


def integrate_unicycle(pose: Sequence[float], v: float, w: float, dt: float) -> np.ndarray:
    """Exact pose after driving ``(v, w)`` for ``dt`` seconds from ``pose`` (arc of a circle)."""
    x, y, th = float(pose[0]), float(pose[1]), float(pose[2])
    if abs(w) < 1e-9:
        return np.array([x + v * dt * math.cos(th), y + v * dt * math.sin(th), wrap_angle(th)])
    th2 = th + w * dt
    r = v / w
    return np.array([x + r * (math.sin(th2) - math.sin(th)), y - r * (math.cos(th2) - math.cos(th)),
                     wrap_angle(th2)])


@dataclass
class DiffDriveLimits:
    """Velocity/acceleration limits of the base. Defaults: TIAGo's ``mobile_base_controller``."""

    v_min: float = -0.2
    v_max: float = 1.0
    w_max: float = math.radians(120.0)
    a_max: float = 1.0
    alpha_max: float = math.radians(120.0)
    footprint_radius: float = 0.275
    cmd_timeout: float = 0.25


TIAGO = DiffDriveLimits()
"""Named preset: TIAGo base limits (v in [-0.2, 1.0] m/s, |w| <= 120 deg/s, 1.0 m/s^2, 120 deg/s^2)."""


@dataclass
class OdometryNoise:
    """Odometry drift: systematic scale errors and white noise on the measured velocities.

    ``v_scale`` / ``w_scale``: relative errors (0.01 = odometry reads 1 % too much); ``sigma_v`` (m/s),
    ``sigma_w`` (rad/s): per-step Gaussian noise. All zero = exact odometry.
    """

    v_scale: float = 0.0
    w_scale: float = 0.0
    sigma_v: float = 0.0
    sigma_w: float = 0.0

    @property
    def exact(self) -> bool:
        return self.v_scale == 0 and self.w_scale == 0 and self.sigma_v == 0 and self.sigma_w == 0


@dataclass
class LocalizationError:
    """``map -> odom`` error as a first-order Gauss-Markov process of the estimated pose.

    ``sigma_xy`` (m) and ``sigma_yaw`` (rad) are the stationary standard deviations, ``correlation_time``
    (s) how slowly the error wanders. All sigmas zero = exact ``map -> odom``.
    """

    sigma_xy: float = 0.0
    sigma_yaw: float = 0.0
    correlation_time: float = 5.0

    @property
    def exact(self) -> bool:
        return self.sigma_xy == 0 and self.sigma_yaw == 0


class DiffDrive:
    """Differential drive with velocity and acceleration limits and a command timeout.

    ``set_cmd(v, w, t)`` stores a command received at sim time ``t``; ``propose(dt, t)`` returns the
    pose and velocities after ``dt`` (commands older than ``cmd_timeout`` count as zero; the actual
    velocities approach the clipped command at most ``a_max`` / ``alpha_max``); ``commit`` applies it,
    ``stop`` zeroes the velocities (collision).
    """

    def __init__(self, pose: Sequence[float], limits: DiffDriveLimits = TIAGO):
        self.limits = limits
        self.pose = np.asarray(pose, dtype=float).reshape(3).copy()
        self.v = 0.0
        self.w = 0.0
        self.cmd_v = 0.0
        self.cmd_w = 0.0
        self.cmd_time = -math.inf

    def set_cmd(self, v: float, w: float, t: float) -> None:
        """Command ``(v, w)`` in ``base_footprint`` received at sim time ``t``; clipped to the limits."""
        lim = self.limits
        v = float(v) if math.isfinite(v) else 0.0
        w = float(w) if math.isfinite(w) else 0.0
        self.cmd_v = min(max(v, lim.v_min), lim.v_max)
        self.cmd_w = min(max(w, -lim.w_max), lim.w_max)
        self.cmd_time = float(t)

    def active_cmd(self, t: float):
        """The command in force at sim time ``t`` (zero after the timeout)."""
        if t - self.cmd_time > self.limits.cmd_timeout + 1e-9:
            return 0.0, 0.0
        return self.cmd_v, self.cmd_w

    def propose(self, dt: float, t: float):
        """(pose, v, w) after ``dt`` from sim time ``t``, without changing the state."""
        lim = self.limits
        cv, cw = self.active_cmd(t)
        dv = min(max(cv - self.v, -lim.a_max * dt), lim.a_max * dt)
        dw = min(max(cw - self.w, -lim.alpha_max * dt), lim.alpha_max * dt)
        v = self.v + dv
        w = self.w + dw
        # trapezoid on the velocity ramp: average velocity over the step
        pose = integrate_unicycle(self.pose, 0.5 * (self.v + v), 0.5 * (self.w + w), dt)
        return pose, v, w

    def commit(self, pose: np.ndarray, v: float, w: float) -> None:
        self.pose = np.asarray(pose, dtype=float).copy()
        self.v = float(v)
        self.w = float(w)

    def stop(self) -> None:
        self.v = 0.0
        self.w = 0.0


class Odometry:
    """Wheel odometry: integrates the measured velocities (true ones + :class:`OdometryNoise`) in ``odom``."""

    def __init__(self, noise: Optional[OdometryNoise] = None):
        self.noise = noise or OdometryNoise()
        self.pose = np.zeros(3)
        self.v = 0.0
        self.w = 0.0

    def reset(self) -> None:
        self.pose = np.zeros(3)
        self.v = 0.0
        self.w = 0.0

    def update(self, v_avg: float, w_avg: float, v_end: float, w_end: float, dt: float,
               rng: Optional[np.random.Generator]) -> None:
        """Integrate one step driven at average ``(v_avg, w_avg)``; report ``(v_end, w_end)`` as twist."""
        n = self.noise
        ev = ew = 0.0
        if rng is not None and (n.sigma_v > 0 or n.sigma_w > 0):
            ev, ew = rng.normal(0.0, 1.0, size=2) * (n.sigma_v, n.sigma_w)
        mv = v_avg * (1.0 + n.v_scale) + ev
        mw = w_avg * (1.0 + n.w_scale) + ew
        self.pose = integrate_unicycle(self.pose, mv, mw, dt)
        self.v = v_end * (1.0 + n.v_scale) + ev
        self.w = w_end * (1.0 + n.w_scale) + ew


class Localization:
    """Estimated pose in ``map`` = true pose (+) a Gauss-Markov error (:class:`LocalizationError`)."""

    def __init__(self, error: Optional[LocalizationError] = None):
        self.error = error or LocalizationError()
        self.e = np.zeros(3)

    def reset(self, rng: Optional[np.random.Generator]) -> None:
        self.e = np.zeros(3)
        if rng is not None and not self.error.exact:
            s = np.array([self.error.sigma_xy, self.error.sigma_xy, self.error.sigma_yaw])
            self.e = rng.normal(0.0, 1.0, size=3) * s

    def update(self, dt: float, rng: Optional[np.random.Generator]) -> None:
        if self.error.exact or rng is None:
            return
        tau = max(self.error.correlation_time, 1e-6)
        s = np.array([self.error.sigma_xy, self.error.sigma_xy, self.error.sigma_yaw])
        a = math.exp(-dt / tau)
        self.e = a * self.e + math.sqrt(max(1.0 - a * a, 0.0)) * s * rng.normal(0.0, 1.0, size=3)

    def map_to_odom(self, true_pose: Sequence[float], odom_pose: Sequence[float]) -> np.ndarray:
        """``map -> odom`` such that ``map_to_odom (+) odom_pose`` = estimated pose in ``map``."""
        est = compose(true_pose, self.e) if not self.error.exact else np.asarray(true_pose, dtype=float)
        return compose(est, inverse(odom_pose))
