"""Baseline ``coverage``: frontier / coverage exploration that never looks at detections (ROS-free).

What a robot that only explores would find: it keeps a map of the free space it has *seen* and drives
to where the most unseen reachable space is, near. Beside ``static``, ``random`` and ``nearest``
(evaluation/episode.py) it is the baseline an active perception policy must beat to show that looking
at people (LIKELY / UNDEFINED points, detections) is what finds them, not moving about.

* **Seen space.** Targets are the free map cells on a lattice of ``cell`` m (where a person could
  stand) in the free region the robot starts in (8-connected on the map, not inflated: space outside
  the building's walls is no target). After every perception window the targets inside the laser's field of view (``half_fov``,
  ``view_range`` from the window's laser pose) that the window's median scan did not show hidden (its
  beam towards the target returned more than ``occlusion_margin`` m before it,
  :meth:`~social_active_perception.perception.window.LaserView.occluded`) are marked seen. Without the
  window's median scan only the field of view counts.
* **Goal.** Candidates are the poses of a ``step`` m lattice that are free on the map inflated by
  ``robot_radius`` with ``goal_clearance`` m to the nearest obstacle and connected to the robot. The
  utility of a candidate is ``gain * exp(-distance_weight * path)`` (Gonzalez-Banos and Latombe's
  next-best-view trade-off): ``gain`` = unseen targets within ``gain_radius`` m of it, ``path`` = its
  8-connected lattice path length from the robot (Dijkstra). The goal faces the unseen targets it
  gains. A candidate is chosen once; a target still unseen after ``max_tries`` goals that counted it
  (hidden from every pose near it, e.g. behind furniture) counts no more. When no open target is left,
  a new sweep starts (everything unseen again but what this window sees: the robot patrols); nothing
  reachable to gain even then: no goal (the robot stays).

Only the map, the robot pose and the window's laser view are read; detections, LIKELY and
UNDEFINED points are not.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Dict, Optional, Tuple

import numpy as np
from scipy import ndimage, sparse
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import cKDTree

from social_active_perception.evaluation.episode import PolicyAdapter
from social_active_perception.navigation.grid import NavigableMap, OccupancyGrid
from social_active_perception.perception.window import LaserView, Snapshot, map_to_laser


@dataclass(frozen=True)
class CoverageConfig:
    """Parameters of :class:`CoverageAdapter` (SI units; see the module docstring)."""

    cell: float = 0.25
    step: float = 0.5
    view_range: float = 6.0
    half_fov: float = 1.80437970161
    occlusion_margin: float = 0.3
    gain_radius: float = 3.0
    distance_weight: float = 0.25
    robot_radius: float = 0.35
    goal_clearance: float = 0.45
    laser_x: float = 0.202
    max_tries: int = 2

    def __post_init__(self) -> None:
        for name in ("cell", "step", "view_range", "half_fov", "gain_radius"):
            if not getattr(self, name) > 0:
                raise ValueError("%s must be > 0" % name)
        if self.max_tries < 1:
            raise ValueError("max_tries must be >= 1")
        for name in ("occlusion_margin", "distance_weight", "robot_radius", "goal_clearance"):
            if not getattr(self, name) >= 0:
                raise ValueError("%s must be >= 0" % name)


def lattice(grid: OccupancyGrid, spacing: float) -> np.ndarray:
    """(N, 2) map points on a ``spacing`` m lattice over the grid's extent (cell centres)."""
    h, w = grid.shape
    xs = grid.origin[0] + np.arange(0.5 * spacing, w * grid.resolution, spacing)
    ys = grid.origin[1] + np.arange(0.5 * spacing, h * grid.resolution, spacing)
    gx, gy = np.meshgrid(xs, ys)
    return np.stack([gx.ravel(), gy.ravel()], axis=1)


def lattice_graph(points: np.ndarray, spacing: float) -> sparse.csr_matrix:
    """Sparse symmetric graph joining lattice points 8-connected (edge = their distance)."""
    n = len(points)
    if n == 0:
        return sparse.csr_matrix((0, 0))
    tree = cKDTree(points)
    pairs = tree.query_pairs(spacing * math.sqrt(2.0) * 1.01, output_type="ndarray")
    if not len(pairs):
        return sparse.csr_matrix((n, n))
    d = np.hypot(*(points[pairs[:, 0]] - points[pairs[:, 1]]).T)
    g = sparse.coo_matrix((d, (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    return (g + g.T).tocsr()


def visible(laser_pose, xy: np.ndarray, cfg: CoverageConfig, view: Optional[LaserView] = None) -> np.ndarray:
    """(N,) True where map points ``xy`` lie in the laser's field of view from ``laser_pose`` and, with a
    window's median scan ``view``, are not hidden behind what it returned."""
    p = map_to_laser(np.asarray(xy, dtype=float).reshape(-1, 2), np.asarray(laser_pose, dtype=float))
    out = (np.abs(np.arctan2(p[:, 1], p[:, 0])) <= cfg.half_fov) & (np.hypot(p[:, 0], p[:, 1]) <= cfg.view_range)
    if view is not None and out.any():
        out[out] &= ~view.occluded(np.asarray(xy, dtype=float).reshape(-1, 2)[out], cfg.occlusion_margin)
    return out


class CoverageAdapter(PolicyAdapter):
    """Baseline: explore the unseen reachable space, nearest-and-largest first (module docstring)."""

    name = "coverage"

    def __init__(self, config: Optional[CoverageConfig] = None) -> None:
        self.config = config or CoverageConfig()
        self.targets = np.zeros((0, 2))
        self.candidates = np.zeros((0, 2))
        self.graph = sparse.csr_matrix((0, 0))
        self._target_region = np.zeros(0, dtype=np.int64)
        self._region_known = True
        self.reset()

    def reset(self) -> None:
        self.seen = np.zeros(len(self.targets), dtype=bool)
        self.tries = np.zeros(len(self.targets), dtype=np.int64)  # goals that counted the target in their gain
        self.chosen = np.zeros(len(self.candidates), dtype=bool)
        self._pending = np.zeros(0, dtype=np.int64)  # the unseen targets the last goal counted

    def set_map(self, grid: OccupancyGrid) -> None:
        c = self.config
        nav = NavigableMap(grid, c.robot_radius)
        occupied = grid.occupied_mask()
        t = lattice(grid, c.cell)
        rows, cols = grid.world_to_cell(t)
        ok = grid.in_bounds(rows, cols)
        free = np.zeros(len(t), dtype=bool)
        free[ok] = ~occupied[rows[ok], cols[ok]]
        labels = ndimage.label(~occupied, structure=np.ones((3, 3), dtype=bool))[0]
        self.targets = t[free]
        self._target_region = labels[rows[free], cols[free]]
        self._region_known = False
        cand = lattice(grid, c.step)
        cand = cand[nav.is_free(cand) & (nav.clearance(cand) >= c.goal_clearance)]
        self.candidates = cand
        self.graph = lattice_graph(cand, c.step)
        self.reset()

    def laser_pose(self, robot_pose) -> np.ndarray:
        x, y, yaw = (float(v) for v in robot_pose)
        return np.array([x + self.config.laser_x * math.cos(yaw), y + self.config.laser_x * math.sin(yaw), yaw])

    def _keep_robot_region(self, robot_pose) -> None:
        """On the first decision: keep only the targets of the free region nearest to the robot."""
        self._region_known = True
        if not len(self.targets):
            return
        _, i = cKDTree(self.targets).query(np.asarray(robot_pose, dtype=float)[:2])
        keep = self._target_region == self._target_region[int(i)]
        self.targets, self._target_region = self.targets[keep], self._target_region[keep]
        self.seen, self.tries = self.seen[keep], self.tries[keep]

    def mark_seen(self, robot_pose, view: Optional[LaserView] = None) -> int:
        """Mark the targets the window saw (the view's own laser pose when known); returns how many are new."""
        if not len(self.targets):
            return 0
        pose = view.pose if view is not None else self.laser_pose(robot_pose)
        new = visible(pose, self.targets, self.config, view) & ~self.seen
        self.seen |= new
        return int(new.sum())

    def open_targets(self) -> np.ndarray:
        """(N,) bool: targets not seen yet and not given up (``max_tries``)."""
        return ~self.seen & (self.tries < self.config.max_tries)

    def utilities(self, robot_pose) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(gain, path length, utility) per candidate; path ``inf`` for candidates the robot cannot reach,
        utility 0 for those chosen before."""
        c = self.config
        n = len(self.candidates)
        unseen = self.targets[self.open_targets()]
        if n == 0:
            return np.zeros(0), np.zeros(0), np.zeros(0)
        gain = (cKDTree(unseen).query_ball_point(self.candidates, c.gain_radius, return_length=True).astype(float)
                if len(unseen) else np.zeros(n))
        robot = np.asarray(robot_pose, dtype=float)[:2]
        start_d, start = cKDTree(self.candidates).query(robot)
        path = dijkstra(self.graph, directed=False, indices=int(start)) + float(start_d)
        util = np.where(np.isfinite(path) & ~self.chosen, gain * np.exp(-c.distance_weight * np.where(np.isfinite(path), path, 0.0)),
                        0.0)
        return gain, path, util

    def decide(self, robot_pose, snap: Snapshot):
        if not self._region_known:
            self._keep_robot_region(robot_pose)
        self.mark_seen(robot_pose, snap.view)
        missed = self._pending[~self.seen[self._pending]]
        self.tries[missed] += 1
        gain, path, util = self.utilities(robot_pose)
        if len(util) and float(util.max()) <= 0.0 and self.seen.any():  # covered: a new sweep
            self.reset()
            self.mark_seen(robot_pose, snap.view)
            gain, path, util = self.utilities(robot_pose)
        if not len(util) or float(util.max()) <= 0.0:
            self._pending = np.zeros(0, dtype=np.int64)
            return None, {"action": "COVERED"}
        best = int(np.argmax(util))
        self.chosen[best] = True
        goal = self.candidates[best]
        idx = np.flatnonzero(self.open_targets())
        self._pending = idx[np.hypot(*(self.targets[idx] - goal).T) <= self.config.gain_radius]
        aim = self.targets[self._pending].mean(axis=0) - goal
        heading = math.atan2(aim[1], aim[0]) if np.hypot(*aim) > 1e-6 else float(robot_pose[2])
        info: Dict[str, Any] = {"action": "COVERAGE", "gain": int(gain[best]), "path": round(float(path[best]), 3),
                                "seen_fraction": round(float(self.seen.mean()), 4)}
        return np.array([goal[0], goal[1], heading]), info
