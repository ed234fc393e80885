"""Path follower: pure pursuit to a ``map``-frame path, final in-place rotation, obstacle stop, limits.

Poses are ``[x, y, yaw]`` of ``base_footprint`` in ``map`` (m, rad); commands ``(v, w)`` are the
``base_footprint`` linear (m/s) and angular (rad/s) velocity, what ``mobile_base_controller/cmd_vel``
takes. Times are seconds of whatever clock the caller uses (sim time in simulation).

* :class:`VelocityLimits` / :data:`TIAGO_LIMITS`: TIAGo's base limits (v in [-0.2, 1.0] m/s,
  |w| <= 120 deg/s, 1.0 m/s^2, 120 deg/s^2). :class:`VelocityLimiter` clamps and rate-limits every
  command; ``nav_server_node`` applies it to everything it publishes, so the limits hold whatever
  the follower asks. A stop (zero twist at the end of a goal, on cancel or shutdown) is sent as it is.
* :class:`PathFollower`: FOLLOW (pure pursuit with a speed-adaptive look-ahead, rotate in place
  when the look-ahead point is more than ``rotate_angle`` off the heading, braking profiles that
  respect the deceleration limits) -> ROTATE (in place to the goal yaw, once within
  ``xy_tolerance * approach_fraction`` of the goal) -> SUCCEEDED when within the xy and yaw
  tolerances and slow enough to stop within one control period without exceeding the limits.
* Obstacle stop (:func:`obstacle_distance_along_arc`, :func:`obstacle_distance_ahead`): scan
  points in ``base_footprint``; the robot is a disc of ``footprint_radius + side_margin`` and the
  free distance is how far it can drive on the arc it is about to take (straight: ahead) before
  the disc touches a point. The forward speed is capped so that it can brake ``stop_distance``
  before that; with less than ``stop_distance`` free it does not advance: BLOCKED, turning in
  place towards the look-ahead point if it is off the heading; blocked for longer than
  ``blocked_timeout`` -> ABORTED_BLOCKED. In-place rotations are never limited (the footprint is
  a circle).
* Slowing near people (:func:`people_speed_cap`): scan points the map does not explain (people,
  unmapped objects; the caller separates them, :class:`~social_active_perception.navigation.executor.GoalExecution`
  does it with the map) cap the forward speed wherever they are, not only in the swept corridor: a
  person ``c`` m from the footprint may step towards it at ``people_speed``, and the robot keeps a
  speed it can brake to ``people_creep_speed`` before that person could cover ``c``, i.e.
  ``v <= people_creep_speed + a_brake c / people_speed``. The obstacle stop alone plans for things
  that stand still and starts braking only when one is in the corridor, too late for a walker who
  steps in beside the robot (issue 17's robot->person contacts).
* Stuck (moved less than ``stuck_distance`` and turned less than ``stuck_angle`` for
  ``stuck_timeout`` while not blocked) -> ABORTED_STUCK; total time over ``timeout`` (> 0) ->
  ABORTED_TIMEOUT.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np
from scipy import ndimage

from social_active_perception.config_checks import check_mapping, integer

FOLLOW = "FOLLOW"
ROTATE = "ROTATE"

ACTIVE = "ACTIVE"
BLOCKED = "BLOCKED"
SUCCEEDED = "SUCCEEDED"
ABORTED_BLOCKED = "ABORTED_BLOCKED"
ABORTED_STUCK = "ABORTED_STUCK"
ABORTED_TIMEOUT = "ABORTED_TIMEOUT"
TERMINAL = (SUCCEEDED, ABORTED_BLOCKED, ABORTED_STUCK, ABORTED_TIMEOUT)


def wrap_angle(a: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


MAX_MEDIAN_WINDOW = 101
"""Largest ``scan_median_window`` (beams): the obstacle stop's median costs beams x window per scan."""
CONTROLLER_RULES = {"scan_median_window": integer(ge=1, le=MAX_MEDIAN_WINDOW)}
"""Types of the ``~controller/*`` keys beyond :class:`FollowerConfig`'s own range checks."""


@dataclass(frozen=True)
class VelocityLimits:
    """Base velocity / acceleration limits (defaults: TIAGo ``mobile_base_controller``)."""

    v_min: float = -0.2
    v_max: float = 1.0
    w_max: float = math.radians(120.0)
    a_max: float = 1.0
    alpha_max: float = math.radians(120.0)

    def __post_init__(self) -> None:
        if not (self.v_min <= 0.0 < self.v_max):
            raise ValueError("need v_min <= 0 < v_max, got [%r, %r]" % (self.v_min, self.v_max))
        for name in ("w_max", "a_max", "alpha_max"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError("%s must be finite and > 0, got %r" % (name, v))

    @classmethod
    def from_dict(cls, d) -> VelocityLimits:
        d = dict(d or {})
        unknown = set(d) - set(cls.__dataclass_fields__)
        if unknown:
            raise KeyError("unknown limits parameters: %s" % sorted(unknown))
        check_mapping(d, cls, "limits")
        return cls(**{k: float(v) for k, v in d.items()})


TIAGO_LIMITS = VelocityLimits()
"""Named preset: TIAGo base (v in [-0.2, 1.0] m/s, |w| <= 120 deg/s, 1.0 m/s^2, 120 deg/s^2)."""


class VelocityLimiter:
    """Clamps ``(v, w)`` to the limits and rate-limits them against the previous output.

    ``limit(v, w, dt)`` returns the command to send; non-finite inputs count as 0. ``reset()``
    after a stop (the robot stands, the next ramp starts from 0).
    """

    def __init__(self, limits: VelocityLimits = TIAGO_LIMITS) -> None:
        self.limits = limits
        self.v = 0.0
        self.w = 0.0

    def reset(self, v: float = 0.0, w: float = 0.0) -> None:
        lim = self.limits
        self.v = float(np.clip(v, lim.v_min, lim.v_max))
        self.w = float(np.clip(w, -lim.w_max, lim.w_max))

    @property
    def last(self) -> Tuple[float, float]:
        return self.v, self.w

    def limit(self, v: float, w: float, dt: float) -> Tuple[float, float]:
        lim = self.limits
        v = float(v) if math.isfinite(v) else 0.0
        w = float(w) if math.isfinite(w) else 0.0
        dt = float(dt) if math.isfinite(dt) and dt > 0 else 0.0
        v = min(max(v, lim.v_min), lim.v_max)
        w = min(max(w, -lim.w_max), lim.w_max)
        dv, dw = lim.a_max * dt, lim.alpha_max * dt
        v = min(max(v, self.v - dv), self.v + dv)
        w = min(max(w, self.w - dw), self.w + dw)
        self.v, self.w = v, w
        return v, w


@dataclass(frozen=True)
class FollowerConfig:
    """Path follower parameters (``~controller/*`` of ``nav_server_node``; SI units).

    Cruise speeds ``max_vel_x`` / ``max_vel_theta`` stay below the hard limits; ``lookahead`` =
    clip(``lookahead_time`` * v, ``lookahead_min``, ``lookahead_max``); ``k_v`` (1/s) linear slow-down
    near the goal; ``k_w`` (1/s) heading gain of in-place rotations; ``decel_fraction`` of the
    deceleration limits planned for (the rest is headroom for the discrete control period).
    """

    max_vel_x: float = 0.5
    max_vel_theta: float = math.radians(90.0)
    lookahead_min: float = 0.3
    lookahead_max: float = 1.0
    lookahead_time: float = 1.5
    rotate_angle: float = math.radians(50.0)
    k_v: float = 1.5
    k_w: float = 2.0
    decel_fraction: float = 0.6
    xy_tolerance: float = 0.1
    yaw_tolerance: float = 0.1
    approach_fraction: float = 0.5
    footprint_radius: float = 0.275
    stop_distance: float = 0.15
    obstacle_min_points: float = 2.0  # scan points needed to count as an obstacle (filters noisy single returns)
    side_margin: float = 0.02
    blocked_timeout: float = 5.0
    scan_median_window: float = 5.0  # beams (odd; 1 = off) of the median filter on the ranges of the obstacle stop
    stuck_timeout: float = 10.0
    stuck_distance: float = 0.05
    stuck_angle: float = 0.1
    timeout: float = 0.0
    people_speed: float = 1.0  # m/s a person beside the robot may step towards it (0 = no slowing near people)
    people_creep_speed: float = 0.1  # m/s the robot may keep right beside a person

    def __post_init__(self) -> None:
        for name, v in self.__dict__.items():
            if not (math.isfinite(v) and v >= 0):
                raise ValueError("controller %s must be finite and >= 0, got %r" % (name, v))
        if self.max_vel_x <= 0 or self.max_vel_theta <= 0:
            raise ValueError("max_vel_x and max_vel_theta must be > 0")
        if self.lookahead_min <= 0 or self.lookahead_max < self.lookahead_min:
            raise ValueError("need 0 < lookahead_min <= lookahead_max")
        if not (0 < self.approach_fraction <= 1) or not (0 < self.decel_fraction <= 1):
            raise ValueError("approach_fraction and decel_fraction must be in (0, 1]")
        if self.xy_tolerance <= 0 or self.yaw_tolerance <= 0:
            raise ValueError("goal tolerances must be > 0")
        w = self.scan_median_window
        if w < 1 or w != int(w) or int(w) % 2 == 0 or w > MAX_MEDIAN_WINDOW:
            raise ValueError("controller scan_median_window must be an odd integer in [1, %d], got %r"
                             % (MAX_MEDIAN_WINDOW, w))

    @classmethod
    def from_dict(cls, d) -> FollowerConfig:
        d = dict(d or {})
        unknown = set(d) - set(cls.__dataclass_fields__)
        if unknown:
            raise KeyError("unknown controller parameters: %s" % sorted(unknown))
        check_mapping(d, cls, "controller", CONTROLLER_RULES)
        return cls(**{k: float(v) for k, v in d.items()})


def median_ranges(ranges, window: int) -> np.ndarray:
    """Running median of a scan's ranges over ``window`` neighbouring beams (odd; 1 = a copy).

    What the obstacle stop looks at: range noise makes a wall the path passes at a safe distance
    return single points well inside it, and the nearest of many noisy returns is always such a
    point; the median keeps real obstacles (several beams wide) and drops the outliers. Non-finite
    ranges (no return) count as infinitely far; the ends of the scan repeat the edge beams.
    """
    r = np.asarray(ranges, dtype=np.float64).reshape(-1)
    w = int(window)
    if w <= 1 or len(r) < 2:
        return r.copy()
    return ndimage.median_filter(np.where(np.isnan(r), np.inf, r), size=w, mode="nearest")


def people_speed_cap(points, radius: float, people_speed: float, creep_speed: float, decel: float,
                     min_points: int = 1) -> float:
    """Forward speed cap (m/s) near people: ``creep_speed + decel * c / people_speed``.

    ``points`` (N, 2) in ``base_footprint``: returns of people / unmapped things (in any direction);
    ``c`` = the ``min_points``-th smallest clearance ``|p| - radius`` to the footprint disc (0 when
    overlapping). A person ``c`` m away who steps towards the robot at ``people_speed`` needs
    ``c / people_speed`` s; braking at ``decel`` (m/s^2) the robot is down to ``creep_speed`` by then.
    ``inf`` without such points or with ``people_speed`` 0 (off)."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    if people_speed <= 0 or not len(p):
        return math.inf
    p = p[np.isfinite(p).all(axis=1)]
    c = _kth_smallest(np.hypot(p[:, 0], p[:, 1]) - radius, min_points)
    if not math.isfinite(c):
        return math.inf
    return float(creep_speed + decel * max(c, 0.0) / people_speed)


def _kth_smallest(v: np.ndarray, k: int) -> float:
    """The ``k``-th smallest value (1-based), ``inf`` when there are fewer than ``k``."""
    k = max(1, int(k))
    if v.size < k:
        return math.inf
    return float(np.partition(v, k - 1)[k - 1])


def _contact_distance(along: np.ndarray, lateral: np.ndarray, radius: float) -> np.ndarray:
    """Travel (m) of a disc of ``radius`` along its course until it touches points at arc length
    ``along`` and offset ``lateral`` (|lateral| <= radius) from the course: exact for a straight
    course, first order for an arc. Negative when the disc already overlaps the point."""
    return along - np.sqrt(np.maximum(radius * radius - lateral * lateral, 0.0))


def obstacle_distance_ahead(points, radius: float, min_points: int = 1) -> float:
    """Free distance (m) the robot can drive straight ahead before its disc touches a point.

    ``points`` (N, 2) in ``base_footprint`` (x forward); the robot is a disc of ``radius`` (the
    footprint radius plus a side margin) that sweeps the corridor ``|y| <= radius``. A point at
    ``(x, y)`` is touched after ``x - sqrt(radius^2 - y^2)``: straight ahead after ``x - radius``,
    near the corridor's edge almost only when the robot's centre passes it (a box-shaped stopping
    zone would stop beside every obstacle the path passes closely). Points behind the centre
    (x < 0) and non-finite points are ignored; ``inf`` when nothing is in the corridor. May be
    negative (the disc already overlaps a point). ``min_points`` > 1 takes the ``min_points``-th
    nearest point, so a single noisy return does not stop the robot (a real obstacle returns several).
    """
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    if not len(p):
        return math.inf
    x, y = p[:, 0], p[:, 1]
    m = np.isfinite(x) & np.isfinite(y) & (x >= 0.0) & (np.abs(y) <= radius)
    if not m.any():
        return math.inf
    return _kth_smallest(_contact_distance(x[m], y[m], radius), min_points)


def obstacle_distance_along_arc(points, curvature: float, radius: float, min_points: int = 1) -> float:
    """Free arc length (m) the robot can drive forward on a circle of ``curvature`` (1/m, > 0 =
    turning left) before its disc of ``radius`` touches a point.

    ``points`` (N, 2) in ``base_footprint``. A point is swept when its distance to the arc is within
    ``radius`` and its projection lies ahead along the arc (up to half a turn); it is touched
    :func:`_contact_distance` before that projection. ``curvature`` 0 is
    :func:`obstacle_distance_ahead` (the straight corridor).
    """
    k = float(curvature)
    if abs(k) < 1e-3:
        return obstacle_distance_ahead(points, radius, min_points)
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    if not len(p):
        return math.inf
    r = 1.0 / k  # centre of the turn at (0, r)
    x, y = p[:, 0], p[:, 1]
    m = np.isfinite(x) & np.isfinite(y)
    x, y = x[m], y[m]
    lateral = np.abs(np.hypot(x, y - r) - abs(r))
    # angle travelled along the circle from the robot to the point's projection, in [0, 2 pi)
    ang = np.mod(np.arctan2(x, (r - y) * math.copysign(1.0, r)), 2.0 * math.pi)
    sel = (lateral <= radius) & (ang <= math.pi)
    if not sel.any():
        return math.inf
    return _kth_smallest(_contact_distance(ang[sel] * abs(r), lateral[sel], radius), min_points)


@dataclass(frozen=True)
class FollowerCommand:
    """One control step: target ``(v, w)`` before the limiter, ``status`` (ACTIVE, BLOCKED or a
    terminal one), ``phase`` (FOLLOW / ROTATE) and diagnostics."""

    v: float
    w: float
    status: str
    phase: str
    distance_to_goal: float
    yaw_error: float
    obstacle_distance: float = math.inf

    @property
    def done(self) -> bool:
        return self.status in TERMINAL


class PathFollower:
    """Follows one path to one goal pose; make a new one per goal.

    ``path`` (K, 2) map-frame polyline from (near) the robot to the goal; ``goal`` ``[x, y, yaw]``.
    Call :meth:`step` every control period with the current pose and the command sent last
    (the limiter's output), optionally the scan points in ``base_footprint``.
    """

    def __init__(self, path, goal, config: Optional[FollowerConfig] = None,
                 limits: VelocityLimits = TIAGO_LIMITS) -> None:
        self.config = config if config is not None else FollowerConfig()
        self.limits = limits
        g = np.asarray(goal, dtype=float).reshape(-1)
        if g.size != 3 or not np.isfinite(g).all():
            raise ValueError("goal must be finite [x, y, yaw], got %s" % (g,))
        p = np.asarray(path, dtype=float).reshape(-1, 2)
        if not np.isfinite(p).all():
            raise ValueError("path has non-finite points")
        self.goal = g
        self._set_path(p)
        self.phase = FOLLOW
        self._t0: Optional[float] = None
        self._t_last: Optional[float] = None
        self._blocked_since: Optional[float] = None
        self._stuck_ref: Optional[Tuple[float, np.ndarray]] = None

    def _set_path(self, p: np.ndarray) -> None:
        g = self.goal
        if not len(p) or np.hypot(*(p[-1] - g[:2])) > 1e-9:
            p = np.vstack([p, g[None, :2]])
        if len(p) == 1:
            p = np.vstack([p, p])
        self.path = p
        seg = np.diff(p, axis=0)
        self._seg_len = np.hypot(seg[:, 0], seg[:, 1])
        self._cum = np.concatenate([[0.0], np.cumsum(self._seg_len)])  # arc length at each vertex
        self._s = 0.0  # progress (arc length of the robot's projection), never decreases

    def replace_path(self, path) -> None:
        """Follow a new path (a replan) to the same goal: progress, phase and the blocked / stuck
        timers start again, the total ``timeout`` keeps counting from the first step."""
        p = np.asarray(path, dtype=float).reshape(-1, 2)
        if not np.isfinite(p).all():
            raise ValueError("path has non-finite points")
        self._set_path(p)
        self.phase = FOLLOW
        self._blocked_since = None
        self._stuck_ref = None

    def blocked_for(self, t: float) -> float:
        """Seconds the robot has been BLOCKED without interruption at time ``t`` (0 when not blocked)."""
        return 0.0 if self._blocked_since is None else max(0.0, float(t) - self._blocked_since)

    # ------------------------------------------------------------------ geometry
    @property
    def length(self) -> float:
        return float(self._cum[-1])

    def _project(self, xy: np.ndarray, window: float) -> float:
        """Arc length of the point of the path nearest to ``xy`` within ``[s, s + window]``."""
        a = self.path[:-1]
        d = np.diff(self.path, axis=0)
        L2 = np.maximum(self._seg_len ** 2, 1e-18)
        t = np.clip(((xy - a) * d).sum(axis=1) / L2, 0.0, 1.0)
        s = self._cum[:-1] + t * self._seg_len
        ok = (self._cum[1:] >= self._s) & (self._cum[:-1] <= self._s + window)
        s = np.maximum(s, self._s)  # no going back along the path
        q = self._point_at(s)
        dist = np.hypot(q[:, 0] - xy[0], q[:, 1] - xy[1])
        dist[~ok] = np.inf
        return float(s[int(np.argmin(dist))])

    def _point_at(self, s) -> np.ndarray:
        s = np.clip(np.asarray(s, dtype=float).reshape(-1), 0.0, self.length)
        i = np.clip(np.searchsorted(self._cum, s, side="right") - 1, 0, len(self._seg_len) - 1)
        t = np.where(self._seg_len[i] > 0, (s - self._cum[i]) / np.maximum(self._seg_len[i], 1e-18), 0.0)
        return self.path[i] + t[:, None] * (self.path[i + 1] - self.path[i])

    # ------------------------------------------------------------------ control
    def _rotation(self, err: float) -> float:
        """In-place rotation rate towards a heading error, with a braking profile."""
        lim, cfg = self.limits, self.config
        mag = min(cfg.max_vel_theta, lim.w_max, cfg.k_w * abs(err),
                  math.sqrt(2.0 * lim.alpha_max * cfg.decel_fraction * abs(err)))
        return math.copysign(mag, err)

    def step(self, pose, t: float, last_cmd: Tuple[float, float] = (0.0, 0.0),
             obstacles=None, people=None) -> FollowerCommand:
        """One control step. ``pose`` [x, y, yaw] (map), ``t`` s, ``last_cmd`` the (v, w) sent last,
        ``obstacles`` (N, 2) points in ``base_footprint`` or ``None`` (no obstacle stop); ``people``
        (M, 2) those of them the map does not explain (slowing near people) or ``None``."""
        cfg, lim = self.config, self.limits
        pose = np.asarray(pose, dtype=float).reshape(3)
        t = float(t)
        if self._t0 is None:
            self._t0 = t
        if self._stuck_ref is None:
            self._stuck_ref = (t, pose.copy())
        dt = 0.0 if self._t_last is None else max(0.0, t - self._t_last)
        self._t_last = t
        xy = pose[:2]
        dist_goal = float(np.hypot(*(self.goal[:2] - xy)))
        yaw_err = wrap_angle(self.goal[2] - pose[2])
        v_last, w_last = float(last_cmd[0]), float(last_cmd[1])

        if cfg.timeout > 0 and t - self._t0 > cfg.timeout:
            return FollowerCommand(0.0, 0.0, ABORTED_TIMEOUT, self.phase, dist_goal, yaw_err)

        # Phase changes (not latched: drifting out of the xy tolerance resumes following).
        if self.phase == FOLLOW and dist_goal <= cfg.xy_tolerance * cfg.approach_fraction:
            self.phase = ROTATE
        elif self.phase == ROTATE and dist_goal > cfg.xy_tolerance:
            self.phase = FOLLOW
            self._s = self._project(xy, math.inf) if self.length > 0 else 0.0

        free = math.inf
        if self.phase == ROTATE:
            v, w = 0.0, self._rotation(yaw_err)
            settled = abs(v_last) <= lim.a_max * max(dt, 1e-3) + 1e-9 and \
                abs(w_last) <= lim.alpha_max * max(dt, 1e-3) + 1e-9
            if abs(yaw_err) <= cfg.yaw_tolerance and settled:
                return FollowerCommand(0.0, 0.0, SUCCEEDED, ROTATE, dist_goal, yaw_err)
            status = ACTIVE
        else:
            look = float(np.clip(cfg.lookahead_time * max(v_last, 0.0), cfg.lookahead_min, cfg.lookahead_max))
            self._s = self._project(xy, look + 1.0)
            remaining = self.length - self._s
            target = self._point_at(self._s + look)[0] if remaining > look else self.goal[:2]
            dx, dy = target - xy
            c, s = math.cos(pose[2]), math.sin(pose[2])
            lx, ly = c * dx + s * dy, -s * dx + c * dy  # target in base_footprint
            ld = math.hypot(lx, ly)
            alpha = math.atan2(ly, lx) if ld > 1e-9 else 0.0
            # Distance still to travel: along the path, but never less than straight to the goal.
            to_go = max(remaining + math.hypot(*(self._point_at(self._s)[0] - xy)), dist_goal)
            if abs(alpha) > cfg.rotate_angle:
                v, w = 0.0, self._rotation(alpha)
            else:
                v = min(cfg.max_vel_x, lim.v_max, cfg.k_v * to_go,
                        math.sqrt(2.0 * lim.a_max * cfg.decel_fraction * to_go))
                curv = 2.0 * math.sin(alpha) / max(ld, 1e-6)
                if obstacles is not None:
                    free = obstacle_distance_along_arc(obstacles, curv, cfg.footprint_radius + cfg.side_margin,
                                                       int(cfg.obstacle_min_points))
                    room = free - cfg.stop_distance
                    v = min(v, math.sqrt(2.0 * lim.a_max * cfg.decel_fraction * room) if room > 0 else 0.0)
                if people is not None:
                    v = min(v, people_speed_cap(people, cfg.footprint_radius, cfg.people_speed,
                                                cfg.people_creep_speed, lim.a_max * cfg.decel_fraction,
                                                int(cfg.obstacle_min_points)))
                w_cap = min(cfg.max_vel_theta, lim.w_max)
                if abs(curv) * v > w_cap:
                    v = w_cap / abs(curv)
                w = v * curv
                if free - cfg.stop_distance <= 0.0:
                    # Blocked on this arc: turn in place towards the look-ahead point (always safe
                    # for a circular footprint); facing it, the swept corridor is the straight box.
                    v, w = 0.0, (self._rotation(alpha) if abs(alpha) > 0.05 else 0.0)
            status = ACTIVE
            if free - cfg.stop_distance <= 0.0:
                status = BLOCKED
                if dist_goal <= cfg.xy_tolerance:
                    # Already within the goal tolerance: the final rotation is safe, no need to
                    # creep closer (a last tight arc towards the exact position sweeps a wide area).
                    self.phase = ROTATE
                    v, w, status = 0.0, self._rotation(yaw_err), ACTIVE

        # Blocked / stuck bookkeeping.
        if status == BLOCKED:
            if self._blocked_since is None:
                self._blocked_since = t
            if t - self._blocked_since > cfg.blocked_timeout:
                return FollowerCommand(0.0, 0.0, ABORTED_BLOCKED, self.phase, dist_goal, yaw_err, free)
            self._stuck_ref = (t, pose.copy())  # waiting for an obstacle is not being stuck
        else:
            self._blocked_since = None
            t_ref, p_ref = self._stuck_ref
            if (np.hypot(*(xy - p_ref[:2])) > cfg.stuck_distance
                    or abs(wrap_angle(pose[2] - p_ref[2])) > cfg.stuck_angle):
                self._stuck_ref = (t, pose.copy())
            elif cfg.stuck_timeout > 0 and t - t_ref > cfg.stuck_timeout:
                return FollowerCommand(0.0, 0.0, ABORTED_STUCK, self.phase, dist_goal, yaw_err, free)
        return FollowerCommand(float(v), float(w), status, self.phase, dist_goal, yaw_err, free)
