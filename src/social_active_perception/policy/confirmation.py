"""When is a detected person *confirmed*? The thesis rule and a tracked, multi-view rule (ROS-free).

Thesis rule (``rule: any``): Algorithm 13 keeps the detector's people with confidence >= 35 %
and Eq 6.2 counts a person as found when "detected at least one time during the test" - one
detection above the threshold in one perception window is enough.

Tracked rule (``rule: tracked``, beyond the thesis): the point of active perception is that the
robot moves until an uncertain detection becomes certain (thesis 6.2 (5): "while getting closer
the robot has to get more confident about the pole as a true negative"; 7.1: "free to navigate
... to increase confidence about people, hence true positive, and to decrease confidence about
false positive objects"). The people of every perception window (``map`` frame) are associated
one to one (Hungarian, gate ``gate + max_speed * dt``) with tracks (position: the mean of the
track's detections, or the last one with ``position: last``); a track is *confirmed* from
the first snapshot at which all of these hold:

* detected in at least ``min_snapshots`` windows (repeated detection);
* the robot positions of those detections span at least ``min_baseline`` metres (seen from
  different viewpoints - the robot moved);
* the median confidence of those detections >= ``min_median_confidence`` (it stayed confident
  from the new viewpoints instead of fading);
* detected in at least ``min_hit_ratio`` of the windows in which its position was inside the
  laser's field of view (+-``half_fov`` about the laser's heading, closer than ``view_range``)
  and, when the window's median scan is known (:class:`~social_active_perception.perception.window.LaserView`,
  beyond the thesis), not hidden: a window whose beam towards the track returned more than
  ``occlusion_margin`` m before it saw whatever stands in front, not the person (``0``: occlusion
  not modelled, the session-5 rule, a lower bound for people behind others);
* (``fov_margin`` > 0) the detection that completes these conditions lies at least ``fov_margin``
  rad inside the edge of the field of view: there the detector sees a cut outline (a desk's side
  cut by the edge looks like a leg);
* footprint veto (beyond the thesis; see below to switch it off): of the views of the track with a measured outline
  (:mod:`~social_active_perception.perception.footprint`: the circle-fit RMS of the window's
  median scan; ``inf`` on a wall or a desk side), at least ``min_footprint_share`` look like two
  legs: RMS in [``min_footprint_rms``, ``max_footprint_rms``] over a fitted circle of at least
  ``min_pair_radius`` (two legs side by side span ~0.3 m, their circle's radius is 0.10 m and
  more; an object as rough but smaller is not a pair of legs; 0 = not checked), or one leg: a
  round outline (RMS below the band) whose fitted circle has a leg's radius, [``min_leg_radius``, ``max_leg_radius``] (the
  other leg is hidden behind it: seen side-on, or half hidden by another person; ``max_leg_radius``
  0 switches this off). A cone, bin or pole stays one clean circle of another size (below the
  band; cones and bins larger, poles smaller than a leg), a box corner is above it. Views without a measurement (far, partly
  hidden, cut by the edge of the field of view, a walking person) do not count,
  but a track needs at least ``min_footprint_views`` measured views - unless its detections
  spread over more than ``moving_spread`` metres: a walking person's motion is its evidence.
  ``min_footprint_share: 0`` with ``min_footprint_views: 0`` switches it off (session-3 rule), as
  ``fov_margin: 0`` does the margin.

Walkers (beyond the thesis, ``min_moving_windows`` > 0): with a pipeline tracker (``+track`` pipelines,
perception/tracker.py) every person of a window carries the tracker's ``moving`` flag (consistent motion
at walking speed over several scans of the window, :meth:`~social_active_perception.perception.window.Snapshot.moving`).
A walker is strong evidence of a person, but the conditions above are made for people standing still: a
walker is never at the same place in two windows (so the track breaks), the robot need not move to see
it from other places, and its outline is measured only in still windows. So a track detected *moving*
in at least ``min_moving_windows`` windows is confirmed once its median confidence reaches
``min_median_confidence`` (and the confirming detection is central, ``fov_margin``), without the
viewpoint baseline, the hit ratio and the footprint veto. A moving detection joins a track that was
moving when last seen within ``gate + moving_speed * dt`` (it walked on since). ``min_moving_windows: 0``
switches this off (the rule before walkers; without a tracker every flag is False and nothing changes).

Once confirmed, a track stays confirmed. Tracks are never deleted (a run is short).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any, Dict, List, Mapping, Optional

import numpy as np
from scipy.optimize import linear_sum_assignment

from social_active_perception.io_utils import load_yaml, package_path
from social_active_perception.perception.footprint import footprints_from_json
from social_active_perception.perception.window import LaserView, WindowConfig
from social_active_perception.policy.memory import as_points

RULES = ("any", "tracked")
POSITIONS = ("mean", "last")  # a track's position: mean of its detections (static people) or the last one


@dataclass(frozen=True)
class ConfirmationConfig:
    """Parameters of the confirmation rule (config/policy.yaml ``confirmation``); SI units."""

    rule: str = "any"
    gate: float = 0.35
    max_speed: float = 0.0
    min_snapshots: int = 2
    min_baseline: float = 0.5
    min_median_confidence: float = 0.7
    min_hit_ratio: float = 0.5
    half_fov: float = 1.80437970161
    view_range: float = 8.0
    occlusion_margin: float = 0.3
    laser_x: float = 0.202
    position: str = "mean"
    fov_margin: float = 0.25
    min_footprint_share: float = 0.34
    min_footprint_views: int = 0
    moving_spread: float = 0.5
    min_footprint_rms: float = 0.03
    max_footprint_rms: float = 0.045
    min_leg_radius: float = 0.04
    max_leg_radius: float = 0.06
    min_pair_radius: float = 0.09
    min_moving_windows: int = 2
    moving_speed: float = 1.5

    def __post_init__(self) -> None:
        if self.rule not in RULES:
            raise ValueError("confirmation rule must be one of %s, got %r" % (RULES, self.rule))
        if self.position not in POSITIONS:
            raise ValueError("position must be one of %s, got %r" % (POSITIONS, self.position))
        if self.min_snapshots < 1:
            raise ValueError("min_snapshots must be >= 1")
        if self.min_footprint_views < 0:
            raise ValueError("min_footprint_views must be >= 0")
        if self.min_moving_windows < 0:
            raise ValueError("min_moving_windows must be >= 0")
        for name in ("gate", "max_speed", "min_baseline", "half_fov", "view_range", "min_footprint_rms",
                     "max_footprint_rms", "moving_spread", "fov_margin", "min_leg_radius", "max_leg_radius",
                     "occlusion_margin", "min_pair_radius", "moving_speed"):
            if not getattr(self, name) >= 0:
                raise ValueError("%s must be >= 0" % name)
        if self.max_leg_radius > 0 and not self.min_leg_radius < self.max_leg_radius:
            raise ValueError("min_leg_radius must be < max_leg_radius (or max_leg_radius 0: off)")
        for name in ("min_median_confidence", "min_hit_ratio", "min_footprint_share"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError("%s must be in [0, 1]" % name)

    def to_dict(self) -> Dict[str, Any]:
        return asdict(self)


THESIS = ConfirmationConfig(rule="any")
"""Eq 6.2 / Algorithm 13: one detection with confidence >= the detector threshold."""


def confirmation_from_mapping(values: Optional[Mapping[str, Any]], overrides: Optional[Mapping[str, Any]] = None
                              ) -> ConfirmationConfig:
    """A config from the ``confirmation`` mapping of config/policy.yaml, then ``overrides``."""
    merged: Dict[str, Any] = dict(values or {})
    merged.update(dict(overrides or {}))
    types = {f.name: f.type for f in fields(ConfirmationConfig)}
    unknown = sorted(set(merged) - set(types))
    if unknown:
        raise ValueError("unknown confirmation parameter(s): %s" % ", ".join(unknown))
    out: Dict[str, Any] = {}
    for k, v in merged.items():
        out[k] = int(v) if types[k] == "int" else float(v) if types[k] == "float" else str(v)
    return ConfirmationConfig(**out)


def load_confirmation_config(path: Optional[str] = None, overrides: Optional[Mapping[str, Any]] = None
                             ) -> ConfirmationConfig:
    """``confirmation`` of config/policy.yaml (or ``path``) with ``overrides`` (e.g. ``{"rule": "tracked"}``)."""
    data = load_yaml(path or package_path("config", "policy.yaml")) or {}
    return confirmation_from_mapping(data.get("confirmation"), overrides)


def load_window_config(path: Optional[str] = None, overrides: Optional[Mapping[str, Any]] = None) -> WindowConfig:
    """``window`` of config/policy.yaml (or ``path``) with ``overrides``: how a perception window's detections
    become its people (:class:`~social_active_perception.perception.window.WindowConfig`)."""
    data = load_yaml(path or package_path("config", "policy.yaml")) or {}
    return WindowConfig.from_mapping(dict(data.get("window") or {}, **dict(overrides or {})))


@dataclass
class Track:
    """One person hypothesis in ``map``: its detections (snapshot index, confidence, robot xy)."""

    track_id: int
    xy: np.ndarray
    last_time: float
    hit_snapshots: List[int] = field(default_factory=list)
    confidences: List[float] = field(default_factory=list)
    robot_xy: List[np.ndarray] = field(default_factory=list)
    footprints: List[float] = field(default_factory=list)  # measured outline RMS (m) of its detections
    outline_radii: List[float] = field(default_factory=list)  # fitted radius (m) of those outlines, nan = unknown
    detection_xy: List[np.ndarray] = field(default_factory=list)  # map positions of its detections
    in_view: int = 0  # windows in which it was detected or inside the field of view
    moving_windows: int = 0  # windows in which its detection carried the tracker's moving flag
    last_moving: bool = False  # its last detection was moving (a walker: the gate grows with time)
    confirmed_at: Optional[int] = None  # snapshot index of the confirmation

    @property
    def hits(self) -> int:
        return len(self.hit_snapshots)

    def baseline(self) -> float:
        """Largest distance between two robot positions the track was detected from (m)."""
        if len(self.robot_xy) < 2:
            return 0.0
        r = np.asarray(self.robot_xy)
        d = np.hypot(r[:, None, 0] - r[None, :, 0], r[:, None, 1] - r[None, :, 1])
        return float(d.max())

    def hit_ratio(self) -> float:
        return self.hits / float(max(1, self.in_view))

    def spread(self) -> float:
        """Diagonal (m) of the bounding box of its detections' positions (how far it moved)."""
        if len(self.detection_xy) < 2:
            return 0.0
        return float(np.hypot(*np.ptp(np.asarray(self.detection_xy), axis=0)))

    def footprint_share(self, low: float, high: float, leg_low: float = 0.0, leg_high: float = 0.0,
                        pair_low: float = 0.0) -> float:
        """Share of its measured outlines that look like a person (nan when none was measured): two legs,
        RMS in [low, high] m with a fitted radius >= ``pair_low`` m (unknown radius: not checked), or
        (``leg_high`` > 0) one round leg, RMS < low with a fitted radius in [leg_low, leg_high] m."""
        if not self.footprints:
            return float("nan")
        v = np.asarray(self.footprints)
        r = np.asarray(self.outline_radii, dtype=float)
        with np.errstate(invalid="ignore"):
            person = (v >= low) & (v <= high) & ~(r < pair_low)
            if leg_high > 0:
                person |= (v < low) & (r >= leg_low) & (r <= leg_high)
        return float(np.mean(person))


def in_field_of_view(robot_pose, xy: np.ndarray, cfg: ConfirmationConfig) -> np.ndarray:
    """(N,) bool: points ``xy`` (map) inside the laser's angular field and range (no occlusion)."""
    x, y, yaw = (float(v) for v in robot_pose)
    lx, ly = x + cfg.laser_x * np.cos(yaw), y + cfg.laser_x * np.sin(yaw)
    p = np.asarray(xy, dtype=float).reshape(-1, 2)
    dx, dy = p[:, 0] - lx, p[:, 1] - ly
    bearing = np.arctan2(dy, dx) - yaw
    bearing = (bearing + np.pi) % (2 * np.pi) - np.pi
    return (np.abs(bearing) <= cfg.half_fov) & (np.hypot(dx, dy) <= cfg.view_range)


class PersonTracker:
    """Applies a :class:`ConfirmationConfig` to successive perception snapshots.

    ``update(robot_pose, people, confidence, time, footprint=None, outline_radius=None, view=None, moving=None)``
    -> (P,) bool: which of this snapshot's people belong to a confirmed person (with ``rule: any``
    every one of them). ``footprint`` (P,) is each person's outline RMS in m (nan: not measured),
    ``outline_radius`` (P,) the radius of that outline's fitted circle (nan / None: unknown) and
    ``view`` the window's median scan (a LaserView or its JSON; None: occlusion unknown) and ``moving``
    (P,) bool the pipeline tracker's flag per person (None / empty: unknown, all False).
    """

    def __init__(self, config: Optional[ConfirmationConfig] = None) -> None:
        self.config = config or THESIS
        self.reset()

    def reset(self) -> None:
        self.tracks: List[Track] = []
        self.n_snapshots = 0
        self.last_assignment = np.zeros(0, dtype=np.int64)  # track index of each person of the last update

    def _is_confirmed(self, t: Track) -> bool:
        c = self.config
        if self._walker_ok(t):
            return True
        return (t.hits >= c.min_snapshots and t.baseline() >= c.min_baseline
                and float(np.median(t.confidences)) >= c.min_median_confidence
                and t.hit_ratio() >= c.min_hit_ratio
                and self._footprint_ok(t))

    def _walker_ok(self, t: Track) -> bool:
        """The walker path of the module docstring: seen moving in >= ``min_moving_windows`` windows, confident."""
        c = self.config
        return (c.min_moving_windows > 0 and t.moving_windows >= c.min_moving_windows
                and float(np.median(t.confidences)) >= c.min_median_confidence)

    def _footprint_ok(self, t: Track) -> bool:
        """The footprint veto of the module docstring (True when it is off or does not apply)."""
        c = self.config
        if c.min_footprint_share <= 0 and c.min_footprint_views <= 0:
            return True
        if t.spread() > c.moving_spread:
            return True
        if len(t.footprints) < c.min_footprint_views:
            return False
        return not t.footprints or t.footprint_share(c.min_footprint_rms, c.max_footprint_rms, c.min_leg_radius,
                                                     c.max_leg_radius, c.min_pair_radius) >= c.min_footprint_share

    def update(self, robot_pose, people, confidence, time: float, footprint=None, outline_radius=None,
               view=None, moving=None) -> np.ndarray:
        cfg = self.config
        robot = np.asarray(robot_pose, dtype=float).reshape(3)
        xy = as_points(people)
        conf = np.asarray(confidence, dtype=float).reshape(-1)
        if len(conf) != len(xy):
            raise ValueError("%d people but %d confidences" % (len(xy), len(conf)))
        shape = footprints_from_json(footprint, len(xy))
        radius = footprints_from_json(outline_radius, len(xy))
        walking = moving_flags(moving, len(xy))
        k = self.n_snapshots
        self.n_snapshots += 1
        central = np.ones(len(xy), dtype=bool)
        if cfg.rule == "tracked" and cfg.fov_margin > 0 and len(xy):  # the thesis rule has no margin
            inner = replace(cfg, half_fov=max(0.0, cfg.half_fov - cfg.fov_margin), view_range=float("inf"))
            central = in_field_of_view(robot, xy, inner)
        assigned = np.full(len(xy), -1, dtype=np.int64)
        if self.tracks and len(xy):
            # the gate grows with the time since each track was last seen (walking people)
            txy = np.asarray([t.xy for t in self.tracks])
            dt = np.asarray([max(0.0, time - t.last_time) for t in self.tracks])
            gate = np.broadcast_to(cfg.gate + cfg.max_speed * dt, (len(xy), len(dt)))
            if cfg.min_moving_windows > 0:  # a walker walked on since: moving detection <-> moving track
                was = np.asarray([t.last_moving for t in self.tracks], dtype=bool)
                gate = np.where(walking[:, None] & was[None, :], gate + cfg.moving_speed * dt[None, :], gate)
            d = np.hypot(xy[:, None, 0] - txy[None, :, 0], xy[:, None, 1] - txy[None, :, 1])
            scaled = d / np.maximum(gate, 1e-9)  # <= 1 inside each track's own gate
            ia, ib = _assign_scaled(scaled)
            assigned[ia] = ib
        for i in np.flatnonzero(assigned < 0):
            self.tracks.append(Track(len(self.tracks), xy[i].copy(), float(time)))
            assigned[i] = len(self.tracks) - 1
        hit = set(assigned.tolist())
        if self.tracks:
            txy = np.asarray([t.xy for t in self.tracks])
            seen = in_field_of_view(robot, txy, cfg)
            laser_view = LaserView.from_json(view)
            if laser_view is not None and cfg.occlusion_margin > 0:
                seen &= ~laser_view.occluded(txy, cfg.occlusion_margin)
            for j, t in enumerate(self.tracks):
                if j in hit or seen[j]:
                    t.in_view += 1
        for i, j in enumerate(assigned.tolist()):
            t = self.tracks[j]
            n = t.hits
            last = cfg.position == "last" or (walking[i] and cfg.min_moving_windows > 0)  # a walker is where it was last
            t.xy = xy[i].copy() if last else (t.xy * n + xy[i]) / (n + 1) if n else xy[i].copy()
            t.last_time = float(time)
            t.last_moving = bool(walking[i])
            t.moving_windows += int(walking[i])
            t.hit_snapshots.append(k)
            t.confidences.append(float(conf[i]))
            t.robot_xy.append(robot[:2].copy())
            t.detection_xy.append(xy[i].copy())
            if not np.isnan(shape[i]):
                t.footprints.append(float(shape[i]))
                t.outline_radii.append(float(radius[i]))
        for j in set(assigned[central].tolist()):  # confirmed only when seen away from the edge of the view
            t = self.tracks[j]
            if t.confirmed_at is None and (cfg.rule == "any" or self._is_confirmed(t)):
                t.confirmed_at = k
        out = np.array([self.tracks[j].confirmed_at is not None for j in assigned.tolist()], dtype=bool)
        self.last_assignment = assigned
        return out

    def confirmed_tracks(self) -> List[Track]:
        return [t for t in self.tracks if t.confirmed_at is not None]


def moving_flags(moving, n: int) -> np.ndarray:
    """(n,) bool from ``moving`` (None / empty: unknown = all False, e.g. a pipeline without a tracker or a
    DetectedPeople message without the field); ValueError for another length."""
    if moving is None:
        return np.zeros(n, dtype=bool)
    m = np.asarray(moving, dtype=bool).reshape(-1)
    if m.size == 0:
        return np.zeros(n, dtype=bool)
    if m.size != n:
        raise ValueError("%d moving flags for %d people" % (m.size, n))
    return m


def _assign_scaled(scaled: np.ndarray):
    """One-to-one assignment of rows to columns where ``scaled <= 1`` (cardinality first, then cost)."""
    n, m = scaled.shape
    if n == 0 or m == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    # like memory.gated_assignment, but the gate differs per column (per track), so costs are pre-scaled
    gate = scaled <= 1.0
    big = (min(n, m) + 1) * 2.0
    cost = np.where(gate, scaled, big)
    r, c = linear_sum_assignment(cost)
    keep = gate[r, c]
    return r[keep].astype(np.int64), c[keep].astype(np.int64)
