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

import functools
import math
from dataclasses import dataclass, field
from typing import Any, Dict, Optional

import numpy as np

from social_active_perception.config_checks import (
    NON_NEGATIVE,
    POSITIVE,
    check_fields,
    choice,
    integer,
)

# Per-beam labels.
LABEL_NONE = -1  # non-physical range, or in a group with too few points
LABEL_REJECTED = 0
LABEL_UNDEFINED = 1
LABEL_LIKELY = 2
LABEL_NAMES = {LABEL_NONE: "NONE", LABEL_REJECTED: "REJECTED", LABEL_UNDEFINED: "UNDEFINED", LABEL_LIKELY: "LIKELY"}

CIRCLE_FITS = ("thesis", "circumcircle", "least_squares", "geometric")
GROUPING_MODES = ("fixed", "adaptive")
SMOOTHING_MODES = ("none", "median")
MAX_HALF_WINDOW = 100
"""Largest ``smoothing.max_half_window`` (beams): the median's work per scan is beams x (2 h + 1)."""
RULES = {
    "template": {"mu_r": POSITIVE, "sigma_r": POSITIVE, "norm_factor": POSITIVE, "likely_sigmas": NON_NEGATIVE,
                 "undefined_sigmas": NON_NEGATIVE, "likely_min_points": integer(ge=0, le=100000)},
    "grouping": {"mode": choice(*GROUPING_MODES), "min_distance": POSITIVE, "min_points": integer(ge=2, le=100000),
                 "adaptive_base": NON_NEGATIVE, "adaptive_factor": NON_NEGATIVE},
    "smoothing": {"mode": choice(*SMOOTHING_MODES), "extent": NON_NEGATIVE,
                  "max_half_window": integer(ge=0, le=MAX_HALF_WINDOW)},
}
"""Ranges of the ``~classifier/{template, grouping, smoothing}`` keys (other fields: their default's type)."""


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
        check_fields(self, "leg classifier template", RULES["template"])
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
        check_fields(self, "leg classifier grouping", RULES["grouping"])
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
        check_fields(self, "leg classifier smoothing", RULES["smoothing"])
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
        for section in ("template", "grouping", "smoothing"):
            if not isinstance(d.get(section) or {}, dict):
                raise ValueError("leg classifier %s must be a mapping, got %r" % (section, d[section]))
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
    with np.errstate(invalid="ignore"):
        return _valid(np.asarray(ranges, dtype=np.float64), range_min, range_max)


def _valid(r: np.ndarray, range_min: float, range_max: float) -> np.ndarray:
    """:func:`valid_mask` of a float64 array, without its ``np.errstate`` (the caller's)."""
    return np.isfinite(r) & (r != 0.0) & (r >= range_min) & (r <= range_max)


def polar_to_cartesian(ranges: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """[N,2] points (x forward, y left) from ranges and angles."""
    r = np.asarray(ranges, dtype=np.float64)
    return np.stack([r * np.cos(angles), r * np.sin(angles)], axis=-1)


def template_score(radius: np.ndarray, template: TemplateParams) -> np.ndarray:
    """Eq 4.5: NORM_FACTOR * N(radius; mu_r, sigma_r) (inf radius -> 0)."""
    with np.errstate(invalid="ignore", over="ignore"):
        return _template_score(np.asarray(radius, dtype=np.float64), template)


def _template_score(r: np.ndarray, template: TemplateParams) -> np.ndarray:
    """:func:`template_score` without its ``np.errstate`` (the caller's)."""
    s = template.sigma_r
    out = template.norm_factor / (s * math.sqrt(2.0 * math.pi)) * np.exp(-((r - template.mu_r) ** 2) / (2.0 * s * s))
    return np.where(np.isfinite(r), out, 0.0)


def assign_class(radius: np.ndarray, template: TemplateParams, sizes: Optional[np.ndarray] = None) -> np.ndarray:
    """LIKELY inside mu +- likely_sigmas*sigma, UNDEFINED inside mu +- undefined_sigmas*sigma, else REJECTED.

    With ``sizes`` (points per group) a group with fewer than ``template.likely_min_points`` points
    is at most UNDEFINED (0 = the thesis' rule, sizes ignored). (A softer variant, a LIKELY band
    narrowed by ``sqrt(min(1, n / F))``, was measured and dropped: the simulator's lab people have
    legs of exactly mu_r, so their far fits stay LIKELY: 79 % at 5 m for F = 8..16.)
    """
    with np.errstate(invalid="ignore"):
        return _assign_class(np.asarray(radius, dtype=np.float64), template, sizes)


def _assign_class(r: np.ndarray, template: TemplateParams, sizes: Optional[np.ndarray] = None) -> np.ndarray:
    """:func:`assign_class` without its ``np.errstate`` (the caller's).

    A NaN or inf deviation compares False with both thresholds: REJECTED.
    """
    dev = np.abs(r - template.mu_r)
    likely = dev <= template.likely_sigmas * template.sigma_r
    if sizes is not None and template.likely_min_points > 0:
        likely &= np.asarray(sizes).reshape(r.shape) >= template.likely_min_points
    out = np.where(dev <= template.undefined_sigmas * template.sigma_r, LABEL_UNDEFINED, LABEL_REJECTED)
    return np.where(likely, LABEL_LIKELY, out).astype(np.int8)


def median_smooth(ranges: np.ndarray, valid: np.ndarray, angle_increment: float, params: SmoothingParams) -> np.ndarray:
    """Range-adaptive median of the ranges (:class:`SmoothingParams`); returns a new array.

    Only valid beams are changed; invalid beams count as ``+inf`` inside a window, so a beam whose
    window is mostly invalid becomes ``inf`` (invalid). The scan ends are padded with the edge
    value. Vectorised in one pass over all beams: every beam with ``h >= 1`` gets the scan's widest
    window ``2 k + 1`` (``k = max h``; a strided view of the padded ranges) with the slots outside
    its own half-width ``h`` set to as many ``-inf`` on the left as ``+inf`` on the right, which
    leaves the middle of the sorted row equal to the median of its ``2 h + 1`` beams (exactly the
    per-window median: measured 2x faster than one ``np.partition`` per window size).
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        return _median_smooth(np.asarray(ranges, dtype=np.float64), valid, angle_increment, params)


def _median_smooth(r: np.ndarray, valid: np.ndarray, angle_increment: float, params: SmoothingParams) -> np.ndarray:
    """:func:`median_smooth` without its ``np.errstate`` (the caller holds one)."""
    out = r.copy()
    if params.mode == "none" or params.max_half_window <= 0 or r.size < 3 or not valid.any():
        return out
    rv = np.where(valid, r, np.inf)
    h = np.floor(params.extent / (2.0 * rv * abs(angle_increment)))
    h = np.where(valid & np.isfinite(h), np.minimum(h, params.max_half_window), 0).astype(np.int64)
    k = int(h.max())
    if k == 0:
        return out
    n = r.size
    padded = np.empty(n + 2 * k)
    padded[:k] = rv[0]
    padded[k:k + n] = rv
    padded[k + n:] = rv[-1]
    sel = np.flatnonzero(h)  # beams with h = 0 are left alone
    hs = h[sel]
    step = padded.strides[0]
    # Row i: the 2k+1 beams around selected beam i (a strided view of padded, copied by [sel]).
    windows = np.ndarray((n, 2 * k + 1), dtype=np.float64, buffer=padded, strides=(step, step))[sel]
    if int(hs.min()) < k:  # beams with a narrower window: as many -inf on the left as +inf on the right
        mask, fill = _median_mask(k)
        np.copyto(windows, fill, where=mask[hs])
    windows.sort(axis=1)  # (np.partition per row is slower than a sort for rows over ~11 values)
    out[sel] = windows[:, k]
    return out


@functools.lru_cache(maxsize=None)
def _median_mask(k: int) -> tuple:
    """([k+1, 2k+1] mask of the window slots outside half-width h (row h), fill row -inf | +inf)."""
    offset = np.arange(-k, k + 1)
    mask = np.abs(offset)[None, :] > np.arange(k + 1)[:, None]
    fill = np.where(offset < 0, -np.inf, np.inf)
    mask.flags.writeable = False
    fill.flags.writeable = False
    return mask, fill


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


def _sum_rows(idx: np.ndarray, cols: np.ndarray, n_groups: int) -> np.ndarray:
    """Per-group sums of the k rows of ``cols`` [k, N] -> [k, G] in one ``np.bincount``.

    ``idx`` is :func:`_row_bins`' ``row * G + group`` array (at least k rows); each bin is summed in
    point order, as a bincount per column is (the same result to the bit). (``np.add.reduceat`` over
    the groups' segments is faster but sums pairwise: the geometric fit of near-straight groups
    (walls, radii of metres) then moves by up to 4 mm. Point-major [N, k] weights make the bincount
    itself faster, but the strided per-point arithmetic costs more than that saves.)
    """
    k, n = cols.shape
    return np.bincount(idx[:k * n], weights=cols.ravel(), minlength=k * n_groups).reshape(k, n_groups)


def _row_bins(group_id: np.ndarray, n_groups: int, rows: int) -> np.ndarray:
    """Bins ``row * G + group`` of ``rows`` rows of per-point terms, for :func:`_sum_rows`."""
    return (group_id[None, :] + n_groups * np.arange(rows)[:, None]).ravel()


def circle_least_squares(points: np.ndarray, group_id: np.ndarray, n_groups: int) -> tuple:
    """Algebraic (Kasa) least-squares circle per group, vectorised with bincount sums."""
    xy = np.ascontiguousarray(np.asarray(points, dtype=np.float64).T)
    gid = np.asarray(group_id, dtype=np.int64)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        c, r = _kasa(xy, gid, n_groups, _row_bins(gid, n_groups, 7), _group_counts(gid, n_groups))
    return c.T, r


def _group_counts(group_id: np.ndarray, n_groups: int) -> np.ndarray:
    """Points per group as float64."""
    return np.bincount(group_id, minlength=n_groups).astype(np.float64)


def _kasa(xy: np.ndarray, gid: np.ndarray, n_groups: int, idx: np.ndarray, n: np.ndarray) -> tuple:
    """Kasa fit on ``xy`` [2, N] -> (centres [2, G], radii [G]); no ``np.errstate`` (the caller's)."""
    m = _sum_rows(idx, xy, n_groups) / n  # per-group mean, to centre the data for conditioning
    uv = xy - np.take(m, gid, axis=1)
    cols = np.empty((7, uv.shape[1]))
    q = np.multiply(uv, uv, out=cols[0:2])  # uu, vv
    np.multiply(uv[0], uv[1], out=cols[2])  # uv
    np.multiply(q, uv, out=cols[3:5])  # uuu, vvv
    np.multiply(uv, q[::-1], out=cols[5:7])  # uvv, vuu
    suu, svv, suv, suuu, svvv, suvv, svuu = _sum_rows(idx, cols, n_groups)
    det = suu * svv - suv * suv
    b1 = 0.5 * (suuu + suvv)
    b2 = 0.5 * (svvv + svuu)
    uc = (b1 * svv - b2 * suv) / det
    vc = (b2 * suu - b1 * suv) / det
    r = np.sqrt(uc * uc + vc * vc + (suu + svv) / n)
    return np.stack([uc + m[0], vc + m[1]]), r


# Normal-equation cofactors of the geometric fit from the rows of the per-group sums T = [A, D, B, C,
# E, g0, g1, g2, n] (J^T J = [[A, B, C], [B, D, E], [C, E, n]]): with F = T[_COF], cofactors
# (c00, c01, c02, c11, c12, c22) = F[0] * F[1] - F[2] * F[3] (c00 = D n - E E, c01 = C E - B n,
# c02 = B E - C D, c11 = A n - C C, c12 = B C - A E, c22 = A D - B B), and the symmetric 3 x 3
# adjugate from them (row i = cofactors multiplying g0, g1, g2 in the update of cx, cy, r).
_COF = np.array([[1, 3, 2, 0, 2, 0], [8, 4, 4, 8, 3, 1], [4, 2, 3, 3, 0, 2], [4, 8, 1, 3, 4, 2]])
_ADJ = np.array([0, 1, 2, 1, 3, 4, 2, 4, 5])


def circle_geometric(points: np.ndarray, group_id: np.ndarray, n_groups: int, iterations: int = 3) -> tuple:
    """Geometric least-squares circle per group (min sum (|p - c| - r)^2), Gauss-Newton from the Kasa fit.

    The algebraic (Kasa) fit underestimates the radius of a short, noisy arc (a 0.11 m cone seen
    under N(0, 0.06 m) noise fits at ~0.09-0.10 m); the geometric fit removes part of that bias.
    Vectorised over groups: per iteration one bincount and a closed-form 3x3 solve of the normal
    equations. A group whose system is singular keeps its circle for that step.
    """
    xy = np.ascontiguousarray(np.asarray(points, dtype=np.float64).T)
    gid = np.asarray(group_id, dtype=np.int64)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        c, r = _circle_geometric(xy, gid, n_groups, _group_counts(gid, n_groups), iterations)
    return c.T, r


def _circle_geometric(xy: np.ndarray, gid: np.ndarray, n_groups: int, n: np.ndarray, iterations: int = 3) -> tuple:
    """:func:`circle_geometric` on ``xy`` [2, N], ``n`` points per group -> (centres [2, G], radii [G]).

    No ``np.errstate`` (the caller's). The same arithmetic, operation for operation, as one array
    per quantity (the results are the same to the bit), with the centre and radius of all groups in
    one [3, G] array and the per-point terms in one [8, N] array: fewer, larger numpy calls.
    """
    idx = _row_bins(gid, n_groups, 8)
    c, r = _kasa(xy, gid, n_groups, idx, n)
    ok = np.isfinite(r) & np.isfinite(c[0]) & np.isfinite(c[1])
    state = np.empty((3, n_groups))  # cx, cy, r
    np.copyto(state[0:2], np.where(ok, c, 0.0))
    state[2] = np.where(ok, r, 1.0)
    npt = xy.shape[1]
    cols = np.empty((8, npt))  # ux^2, uy^2, ux uy, ux, uy, ux e, uy e, e
    u, e = cols[3:5], cols[7]
    sums = np.empty((9, n_groups))
    sums[8] = n
    for _ in range(int(iterations)):  # a fixed handful of iterations, vectorised over all groups
        at = np.take(state, gid, axis=1)
        dxy = xy - at[0:2]
        d = np.hypot(dxy[0], dxy[1])
        np.divide(dxy, d, out=u)
        pos = d > 0
        if not pos.all():  # a point on the centre (or a non-finite circle): no direction
            u[:, ~pos] = 0.0
        np.subtract(d, at[2], out=e)
        np.multiply(u, u, out=cols[0:2])
        np.multiply(u[0], u[1], out=cols[2])
        np.multiply(u, e, out=cols[5:7])
        sums[0:8] = _sum_rows(idx, cols, n_groups)
        # J = [-ux, -uy, -1]; normal equations (J^T J) delta = -J^T e, solved in closed form
        # (adjugate / determinant).
        f = sums[_COF]
        cof = f[0] * f[1] - f[2] * f[3]
        det = sums[0] * cof[0] + sums[2] * cof[1] + sums[3] * cof[2]
        good = ok & np.isfinite(det) & (np.abs(det) > 1e-18)
        inv = np.divide(1.0, det, out=np.zeros(n_groups), where=good)  # 0: keep the circle this step
        terms = cof[_ADJ].reshape(3, 3, n_groups) * sums[5:8]  # [target, j, G]: cofactor * g_j
        state = state + ((terms[:, 0] + terms[:, 1]) + terms[:, 2]) * inv
    out_c = np.where(ok, state[0:2], c)
    out_r = np.where(ok, np.abs(state[2]), r)
    return out_c, out_r


def group_points(
    points: np.ndarray, beam_index: np.ndarray, ranges: np.ndarray, angle_increment: float, params: GroupingParams
) -> tuple:
    """Alg 7 on the valid points (in beam order). Returns (group id per point, n_groups_all).

    A new group starts where the distance to the previous valid point exceeds the threshold
    (or, with ``split_on_invalid``, where beam indices are not adjacent).
    """
    return _group_points(np.asarray(points, dtype=np.float64).T, np.asarray(beam_index), np.asarray(ranges),
                         angle_increment, params)


def _group_points(xy: np.ndarray, beam_index: np.ndarray, ranges: np.ndarray, angle_increment: float,
                  params: GroupingParams) -> tuple:
    """:func:`group_points` on ``xy`` [2, N]."""
    n = xy.shape[1]
    if n == 0:
        return np.zeros(0, dtype=np.int64), 0
    gid = np.zeros(n, dtype=np.int64)
    if n == 1:
        return gid, 1
    d = xy[:, 1:] - xy[:, :-1]
    gaps = np.hypot(d[0], d[1])
    if params.mode == "fixed":
        thr = params.min_distance
    else:
        r_near = np.minimum(ranges[:-1], ranges[1:])
        thr = np.maximum(params.min_distance, params.adaptive_base + params.adaptive_factor * r_near * abs(angle_increment))
    breaks = gaps > thr
    if params.split_on_invalid:
        breaks |= (beam_index[1:] - beam_index[:-1]) > 1
    np.cumsum(breaks, out=gid[1:])
    return gid, int(gid[-1]) + 1


_TRIG_CACHE: Dict[tuple, tuple] = {}


def _beam_trig(angle_min: float, angle_increment: float, n: int) -> tuple:
    """(cos, sin) of :func:`beam_angles`, cached per scan geometry (read-only arrays)."""
    key = (float(angle_min), float(angle_increment), int(n))
    hit = _TRIG_CACHE.get(key)
    if hit is None:
        a = beam_angles(angle_min, angle_increment, n)
        hit = (np.cos(a), np.sin(a))
        for arr in hit:
            arr.flags.writeable = False
        if len(_TRIG_CACHE) >= 16:  # a node sees one geometry; keep the cache bounded anyway
            _TRIG_CACHE.clear()
        _TRIG_CACHE[key] = hit
    return hit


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
    with np.errstate(all="ignore"):  # one errstate for the whole scan (entering one costs microseconds)
        return _classify_scan(np.asarray(ranges, dtype=np.float64).reshape(-1), angle_min, angle_increment,
                              range_min, range_max, params)


def _classify_scan(
    r: np.ndarray, angle_min: float, angle_increment: float, range_min: float, range_max: float,
    params: ClassifierParams,
) -> ClassifiedScan:
    n_beams = r.shape[0]
    cos_a, sin_a = _beam_trig(angle_min, angle_increment, n_beams)
    valid = _valid(r, range_min, range_max)  # Alg 9
    all_points = np.empty((n_beams, 2))
    r_valid = np.where(valid, r, np.nan)  # NaN points where invalid
    np.multiply(r_valid, cos_a, out=all_points[:, 0])
    np.multiply(r_valid, sin_a, out=all_points[:, 1])

    smoothed = params.smoothing.mode != "none"
    if smoothed:
        # Group and fit on the smoothed ranges; labels, points and output scans stay the raw beams'.
        rs = _median_smooth(r, valid, angle_increment, params.smoothing)
        valid = valid & _valid(rs, range_min, range_max)
    else:
        rs = r
    beam_index = np.flatnonzero(valid)
    rb = rs[beam_index]
    if smoothed:
        xy = np.empty((2, beam_index.size))  # [2, N]: contiguous rows for the fits
        np.multiply(rb, cos_a[beam_index], out=xy[0])
        np.multiply(rb, sin_a[beam_index], out=xy[1])
        pts = xy.T
    else:
        pts = all_points[beam_index]
        xy = pts.T
    gid, n_all = _group_points(xy, beam_index, rb, angle_increment, params.grouping)

    sizes_all = np.bincount(gid, minlength=n_all) if n_all else np.zeros(0, dtype=np.int64)
    keep_group = sizes_all >= params.grouping.min_points
    G = int(np.count_nonzero(keep_group))
    all_kept = G == n_all
    if all_kept:  # no renumbering needed
        pgid = gid
    else:  # renumber the kept groups 0..G-1
        new_id = np.full(n_all, -1, dtype=np.int64)
        new_id[keep_group] = np.arange(G)
        pgid = new_id[gid] if n_all else gid
    in_group = pgid >= 0

    ends_all = np.cumsum(sizes_all) - 1  # index into pts
    ends = ends_all[keep_group]
    sizes = sizes_all[keep_group]
    starts = ends - sizes + 1
    mids = starts + sizes // 2  # 0-based P[floor(N/2)], as the thesis' code (Alg 12 indexes g_i[0], g_i[1])

    if G:
        p1, pc, p2 = pts[starts], pts[mids], pts[ends]
        three = sizes >= 3  # every kept group has >= 2 points: the others have 2
        fit = params.circle_fit
        if fit == "thesis":
            c3, r3 = circle_thesis(p1, pc, p2)
        elif fit == "circumcircle":
            c3, r3 = circle_circumcircle(p1, pc, p2)
        else:
            gxy, ggid = (xy, pgid) if all_kept else (xy[:, in_group], pgid[in_group])
            gxy = np.ascontiguousarray(gxy)
            if fit == "least_squares":
                c3, r3 = _kasa(gxy, ggid, G, _row_bins(ggid, G, 7), sizes.astype(np.float64))
            else:
                c3, r3 = _circle_geometric(gxy, ggid, G, sizes.astype(np.float64))
            c3 = c3.T
        # two points: their midpoint and half their distance
        centers = np.where(three[:, None], c3, 0.5 * (p1 + p2))
        d12 = p2 - p1
        radii = np.where(three, r3, 0.5 * np.hypot(d12[:, 0], d12[:, 1]))
        radii[~np.isfinite(radii)] = np.inf  # NaN radius -> inf (Alg 12)
    else:
        centers = np.full((0, 2), np.nan)
        radii = np.full(0, np.inf)

    group_labels = _assign_class(radii, params.template, sizes)
    scores = _template_score(radii, params.template)

    labels = np.full(n_beams, LABEL_NONE, dtype=np.int8)
    group_of_beam = np.full(n_beams, -1, dtype=np.int64)
    if G:
        if all_kept:
            beams_in, ids_in = beam_index, pgid
        else:
            beams_in, ids_in = beam_index[in_group], pgid[in_group]
        labels[beams_in] = group_labels[ids_in]
        group_of_beam[beams_in] = ids_in

    likely = np.full(n_beams, np.inf, dtype=np.float32)
    undefined = np.full(n_beams, np.inf, dtype=np.float32)
    # Alg 11 maps each point back through polar coordinates to its index; the beam index is kept
    # here directly, which is the same index without the float round trip.
    is_likely = labels == LABEL_LIKELY
    is_undefined = labels == LABEL_UNDEFINED
    likely[is_likely] = r[is_likely]
    undefined[is_undefined] = r[is_undefined]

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


def pair_indices(centers: np.ndarray, max_leg_distance: float = 0.6) -> tuple:
    """Greedy leg pairing: the two closest unpaired legs within ``max_leg_distance`` (m) pair up,
    repeatedly. Returns (pairs (P, 2) int indices into ``centers``, ascending distance; singles (S,) int)."""
    c = np.asarray(centers, dtype=float).reshape(-1, 2)
    n = c.shape[0]
    free = np.ones(n, dtype=bool)
    pairs = []
    if n > 1:
        iu = np.triu_indices(n, k=1)
        d = np.hypot(c[iu[0], 0] - c[iu[1], 0], c[iu[0], 1] - c[iu[1], 1])
        order = np.argsort(d, kind="stable")
        for k in order[: int(np.searchsorted(d[order], max_leg_distance, side="right"))]:  # a handful of legs
            i, j = int(iu[0][k]), int(iu[1][k])
            if free[i] and free[j]:
                free[i] = free[j] = False
                pairs.append((i, j))
    return np.asarray(pairs, dtype=np.int64).reshape(-1, 2), np.flatnonzero(free)


MAX_PAIRED_LEGS = 512
""":func:`pair_legs` pairs at most this many legs (the best-scoring; the others stay alone): its
work is quadratic in the legs, and a scan has a few (a 626-beam scan at most 313 groups)."""


def pair_legs(centers: np.ndarray, scores: np.ndarray, template: TemplateParams, max_leg_distance: float = 0.6,
              single_leg_factor: float = 0.5) -> tuple:
    """People from LIKELY leg centres without a network (the "template" detection mode).

    Greedy (:func:`pair_indices`): the two closest unpaired legs within ``max_leg_distance`` form a
    person at their midpoint; a leg left alone is a person at the leg. Confidence = mean template
    score of the legs (Eq 4.5) divided by its peak value, times ``single_leg_factor`` for a lone leg.
    Returns (xy (P, 2), confidence (P,)) in the frame of ``centers``. Of more than
    :data:`MAX_PAIRED_LEGS` legs (a huge scan) only that many, the best-scoring, are paired.
    """
    c = np.asarray(centers, dtype=float).reshape(-1, 2)
    s = np.asarray(scores, dtype=float).reshape(-1)
    if c.shape[0] == 0:
        return np.zeros((0, 2)), np.zeros(0)
    peak = template.norm_factor / (template.sigma_r * math.sqrt(2.0 * math.pi))
    q = np.clip(s / peak, 0.0, 1.0)
    cand = np.arange(len(c))
    if len(c) > MAX_PAIRED_LEGS:  # a huge scan: pair only the best-scoring legs (bounded G x G work)
        cand = np.sort(np.argsort(-s, kind="stable")[:MAX_PAIRED_LEGS])
    pairs = cand[pair_indices(c[cand], max_leg_distance)[0]].reshape(-1, 2)
    paired = np.zeros(len(c), dtype=bool)
    paired[pairs.ravel()] = True
    singles = np.flatnonzero(~paired)
    xy = np.concatenate([0.5 * (c[pairs[:, 0]] + c[pairs[:, 1]]), c[singles]])
    conf = np.concatenate([0.5 * (q[pairs[:, 0]] + q[pairs[:, 1]]), single_leg_factor * q[singles]])
    return xy, conf
