"""Goal poses of the three actions (thesis 5.6.2-5.6.3), plus map-aware goals (thesis 7.2).

Poses are ``numpy`` arrays ``[x, y, yaw]`` in the global frame (``map``), yaw in radians.

Thesis behaviour:

* GO LIKELY / GO UNDEFINED (:func:`approach_goal`): drive towards the chosen group's mean and
  stop ``approach_distance`` metres from it, facing it (1.2 m in the examples of 5.6.3, footnote
  11; ``distance_robot_group`` = 3.6 m in Table 5.23). The goal lies on the robot-mean line; a
  robot already closer than the approach distance backs off to it.
* SCANNING (:func:`scanning_goal`): "a little random movement of position and rotation" of 0.5 m
  (examples, footnote 12) or 1.0 m (Table 5.23 ``distance_random_step``). Default ``circle``: a
  uniformly random direction at exactly that distance; ``box``: uniform offsets in
  ``[-r, r]`` per axis (the example of Fig 5.27 moved 0.477 m, inside both readings). The new
  yaw is uniform in ``[-pi, pi)``. Randomness only from the caller's ``numpy.random.Generator``.

Beyond the thesis (its future work, 7.2; :func:`feasible_approach_goal`,
:func:`feasible_scanning_goal`): candidates on rings around the group (the thesis goal first,
then by distance from it) or random scanning poses are kept only when they are inside the map,
free of the obstacles inflated by the robot radius (0.275 m, TIAGo base), reachable from the
robot through free space (flood fill, :class:`~social_active_perception.navigation.grid.NavigableMap`),
optionally with more room to the nearest obstacle (``clearance``: a goal just outside the
inflation cannot be reached without the obstacle stop blocking the last centimetres) and at
least the Hall personal-space radius (1.2 m) from every person. ``None`` when no
candidate qualifies: a goal inside an obstacle is never returned.
"""
from __future__ import annotations

from typing import Optional

import numpy as np
from scipy.spatial.distance import cdist

from social_active_perception.navigation.grid import NavigableMap

APPROACH_DISTANCE_EXAMPLES = 1.2
"""Metres, thesis 5.6.3 footnote 11."""
APPROACH_DISTANCE_TABLE_5_23 = 3.6
"""Metres, thesis Table 5.23 distance_robot_group."""
SCAN_DISTANCE_EXAMPLES = 0.5
"""Metres, thesis 5.6.3 footnote 12."""
SCAN_DISTANCE_TABLE_5_23 = 1.0
"""Metres, thesis Table 5.23 distance_random_step."""
PERSONAL_SPACE_RADIUS = 1.2
"""Metres, Hall personal space (thesis Fig 2.3, 5.7)."""
ROBOT_RADIUS = 0.275
"""Metres, TIAGo base footprint radius."""
SCAN_MODES = ("circle", "box")


def as_pose(robot_pose) -> np.ndarray:
    """Validate a pose ``[x, y, yaw]`` (``[x, y]`` gets yaw 0) as a float array of shape (3,)."""
    p = np.asarray(robot_pose, dtype=float).reshape(-1)
    if p.size == 2:
        p = np.array([p[0], p[1], 0.0])
    if p.size != 3 or not np.isfinite(p).all():
        raise ValueError("robot_pose must be finite [x, y, yaw], got %s" % (p,))
    return p


def wrap_angle(a):
    """Wrap angles to ``[-pi, pi)``."""
    return (np.asarray(a, dtype=float) + np.pi) % (2.0 * np.pi) - np.pi


def approach_goal(robot_pose, target_xy, distance: float) -> np.ndarray:
    """Pose ``distance`` metres from ``target_xy`` on the line towards the robot, facing the target.

    When the robot stands on the target the line is undefined: the goal is then ``distance``
    metres behind the robot along its heading, keeping the heading (still facing the target).
    """
    robot = as_pose(robot_pose)
    target = np.asarray(target_xy, dtype=float).reshape(2)
    if distance < 0:
        raise ValueError("distance must be >= 0")
    v = robot[:2] - target
    n = float(np.hypot(v[0], v[1]))
    u = v / n if n > 1e-9 else -np.array([np.cos(robot[2]), np.sin(robot[2])])
    xy = target + distance * u
    yaw = float(np.arctan2(-u[1], -u[0]))
    return np.array([xy[0], xy[1], yaw])


def scanning_goal(robot_pose, distance: float, rng: np.random.Generator, mode: str = "circle") -> np.ndarray:
    """A random nearby pose for the SCANNING action (see module docstring)."""
    return _scan_samples(as_pose(robot_pose), distance, rng, mode, 1)[0]


def _scan_samples(robot: np.ndarray, distance: float, rng: np.random.Generator, mode: str, n: int) -> np.ndarray:
    if mode not in SCAN_MODES:
        raise ValueError("unknown scan mode %r (expected one of %s)" % (mode, SCAN_MODES))
    if not isinstance(rng, np.random.Generator):
        raise TypeError("rng must be a numpy.random.Generator")
    if mode == "circle":
        phi = rng.uniform(-np.pi, np.pi, size=n)
        offsets = distance * np.stack([np.cos(phi), np.sin(phi)], axis=1)
    else:
        offsets = rng.uniform(-distance, distance, size=(n, 2))
    yaw = rng.uniform(-np.pi, np.pi, size=n)
    return np.column_stack([robot[0] + offsets[:, 0], robot[1] + offsets[:, 1], yaw])


def ring_candidates(robot_pose, target_xy, radii, n_angles: int = 36) -> np.ndarray:
    """Poses on circles of ``radii`` around ``target_xy``, facing it, shape (R * n_angles, 3).

    Ordered by distance from the thesis goal (:func:`approach_goal` with ``radii[0]``), which
    comes first.
    """
    robot = as_pose(robot_pose)
    target = np.asarray(target_xy, dtype=float).reshape(2)
    radii = np.asarray(radii, dtype=float).reshape(-1)
    if n_angles < 1 or radii.size == 0:
        raise ValueError("need n_angles >= 1 and at least one radius")
    first = approach_goal(robot, target, float(radii[0]))
    theta0 = float(np.arctan2(first[1] - target[1], first[0] - target[0]))
    theta = theta0 + 2.0 * np.pi * np.arange(n_angles) / n_angles
    r, t = np.meshgrid(radii, theta, indexing="ij")
    xy = target + np.stack([r.ravel() * np.cos(t.ravel()), r.ravel() * np.sin(t.ravel())], axis=1)
    yaw = np.arctan2(target[1] - xy[:, 1], target[0] - xy[:, 0])
    poses = np.column_stack([xy, yaw])
    order = np.argsort(np.hypot(xy[:, 0] - first[0], xy[:, 1] - first[1]), kind="stable")
    return poses[order]


def feasible_mask(candidates, robot_xy, nav: Optional[NavigableMap] = None, people=None,
                  personal_radius: float = PERSONAL_SPACE_RADIUS, clearance: float = 0.0) -> np.ndarray:
    """True for candidate poses (K, >=2) that are free, reachable and outside personal space.

    ``nav`` None skips the map tests; ``people`` (P, 2) None or empty skips the personal space;
    ``clearance`` (m) > 0 also needs that much room from the goal to the nearest map obstacle.
    """
    c = np.asarray(candidates, dtype=float)
    c = c.reshape(-1, c.shape[-1]) if c.size else np.empty((0, 3))
    ok = np.isfinite(c[:, :2]).all(axis=1)
    if nav is not None:
        ok &= nav.reachable(np.asarray(robot_xy, dtype=float)[:2], c[:, :2])
        if clearance > 0:
            ok &= nav.clearance(c[:, :2]) >= clearance
    if people is not None:
        ppl = np.asarray(people, dtype=float).reshape(-1, 2)
        if len(ppl) and len(c):
            ok &= (cdist(c[:, :2], ppl) >= personal_radius).all(axis=1)
    return ok


def feasible_approach_goal(robot_pose, target_xy, distance: float, nav: Optional[NavigableMap] = None,
                           people=None, personal_radius: float = PERSONAL_SPACE_RADIUS, n_angles: int = 36,
                           ring_step: float = 0.5, n_rings: int = 4, clearance: float = 0.0) -> Optional[np.ndarray]:
    """The feasible candidate closest to the thesis goal, on rings ``distance + k * ring_step``."""
    robot = as_pose(robot_pose)
    radii = float(distance) + float(ring_step) * np.arange(max(int(n_rings), 1))
    cand = ring_candidates(robot, target_xy, radii, n_angles)
    ok = feasible_mask(cand, robot[:2], nav, people, personal_radius, clearance)
    idx = np.flatnonzero(ok)
    return cand[idx[0]].copy() if idx.size else None


def feasible_scanning_goal(robot_pose, distance: float, rng: np.random.Generator,
                           nav: Optional[NavigableMap] = None, people=None,
                           personal_radius: float = PERSONAL_SPACE_RADIUS, mode: str = "circle",
                           n_samples: int = 32, clearance: float = 0.0) -> Optional[np.ndarray]:
    """The first of ``n_samples`` random scanning poses that is feasible (None if none is)."""
    robot = as_pose(robot_pose)
    cand = _scan_samples(robot, distance, rng, mode, max(int(n_samples), 1))
    ok = feasible_mask(cand, robot[:2], nav, people, personal_radius, clearance)
    idx = np.flatnonzero(ok)
    return cand[idx[0]].copy() if idx.size else None
