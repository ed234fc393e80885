"""Template leg classifier (thesis chapter 4, Algorithms 5-13), vectorised with numpy.

A 2D scan (frame of the scan, e.g. ``base_laser_link``) is turned into Cartesian points, the
non-physical ranges are dropped (Alg 9), consecutive points closer than a threshold are grouped
(Alg 7), each group with at least two points is interpolated by a circle (Eq 4.1-4.4, Alg 5; two
points: half their distance) and its radius is compared with a Gaussian template of human-leg
radii (Eq 4.5): groups within ``mu +- 0.5 sigma`` are LIKELY legs, within ``mu +- 1.0 sigma``
UNDEFINED, the rest rejected. The two output scans (Alg 10-11) are copies of the input ranges
holding only the LIKELY / UNDEFINED points, every other beam ``inf``.

Faithful to the thesis (preset ``thesis``) with documented options beside it:
- ``grouping.mode = "adaptive"``: threshold grows with range (``base + factor * r * dtheta``);
  the thesis' fixed 0.01 m is below the beam spacing beyond ~1.7 m at 0.33 deg/beam, which
  splits every far object into single points that are then discarded.
- ``circle_fit = "circumcircle"`` or ``"least_squares"``: the thesis' construction (Eq 4.2-4.3)
  puts the centre on the line through the middle point perpendicular to the chord, which is the
  true circle only when the middle point bisects the arc.
- ``grouping.split_on_invalid``: the thesis drops invalid beams first, so two points either side
  of an ``inf`` beam are "consecutive"; this option splits groups there.
- ``smoothing.mode = "median"``: a range-adaptive median filter of the ranges before grouping and
  fitting (the window covers ``smoothing.extent`` metres across the beams at each beam's range).
  Under the simulator's N(0, 0.06 m) range noise, consecutive points on one leg differ by
  ~0.085 m, so at close range (many beams per leg) a leg falls apart into 2-point fragments with
  near-zero radii and the LIKELY share *falls* as the robot approaches (docs/RESULTS.md
  "Approach"); the median keeps the leg in one group and the fit on its many points stable.
  Output points, scans and labels stay those of the raw beams.
- ``template.likely_min_points``: a group needs this many points to be LIKELY (else it is at most
  UNDEFINED): a radius from 2-4 noisy points says little, which is the thesis' premise (6.3) that
  a far person is uncertain and becomes LIKELY as the robot approaches.
- ``circle_fit = "geometric"``: geometric least-squares circle (Gauss-Newton from the algebraic
  fit) over all points of a group.

Presets (:data:`PRESETS`): ``thesis`` (as written), ``adaptive`` (range-adaptive grouping +
circumcircle), ``approach`` (``adaptive`` + median smoothing + wider grouping base + geometric
fit + ``likely_min_points`` 8: the LIKELY share rises as the robot approaches, measured by
``approach_study``) and ``denoised`` (``approach`` without the point-count rule).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Dict, Optional

import numpy as np

# Per-beam labels.
LABEL_NONE = -1  # non-physical range, or in a group with too few points
LABEL_REJECTED = 0
LABEL_UNDEFINED = 1
LABEL_LIKELY = 2
LABEL_NAMES = {LABEL_NONE: "NONE", LABEL_REJECTED: "REJECTED", LABEL_UNDEFINED: "UNDEFINED", LABEL_LIKELY: "LIKELY"}

CIRCLE_FITS = ("thesis", "circumcircle", "least_squares", "geometric")
GROUPING_MODES = ("fixed", "adaptive")
SMOOTHING_MODES = ("none", "median")


@dataclass(frozen=True)
class TemplateParams:
    """Gaussian template of leg radii (Eq 4.5) and the class thresholds (Alg 13), metres."""

    mu_r: float = 0.0666
    sigma_r: float = 0.0541
    norm_factor: float = 0.1  # NORM_FACTOR
    likely_sigmas: float = 0.5  # STDDEV_THRESHOLDS[0]
    undefined_sigmas: float = 1.0  # STDDEV_THRESHOLDS[1]
    likely_min_points: int = 0  # not in the thesis: groups with fewer points are at most UNDEFINED

    def __post_init__(self) -> None:
        if not (math.isfinite(self.mu_r) and math.isfinite(self.sigma_r)) or self.sigma_r <= 0:
            raise ValueError("template needs finite mu_r and sigma_r > 0, got (%r, %r)" % (self.mu_r, self.sigma_r))
        if not 0 <= self.likely_sigmas <= self.undefined_sigmas:
            raise ValueError(
                "need 0 <= likely_sigmas <= undefined_sigmas, got %r, %r" % (self.likely_sigmas, self.undefined_sigmas)
            )
        if int(self.likely_min_points) != self.likely_min_points or self.likely_min_points < 0:
            raise ValueError("likely_min_points must be an integer >= 0, got %r" % (self.likely_min_points,))


@dataclass(frozen=True)
class GroupingParams:
    """Grouping of consecutive points (Alg 7)."""

    mode: str = "fixed"  # "fixed" (thesis) or "adaptive"
    min_distance: float = 0.01  # MINIMUM_DISTANCE_OBJECTS, m (fixed mode; floor in adaptive mode)
    min_points: int = 2  # MINIMUM_NUMBER_OF_POINTS
    adaptive_base: float = 0.03  # m, adaptive mode: threshold = base + factor * r * angle_increment
    adaptive_factor: float = 3.0  # beam spacings
    split_on_invalid: bool = False  # thesis: invalid beams are dropped before grouping

    def __post_init__(self) -> None:
        if self.mode not in GROUPING_MODES:
            raise ValueError("grouping mode must be one of %s, got %r" % (GROUPING_MODES, self.mode))
        if self.min_points < 2:
            raise ValueError("min_points must be >= 2 (a circle needs two points), got %r" % self.min_points)
        if self.min_distance <= 0 or self.adaptive_base < 0 or self.adaptive_factor < 0:
            raise ValueError("grouping distances must be positive")


@dataclass(frozen=True)
class SmoothingParams:
    """Range-adaptive median filter of the ranges before Alg 7 (not in the thesis; ``none`` = thesis).

    Beam i gets the median of the ``2 h_i + 1`` beams around it, ``h_i = min(max_half_window,
    floor(extent / (2 r_i |angle_increment|)))``: the window spans about ``extent`` metres
    across the beams at the beam's own range, so far objects (few beams) are left alone and near
    ones (many beams, where the noise dominates the shape) are smoothed. (Scaling it by the median
    range of the beam and its neighbours instead was measured: template recall in the simulated
    crowd 0.50 instead of 0.56.) A 1D median keeps steps and runs of at least ``h + 1`` equal beams and
    erases narrower ones: objects narrower than ~``extent / 2`` (a 6 cm pole at 0.1 m) vanish
    into their background, legs (>= 8 cm wide) stay.
    """

    mode: str = "none"  # "none" (thesis) or "median"
    extent: float = 0.1  # m, lateral width of the window at the beam's range
    max_half_window: int = 6  # beams each side at most

    def __post_init__(self) -> None:
        if self.mode not in SMOOTHING_MODES:
            raise ValueError("smoothing mode must be one of %s, got %r" % (SMOOTHING_MODES, self.mode))
        if not (math.isfinite(self.extent) and self.extent >= 0):
            raise ValueError("smoothing extent must be finite and >= 0, got %r" % (self.extent,))
        if int(self.max_half_window) != self.max_half_window or self.max_half_window < 0:
            raise ValueError("max_half_window must be an integer >= 0, got %r" % (self.max_half_window,))


@dataclass(frozen=True)
class ClassifierParams:
    template: TemplateParams = field(default_factory=TemplateParams)
    grouping: GroupingParams = field(default_factory=GroupingParams)
    circle_fit: str = "thesis"
    smoothing: SmoothingParams = field(default_factory=SmoothingParams)

    def __post_init__(self) -> None:
        if self.circle_fit not in CIRCLE_FITS:
            raise ValueError("circle_fit must be one of %s, got %r" % (CIRCLE_FITS, self.circle_fit))

    @classmethod
    def from_dict(cls, d: Optional[Dict[str, Any]]) -> ClassifierParams:
        """Build from a mapping like ``config/leg_classifier.yaml`` (unknown keys are an error)."""
        d = dict(d or {})
        preset = d.pop("preset", None)
        if preset is not None and preset not in PRESETS:
            raise ValueError("unknown preset %r (known: %s)" % (preset, sorted(PRESETS)))
        base = PRESETS[preset] if preset else cls()
        t = dict(base.template.__dict__)
        t.update(d.pop("template", None) or {})
        g = dict(base.grouping.__dict__)
        g.update(d.pop("grouping", None) or {})
        sm = dict(base.smoothing.__dict__)
        sm.update(d.pop("smoothing", None) or {})
        fit = d.pop("circle_fit", base.circle_fit)
        if d:
            raise ValueError("unknown leg classifier parameters: %s" % sorted(d))
        try:
            return cls(TemplateParams(**t), GroupingParams(**g), fit, SmoothingParams(**sm))
        except TypeError as e:  # unknown nested key
            raise ValueError("bad leg classifier parameter: %s" % e) from None


PRESETS = {
    # The thesis as written (Alg 6, 13; mu/sigma of section 6.2).
    "thesis": ClassifierParams(),
    # Range-adaptive grouping that splits at invalid beams, exact circumcircle.
    "adaptive": ClassifierParams(
        grouping=GroupingParams(mode="adaptive", split_on_invalid=True), circle_fit="circumcircle"
    ),
    # For a noisy scanner (the simulator's / PAL Gazebo's N(0, 0.06 m)), thesis template:
    # - median over ~0.1 m across the beams (smoothing): keeps a near leg in one group;
    # - grouping base 0.1 m (~1.2 x the 0.085 m spread of the difference of two noisy ranges);
    # - geometric least-squares circle over all points of a group (the 3-point circle of a noisy
    #   arc is near random; the algebraic fit under-sizes a noisy 0.11 m cone to ~0.09 m);
    # - LIKELY only from 8 points on (a 0.0666 m leg shows 8 TIAGo beams from ~3 m): fewer noisy
    #   points are UNDEFINED, which is the thesis' premise (6.3) that a far person is uncertain.
    # Measured by approach_study (docs/RESULTS.md "Approach").
    "approach": ClassifierParams(
        grouping=GroupingParams(mode="adaptive", split_on_invalid=True, adaptive_base=0.1),
        circle_fit="geometric",
        smoothing=SmoothingParams(mode="median", extent=0.1, max_half_window=10),
        template=TemplateParams(likely_min_points=8),
    ),
    # ``approach`` without the point-count rule: far legs can be LIKELY too (for detection
    # pipelines that only see scan_likely, e.g. the hybrid).
    "denoised": ClassifierParams(
        grouping=GroupingParams(mode="adaptive", split_on_invalid=True, adaptive_base=0.1),
        circle_fit="geometric",
        smoothing=SmoothingParams(mode="median", extent=0.1, max_half_window=10),
    ),
}


@dataclass
class ClassifiedScan:
    """Result of :func:`classify_scan` (all arrays in the scan's frame, metres).

    Per beam: ``labels`` (LABEL_*), ``group_of_beam`` (-1 if none). Per group (>= min_points):
    ``group_start``/``group_end`` (beam indices, inclusive), ``group_size``, ``centers`` [G,2],
    ``radii`` (inf when the fit is undefined), ``scores`` (Eq 4.5), ``group_labels``.
    ``likely_ranges``/``undefined_ranges``: the Alg 10-11 scans.
    """

    labels: np.ndarray
    group_of_beam: np.ndarray
    group_start: np.ndarray
    group_end: np.ndarray
    group_size: np.ndarray
    centers: np.ndarray
    radii: np.ndarray
    scores: np.ndarray
    group_labels: np.ndarray
    likely_ranges: np.ndarray
    undefined_ranges: np.ndarray
    points: np.ndarray  # [n_beams, 2] Cartesian point of every beam (NaN where invalid)

    def points_of(self, label: int) -> np.ndarray:
        """[K,2] points of all beams with ``label``."""
        return self.points[self.labels == label]


def beam_angles(angle_min: float, angle_increment: float, n: int) -> np.ndarray:
    """Beam angles (rad) of a LaserScan with ``n`` ranges."""
    return angle_min + angle_increment * np.arange(n, dtype=np.float64)


def valid_mask(ranges: np.ndarray, range_min: float, range_max: float) -> np.ndarray:
    """Physical measurements (Alg 9): finite, non-zero and within [range_min, range_max]."""
    r = np.asarray(ranges, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        return np.isfinite(r) & (r != 0.0) & (r >= range_min) & (r <= range_max)


def polar_to_cartesian(ranges: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """[N,2] points (x forward, y left) from ranges and angles."""
    r = np.asarray(ranges, dtype=np.float64)
    return np.stack([r * np.cos(angles), r * np.sin(angles)], axis=-1)


def template_score(radius: np.ndarray, template: TemplateParams) -> np.ndarray:
    """Eq 4.5: NORM_FACTOR * N(radius; mu_r, sigma_r) (inf radius -> 0)."""
    r = np.asarray(radius, dtype=np.float64)
    s = template.sigma_r
    with np.errstate(invalid="ignore", over="ignore"):
        out = template.norm_factor / (s * math.sqrt(2.0 * math.pi)) * np.exp(-((r - template.mu_r) ** 2) / (2.0 * s * s))
    return np.where(np.isfinite(r), out, 0.0)


def assign_class(radius: np.ndarray, template: TemplateParams, sizes: Optional[np.ndarray] = None) -> np.ndarray:
    """LIKELY inside mu +- likely_sigmas*sigma, UNDEFINED inside mu +- undefined_sigmas*sigma, else REJECTED.

    With ``sizes`` (points per group) a group with fewer than ``template.likely_min_points`` points
    is at most UNDEFINED (0 = the thesis' rule, sizes ignored). (A softer variant, a LIKELY band
    narrowed by ``sqrt(min(1, n / F))``, was measured and dropped: the simulator's lab people have
    legs of exactly mu_r, so their far fits stay LIKELY: 79 % at 5 m for F = 8..16.)
    """
    r = np.asarray(radius, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        dev = np.abs(r - template.mu_r)
    dev = np.where(np.isfinite(dev), dev, np.inf)
    out = np.full(r.shape, LABEL_REJECTED, dtype=np.int8)
    out[dev <= template.undefined_sigmas * template.sigma_r] = LABEL_UNDEFINED
    likely = dev <= template.likely_sigmas * template.sigma_r
    if sizes is not None and template.likely_min_points > 0:
        likely &= np.asarray(sizes).reshape(r.shape) >= template.likely_min_points
    out[likely] = LABEL_LIKELY
    return out


def median_smooth(ranges: np.ndarray, valid: np.ndarray, angle_increment: float, params: SmoothingParams) -> np.ndarray:
    """Range-adaptive median of the ranges (:class:`SmoothingParams`); returns a new array.

    Only valid beams are changed; invalid beams count as ``+inf`` inside a window, so a beam whose
    window is mostly invalid becomes ``inf`` (invalid). The scan ends are padded with the edge
    value. Vectorised: one pass per half-window size (at most ``max_half_window``), none per beam.
    """
    r = np.asarray(ranges, dtype=np.float64)
    out = r.copy()
    if params.mode == "none" or params.max_half_window <= 0 or r.size < 3 or not valid.any():
        return out
    rv = np.where(valid, r, np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        h = np.floor(params.extent / (2.0 * rv * abs(angle_increment)))
    h = np.where(valid & np.isfinite(h), np.minimum(h, params.max_half_window), 0).astype(np.int64)
    k_max = int(h.max())
    if k_max == 0:
        return out
    padded = np.pad(rv, k_max, mode="edge")
    for k in range(1, k_max + 1):  # loop over window sizes, not beams
        sel = np.flatnonzero(h == k)
        if sel.size == 0:
            continue
        windows = padded[sel[:, None] + (k_max - k) + np.arange(2 * k + 1)[None, :]]
        out[sel] = np.partition(windows, k, axis=1)[:, k]
    return out


def circle_thesis(p1: np.ndarray, pc: np.ndarray, p2: np.ndarray) -> tuple:
    """Centres [G,2] and radii [G] by Eq 4.1-4.4 (centre on the line through P_C normal to P_1P_2).

    Degenerate inputs (y_1 = y_2, collinear points) give NaN/inf, which the caller maps to inf.
    """
    x1, y1 = p1[:, 0], p1[:, 1]
    xc, yc = pc[:, 0], pc[:, 1]
    x2, y2 = p2[:, 0], p2[:, 1]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        m_cm = -(x2 - x1) / (y2 - y1)  # Eq 4.3
        dy = yc - y1
        x_m = (dy**2 + x1**2 - xc**2 - 2.0 * m_cm * xc * dy) / (2.0 * (x1 - xc - m_cm * dy))  # Eq 4.4
        y_m = m_cm * (x_m - xc) + yc  # Eq 4.2
        r = np.hypot(x_m - x1, y_m - y1)
    return np.stack([x_m, y_m], axis=-1), r


def circle_circumcircle(p1: np.ndarray, pc: np.ndarray, p2: np.ndarray) -> tuple:
    """Exact circle through three points (inf radius when collinear)."""
    ax, ay = p1[:, 0], p1[:, 1]
    bx, by = pc[:, 0], pc[:, 1]
    cx, cy = p2[:, 0], p2[:, 1]
    d = 2.0 * (ax * (by - cy) + bx * (cy - ay) + cx * (ay - by))
    a2, b2, c2 = ax * ax + ay * ay, bx * bx + by * by, cx * cx + cy * cy
    with np.errstate(divide="ignore", invalid="ignore"):
        ux = (a2 * (by - cy) + b2 * (cy - ay) + c2 * (ay - by)) / d
        uy = (a2 * (cx - bx) + b2 * (ax - cx) + c2 * (bx - ax)) / d
        r = np.hypot(ux - ax, uy - ay)
    return np.stack([ux, uy], axis=-1), r


def circle_least_squares(points: np.ndarray, group_id: np.ndarray, n_groups: int) -> tuple:
    """Algebraic (Kasa) least-squares circle per group, vectorised with bincount sums."""
    x, y = points[:, 0], points[:, 1]

    def sums(*cols: np.ndarray) -> np.ndarray:  # per-group sums of several columns in one bincount
        k = len(cols)
        idx = (group_id[:, None] * k + np.arange(k)[None, :]).ravel()
        return np.bincount(idx, weights=np.stack(cols, axis=1).ravel(), minlength=k * n_groups).reshape(n_groups, k)

    s0 = sums(np.ones_like(x), x, y)
    n = s0[:, 0]
    # Centre the data per group for conditioning.
    with np.errstate(divide="ignore", invalid="ignore"):
        mx, my = s0[:, 1] / n, s0[:, 2] / n
    u, v = x - mx[group_id], y - my[group_id]
    uu, vv = u * u, v * v
    s1 = sums(uu, vv, u * v, uu * u, vv * v, u * vv, v * uu)
    suu, svv, suv, suuu, svvv, suvv, svuu = (s1[:, j] for j in range(7))
    det = suu * svv - suv * suv
    b1 = 0.5 * (suuu + suvv)
    b2 = 0.5 * (svvv + svuu)
    with np.errstate(divide="ignore", invalid="ignore"):
        uc = (b1 * svv - b2 * suv) / det
        vc = (b2 * suu - b1 * suv) / det
        r = np.sqrt(uc * uc + vc * vc + (suu + svv) / n)
    return np.stack([uc + mx, vc + my], axis=-1), r


def circle_geometric(points: np.ndarray, group_id: np.ndarray, n_groups: int, iterations: int = 3) -> tuple:
    """Geometric least-squares circle per group (min sum (|p - c| - r)^2), Gauss-Newton from the Kasa fit.

    The algebraic (Kasa) fit underestimates the radius of a short, noisy arc (a 0.11 m cone seen
    under N(0, 0.06 m) noise fits at ~0.09-0.10 m); the geometric fit removes part of that bias.
    Vectorised over groups: per iteration one bincount and a closed-form 3x3 solve of the normal
    equations. A group whose system is singular keeps its circle for that step.
    """
    c, r = circle_least_squares(points, group_id, n_groups)
    x, y = points[:, 0], points[:, 1]
    ok = np.isfinite(r) & np.all(np.isfinite(c), axis=1)
    cx, cy, rr = np.where(ok, c[:, 0], 0.0), np.where(ok, c[:, 1], 0.0), np.where(ok, r, 1.0)
    n = np.bincount(group_id, minlength=n_groups).astype(np.float64)
    idx8 = (group_id[:, None] * 8 + np.arange(8)[None, :]).ravel()  # one bincount for the 8 per-group sums
    for _ in range(int(iterations)):  # a fixed handful of iterations, vectorised over all groups
        dx, dy = x - cx[group_id], y - cy[group_id]
        d = np.hypot(dx, dy)
        safe = np.where(d > 0, d, 1.0)
        ux, uy = np.where(d > 0, dx / safe, 0.0), np.where(d > 0, dy / safe, 0.0)
        e = d - rr[group_id]
        cols = np.stack([ux * ux, uy * uy, ux * uy, ux, uy, ux * e, uy * e, e], axis=1)
        sm = np.bincount(idx8, weights=cols.ravel(), minlength=8 * n_groups).reshape(n_groups, 8)
        # J = [-ux, -uy, -1]; normal equations (J^T J) delta = -J^T e with the symmetric
        # J^T J = [[A, B, C], [B, D, E], [C, E, n]], solved in closed form (adjugate / determinant).
        a_, d_, b_, c_, e_ = sm[:, 0], sm[:, 1], sm[:, 2], sm[:, 3], sm[:, 4]
        f_ = n
        g0, g1, g2 = sm[:, 5], sm[:, 6], sm[:, 7]
        c00, c01, c02 = d_ * f_ - e_ * e_, c_ * e_ - b_ * f_, b_ * e_ - c_ * d_
        c11, c12, c22 = a_ * f_ - c_ * c_, b_ * c_ - a_ * e_, a_ * d_ - b_ * b_
        det = a_ * c00 + b_ * c01 + c_ * c02
        good = ok & np.isfinite(det) & (np.abs(det) > 1e-18)
        inv = np.where(good, 1.0 / np.where(good, det, 1.0), 0.0)
        cx = cx + (c00 * g0 + c01 * g1 + c02 * g2) * inv
        cy = cy + (c01 * g0 + c11 * g1 + c12 * g2) * inv
        rr = rr + (c02 * g0 + c12 * g1 + c22 * g2) * inv
    out_c = np.where(ok[:, None], np.stack([cx, cy], axis=-1), c)
    out_r = np.where(ok, np.abs(rr), r)
    return out_c, out_r


def group_points(
    points: np.ndarray, beam_index: np.ndarray, ranges: np.ndarray, angle_increment: float, params: GroupingParams
) -> tuple:
    """Alg 7 on the valid points (in beam order). Returns (group id per point, n_groups_all).

    A new group starts where the distance to the previous valid point exceeds the threshold
    (or, with ``split_on_invalid``, where beam indices are not adjacent).
    """
    n = len(points)
    if n == 0:
        return np.zeros(0, dtype=np.int64), 0
    gaps = np.hypot(*(np.diff(points, axis=0).T)) if n > 1 else np.zeros(0)
    if params.mode == "fixed":
        thr = params.min_distance
    else:
        r_near = np.minimum(ranges[:-1], ranges[1:])
        thr = np.maximum(params.min_distance, params.adaptive_base + params.adaptive_factor * r_near * abs(angle_increment))
    breaks = gaps > thr
    if params.split_on_invalid and n > 1:
        breaks |= np.diff(beam_index) > 1
    gid = np.concatenate([[0], np.cumsum(breaks)]).astype(np.int64)
    return gid, int(gid[-1]) + 1


def classify_scan(
    ranges: np.ndarray,
    angle_min: float,
    angle_increment: float,
    range_min: float,
    range_max: float,
    params: Optional[ClassifierParams] = None,
) -> ClassifiedScan:
    """Run Algorithms 9, 7, 12, 10, 11 on one scan. Never raises on bad ranges (NaN/inf/0 are invalid)."""
    params = params or ClassifierParams()
    r = np.asarray(ranges, dtype=np.float64).reshape(-1)
    n_beams = r.shape[0]
    angles = beam_angles(angle_min, angle_increment, n_beams)
    valid = valid_mask(r, range_min, range_max)
    all_points = np.full((n_beams, 2), np.nan)
    all_points[valid] = polar_to_cartesian(r[valid], angles[valid])

    if params.smoothing.mode != "none":
        # Group and fit on the smoothed ranges; labels, points and output scans stay the raw beams'.
        rs = median_smooth(r, valid, angle_increment, params.smoothing)
        valid = valid & valid_mask(rs, range_min, range_max)
    else:
        rs = r
    beam_index = np.flatnonzero(valid)
    pts = polar_to_cartesian(rs[beam_index], angles[beam_index]) if params.smoothing.mode != "none" \
        else all_points[beam_index]
    gid, n_all = group_points(pts, beam_index, rs[beam_index], angle_increment, params.grouping)

    sizes_all = np.bincount(gid, minlength=n_all) if n_all else np.zeros(0, dtype=np.int64)
    keep_group = sizes_all >= params.grouping.min_points
    # Renumber the kept groups 0..G-1.
    new_id = np.full(n_all, -1, dtype=np.int64)
    new_id[keep_group] = np.arange(int(keep_group.sum()))
    pgid = new_id[gid] if n_all else gid
    in_group = pgid >= 0
    G = int(keep_group.sum())

    starts_all = np.concatenate([[0], np.cumsum(sizes_all)[:-1]]).astype(np.int64) if n_all else np.zeros(0, np.int64)
    starts = starts_all[keep_group]  # index into pts
    sizes = sizes_all[keep_group]
    ends = starts + sizes - 1
    mids = starts + sizes // 2  # 0-based P[floor(N/2)], as the thesis' code (Alg 12 indexes g_i[0], g_i[1])

    centers = np.full((G, 2), np.nan)
    radii = np.full(G, np.inf)
    if G:
        p1, pc, p2 = pts[starts], pts[mids], pts[ends]
        three = sizes >= 3
        if params.circle_fit == "thesis":
            c3, r3 = circle_thesis(p1, pc, p2)
        elif params.circle_fit == "circumcircle":
            c3, r3 = circle_circumcircle(p1, pc, p2)
        elif params.circle_fit == "least_squares":
            c3, r3 = circle_least_squares(pts[in_group], pgid[in_group], G)
        else:
            c3, r3 = circle_geometric(pts[in_group], pgid[in_group], G)
        centers[three] = c3[three]
        radii[three] = r3[three]
        two = sizes == 2
        centers[two] = 0.5 * (p1[two] + p2[two])
        radii[two] = 0.5 * np.hypot(*(p2[two] - p1[two]).T)
        bad = ~np.isfinite(radii)  # NaN radius -> inf (Alg 12)
        radii[bad] = np.inf

    group_labels = assign_class(radii, params.template, sizes)
    scores = template_score(radii, params.template)

    labels = np.full(n_beams, LABEL_NONE, dtype=np.int8)
    group_of_beam = np.full(n_beams, -1, dtype=np.int64)
    if G:
        beams_in = beam_index[in_group]
        labels[beams_in] = group_labels[pgid[in_group]]
        group_of_beam[beams_in] = pgid[in_group]

    likely = np.full(n_beams, np.inf, dtype=np.float32)
    undefined = np.full(n_beams, np.inf, dtype=np.float32)
    # Alg 11 maps each point back through polar coordinates to its index; the beam index is kept
    # here directly, which is the same index without the float round trip.
    likely[labels == LABEL_LIKELY] = r[labels == LABEL_LIKELY]
    undefined[labels == LABEL_UNDEFINED] = r[labels == LABEL_UNDEFINED]

    return ClassifiedScan(
        labels=labels,
        group_of_beam=group_of_beam,
        group_start=beam_index[starts] if G else np.zeros(0, np.int64),
        group_end=beam_index[ends] if G else np.zeros(0, np.int64),
        group_size=sizes.astype(np.int64),
        centers=centers,
        radii=radii,
        scores=scores,
        group_labels=group_labels,
        likely_ranges=likely,
        undefined_ranges=undefined,
        points=all_points,
    )


def group_radii(
    ranges: np.ndarray,
    angle_min: float,
    angle_increment: float,
    range_min: float,
    range_max: float,
    grouping: Optional[GroupingParams] = None,
    circle_fit: str = "thesis",
) -> np.ndarray:
    """Radii of every group with >= min_points points (Alg 8 inner loop); non-finite radii are kept as inf."""
    params = ClassifierParams(grouping=grouping or GroupingParams(), circle_fit=circle_fit)
    return classify_scan(ranges, angle_min, angle_increment, range_min, range_max, params).radii


def template_parameters(radii: np.ndarray) -> tuple:
    """Alg 8: mean and population standard deviation of the finite radii -> (mu_r, sigma_r).

    The thesis does not say what to do with undefined fits; they are left out here.
    """
    r = np.asarray(radii, dtype=np.float64)
    r = r[np.isfinite(r)]
    if r.size == 0:
        raise ValueError("no finite group radius to compute the template from")
    mu = float(r.sum() / r.size)
    sigma = float(math.sqrt(((r - mu) ** 2).sum() / r.size))
    return mu, sigma


def pair_legs(centers: np.ndarray, scores: np.ndarray, template: TemplateParams, max_leg_distance: float = 0.6,
              single_leg_factor: float = 0.5) -> tuple:
    """People from LIKELY leg centres without a network (the "template" detection mode).

    Greedy: the two closest unpaired legs within ``max_leg_distance`` form a person at their
    midpoint; a leg left alone is a person at the leg. Confidence = mean template score of the legs
    (Eq 4.5) divided by its peak value, times ``single_leg_factor`` for a lone leg.
    Returns (xy (P, 2), confidence (P,)) in the frame of ``centers``.
    """
    c = np.asarray(centers, dtype=float).reshape(-1, 2)
    s = np.asarray(scores, dtype=float).reshape(-1)
    if c.shape[0] == 0:
        return np.zeros((0, 2)), np.zeros(0)
    peak = template.norm_factor / (template.sigma_r * math.sqrt(2.0 * math.pi))
    q = np.clip(s / peak, 0.0, 1.0)
    d = np.hypot(c[:, None, 0] - c[None, :, 0], c[:, None, 1] - c[None, :, 1])
    d[np.arange(len(c)), np.arange(len(c))] = np.inf
    free = np.ones(len(c), dtype=bool)
    xy, conf = [], []
    iu = np.triu_indices(len(c), k=1)
    order = np.argsort(d[iu], kind="stable")
    for k in order:  # pairs sorted by distance; a handful of legs per scan
        i, j = int(iu[0][k]), int(iu[1][k])
        if d[i, j] > max_leg_distance:
            break
        if free[i] and free[j]:
            free[i] = free[j] = False
            xy.append(0.5 * (c[i] + c[j]))
            conf.append(0.5 * (q[i] + q[j]))
    for i in np.flatnonzero(free):
        xy.append(c[i])
        conf.append(single_leg_factor * q[i])
    return np.asarray(xy), np.asarray(conf)
