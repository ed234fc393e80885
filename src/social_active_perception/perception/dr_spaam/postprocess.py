"""Votes -> detections: canonical offsets to Cartesian points, confidence-sorted NMS.

Each centre beam ``i`` (range ``r_i``, angle ``phi_i``, scan frame e.g. ``base_laser_link``) votes
for a person centre at an offset ``(dx, dy)`` in its *canonical frame* (published DROW
convention): origin at the scan point, ``dy`` along the beam away from the sensor, ``dx``
perpendicular to the beam towards increasing angle. In the scan frame::

    vote = (r_i + dy) * (cos phi_i, sin phi_i) + dx * (-sin phi_i, cos phi_i)

which is the published ``canonical_to_global`` (angle ``phi_i + atan2(dx, r_i + dy)``, range
``hypot(dx, r_i + dy)``) written in Cartesian form.

Detections are the votes that survive a greedy non-maximum suppression: votes are visited by
decreasing confidence; a vote is kept unless a kept vote lies *strictly* closer than
``min_dist`` (0.5 m published). The Python loop runs over the kept detections only (each
iteration suppresses all remaining votes within ``min_dist`` at once), not over beams.
"""
from __future__ import annotations

from typing import Any, Tuple

import numpy as np

NMS_RADIUS = 0.5
"""Published NMS distance (m)."""


def votes_to_xy(ranges: Any, angles: Any, offsets: Any) -> np.ndarray:
    """Votes in the scan frame, ``(N, 2)`` float64, from ``(N,)`` ranges/angles and ``(N, 2)`` (dx, dy)."""
    r = np.asarray(ranges, dtype=np.float64).reshape(-1)
    phi = np.asarray(angles, dtype=np.float64).reshape(-1)
    off = np.asarray(offsets, dtype=np.float64).reshape(-1, 2)
    c, s = np.cos(phi), np.sin(phi)
    along = r + off[:, 1]
    return np.stack((along * c - off[:, 0] * s, along * s + off[:, 0] * c), axis=1)


def xy_to_offsets(ranges: Any, angles: Any, xy: Any) -> np.ndarray:
    """Inverse of :func:`votes_to_xy`: canonical (dx, dy) of points ``xy`` (N, 2) seen from beams (N,).

    Equals the published ``global_to_canonical``: ``dx = d sin(theta - phi)``,
    ``dy = d cos(theta - phi) - r`` with ``(d, theta)`` the polar coordinates of ``xy``.
    """
    r = np.asarray(ranges, dtype=np.float64).reshape(-1)
    phi = np.asarray(angles, dtype=np.float64).reshape(-1)
    p = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    c, s = np.cos(phi), np.sin(phi)
    dx = -p[:, 0] * s + p[:, 1] * c
    dy = p[:, 0] * c + p[:, 1] * s - r
    return np.stack((dx, dy), axis=1)


def nms(xy: Any, confidences: Any, min_dist: float = NMS_RADIUS) -> np.ndarray:
    """Indices of the votes kept by confidence-sorted greedy NMS, by decreasing confidence.

    Ties in confidence are broken by the lower index first (stable sort). Non-finite votes or
    confidences are never kept.
    """
    p = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    conf = np.asarray(confidences, dtype=np.float64).reshape(-1)
    if p.shape[0] != conf.shape[0]:
        raise ValueError("xy and confidences differ in length")
    finite = np.isfinite(conf) & np.all(np.isfinite(p), axis=1)
    cand = np.flatnonzero(finite)
    order = cand[np.argsort(-conf[cand], kind="stable")]
    keep = []
    min_d2 = float(min_dist) ** 2
    while order.size:
        best = order[0]
        keep.append(best)
        rest = order[1:]
        d2 = np.sum((p[rest] - p[best]) ** 2, axis=1)
        order = rest[d2 >= min_d2]
    return np.asarray(keep, dtype=np.int64)


def votes_to_detections(
    ranges: Any,
    angles: Any,
    confidences: Any,
    offsets: Any,
    min_dist: float = NMS_RADIUS,
    min_confidence: float = 0.0,
) -> Tuple[np.ndarray, np.ndarray]:
    """Detections ``(xy (K, 2), confidence (K,))`` in the scan frame, by decreasing confidence.

    ``confidences`` are probabilities (sigmoid of the logits). Votes with confidence below
    ``min_confidence`` are dropped before the NMS (0 keeps all, as published; the node's
    ``conf_thresh`` is applied by the caller).
    """
    conf = np.asarray(confidences, dtype=np.float64).reshape(-1)
    votes = votes_to_xy(ranges, angles, offsets)
    sel = np.flatnonzero(conf >= float(min_confidence)) if min_confidence > 0 else np.arange(conf.size)
    keep = sel[nms(votes[sel], conf[sel], min_dist)]
    return votes[keep], conf[keep]


def empty_detections() -> Tuple[np.ndarray, np.ndarray]:
    """``(zeros((0, 2)), zeros((0,)))``."""
    return np.zeros((0, 2), dtype=np.float64), np.zeros((0,), dtype=np.float64)
