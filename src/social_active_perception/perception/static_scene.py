"""Static-scene suppression of person detections for a scanner that knows its pose (ROS-free).

Most false positives of the detector on the real evaluation bag are small static objects (chair
and table legs, wall ends) that the robot sees for many seconds while it drives past, whereas the
annotated people walk. This is the cue leg_tracker (Leigh et al., ICRA 2015) takes from a local
occupancy grid. :class:`StaticScene` keeps, per cell of a grid in a fixed frame (``odom``), the time
since the cell has been occupied without interruption; a cell crossed by a laser ray (seen free)
starts again. A detection whose nearby scan points lie in cells occupied for at least ``min_age``
seconds is scaled down: ``conf * (1 - static_share)``.

Limitation, by design: a person who stands still for ``min_age`` seconds becomes "static" too.
The thesis' lab scenes have standing people, so the filter is an *option* (off by default in the
nodes and the policy) for moving robots among walking people; docs/RESULTS.md measures both.

Frames: points and poses in the fixed frame (metres, radians); times in seconds.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Tuple

import numpy as np

from social_active_perception.perception.dr_spaam.cutouts import valid_mask
from social_active_perception.perception.window import laser_to_map, ranges_to_points


@dataclass
class StaticSceneConfig:
    resolution: float = 0.1
    """Grid cell size (m)."""
    size: float = 40.0
    """Side of the square grid (m), re-centred on the scanner when it gets near the border."""
    min_age: float = 2.0
    """A cell occupied this long (s) without being seen free is static scene."""
    free_margin: float = 0.3
    """Rays clear cells only up to this distance (m) before their end point (noise, thin objects)."""
    max_free_range: float = 8.0
    """Rays clear cells up to this range (m) (cost: cells per beam = range / resolution)."""
    support_radius: float = 0.35
    """Scan points within this distance (m) of a detection decide its static share."""


class StaticScene:
    """Occupancy age grid in a fixed frame; call :meth:`update` once per scan, in time order."""

    def __init__(self, config: Any = None):
        self.cfg = config if isinstance(config, StaticSceneConfig) else StaticSceneConfig(**(config or {}))
        if self.cfg.resolution <= 0 or self.cfg.size <= 4 * self.cfg.resolution:
            raise ValueError("static scene grid: resolution > 0 and size > 4 cells required")
        self.n = int(round(self.cfg.size / self.cfg.resolution))
        self.reset()

    def reset(self) -> None:
        self.origin = None  # fixed-frame xy (m) of cell (0, 0)'s corner
        self.since = np.full((self.n, self.n), np.nan)  # time the cell became occupied (NaN: not occupied)
        self.last_t = -np.inf

    # ------------------------------------------------------------------ grid bookkeeping
    def _recentre(self, xy: np.ndarray) -> None:
        half = 0.5 * self.cfg.size
        new_origin = np.floor((xy - half) / self.cfg.resolution) * self.cfg.resolution
        if self.origin is not None:
            shift = np.round((new_origin - self.origin) / self.cfg.resolution).astype(int)
            moved = np.full_like(self.since, np.nan)
            sx, sy = int(shift[0]), int(shift[1])
            src_x = slice(max(0, sx), min(self.n, self.n + sx))
            dst_x = slice(max(0, -sx), min(self.n, self.n - sx))
            src_y = slice(max(0, sy), min(self.n, self.n + sy))
            dst_y = slice(max(0, -sy), min(self.n, self.n - sy))
            if src_x.start < src_x.stop and src_y.start < src_y.stop:
                moved[dst_x, dst_y] = self.since[src_x, src_y]
            self.since = moved
        self.origin = new_origin

    def _cells(self, xy: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        """(flat cell index, inside mask) of points (K, 2)."""
        ij = np.floor((xy - self.origin) / self.cfg.resolution).astype(np.int64)
        inside = np.all((ij >= 0) & (ij < self.n), axis=1)
        flat = np.where(inside, ij[:, 0] * self.n + ij[:, 1], 0)
        return flat, inside

    # ------------------------------------------------------------------ public
    def update(self, points_xy: Any, sensor_xy: Any, stamp: float) -> np.ndarray:
        """Add one scan: valid end points (K, 2) and the scanner position (2,), fixed frame.

        Returns the occupancy age (s) of each point's cell after the update (0 for new cells).
        """
        pts = np.asarray(points_xy, dtype=np.float64).reshape(-1, 2)
        pts = pts[np.all(np.isfinite(pts), axis=1)] if pts.size else pts
        sensor = np.asarray(sensor_xy, dtype=np.float64).reshape(2)
        t = float(stamp)
        if t < self.last_t:
            self.reset()  # time went backwards (bag loop, sim reset): start again
        self.last_t = t
        # keep the scanner in the grid's central half (rays reach max_free_range < size / 4)
        if self.origin is None or np.any(np.abs(sensor - (self.origin + 0.5 * self.cfg.size)) > 0.25 * self.cfg.size):
            self._recentre(sensor)
        flat_since = self.since.reshape(-1)
        hit, inside = self._cells(pts)
        hit = hit[inside]
        # free space: cells along each ray, up to free_margin before the end point
        if pts.shape[0]:
            d = pts - sensor
            rng = np.hypot(d[:, 0], d[:, 1])
            reach = np.minimum(rng - self.cfg.free_margin, self.cfg.max_free_range)
            steps = np.arange(0.0, self.cfg.max_free_range, self.cfg.resolution)
            frac = steps[None, :] / np.maximum(rng[:, None], 1e-9)
            ok = steps[None, :] < reach[:, None]
            ray = sensor + frac[..., None] * d[:, None, :]
            free, fin = self._cells(ray[ok])
            free = np.setdiff1d(free[fin], hit)
            flat_since[free] = np.nan
        new = np.isnan(flat_since[hit])
        flat_since[hit[new]] = t
        ages = np.zeros(pts.shape[0])
        if pts.shape[0]:
            cells, inside = self._cells(pts)
            a = t - flat_since[cells]
            ages = np.where(inside & np.isfinite(a), a, 0.0)
        return ages

    def static_share(self, det_xy: Any, points_xy: Any, ages: Any) -> np.ndarray:
        """Share (0..1) of the scan points within ``support_radius`` of each detection that are static."""
        det = np.asarray(det_xy, dtype=np.float64).reshape(-1, 2)
        pts = np.asarray(points_xy, dtype=np.float64).reshape(-1, 2)
        age = np.asarray(ages, dtype=np.float64).reshape(-1)
        if det.shape[0] == 0 or pts.shape[0] == 0:
            return np.zeros(det.shape[0])
        d = np.hypot(det[:, None, 0] - pts[None, :, 0], det[:, None, 1] - pts[None, :, 1])
        near = d < self.cfg.support_radius
        static = near & (age[None, :] >= self.cfg.min_age)
        return np.where(near.any(axis=1), static.sum(axis=1) / np.maximum(1, near.sum(axis=1)), 0.0)

    def rescore_scan(self, ranges: Any, angles: Any, range_min: float, range_max: float,
                     det_xy: Any, conf: Any, laser_pose: Any, stamp: float) -> np.ndarray:
        """Add one scan (its frame at ``laser_pose`` ``[x, y, yaw]`` in the fixed frame, time ``stamp`` s)
        and return the confidences of its detections ``det_xy`` (K, 2, *scan frame*) after :meth:`rescore`."""
        pose = np.asarray(laser_pose, dtype=np.float64).reshape(3)
        pts = scan_points_fixed(ranges, angles, range_min, range_max, pose)
        ages = self.update(pts, pose[:2], stamp)
        det = np.asarray(det_xy, dtype=np.float64).reshape(-1, 2)
        return self.rescore(laser_to_map(det, pose), conf, pts, ages)

    def rescore(self, det_xy: Any, conf: Any, points_xy: Any, ages: Any) -> np.ndarray:
        """``conf * (1 - static_share)``."""
        c = np.asarray(conf, dtype=np.float64).reshape(-1)
        return c * (1.0 - self.static_share(det_xy, points_xy, ages))


def scan_points_fixed(ranges: Any, angles: Any, range_min: float, range_max: float, laser_pose: Any) -> np.ndarray:
    """(K, 2) fixed-frame points of the scan's valid returns.

    Valid: finite, > 0, inside ``[range_min, range_max)`` (``range_max`` itself means "no return"
    on many drivers). ``laser_pose`` ``[x, y, yaw]`` of the scan frame in the fixed frame.
    """
    r = np.asarray(ranges, dtype=np.float64).reshape(-1)
    a = np.asarray(angles, dtype=np.float64).reshape(-1)
    n = min(len(r), len(a))
    r, a = r[:n], a[:n]
    with np.errstate(invalid="ignore"):
        r = np.where(valid_mask(r, range_min, range_max) & (r < range_max), r, np.inf)
    return laser_to_map(ranges_to_points(r, a), laser_pose)
