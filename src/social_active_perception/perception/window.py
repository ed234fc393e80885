"""Aggregation of perception over a window of scans, in the global frame (thesis 5.3.1, footnote 3).

The policy does not act on one scan: "it should acquire people detection for some time
interval", so a person seen only once (a likely false positive) weighs less. A
:class:`PerceptionWindow` collects, for each scan of the window, the LIKELY / UNDEFINED points of
the leg classifier and the detector's people, transformed into ``map`` with the laser pose of
that scan, and :meth:`PerceptionWindow.snapshot` merges them:

* points: a voxel grid of ``point_resolution`` metres (one point per occupied cell, the cell's
  mean), so a leg seen in ten scans is one point and not two hundred beams - the thesis' points
  of Tables 5.5-5.12 are of that granularity;
* detections: greedy merge by confidence within ``merge_radius`` (the NMS radius of DR-SPAAM);
  a merged person keeps its best confidence and the number of scans it was seen in. Beyond the
  thesis (``merge="track"``, :class:`WindowConfig`): with the pipeline tracker's track id per detection,
  first one entry per track (a walker covers ~1.3 m in a 1 s window, which the radius merge cuts into two
  or three people), at its latest detection when the track was flagged moving (``moving_position="last"``;
  the mean lies behind the walker), then the same greedy merge of those entries;
* footprint (beyond the thesis, when the raw scans were added with :meth:`PerceptionWindow.add_ranges`
  and the laser stood still): each person's outline roundness in the per-beam median scan
  (:mod:`~social_active_perception.perception.footprint`), ``nan`` when unknown; and that median
  scan itself (:class:`LaserView`), so the tracked rule can tell a hidden person from a missed one.

Shared by ``policy_node`` (ROS) and the in-process episode runner, so both see the same state.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, List, Mapping, Optional

import numpy as np

from social_active_perception.perception.footprint import FootprintConfig, footprint_fit, median_ranges

STILL_TRANSLATION = 0.02  # m: the laser poses of a window this close count as one viewpoint (median scan)
STILL_ROTATION = 0.01  # rad


def laser_to_map(points_laser: np.ndarray, laser_pose) -> np.ndarray:
    """Transform (N, 2) points from the laser frame into ``map`` with the laser pose [x, y, yaw]."""
    p = np.asarray(points_laser, dtype=float).reshape(-1, 2)
    x, y, yaw = (float(v) for v in laser_pose)
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([x + c * p[:, 0] - s * p[:, 1], y + s * p[:, 0] + c * p[:, 1]], axis=1)


def map_to_laser(points_map: np.ndarray, laser_pose) -> np.ndarray:
    """Transform (N, 2) points from ``map`` into the laser frame whose pose in ``map`` is [x, y, yaw]
    (the inverse of :func:`laser_to_map`)."""
    p = np.asarray(points_map, dtype=float).reshape(-1, 2)
    x, y, yaw = (float(v) for v in laser_pose)
    c, s = np.cos(yaw), np.sin(yaw)
    dx, dy = p[:, 0] - x, p[:, 1] - y
    return np.stack([c * dx + s * dy, -s * dx + c * dy], axis=1)


def ranges_to_points(ranges: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """(K, 2) laser-frame points of the finite ranges (the classified scans hold inf elsewhere)."""
    r = np.asarray(ranges, dtype=float).reshape(-1)
    a = np.asarray(angles, dtype=float).reshape(-1)
    ok = np.isfinite(r) & (r > 0)
    return np.stack([r[ok] * np.cos(a[ok]), r[ok] * np.sin(a[ok])], axis=1)


def voxel_downsample(points: np.ndarray, resolution: float) -> np.ndarray:
    """One point (the mean) per occupied ``resolution`` cell; order of first appearance."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    if p.shape[0] == 0 or resolution <= 0:
        return p.copy()
    cells = np.floor(p / resolution).astype(np.int64)
    _, first, inverse = np.unique(cells, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.reshape(-1)
    n = first.shape[0]
    counts = np.bincount(inverse, minlength=n).astype(float)
    means = np.stack([np.bincount(inverse, weights=p[:, k], minlength=n) / counts for k in range(2)], axis=1)
    return means[np.argsort(first, kind="stable")]


def merge_detections(xy: np.ndarray, conf: np.ndarray, radius: float):
    """Greedy merge by decreasing confidence: -> (centres (M,2), best conf (M,), support counts (M,)).

    Each kept detection absorbs every not-yet-absorbed detection within ``radius``; its position
    is the confidence-weighted mean of what it absorbed.
    """
    return merge_flagged_detections(xy, conf, np.zeros(len(np.asarray(conf).reshape(-1)), dtype=bool), radius)[:3]


def merge_flagged_detections(xy: np.ndarray, conf: np.ndarray, flags: np.ndarray, radius: float,
                             counts: Optional[np.ndarray] = None, anchor: Optional[np.ndarray] = None):
    """:func:`merge_detections` that also carries a per-detection flag (e.g. the tracker's "moving"):
    -> (centres, best conf, support, any flag among the merged (M,) bool). ``counts`` (K,): the support
    each input stands for (default 1 each); ``anchor`` (K,) bool: a merged centre is the weighted mean of
    its anchored members only when it has some (a walker's position is not pulled towards others)."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    conf = np.asarray(conf, dtype=float).reshape(-1)
    flags = np.asarray(flags, dtype=bool).reshape(-1)
    if flags.shape != conf.shape:
        raise ValueError("%d flags for %d detections" % (flags.size, conf.size))
    n_in = np.ones(len(conf), dtype=np.int64) if counts is None else np.asarray(counts, dtype=np.int64).reshape(-1)
    anc = np.zeros(len(conf), dtype=bool) if anchor is None else np.asarray(anchor, dtype=bool).reshape(-1)
    if n_in.shape != conf.shape or anc.shape != conf.shape:
        raise ValueError("counts / anchor need one value per detection")
    if xy.shape[0] == 0:
        return np.zeros((0, 2)), np.zeros(0), np.zeros(0, dtype=np.int64), np.zeros(0, dtype=bool)
    order = np.argsort(-conf, kind="stable")
    xy, conf, flags, n_in, anc = xy[order], conf[order], flags[order], n_in[order], anc[order]
    taken = np.zeros(len(conf), dtype=bool)
    d = np.hypot(xy[:, None, 0] - xy[None, :, 0], xy[:, None, 1] - xy[None, :, 1])
    centres: List[np.ndarray] = []
    best: List[float] = []
    support: List[int] = []
    flagged: List[bool] = []
    for i in range(len(conf)):  # loop over detections (a few per scan), not over beams
        if taken[i]:
            continue
        members = (~taken) & (d[i] <= radius)
        taken |= members
        if (members & anc).any():
            members_xy = members & anc
        else:
            members_xy = members
        w = np.maximum(conf[members_xy], 1e-9)
        centres.append((xy[members_xy] * w[:, None]).sum(axis=0) / w.sum())
        best.append(float(conf[i]))
        support.append(int(n_in[members].sum()))
        flagged.append(bool(flags[members].any()))
    return np.asarray(centres), np.asarray(best), np.asarray(support, dtype=np.int64), np.asarray(flagged, dtype=bool)


def chain_tracks(xy: np.ndarray, track_ids: np.ndarray, scan: np.ndarray, radius: float) -> np.ndarray:
    """(K,) track ids with consecutive fragments of one person joined: a track whose last detection lies within
    ``radius`` m of the first detection of a track that began after it ended (the tracker lost a walker and
    started a new track) takes the later track's id; chains (A -> B -> C) join too. ``radius`` 0: unchanged."""
    ids = np.asarray(track_ids, dtype=np.int64).reshape(-1).copy()
    if radius <= 0:
        return ids
    tracks = [int(t) for t in np.unique(ids[ids >= 0])]
    first = {t: int(np.flatnonzero(ids == t)[np.argmin(scan[ids == t])]) for t in tracks}
    last = {t: int(np.flatnonzero(ids == t)[np.argmax(scan[ids == t])]) for t in tracks}
    alive = set(tracks)
    for a in sorted(tracks, key=lambda t: scan[first[t]]):  # a few tracks per window: a loop over tracks
        later = [b for b in alive if b != a and scan[first[b]] > scan[last[a]]
                 and float(np.hypot(*(xy[first[b]] - xy[last[a]]))) <= radius]
        if later:
            b = min(later, key=lambda t: (scan[first[t]], float(np.hypot(*(xy[first[t]] - xy[last[a]])))))
            ids[ids == a] = b
            first[b] = first[a]  # a began before b: b now starts where a did
            alive.discard(a)
    return ids


def group_by_track(xy: np.ndarray, conf: np.ndarray, flags: np.ndarray, track_ids: np.ndarray, scan: np.ndarray,
                   moving_last: bool = True, moving_spread: float = float("inf"), flag_spread: float = float("inf"),
                   chain_radius: float = 0.0):
    """One entry per pipeline track id (``track_ids`` >= 0) of a window's detections, the others as they are:
    -> (xy (M,2), best conf (M,), flag (M,), count (M,), at_last (M,) bool). A track's position is the
    confidence-weighted mean of its detections or, with ``moving_last``, for a track that moved in the window
    (flagged moving, or its detections spread over more than ``moving_spread`` m, the diagonal of their
    bounding box) its detection of the latest scan (``scan`` (K,) index; ``at_last`` True): the walker is
    there at the end of the window, the mean lies behind it. A track whose detections spread over more than
    ``flag_spread`` m is flagged moving (besides the tracker's own flag). Fragments of one track are joined
    first (:func:`chain_tracks` with ``chain_radius``)."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    conf = np.asarray(conf, dtype=float).reshape(-1)
    flags = np.asarray(flags, dtype=bool).reshape(-1)
    ids = np.asarray(track_ids, dtype=np.int64).reshape(-1)
    scan = np.asarray(scan, dtype=np.int64).reshape(-1)
    if not (ids.shape == conf.shape == flags.shape == scan.shape):
        raise ValueError("track ids / scan indices need one value per detection")
    ids = chain_tracks(xy, ids, scan, chain_radius)
    loose = ids < 0
    out_xy = [xy[loose]]
    out_conf, out_flag = [conf[loose]], [flags[loose]]
    out_n = [np.ones(int(loose.sum()), dtype=np.int64)]
    out_moving = [np.zeros(int(loose.sum()), dtype=bool)]
    for tid in np.unique(ids[~loose]):  # loop over the window's tracks (a few), not over beams
        m = np.flatnonzero(ids == tid)
        spread = float(np.hypot(*np.ptp(xy[m], axis=0)))
        moving = bool(flags[m].any()) or spread > flag_spread
        moved = moving or spread > moving_spread
        if moved and moving_last:
            last = m[scan[m] == scan[m].max()]
            pos = xy[last[np.argmax(conf[last])]]
        else:
            w = np.maximum(conf[m], 1e-9)
            pos = (xy[m] * w[:, None]).sum(axis=0) / w.sum()
        out_xy.append(pos.reshape(1, 2))
        out_conf.append(np.array([conf[m].max()]))
        out_flag.append(np.array([moving]))
        out_n.append(np.array([len(m)], dtype=np.int64))
        out_moving.append(np.array([moved and moving_last]))
    return (np.vstack(out_xy), np.concatenate(out_conf), np.concatenate(out_flag), np.concatenate(out_n),
            np.concatenate(out_moving))


WINDOW_MERGES = ("radius", "track")


@dataclass(frozen=True)
class WindowConfig:
    """How a window's detections become its people (config/policy.yaml ``window``).

    ``merge: radius`` (the thesis' DR-SPAAM NMS radius): greedy merge within ``merge_radius``, so a walker,
    who covers ~1.3 m in a 1 s window, becomes two or three people. ``merge: track``: first one entry per
    pipeline track id (:func:`group_by_track`; detections without a track id, or a pipeline without a
    tracker, as they are), then the same greedy merge of those entries; ``moving_position: last`` puts a
    track that moved in the window (flagged moving by the tracker, or its detections spread over more than
    ``moving_spread`` m) at its latest detection (``mean``: the mean of the window's detections); a track whose
    detections spread over more than ``flag_spread`` m carries the moving flag (the tracked rule's walker path)
    even when the tracker did not flag it (``inf``: the tracker's flag only); ``chain_radius`` > 0 joins the
    fragments of a track the tracker lost and started again within the window (:func:`chain_tracks`)."""

    merge: str = "radius"
    merge_radius: float = 0.5
    moving_position: str = "mean"
    moving_spread: float = float("inf")
    flag_spread: float = float("inf")
    chain_radius: float = 0.0

    def __post_init__(self) -> None:
        if self.merge not in WINDOW_MERGES:
            raise ValueError("window merge must be one of %s, got %r" % (WINDOW_MERGES, self.merge))
        if self.moving_position not in ("mean", "last"):
            raise ValueError("window moving_position must be mean or last, got %r" % (self.moving_position,))
        if not self.merge_radius > 0:
            raise ValueError("window merge_radius must be > 0")
        if not (self.moving_spread >= 0 and self.flag_spread >= 0 and self.chain_radius >= 0):
            raise ValueError("window moving_spread, flag_spread and chain_radius must be >= 0")

    @classmethod
    def from_mapping(cls, values: Optional[Mapping[str, Any]]) -> WindowConfig:
        d = dict(values or {})
        numbers = ("merge_radius", "moving_spread", "flag_spread", "chain_radius")
        unknown = sorted(set(d) - {"merge", "moving_position"} - set(numbers))
        if unknown:
            raise ValueError("unknown window parameter(s): %s" % ", ".join(unknown))
        return cls(**{k: (float(v) if k in numbers else str(v)) for k, v in d.items()})


def merge_window(xy: np.ndarray, conf: np.ndarray, flags: np.ndarray, track_ids: Optional[np.ndarray],
                 scan: np.ndarray, config: WindowConfig):
    """A window's detections (``map``) -> (centres, best conf, support, moving flag) under ``config``
    (:class:`WindowConfig`; ``track_ids`` None: no tracker, always the radius merge)."""
    if config.merge == "radius" or track_ids is None:
        return merge_flagged_detections(xy, conf, flags, config.merge_radius)
    g_xy, g_conf, g_flag, g_n, g_anchor = group_by_track(xy, conf, flags, track_ids, scan,
                                                         config.moving_position == "last", config.moving_spread,
                                                         config.flag_spread, config.chain_radius)
    return merge_flagged_detections(g_xy, g_conf, g_flag, config.merge_radius, counts=g_n, anchor=g_anchor)


@dataclass(frozen=True)
class LaserView:
    """What one window's laser could see: the per-beam median ``ranges`` (N,) (m, ``inf`` = no
    return) over the beam ``angles`` (N,) (rad, laser frame, increasing) from ``pose`` [x, y, yaw]
    (laser in ``map``). Used to tell a person hidden behind something from one the detector missed."""

    pose: np.ndarray
    angles: np.ndarray
    ranges: np.ndarray

    def occluded(self, xy, margin: float) -> np.ndarray:
        """(N,) True where the beam towards a ``map`` point returned more than ``margin`` m before
        it (something stood in front). Points outside the beams' angular span are not occluded."""
        p = map_to_laser(np.asarray(xy, dtype=float).reshape(-1, 2), self.pose)
        out = np.zeros(len(p), dtype=bool)
        a, r = np.asarray(self.angles, dtype=float), np.asarray(self.ranges, dtype=float)
        if not len(p) or len(a) < 2:
            return out
        bearing = np.arctan2(p[:, 1], p[:, 0])
        dist = np.hypot(p[:, 0], p[:, 1])
        inside = (bearing >= a[0]) & (bearing <= a[-1])
        beam = np.clip(np.searchsorted(a, bearing), 1, len(a) - 1)
        beam = np.where(np.abs(a[beam - 1] - bearing) < np.abs(a[beam] - bearing), beam - 1, beam)
        with np.errstate(invalid="ignore"):
            out[inside] = r[beam[inside]] < dist[inside] - float(margin)
        return out

    def to_json(self) -> dict:
        return {"pose": np.round(self.pose, 4).tolist(), "angle_min": float(self.angles[0]),
                "angle_increment": float((self.angles[-1] - self.angles[0]) / max(len(self.angles) - 1, 1)),
                "ranges": [None if not np.isfinite(v) else round(float(v), 3) for v in self.ranges]}

    @classmethod
    def from_json(cls, d) -> Optional[LaserView]:
        """Inverse of :meth:`to_json`; a :class:`LaserView` or ``None`` passes through."""
        if d is None or isinstance(d, LaserView):
            return d
        r = np.array([np.inf if v is None else float(v) for v in d["ranges"]], dtype=float)
        a = float(d["angle_min"]) + float(d["angle_increment"]) * np.arange(len(r))
        return cls(np.asarray(d["pose"], dtype=float).reshape(3), a, r)


@dataclass
class Snapshot:
    """Merged perception of one window, ``map`` frame."""

    likely: np.ndarray  # (L, 2)
    undefined: np.ndarray  # (U, 2)
    people: np.ndarray  # (P, 2) merged detections with confidence >= conf_thresh
    people_confidence: np.ndarray  # (P,)
    people_support: np.ndarray  # (P,) scans in which the person was detected
    all_detections: np.ndarray  # (D, 2) merged detections of any confidence
    all_confidence: np.ndarray  # (D,)
    laser_poses: np.ndarray  # (S, 3) laser pose of every scan in the window
    n_scans: int
    people_footprint: Optional[np.ndarray] = None  # (P,) outline circle-fit RMS (m), nan = unknown; None = not measured
    people_outline_radius: Optional[np.ndarray] = None  # (P,) that circle's radius (m), nan = unknown
    view: Optional[LaserView] = None  # the window's median scan (None: no raw scans, or the robot moved)
    people_moving: Optional[np.ndarray] = None  # (P,) the tracker saw the person walk in the window; None = unknown

    def footprint(self) -> np.ndarray:
        """(P,) :attr:`people_footprint`, all ``nan`` when it was not measured."""
        if self.people_footprint is None:
            return np.full(len(self.people), np.nan)
        return np.asarray(self.people_footprint, dtype=float).reshape(-1)

    def moving(self) -> np.ndarray:
        """(P,) :attr:`people_moving`, all False when unknown."""
        if self.people_moving is None:
            return np.zeros(len(self.people), dtype=bool)
        return np.asarray(self.people_moving, dtype=bool).reshape(-1)

    def outline_radius(self) -> np.ndarray:
        """(P,) :attr:`people_outline_radius`, all ``nan`` when it was not measured."""
        if self.people_outline_radius is None:
            return np.full(len(self.people), np.nan)
        return np.asarray(self.people_outline_radius, dtype=float).reshape(-1)


class PerceptionWindow:
    """Collects classified scans and detections; ``snapshot()`` merges them (see module docstring)."""

    def __init__(self, point_resolution: float = 0.15, merge_radius: float = 0.5, conf_thresh: float = 0.35,
                 min_support: int = 1, footprint: Optional[FootprintConfig] = None, merge: str = "radius",
                 moving_position: str = "mean", moving_spread: float = float("inf"),
                 flag_spread: float = float("inf"), chain_radius: float = 0.0) -> None:
        if point_resolution < 0 or merge_radius <= 0 or not 0 <= conf_thresh <= 1 or min_support < 1:
            raise ValueError("bad window parameters")
        self.point_resolution = float(point_resolution)
        self.merge_radius = float(merge_radius)
        self.merge_config = WindowConfig(merge, self.merge_radius, moving_position, moving_spread, flag_spread,
                                         chain_radius)
        self.conf_thresh = float(conf_thresh)
        self.min_support = int(min_support)
        self.footprint_config = footprint or FootprintConfig()
        self.clear()


    @classmethod
    def from_config(cls, config: WindowConfig, point_resolution: float = 0.15, conf_thresh: float = 0.35,
                    min_support: int = 1, footprint: Optional[FootprintConfig] = None) -> PerceptionWindow:
        """A window merging its detections as ``config`` says (config/policy.yaml ``window``): what the sim
        episodes and policy_node both build."""
        return cls(point_resolution, conf_thresh=conf_thresh, min_support=min_support, footprint=footprint,
                   **asdict(config))
    def clear(self) -> None:
        self._likely: List[np.ndarray] = []
        self._undefined: List[np.ndarray] = []
        self._det_xy: List[np.ndarray] = []
        self._det_conf: List[np.ndarray] = []
        self._det_moving: List[np.ndarray] = []
        self._det_track: List[np.ndarray] = []
        self._det_scan: List[np.ndarray] = []
        self._moving_known = False
        self._track_known = False
        self._poses: List[np.ndarray] = []
        self._ranges: List[np.ndarray] = []
        self._range_pose: Optional[np.ndarray] = None
        self._range_angles: Optional[np.ndarray] = None
        self._moved = False

    @property
    def n_scans(self) -> int:
        return len(self._poses)

    def add_points(self, laser_pose, likely_laser: Optional[np.ndarray] = None,
                   undefined_laser: Optional[np.ndarray] = None) -> None:
        """Add the LIKELY / UNDEFINED points (laser frame) of one scan seen from ``laser_pose`` (map)."""
        pose = np.asarray(laser_pose, dtype=float).reshape(3)
        if not np.all(np.isfinite(pose)):
            raise ValueError("laser pose must be finite, got %r" % (pose,))
        self._poses.append(pose)
        if likely_laser is not None:
            self._likely.append(laser_to_map(likely_laser, pose))
        if undefined_laser is not None:
            self._undefined.append(laser_to_map(undefined_laser, pose))

    def add_detections(self, laser_pose, xy_laser: np.ndarray, confidence: np.ndarray,
                       moving: Optional[np.ndarray] = None, track_ids: Optional[np.ndarray] = None) -> None:
        """Add the detector's people (laser frame) of one scan seen from ``laser_pose`` (map);
        ``moving`` (K,) bool: the perception pipeline's tracker saw them walk (None: unknown);
        ``track_ids`` (K,) int: that tracker's track of each (-1: none; None: no tracker, radius merge)."""
        xy = np.asarray(xy_laser, dtype=float).reshape(-1, 2)
        conf = np.asarray(confidence, dtype=float).reshape(-1)
        if xy.shape[0] != conf.shape[0]:
            raise ValueError("%d detections but %d confidences" % (xy.shape[0], conf.shape[0]))
        mv = np.zeros(len(conf), dtype=bool) if moving is None else np.asarray(moving, dtype=bool).reshape(-1)
        if mv.shape != conf.shape:
            raise ValueError("%d moving flags for %d detections" % (mv.size, conf.size))
        tid = np.full(len(conf), -1, dtype=np.int64) if track_ids is None else \
            np.asarray(track_ids, dtype=np.int64).reshape(-1)
        if tid.shape != conf.shape:
            raise ValueError("%d track ids for %d detections" % (tid.size, conf.size))
        if moving is not None:
            self._moving_known = True
        if track_ids is not None:
            self._track_known = True
        ok = np.all(np.isfinite(xy), axis=1) & np.isfinite(conf)
        self._det_xy.append(laser_to_map(xy[ok], laser_pose))
        self._det_conf.append(conf[ok])
        self._det_moving.append(mv[ok])
        self._det_track.append(tid[ok])
        self._det_scan.append(np.full(int(ok.sum()), len(self._det_scan), dtype=np.int64))

    def add_ranges(self, laser_pose, ranges: np.ndarray, angles: np.ndarray) -> None:
        """Add one raw scan (ranges (N,), beam angles (N,), laser frame) seen from ``laser_pose`` (map),
        for the footprint of :meth:`snapshot`. A window whose poses or beam layout differ gives no footprint."""
        pose = np.asarray(laser_pose, dtype=float).reshape(3)
        r = np.asarray(ranges, dtype=float).reshape(-1)
        a = np.asarray(angles, dtype=float).reshape(-1)
        if r.shape != a.shape:
            raise ValueError("%d ranges but %d angles" % (len(r), len(a)))
        if not np.all(np.isfinite(pose)):
            raise ValueError("laser pose must be finite, got %r" % (pose,))
        if self._range_pose is None:
            self._range_pose, self._range_angles = pose, a
        else:
            d_yaw = abs((pose[2] - self._range_pose[2] + np.pi) % (2 * np.pi) - np.pi)
            if (np.hypot(*(pose[:2] - self._range_pose[:2])) > STILL_TRANSLATION or d_yaw > STILL_ROTATION
                    or a.shape != self._range_angles.shape):
                self._moved = True
        self._ranges.append(r)

    def _median_scan(self):
        """(median (N,), agreement (N,)) of the window's raw scans; None without raw scans or when it moved."""
        if not self._ranges or self._moved:
            return None
        return median_ranges(np.vstack(self._ranges), self.footprint_config.agree)

    def _footprint(self, people_map: np.ndarray, median) -> Optional[np.ndarray]:
        """(P, 2) [RMS, radius] of :func:`footprint_fit`; None without raw scans."""
        if not self._ranges:
            return None
        out = np.full((len(people_map), 2), np.nan)
        if median is None or len(self._ranges) < self.footprint_config.min_scans or not len(people_map):
            return out
        laser = map_to_laser(people_map, self._range_pose)
        return footprint_fit(median[0], self._range_angles, laser, self.footprint_config, median[1])

    def detections(self):
        """Every detection added so far (``map``): (xy (K, 2), conf (K,), moving (K,), track id (K,) (-1: none),
        index of its :meth:`add_detections` call (K,))."""
        def cat(parts: List[np.ndarray], dtype) -> np.ndarray:
            return np.concatenate(parts).astype(dtype) if parts else np.zeros(0, dtype=dtype)

        xy = np.vstack(self._det_xy) if self._det_xy else np.zeros((0, 2))
        return (xy, cat(self._det_conf, float), cat(self._det_moving, bool), cat(self._det_track, np.int64),
                cat(self._det_scan, np.int64))

    def snapshot(self) -> Snapshot:
        def cat(parts: List[np.ndarray], width: int) -> np.ndarray:
            return np.vstack(parts) if parts else np.zeros((0, width))

        likely = voxel_downsample(cat(self._likely, 2), self.point_resolution)
        undefined = voxel_downsample(cat(self._undefined, 2), self.point_resolution)
        xy, conf, mv, tid, scan = self.detections()
        centres, best, support, moving = merge_window(xy, conf, mv, tid if self._track_known else None, scan,
                                                      self.merge_config)
        keep = (best >= self.conf_thresh) & (support >= self.min_support)
        median = self._median_scan()
        fit = self._footprint(centres[keep], median)
        return Snapshot(
            likely=likely,
            undefined=undefined,
            people=centres[keep],
            people_confidence=best[keep],
            people_support=support[keep],
            all_detections=centres,
            all_confidence=best,
            laser_poses=cat(self._poses, 3),
            n_scans=self.n_scans,
            people_footprint=None if fit is None else fit[:, 0],
            people_outline_radius=None if fit is None else fit[:, 1],
            view=None if median is None else LaserView(self._range_pose.copy(),
                                                        np.asarray(self._range_angles, dtype=float), median[0]),
            people_moving=moving[keep] if self._moving_known else None,
        )
