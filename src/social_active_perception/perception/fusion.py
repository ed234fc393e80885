"""Late fusion of the template leg classifier with the person detector (ROS-free, beyond the thesis).

The thesis' hybrid feeds the detector the classifier's ``scan_likely`` (early fusion: the network
sees only LIKELY points). Here the network sees the raw scan and the classifier only filters its
detections afterwards, so DR-SPAAM keeps the context of the whole scan:

- :func:`gate_on_legs` (pipeline ``gated``): keep a detection with a LIKELY / UNDEFINED beam near it;
- :func:`veto_long_groups` (pipeline ``veto``, ``dr_spaam_node ~veto_preset``): drop a detection
  only when every valid beam near it lies on a group longer than a person's legs can be (walls,
  counters, long furniture).

Inputs: detections (K, 2) and confidences (K,) in the scan frame (m), and the
:class:`..leg_classifier.ClassifiedScan` of the same scan. Measured in docs/RESULTS.md ``## Detection``.
"""
from __future__ import annotations

from typing import Any, Tuple

import numpy as np

from social_active_perception.perception import leg_classifier as lc

GATE_RADIUS = 0.3
"""Pipeline ``gated``: a detection needs a LIKELY / UNDEFINED beam this close (m, scan frame)."""
VETO_EXTENT = 1.0
"""Pipeline ``veto``: groups whose end points are farther apart than this (m) cannot be a person's legs
(a two-leg footprint is at most a stride, ~0.7 m), chosen a priori. 0.6 m was also tried in a scratch run
on the report's scenes: a little more precision in simple_office, a little less recall."""


def gate_detections(xy: Any, conf: Any, leg_points: Any, radius: float = GATE_RADIUS
                    ) -> Tuple[np.ndarray, np.ndarray]:
    """Detections (K, 2) + confidences (K,) with at least one of ``leg_points`` (M, 2) within ``radius`` (m)."""
    d_xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    c = np.asarray(conf, dtype=np.float64).reshape(-1)
    pts = np.asarray(leg_points, dtype=np.float64).reshape(-1, 2)
    if d_xy.shape[0] == 0 or pts.shape[0] == 0:
        return d_xy[:0], c[:0]
    d2 = (d_xy[:, None, 0] - pts[None, :, 0]) ** 2 + (d_xy[:, None, 1] - pts[None, :, 1]) ** 2
    keep = d2.min(axis=1) < radius * radius
    return d_xy[keep], c[keep]


def long_group_beams(cs: Any, max_extent: float = VETO_EXTENT) -> np.ndarray:
    """(N,) bool: beams of a :class:`..leg_classifier.ClassifiedScan` on a group whose first and last
    points are more than ``max_extent`` (m) apart."""
    group = np.asarray(cs.group_of_beam)
    out = np.zeros(group.shape[0], dtype=bool)
    if len(cs.group_start) == 0:
        return out
    pts = np.asarray(cs.points, dtype=np.float64)
    start, end = pts[np.asarray(cs.group_start)], pts[np.asarray(cs.group_end)]
    extent = np.hypot(end[:, 0] - start[:, 0], end[:, 1] - start[:, 1])
    on = group >= 0
    out[on] = extent[group[on]] > max_extent
    return out


def gate_on_legs(xy: Any, conf: Any, cs: Any, radius: float = GATE_RADIUS) -> Tuple[np.ndarray, np.ndarray]:
    """Detections with a LIKELY or UNDEFINED beam of ``cs`` within ``radius`` (m)."""
    legs = cs.points[(cs.labels == lc.LABEL_LIKELY) | (cs.labels == lc.LABEL_UNDEFINED)]
    return gate_detections(xy, conf, legs, radius)


def veto_long_groups(xy: Any, conf: Any, cs: Any, radius: float = GATE_RADIUS,
                     max_extent: float = VETO_EXTENT) -> Tuple[np.ndarray, np.ndarray]:
    """Detections with a valid beam of ``cs`` within ``radius`` (m) that is not on a group longer than
    ``max_extent`` (m); a detection without any beam near it is dropped too."""
    valid = np.all(np.isfinite(cs.points), axis=1)
    return gate_detections(xy, conf, cs.points[valid & ~long_group_beams(cs, max_extent)], radius)


GEOMETRIC_WEIGHT = 0.5
"""Pipeline fusion ``geometric``: the geometric floor's share of a fused confidence."""


def fuse_with_geometric(xy: Any, conf: Any, geo_xy: Any, geo_conf: Any, radius: float = GATE_RADIUS,
                        weight: float = GEOMETRIC_WEIGHT) -> Tuple[np.ndarray, np.ndarray]:
    """Late fusion of two detectors (fusion kind ``geometric``): each network detection (K, 2) gets
    ``(1 - weight) * conf + weight * g``, ``g`` = the best geometric confidence within ``radius`` m
    (0 if none); a geometric detection with no network detection within ``radius`` is added with
    ``weight * g`` (the network saw nothing there). So a person both see ranks above either alone,
    and the floor's recall is kept at a lower confidence. Scan frame, m."""
    d = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    c = np.asarray(conf, dtype=np.float64).reshape(-1)
    g = np.asarray(geo_xy, dtype=np.float64).reshape(-1, 2)
    gc = np.asarray(geo_conf, dtype=np.float64).reshape(-1)
    w = float(weight)
    if g.shape[0] == 0:
        return d, (1.0 - w) * c
    if d.shape[0] == 0:
        return g, w * gc
    near = (d[:, None, 0] - g[None, :, 0]) ** 2 + (d[:, None, 1] - g[None, :, 1]) ** 2 < radius * radius
    support = np.where(near, gc[None, :], 0.0).max(axis=1)
    alone = ~near.any(axis=0)
    return (np.concatenate([d, g[alone]]),
            np.concatenate([(1.0 - w) * c + w * support, w * gc[alone]]))
