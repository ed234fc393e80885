"""The RL / policy-learning state vector of thesis Table 5.4 (212 x 3), encode and decode.

Rows ``0 .. N-1`` hold the people detections, rows ``N .. 2N-1`` the UNDEFINED points, each row
``[x, y, f]`` in the global frame (``map``) with ``f = 1`` for a valid point and ``f = 0`` for a
padding point ``[PAD_VALUE, PAD_VALUE, 0]`` (thesis: "in a world of size 150 m x 270 m a padding
point can be [500, 500]"). ``N = 106`` is Eq 5.9 (:func:`max_detections`): the number of intimate
spaces (radius 0.45 m) on the laser's circular sector at ``range_max``.

When there are more than ``N`` points of one kind (UNDEFINED points often are: a wall edge is
dozens of beams), the ``N`` nearest to ``origin`` (the robot) are kept, nearest first - the
thesis does not say which ones it kept. :func:`decode_state` returns exactly what was encoded
(float32 precision), so the encoding round-trips for up to ``N`` points per kind.

Option beside the thesis: ``frame="robot"`` of :func:`to_robot_frame` expresses the points in
``base_footprint`` (the map-frame state carries no robot pose, so a Q-network cannot know where
"forward" points); the thesis state is ``frame="map"``.
"""
from __future__ import annotations

import math
from typing import Optional, Tuple

import numpy as np

PAD_VALUE = 500.0
"""Coordinate of a padding point (thesis 5.6.1)."""

INTIMATE_RADIUS = 0.45
"""Metres, Hall's intimate space (Eq 5.9)."""


def max_detections(angle_min_deg: float = -110.0, angle_max_deg: float = 110.0, range_max: float = 25.0,
                   intimate_radius: float = INTIMATE_RADIUS) -> int:
    """Eq 5.9: circular sector length at ``range_max`` / intimate-space diameter, rounded down (106)."""
    arc = (angle_max_deg - angle_min_deg) / 360.0 * 2.0 * math.pi * range_max
    return int(math.floor(arc / (2.0 * intimate_radius)))


N_POINTS = max_detections()
"""106 (Eq 5.9)."""

STATE_SHAPE = (2 * N_POINTS, 3)
"""(212, 3), Table 5.4."""


def _select(points: np.ndarray, n: int, origin: Optional[np.ndarray]) -> np.ndarray:
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    p = p[np.all(np.isfinite(p), axis=1)]
    if p.shape[0] <= n:
        return p
    if origin is None:
        return p[:n]
    d = np.hypot(p[:, 0] - origin[0], p[:, 1] - origin[1])
    return p[np.argsort(d, kind="stable")[:n]]


def encode_state(detections, undefined, origin=None, n_points: int = N_POINTS) -> np.ndarray:
    """Table 5.4 state (2 n_points, 3) float32 from (P, 2) detections and (U, 2) UNDEFINED points.

    ``origin`` [x, y] (robot position, same frame) chooses which points survive when a kind has
    more than ``n_points`` (the nearest); without it the first ``n_points`` are kept.
    """
    o = None if origin is None else np.asarray(origin, dtype=float).reshape(-1)[:2]
    state = np.zeros((2 * n_points, 3), dtype=np.float32)
    state[:, :2] = PAD_VALUE
    for k, pts in enumerate((detections, undefined)):
        sel = _select(pts, n_points, o)
        rows = slice(k * n_points, k * n_points + sel.shape[0])
        state[rows, :2] = sel
        state[rows, 2] = 1.0
    return state


def decode_state(state, n_points: Optional[int] = None) -> Tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`encode_state`: -> (detections (P, 2), undefined (U, 2)), valid rows only."""
    s = np.asarray(state, dtype=float)
    if s.ndim != 2 or s.shape[1] != 3 or s.shape[0] % 2:
        raise ValueError("state must be (2N, 3), got %s" % (s.shape,))
    n = s.shape[0] // 2 if n_points is None else int(n_points)
    det, und = s[:n], s[n:2 * n]
    return det[det[:, 2] > 0.5, :2].copy(), und[und[:, 2] > 0.5, :2].copy()


def to_robot_frame(points, robot_pose) -> np.ndarray:
    """(N, 2) ``map`` points -> ``base_footprint`` with the robot pose [x, y, yaw] (map)."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    x, y, yaw = (float(v) for v in np.asarray(robot_pose, dtype=float).reshape(3))
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = p[:, 0] - x, p[:, 1] - y
    return np.stack([c * dx + s * dy, -s * dx + c * dy], axis=1)


def state_from_snapshot(people, undefined, robot_pose, frame: str = "map", n_points: int = N_POINTS) -> np.ndarray:
    """State of people / UNDEFINED points (map) seen from ``robot_pose``, in ``frame`` (map | robot)."""
    pose = np.asarray(robot_pose, dtype=float).reshape(3)
    if frame == "map":
        return encode_state(people, undefined, pose[:2], n_points)
    if frame == "robot":
        return encode_state(to_robot_frame(people, pose), to_robot_frame(undefined, pose), (0.0, 0.0), n_points)
    raise ValueError("frame must be map or robot, got %r" % (frame,))
