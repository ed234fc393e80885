"""Per-beam training targets (classification + canonical offset), as published for DR-SPAAM.

For a scan with annotated person centres (scan frame, metres): every beam is assigned to its
closest person centre; it is foreground (1) if that distance is ``< radius_small`` (0.4 m) and the
person is *supported* by more than ``min_close_points`` (5) such beams, background (0) if
the distance is ``> radius_large`` (0.8 m), else ignored for classification (-1, its offset is
still supervised). Invalid beams (no return, sanitised to the far padding) are background and
never support a person. Offsets are the person centre
in the beam's canonical frame (:func:`.postprocess.xy_to_offsets`). Only beams at the centre
indices (``stride``) are returned.
"""
from __future__ import annotations

from typing import Any, Optional, Tuple

import numpy as np

from .cutouts import center_indices
from .postprocess import xy_to_offsets

RADIUS_SMALL = 0.4
RADIUS_LARGE = 0.8
MIN_CLOSE_POINTS = 5


def point_targets(
    ranges: Any,
    angles: Any,
    people_xy: Any,
    stride: int = 1,
    valid: Optional[Any] = None,
    radius_small: float = RADIUS_SMALL,
    radius_large: float = RADIUS_LARGE,
    min_close_points: int = MIN_CLOSE_POINTS,
) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return ``(target_cls (C,) int64, target_reg (C, 2) float32, people_supported (M,) bool)``.

    ``ranges``/``angles`` (N,) sanitised scan; ``people_xy`` (M, 2); ``valid`` (N,) mask of real
    returns (default: all). ``min_close_points`` counts supporting beams of the *full* scan.
    """
    r = np.asarray(ranges, dtype=np.float64).reshape(-1)
    phi = np.asarray(angles, dtype=np.float64).reshape(-1)
    ok = np.ones(r.shape, dtype=bool) if valid is None else np.asarray(valid, dtype=bool).reshape(-1)
    people = np.asarray(people_xy, dtype=np.float64).reshape(-1, 2)
    idx = center_indices(r.size, stride)
    n_c = idx.size
    if people.shape[0] == 0 or r.size == 0:
        return np.zeros(n_c, dtype=np.int64), np.zeros((n_c, 2), dtype=np.float32), np.zeros(0, dtype=bool)
    pts = np.stack((r * np.cos(phi), r * np.sin(phi)), axis=1)
    d = np.hypot(pts[:, None, 0] - people[None, :, 0], pts[:, None, 1] - people[None, :, 1])  # (N, M)
    d = np.where(ok[:, None], d, np.inf)
    supported = np.sum(d < radius_small, axis=0) > int(min_close_points)
    nearest = np.argmin(d, axis=1)
    dmin = d[np.arange(r.size), nearest]
    cls = np.full(r.size, -1, dtype=np.int64)
    cls[(dmin < radius_small) & supported[nearest]] = 1
    cls[dmin > radius_large] = 0
    cls[~ok] = 0  # a beam without return is not a person
    reg = xy_to_offsets(r, phi, people[nearest]).astype(np.float32)
    return cls[idx], reg[idx], supported
