"""Footprint shape of a detection, from the scans a still robot takes in one perception window (ROS-free).

Beyond the thesis. Its lab runs and ours keep cones as confirmed people (thesis 6.4.1): one scan
of a cone (r 0.11 m at laser height) and of a person seen from the side look alike to both
detectors. The outline, though, differs. A cone, a bin or a pole is one circle. A person's two
legs stand ~0.2 m apart, and seen from most directions they give two arcs, or one bulge, that no
single circle fits. One scan cannot show that: the TIAGo laser's Gaussian noise (sigma 0.06 m in
PAL's Gazebo model) is as large as the object. The robot, however, stands still while it perceives
(thesis 5.3.1: a window of scans). The per-beam median of the S scans of that window cuts the
noise by about sqrt(S), and the outline becomes measurable.

``footprint_rms`` is the root-mean-square distance (m) of an object's median-scan points to their
least-squares circle (Kasa fit). Measured in the lab worlds (1 s windows, 10 scans): cones
0.012-0.022 m, bins 0.013-0.024, poles 0.003-0.019 (10th-90th percentile), people 0.013-0.036 with
a median of 0.032 (side-on people are round too). ``footprint_fit`` also gives the fitted circle's
radius: a round person (one leg hidden behind the other, or behind another person) is one leg's
circle, smaller than a cone and larger than a pole. In the lab worlds the round outlines (RMS <
0.03 m) fit, 5th-95th percentile: poles 0.022-0.040 m, cones 0.074-0.097, bins 0.109-0.137; 41 % of
the people's round outlines fit 0.04-0.06 m (one 0.067 m leg, the Kasa fit biased low by the
noise), the others are two legs merged into one larger bulge. ``policy.confirmation`` uses both as
a veto: a still track is confirmed only when a share of its measured outlines looks like two legs
or like one leg.

Frames: everything is in the laser frame of the still robot (``base_laser_link``), metres and
radians. ``nan`` means *no shape measured*: too few points, too far, partly hidden, cut by the
edge of the field of view, smeared by motion, or the robot moved during the window. ``inf``
means *part of something longer than a person*: a wall or a desk side.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from social_active_perception.config_checks import check_fields, integer, number
from social_active_perception.perception import leg_classifier as lc


@dataclass(frozen=True)
class FootprintConfig:
    """How an object's outline is cut out of the median scan (metres)."""

    radius: float = 0.3  # a segment belongs to the detection when one of its points is this close
    jump: float = 0.15  # consecutive points farther apart than this start a new segment
    max_extent: float = 0.45  # m, longest outline of two legs (0.24 m apart, r <= 0.1 m)
    min_points: int = 5  # fewer points on the object -> unknown
    min_scans: int = 3  # median over fewer scans -> unknown (the noise is not reduced)
    max_range: float = 3.5  # m from the laser; farther objects have too few beams for a shape -> unknown
    agree: float = 0.15  # m, a scan agrees with the median of its beam this closely (2.5 sigma of the noise)
    min_agreement: float = 0.8  # mean share of agreeing scans over the outline's beams; less: it moved -> unknown
    max_beams: int = 4096  # a median scan with more beams -> every shape unknown (bounded work per scan)

    def __post_init__(self) -> None:
        check_fields(self, "footprint", {"max_extent": number(gt=0, le=1.0), "max_beams": integer(ge=1)})
        if not (self.radius > 0 and self.jump > 0 and self.max_extent > 0 and self.max_range > 0):
            raise ValueError("footprint radius, jump, max_extent and max_range must be > 0")
        if self.min_points < 3 or self.min_scans < 1:
            raise ValueError("footprint min_points must be >= 3 and min_scans >= 1")
        if not (self.agree > 0 and 0 <= self.min_agreement <= 1):
            raise ValueError("footprint agree must be > 0 and min_agreement in [0, 1]")


def footprint_json(value: float):
    """A footprint RMS for JSON logs: metres (4 decimals), None when unknown (nan), "inf" on a wall or desk side."""
    if np.isnan(value):
        return None
    return "inf" if np.isinf(value) else round(float(value), 4)


def footprints_from_json(values, n: int) -> np.ndarray:
    """(n,) footprints from :func:`footprint_json` values (None -> nan, "inf" -> inf); None -> all nan."""
    if values is None:
        return np.full(n, np.nan)
    out = np.array([np.nan if v is None else float(v) for v in values], dtype=float).reshape(-1)
    if len(out) != n:
        raise ValueError("%d people but %d footprints" % (n, len(out)))
    return out


def median_ranges(scans: np.ndarray, agree: float = FootprintConfig.agree):
    """Per-beam median of ``scans`` (S, N) -> (median (N,), agreement (N,)).

    The median is over the finite returns, ``inf`` where fewer than half of the scans returned (a
    beam that mostly misses is a miss). ``agreement`` is the share of the S scans whose return lies
    within ``agree`` m of that median: ~1 on a still object, low where something moved through.
    """
    s = np.asarray(scans, dtype=float)
    if s.ndim != 2:
        raise ValueError("scans must be (S, N), got shape %r" % (s.shape,))
    finite = np.isfinite(s) & (s > 0)
    out = np.full(s.shape[1], np.inf)
    agreement = np.zeros(s.shape[1])
    if s.shape[0] == 0:
        return out, agreement
    enough = finite.sum(axis=0) * 2 >= s.shape[0]
    if np.any(enough):
        masked = np.where(finite[:, enough], s[:, enough], np.nan)
        med = np.nanmedian(masked, axis=0)
        out[enough] = med
        with np.errstate(invalid="ignore"):
            agreement[enough] = (np.abs(masked - med[None, :]) <= agree).sum(axis=0) / float(s.shape[0])
    return out, agreement


def circle_fit(points: np.ndarray):
    """Least-squares circle through (K, 2) points (the leg classifier's Kasa fit) -> (cx, cy, r, rms residual)."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(p) < 3:
        raise ValueError("a circle fit needs >= 3 points, got %d" % len(p))
    centres, radii = lc.circle_least_squares(p, np.zeros(len(p), dtype=np.int64), 1)
    (cx, cy), r = centres[0], float(radii[0])
    res = np.hypot(p[:, 0] - cx, p[:, 1] - cy) - r
    return float(cx), float(cy), r, float(np.sqrt(np.mean(res ** 2)))


def segment_labels(points: np.ndarray, jump: float) -> np.ndarray:
    """(K,) segment index of consecutive (beam-ordered) points; a gap > ``jump`` m starts a new one
    (the leg classifier's fixed-distance grouping, Alg 7)."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    n = len(p)
    labels, _ = lc.group_points(p, np.arange(n), np.zeros(n), 0.0, lc.GroupingParams(mode="fixed", min_distance=jump))
    return labels


def footprint_rms(ranges: np.ndarray, angles: np.ndarray, centres, config: FootprintConfig = FootprintConfig(),
                  agreement: Optional[np.ndarray] = None) -> np.ndarray:
    """(P,) circle-fit RMS (m) of each outline: column 0 of :func:`footprint_fit`."""
    return footprint_fit(ranges, angles, centres, config, agreement)[:, 0]


def footprint_fit(ranges: np.ndarray, angles: np.ndarray, centres, config: FootprintConfig = FootprintConfig(),
                  agreement: Optional[np.ndarray] = None) -> np.ndarray:
    """(P, 2) [circle-fit RMS, circle radius] (m) of the outline at each of ``centres`` (P, 2) in a (median) scan.

    The outline of a detection is every segment (:func:`segment_labels`) with a point within
    ``config.radius`` of its centre, nearest first while it stays a person's size (``max_extent``);
    two legs seen apart are two segments and are pooled. With ``agreement`` (N,) from
    :func:`median_ranges`, an outline whose beams agree less than ``min_agreement`` on average
    (a walking person smeared over the window) is unknown.
    ``nan``: unknown: more than ``config.max_beams`` beams (the work per scan is bounded: per
    detection linear in the beams plus outline x nearby points), too few points, too far, or something nearer or the edge of the field of view
    cuts the outline (a leg hidden behind another person tells nothing about its shape). ``inf``:
    the detection lies on a segment longer than a person (a wall, a desk side). A leg hidden
    whole by an object that does not touch the other leg's outline is not noticed: the visible leg
    is a clean circle (conservative: it counts against the person; measured, checking for such
    shadows let more cones through than it saved people). The radius (column 1) is the fitted
    circle's, ``nan`` unless the RMS is finite; the Kasa fit of a half-seen circle under the
    window's noise is biased low (about 0.05 m for a 0.067 m leg, 0.085 m for a 0.11 m cone at 1-3 m).
    """
    c = np.asarray(centres, dtype=float).reshape(-1, 2)
    out = np.full((len(c), 2), np.nan)
    r = np.asarray(ranges, dtype=float).reshape(-1)
    a = np.asarray(angles, dtype=float).reshape(-1)
    if r.shape != a.shape:
        raise ValueError("%d ranges but %d angles" % (len(r), len(a)))
    ok = np.isfinite(r) & (r > 0)
    if not len(c) or ok.sum() < config.min_points or len(r) > config.max_beams:
        return out
    rng = r[ok]
    beams = np.flatnonzero(ok)
    agree = None if agreement is None else np.asarray(agreement, dtype=float).reshape(-1)[ok]
    pts = np.column_stack([rng * np.cos(a[ok]), rng * np.sin(a[ok])])
    labels = segment_labels(pts, config.jump)
    for i, centre in enumerate(c):
        if not np.all(np.isfinite(centre)) or np.hypot(*centre) > config.max_range:
            continue
        member = _outline(pts, labels, centre, config)
        if member is None:
            out[i, 0] = np.inf
        elif (member.sum() >= config.min_points and not _occluded(rng, member)
                and not _cut_by_fov(beams, member, len(r))
                and (agree is None or float(agree[member].mean()) >= config.min_agreement)):
            fit = circle_fit(pts[member])
            out[i] = fit[3], fit[2]
    return out


def _outline(pts: np.ndarray, labels: np.ndarray, centre: np.ndarray, config: FootprintConfig):
    """(K,) bool of the detection's outline, None when the nearest segment is longer than a person,
    or all False when no point is within ``radius``.

    Segments with a point within ``radius`` join nearest first, as long as the outline stays within
    ``max_extent`` (two legs join; a pole or a desk beside them does not).
    """
    dist = np.hypot(pts[:, 0] - centre[0], pts[:, 1] - centre[1])
    near = dist <= config.radius
    if not np.any(near):
        return np.zeros(len(pts), dtype=bool)
    segs = np.unique(labels[near])
    # labels run 0, 1, ... along the points: segment k is the slice bounds[k]:bounds[k + 1]
    bounds = np.searchsorted(labels, np.arange(int(labels[-1]) + 2))
    order = np.argsort(np.minimum.reduceat(dist, bounds[:-1])[segs])
    member = np.zeros(len(pts), dtype=bool)
    chosen = pts[:0]  # the outline's points so far
    lo, hi = np.full(2, np.inf), np.full(2, -np.inf)  # their bounding box
    d2_max = 0.0  # their largest squared distance
    for k in segs[order]:  # a handful of segments near the detection
        seg = pts[bounds[k]:bounds[k + 1]]
        new_lo, new_hi = np.minimum(lo, seg.min(axis=0)), np.maximum(hi, seg.max(axis=0))
        d2 = d2_max
        side = float((new_hi - new_lo).max())
        if side > 1.0:  # a wall: only "longer than a person" matters (max_extent <= 1 m)
            extent = side
        else:  # the outline's length: the largest of its pairwise distances, the new pairs only
            d2 = max(d2_max, _max_d2(seg, seg), _max_d2(chosen, seg))
            extent = float(np.sqrt(d2))
        if extent <= config.max_extent:
            member[bounds[k]:bounds[k + 1]] = True
            chosen = np.concatenate([chosen, seg])
            lo, hi, d2_max = new_lo, new_hi, d2
        elif not member.any():
            return None  # the nearest segment alone is longer than a person
    return member


def _max_d2(a: np.ndarray, b: np.ndarray, rows: int = 1024) -> float:
    """Largest squared distance between a point of (K, 2) ``a`` and one of (M, 2) ``b`` (0 if either is
    empty), in blocks of ``rows`` points of ``a`` (memory ~ rows x M)."""
    out = 0.0
    for i in range(0, len(a), rows):  # blocks of points, not single points
        d = a[i:i + rows, None, :] - b[None, :, :]
        if d.size:
            out = max(out, float((d ** 2).sum(axis=2).max()))
    return out


def _occluded(ranges: np.ndarray, member: np.ndarray) -> bool:
    """Is the outline (``member`` of the beam-ordered valid returns ``ranges``) cut by a nearer object?

    Nearer returns between its first and last beam, or just beside it, hide part of it.
    """
    idx = np.flatnonzero(member)
    first, last = int(idx[0]), int(idx[-1])
    inside = ~member[first:last + 1]
    if np.any(ranges[first:last + 1][inside] < ranges[member].min()):
        return True
    if first > 0 and ranges[first - 1] < ranges[first]:
        return True
    return last + 1 < len(ranges) and ranges[last + 1] < ranges[last]


def _cut_by_fov(beams: np.ndarray, member: np.ndarray, n_beams: int) -> bool:
    """Does the outline reach the first or last beam of the scan (the edge of the field of view)?"""
    idx = beams[member]
    return bool(idx.min() == 0 or idx.max() == n_beams - 1)

