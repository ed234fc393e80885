"""Occupancy grid in numpy, robot-radius inflation and reachability (flood fill).

Shared by the policy (goal feasibility, thesis 7.2 future work) and the navigation part (global
planner). ROS-free: ``nav_msgs/OccupancyGrid`` is converted in ``social_active_perception.ros``.

Conventions follow ``nav_msgs/OccupancyGrid`` (frame ``map``):

* ``data`` is an ``int8`` array of shape ``(height, width)``; ``data[row, col]`` is the cell whose
  lower-left corner is at ``origin + (col, row) * resolution``; values ``-1`` unknown, ``0`` free,
  ``100`` occupied (``0..100`` occupancy probability in percent).
* ``origin`` is the ``(x, y)`` of the lower-left corner of cell ``(0, 0)`` in metres; the map is
  axis aligned (origin yaw 0, what ``map_server`` and gmapping publish).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional, Tuple

import numpy as np
from scipy import ndimage

OCCUPIED_THRESHOLD = 50
"""Cells with occupancy >= this value (percent) are obstacles."""


@dataclass(frozen=True)
class OccupancyGrid:
    """A 2D occupancy grid in the ``map`` frame (see module docstring for conventions)."""

    data: np.ndarray
    resolution: float
    origin: Tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        data = np.asarray(self.data)
        if data.ndim != 2:
            raise ValueError("OccupancyGrid.data must be 2D (height, width), got shape %s" % (data.shape,))
        if not (np.isfinite(self.resolution) and self.resolution > 0):
            raise ValueError("OccupancyGrid.resolution must be > 0, got %r" % (self.resolution,))
        object.__setattr__(self, "data", data.astype(np.int8, copy=False))
        object.__setattr__(self, "origin", (float(self.origin[0]), float(self.origin[1])))

    @classmethod
    def from_flat(cls, data, width: int, height: int, resolution: float, origin_x: float = 0.0,
                  origin_y: float = 0.0) -> OccupancyGrid:
        """Build from the row-major flat list of ``nav_msgs/OccupancyGrid.data``."""
        arr = np.asarray(data, dtype=np.int8)
        if arr.size != int(width) * int(height):
            raise ValueError("flat grid has %d cells, expected %d x %d" % (arr.size, width, height))
        return cls(arr.reshape(int(height), int(width)), float(resolution), (origin_x, origin_y))

    @property
    def shape(self) -> Tuple[int, int]:
        return (int(self.data.shape[0]), int(self.data.shape[1]))

    def world_to_cell(self, xy) -> Tuple[np.ndarray, np.ndarray]:
        """``(rows, cols)`` integer indices of world points ``xy`` (N, 2); may be out of bounds."""
        p = np.asarray(xy, dtype=float).reshape(-1, 2)
        cols = np.floor((p[:, 0] - self.origin[0]) / self.resolution).astype(np.int64)
        rows = np.floor((p[:, 1] - self.origin[1]) / self.resolution).astype(np.int64)
        return rows, cols

    def cell_to_world(self, rows, cols) -> np.ndarray:
        """World ``(x, y)`` of cell centres, shape (N, 2)."""
        r = np.asarray(rows, dtype=float).reshape(-1)
        c = np.asarray(cols, dtype=float).reshape(-1)
        return np.stack([self.origin[0] + (c + 0.5) * self.resolution,
                         self.origin[1] + (r + 0.5) * self.resolution], axis=1)

    def in_bounds(self, rows, cols) -> np.ndarray:
        h, w = self.shape
        rows = np.asarray(rows)
        cols = np.asarray(cols)
        return (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)

    def occupied_mask(self, threshold: int = OCCUPIED_THRESHOLD, unknown_is_occupied: bool = True) -> np.ndarray:
        """Boolean (height, width) obstacle mask; unknown (-1) cells count as obstacles by default."""
        occ = self.data >= threshold
        if unknown_is_occupied:
            occ = occ | (self.data < 0)
        return occ


def inflate(occupied: np.ndarray, radius: float, resolution: float) -> np.ndarray:
    """Cells whose centre is within ``radius`` metres of an obstacle cell centre (and the obstacles).

    Vectorised with a Euclidean distance transform, i.e. a disc-shaped dilation.
    """
    occupied = np.asarray(occupied, dtype=bool)
    if radius <= 0 or not occupied.any():
        return occupied.copy()
    dist = ndimage.distance_transform_edt(~occupied) * resolution
    return occupied | (dist <= radius)


@dataclass
class NavigableMap:
    """An occupancy grid inflated by the robot radius, with its free-space connected components.

    Build once per map (the map is latched); the queries are then O(1) per point.
    ``robot_radius`` defaults to the TIAGo base radius (0.275 m).
    """

    grid: OccupancyGrid
    robot_radius: float = 0.275
    unknown_is_occupied: bool = True
    connectivity: int = 4
    blocked: np.ndarray = field(init=False, repr=False)
    components: np.ndarray = field(init=False, repr=False)
    _nearest_free: np.ndarray = field(init=False, repr=False)
    _clearance: np.ndarray = field(init=False, repr=False)
    _sight_blocked: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.connectivity not in (4, 8):
            raise ValueError("connectivity must be 4 or 8, got %r" % (self.connectivity,))
        occ = self.grid.occupied_mask(unknown_is_occupied=self.unknown_is_occupied)
        self.blocked = inflate(occ, self.robot_radius, self.grid.resolution)
        self._sight_blocked = self.grid.occupied_mask(unknown_is_occupied=False)  # what hides a person (sight)
        self._clearance = (ndimage.distance_transform_edt(~occ) * self.grid.resolution if occ.any()
                           else np.full(occ.shape, np.inf))
        self.components = self._label_free(self.blocked)
        if self.blocked.all():
            self._nearest_free = np.zeros((2,) + self.blocked.shape, dtype=np.int64) - 1
        else:
            # For every cell, the index of the nearest free cell (itself when free).
            _, idx = ndimage.distance_transform_edt(self.blocked, return_indices=True)
            self._nearest_free = idx

    def is_free(self, xy) -> np.ndarray:
        """True where the point is inside the map and not within the inflated obstacles."""
        rows, cols = self.grid.world_to_cell(xy)
        ok = self.grid.in_bounds(rows, cols)
        out = np.zeros(rows.shape, dtype=bool)
        out[ok] = ~self.blocked[rows[ok], cols[ok]]
        return out

    @property
    def clearance_grid(self) -> np.ndarray:
        """(H, W) metres from each cell centre to the nearest obstacle cell centre (``inf``: no obstacles)."""
        return self._clearance

    def clearance(self, xy) -> np.ndarray:
        """(N,) metres from each point's cell centre to the nearest obstacle cell centre (before
        inflation); 0 off the map, ``inf`` on a map without obstacles."""
        rows, cols = self.grid.world_to_cell(xy)
        ok = self.grid.in_bounds(rows, cols)
        out = np.zeros(rows.shape, dtype=float)
        out[ok] = self._clearance[rows[ok], cols[ok]]
        return out

    def robot_component(self, robot_xy) -> int:
        """Label of the free region the robot is in (0 when the robot is off the map / no free cell).

        When the robot's own cell is inside the inflation (it stands close to a wall, or on a
        discretisation edge), the nearest free cell is used: that is where a planner would start.
        """
        rows, cols = self.grid.world_to_cell(np.asarray(robot_xy, dtype=float).reshape(1, 2))
        if not self.grid.in_bounds(rows, cols)[0] or self._nearest_free[0, 0, 0] < 0:
            return 0
        r, c = int(rows[0]), int(cols[0])
        r2, c2 = int(self._nearest_free[0, r, c]), int(self._nearest_free[1, r, c])
        return int(self.components[r2, c2])

    def nearest_free_cell(self, xy) -> Optional[Tuple[int, int]]:
        """``(row, col)`` of the free (inflated-map) cell nearest to the point; ``None`` off the map.

        The point's own cell when it is free; ``None`` also when the map has no free cell.
        """
        rows, cols = self.grid.world_to_cell(np.asarray(xy, dtype=float).reshape(1, 2))
        if not self.grid.in_bounds(rows, cols)[0] or self._nearest_free[0, 0, 0] < 0:
            return None
        r, c = int(rows[0]), int(cols[0])
        return int(self._nearest_free[0, r, c]), int(self._nearest_free[1, r, c])

    def sight(self, from_xy, to_xy, end_margin: float = 0.3) -> np.ndarray:
        """(N,) True where the straight segment from each ``from_xy`` (N, 2) point to ``to_xy`` (2,) (map, m)
        crosses no occupied cell of the map (not inflated; unknown cells do not block), up to
        ``end_margin`` m before ``to_xy`` (what stands right at the target, e.g. the furniture a person
        is next to, does not hide it). Sampled every half cell; a point off the map sees nothing."""
        a = np.asarray(from_xy, dtype=float).reshape(-1, 2)
        b = np.asarray(to_xy, dtype=float).reshape(2)
        if not len(a):
            return np.zeros(0, dtype=bool)
        d = b[None, :] - a
        length = np.hypot(d[:, 0], d[:, 1])
        n = int(np.ceil(length.max() / (0.5 * self.grid.resolution))) + 1
        t = np.linspace(0.0, 1.0, max(n, 2))[None, :]
        keep = t * length[:, None] <= np.maximum(length[:, None] - end_margin, 0.0)
        pts = a[:, None, :] + t[..., None] * d[:, None, :]
        rows, cols = self.grid.world_to_cell(pts.reshape(-1, 2))
        inside = self.grid.in_bounds(rows, cols)
        hit = np.zeros(rows.shape, dtype=bool)
        hit[inside] = self._sight_blocked[rows[inside], cols[inside]]
        hit = hit.reshape(pts.shape[:2]) & keep
        return inside.reshape(pts.shape[:2])[:, 0] & ~hit.any(axis=1)

    def reachable(self, robot_xy, xy) -> np.ndarray:
        """True where the point is free and connected to the robot through free (inflated) space."""
        return self._in_region(self.components, self.robot_component(robot_xy), xy)

    def _label_free(self, blocked: np.ndarray) -> np.ndarray:
        """Flood fill of every free region at once: label 0 = blocked, 1..K = connected free regions."""
        structure = ndimage.generate_binary_structure(2, 1 if self.connectivity == 4 else 2)
        return ndimage.label(~blocked, structure=structure)[0]

    def _in_region(self, labels: np.ndarray, region: int, xy) -> np.ndarray:
        """(N,) True where the points lie in the map inside free region ``region`` of ``labels`` (0: none)."""
        rows, cols = self.grid.world_to_cell(xy)
        ok = self.grid.in_bounds(rows, cols)
        out = np.zeros(rows.shape, dtype=bool)
        if region == 0:
            return out
        out[ok] = labels[rows[ok], cols[ok]] == region
        return out

    def reachable_avoiding(self, robot_xy, xy, avoid_xy, radius: float) -> np.ndarray:
        """Like :meth:`reachable`, but the free space within ``radius`` m of every point of ``avoid_xy``
        (P, 2) (people's personal space) is blocked too: a point only reachable by passing
        someone that closely is False. The discs around the robot's own position are left free
        (it may stand inside one and still move away)."""
        pts = np.asarray(xy, dtype=float).reshape(-1, 2)
        avoid = np.asarray(avoid_xy, dtype=float).reshape(-1, 2)
        robot = np.asarray(robot_xy, dtype=float).reshape(2)
        start = self.nearest_free_cell(robot)
        out = np.zeros(len(pts), dtype=bool)
        if start is None or not len(pts):
            return out
        avoid = avoid[np.hypot(avoid[:, 0] - robot[0], avoid[:, 1] - robot[1]) > radius]
        blocked = self.blocked.copy()
        res = self.grid.resolution
        h, w = blocked.shape
        for p in avoid:  # each disc only touches its bounding box of cells
            r0, c0 = self.grid.world_to_cell(p - radius)
            r1, c1 = self.grid.world_to_cell(p + radius)
            rs = np.arange(max(int(r0[0]), 0), min(int(r1[0]) + 1, h))
            cs = np.arange(max(int(c0[0]), 0), min(int(c1[0]) + 1, w))
            if not len(rs) or not len(cs):
                continue
            rr, cc = np.meshgrid(rs, cs, indexing="ij")
            centre = self.grid.cell_to_world(rr, cc)
            inside = np.hypot(centre[:, 0] - p[0], centre[:, 1] - p[1]) <= radius + 0.5 * res
            blocked[rr.reshape(-1)[inside], cc.reshape(-1)[inside]] = True
        if blocked[start]:
            return out
        labels = self._label_free(blocked)
        return self._in_region(labels, int(labels[start]), pts)
