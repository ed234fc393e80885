"""Scan sanitising and metric cutouts: the input representation of DROW3 / DR-SPAAM.

For every *centre* beam ``i`` (every ``stride``-th beam of the scan) a cutout is a fixed-size
1D window of the scan around that beam, whose *angular* extent is chosen so that it spans a
fixed *metric* width at the centre's range (Beyer et al. 2018 "DROW", kept by Jia et al. 2020
"DR-SPAAM")::

    half_angle_i = arctan(0.5 * window_width / max(r_i, 1 cm))
    phi_ik       = phi_i - half_angle_i + k * 2 * half_angle_i / (P - 1),   k = 0 .. P-1

The scan is resampled at the ``P`` angles ``phi_ik`` (linear interpolation between beams, or,
when the window holds more beams than ``P`` -- close objects -- by *area sampling*: the window is
sampled at ``s * P`` nearest beams and every ``s`` consecutive samples are averaged). Samples
outside the scanner's field of view get the padding value. The values are then clipped to
``r_i +- window_depth`` and normalised to ``(value - r_i) / window_depth`` in ``[-1, 1]``.

Published DR-SPAAM/DROW3 settings (``base_dr_spaam_drow_cfg.yaml`` of
VisualComputingInstitute/2D_lidar_person_detection): ``P = 56``, ``window_width = 1.0 m``,
``window_depth = 0.5 m``, padding 29.99 m, area mode on. They are :data:`PUBLISHED_CUTOUT`.

Because the window is defined in metres, the same network works on any angular resolution /
beam count / field of view: only the number of beams per window changes, and the resampling
to ``P`` points absorbs it. All angles are in the scan's own frame (e.g. ``base_laser_link``),
radians, counter-clockwise from the x axis; ranges in metres.

Work per scan (issue 16): the area sampling takes ``s * P`` samples for *every* area window, with
``s`` set by the widest window of the scan, which holds about half the scan for a centre at 1 cm
on a 360 deg scanner: unbounded, that is quadratic in the beam count (a 16,000-beam scan: 7.5 s
and 3.8 GB). ``s * P`` is therefore capped at ``max_window_samples`` (:data:`MAX_WINDOW_SAMPLES`,
``config/detector.yaml``): a window holding more beams is then sampled at ``s * P`` evenly spaced
nearest beams instead of all of them (no scan of up to 4096 beams over >= 350 deg reaches the cap,
so their cutouts are unchanged), and the area windows are processed in chunks of at most
:data:`AREA_CHUNK_SAMPLES` samples. Work and memory are then linear in the beam count. The
detector also refuses scans of more than ``max_beams`` beams (:func:`check_scan_size`).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Dict, Optional

import numpy as np

from social_active_perception.config_checks import POSITIVE, check_mapping, integer

FAR_RANGE = 29.99
"""Range (m) written for 'no return' beams and out-of-FoV samples (the published padding value)."""

MAX_BEAMS = 4096
"""Default bound on the beams of one scan the detector accepts (``config/detector.yaml`` ``max_beams``);
larger scans are skipped with a reason (:func:`check_scan_size`). Real 2D scanners have 500-3200."""
MAX_WINDOW_SAMPLES = 2048
"""Default bound on the samples of one area-mode window, ``s * P`` (``config/detector.yaml``
``max_window_samples``). A TIAGo scan needs 560 at most (626 beams, a centre at range_min 0.05 m)."""
AREA_CHUNK_SAMPLES = 1 << 20
"""Area-mode windows are resampled in chunks of at most this many samples (about 32 MB of arrays)."""


def check_scan_size(num_beams: int, max_beams: int = MAX_BEAMS) -> Optional[str]:
    """None when a scan of ``num_beams`` beams is within ``max_beams``, else the one-line reason
    ``"scan has N beams > max_beams M: skipped"``."""
    if int(num_beams) > int(max_beams):
        return "scan has %d beams > max_beams %d: skipped" % (int(num_beams), int(max_beams))
    return None


def check_work_limits(max_beams: Any, max_window_samples: Any, num_points: int) -> None:
    """Raise ValueError unless ``max_beams`` is an integer >= 1 and ``max_window_samples`` an integer
    >= ``num_points`` (one sample per cutout point) or None (unbounded: the published, quadratic work)."""
    if isinstance(max_beams, bool) or not isinstance(max_beams, (int, np.integer)) or max_beams < 1:
        raise ValueError("max_beams must be an integer >= 1, got %r" % (max_beams,))
    if max_window_samples is None:
        return
    if (isinstance(max_window_samples, bool) or not isinstance(max_window_samples, (int, np.integer))
            or max_window_samples < num_points):
        raise ValueError("max_window_samples must be an integer >= num_points (%d), got %r"
                         % (num_points, max_window_samples))


def area_oversampling(max_span: float, num_points: int, max_window_samples: Optional[int] = MAX_WINDOW_SAMPLES) -> int:
    """Samples per cutout point ``s`` of the area mode: ``ceil(max_span / P)`` beams of the widest
    window per point, capped so that ``s * P <= max_window_samples`` (None: uncapped)."""
    s = int(math.ceil(float(max_span) / num_points))
    if max_window_samples is not None:
        s = min(s, max(1, int(max_window_samples) // num_points))
    return max(1, s)


@dataclass(frozen=True)
class CutoutConfig:
    """Cutout geometry. Defaults are the published DR-SPAAM / DROW3 values."""

    num_points: int = 56
    """P, samples per cutout."""
    window_width: float = 1.0
    """Metric width (m) of the window at the centre's range."""
    window_depth: float = 0.5
    """Half depth (m): values are clipped to centre +- depth and divided by it."""
    padding: float = FAR_RANGE
    """Range (m) used for samples outside the field of view."""
    area_mode: bool = True
    """Average over oversampled nearest beams when the window holds more than P beams."""

    def to_dict(self) -> Dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: Optional[Dict[str, Any]]) -> CutoutConfig:
        data = dict(data or {})
        known = {k: data[k] for k in cls.__dataclass_fields__ if k in data}
        check_mapping(known, cls, "cutout", CUTOUT_RULES)
        cfg = cls(**known)
        if cfg.num_points < 2:
            raise ValueError("num_points must be >= 2, got %d" % cfg.num_points)
        if cfg.window_width <= 0 or cfg.window_depth <= 0:
            raise ValueError("window_width and window_depth must be > 0")
        return cfg


CUTOUT_RULES = {"num_points": integer(ge=2, le=4096), "window_width": POSITIVE, "window_depth": POSITIVE,
                "padding": POSITIVE}
"""Ranges of the ``cutout:`` keys (checked by :meth:`CutoutConfig.from_dict`)."""

PUBLISHED_CUTOUT = CutoutConfig()


def sanitize_ranges(
    ranges: Any,
    range_min: Optional[float] = None,
    range_max: Optional[float] = None,
    fill: float = FAR_RANGE,
) -> np.ndarray:
    """Return a float32 copy of ``ranges`` where every non-physical value is ``fill``.

    Non-physical: NaN, +-inf, ``<= 0``, ``< range_min`` or ``> range_max`` (when given). They are
    all 'no return' beams for the detector; ``fill`` defaults to :data:`FAR_RANGE` (29.99 m, the
    published padding), i.e. "nothing within reach", rather than ``range_max``, because
    ``range_max`` can be a valid reading of a real wall (e.g. 25 m on TIAGo). Either value gives
    the same normalised cutout for any centre closer than ``fill - window_depth``.
    Use :func:`valid_mask` to know which beams were real.
    """
    r = np.array(ranges, dtype=np.float64, copy=True).reshape(-1)
    bad = ~valid_mask(r, range_min, range_max)
    r[bad] = fill
    return r.astype(np.float32)


def valid_mask(ranges: Any, range_min: Optional[float] = None, range_max: Optional[float] = None) -> np.ndarray:
    """Boolean mask of physical ranges (finite, > 0 and inside [range_min, range_max] when given)."""
    r = np.asarray(ranges, dtype=np.float64).reshape(-1)
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(r) & (r > 0.0)
        if range_min is not None and np.isfinite(range_min):
            ok &= r >= float(range_min)
        if range_max is not None and np.isfinite(range_max):
            ok &= r <= float(range_max)
    return ok


def scan_angles(angle_min: float, angle_increment: float, num_beams: int) -> np.ndarray:
    """Beam angles (rad) of a LaserScan: ``angle_min + i * angle_increment``, float64."""
    return float(angle_min) + float(angle_increment) * np.arange(int(num_beams), dtype=np.float64)


def center_indices(num_beams: int, stride: int = 1) -> np.ndarray:
    """Indices of the beams the network runs on: every ``stride``-th beam, starting at 0."""
    if stride < 1:
        raise ValueError("stride must be >= 1, got %r" % stride)
    return np.arange(0, int(num_beams), int(stride), dtype=np.int64)


def cutout_half_angles(center_ranges: Any, window_width: float = PUBLISHED_CUTOUT.window_width) -> np.ndarray:
    """Half angular extent (rad) of the window of a centre at range ``r``: ``arctan(w / 2 / max(r, 0.01))``."""
    r = np.asarray(center_ranges, dtype=np.float64)
    return np.arctan(0.5 * float(window_width) / np.maximum(r, 1e-2))


def cutout_sample_angles(
    center_ranges: Any, center_angles: Any, cfg: CutoutConfig = PUBLISHED_CUTOUT, num_samples: Optional[int] = None
) -> np.ndarray:
    """Angles (rad) at which each centre's window is sampled: shape ``(n_centres, num_samples)``.

    ``num_samples`` defaults to ``cfg.num_points``; the first and last sample lie at
    ``phi_i -+ half_angle_i`` (the window edges).
    """
    n = cfg.num_points if num_samples is None else int(num_samples)
    half = cutout_half_angles(center_ranges, cfg.window_width)[:, None]
    steps = np.arange(n, dtype=np.float64)[None, :] * (2.0 * half / (n - 1))
    return np.asarray(center_angles, dtype=np.float64)[:, None] - half + steps


def _prepare_angles(angles: np.ndarray):
    """Return (increasing angles, flipped?, periodic?) for a monotonic beam-angle array."""
    a = np.asarray(angles, dtype=np.float64).reshape(-1)
    flip = a.size > 1 and a[-1] < a[0]
    if flip:
        a = a[::-1]
    if a.size > 1:
        inc = (a[-1] - a[0]) / (a.size - 1)
        periodic = bool(a.size * inc >= 2.0 * math.pi - 1e-6)
    else:
        periodic = False
    return a, flip, periodic


def scan_cutouts(
    ranges: Any,
    angles: Any,
    stride: int = 1,
    cfg: CutoutConfig = PUBLISHED_CUTOUT,
    center_ranges: Any = None,
    centers: Any = None,
    max_window_samples: Optional[int] = MAX_WINDOW_SAMPLES,
) -> np.ndarray:
    """Normalised cutouts of one scan, shape ``(n_centres, cfg.num_points)``, float32 in [-1, 1].

    Args:
        ranges: ``(N,)`` ranges (m), sanitised (:func:`sanitize_ranges`); any remaining
            non-finite value is treated as the padding range.
        angles: ``(N,)`` beam angles (rad), strictly monotonic (increasing or decreasing), any
            spacing; a scan whose beams cover 360 deg is treated as periodic (windows wrap).
        stride: run on every ``stride``-th beam (centres :func:`center_indices`).
        cfg: window geometry.
        center_ranges: ``(N,)`` ranges that define the centres and the window size; default
            ``ranges``. Pass the *latest* scan here to cut an *older* scan of the same scanner at
            the latest scan's windows (DROW3 temporal stacking, the published ``fixed=False``).
        max_window_samples: cap of the area mode's samples per window (module docstring); None =
            uncapped (the published code; work quadratic in the beam count).

    Cutouts are ordered like the centres (the caller's beam order); the samples inside a cutout
    always run along *increasing* angle, so a scanner with a negative increment shows the network
    the same (not mirrored) world, and the regressed offsets keep their meaning.
    """
    r = np.asarray(ranges, dtype=np.float64).reshape(-1)
    r = np.where(np.isfinite(r), r, cfg.padding)
    a_in = np.asarray(angles, dtype=np.float64).reshape(-1)
    if r.shape != a_in.shape:
        raise ValueError("ranges and angles differ in length: %d vs %d" % (r.size, a_in.size))
    rc_all = r if center_ranges is None else np.asarray(center_ranges, dtype=np.float64).reshape(-1)
    rc_all = np.where(np.isfinite(rc_all), rc_all, cfg.padding)
    if rc_all.shape != r.shape:
        raise ValueError("center_ranges must have the length of ranges")
    if r.size == 0 or (centers is not None and np.size(centers) == 0):
        return np.zeros((0, cfg.num_points), dtype=np.float32)

    idx = center_indices(r.size, stride) if centers is None else np.asarray(centers, dtype=np.int64).reshape(-1)
    rc = rc_all[idx]
    phic = a_in[idx]

    a, flip, periodic = _prepare_angles(a_in)
    rr = r[::-1] if flip else r
    n = rr.size
    # Fractional beam index of a sample angle, on the increasing-angle copy of the scan.
    if periodic:
        a_ext = np.concatenate([a, [a[0] + 2.0 * math.pi]])
        i_ext = np.arange(n + 1, dtype=np.float64)
    else:
        a_ext = a
        i_ext = np.arange(n, dtype=np.float64)

    def frac_index(ang: np.ndarray):
        if periodic:
            ang = a[0] + np.mod(ang - a[0], 2.0 * math.pi)
            out = np.zeros(ang.shape, dtype=bool)
        else:
            out = (ang < a[0]) | (ang > a[-1])
        if n == 1:
            return np.zeros(ang.shape), out | (ang != a[0])
        return np.interp(ang, a_ext, i_ext), out

    def take(fi: np.ndarray) -> np.ndarray:
        lo = np.floor(fi).astype(np.int64)
        w = fi - lo
        lo_c = np.mod(lo, n) if periodic else np.clip(lo, 0, n - 1)
        hi_c = np.mod(lo + 1, n) if periodic else np.clip(lo + 1, 0, n - 1)
        return rr[lo_c] + w * (rr[hi_c] - rr[lo_c])

    P = cfg.num_points
    ang = cutout_sample_angles(rc, phic, cfg)  # (C, P)
    fi, outbound = frac_index(ang)
    ct = take(fi)

    if cfg.area_mode and n > 1:
        # beams inside each window (at the mean angular spacing), as in the published code
        span = 2.0 * cutout_half_angles(rc, cfg.window_width) / ((a[-1] - a[0]) / (n - 1))
        area = span > P
        if np.any(area):
            s = area_oversampling(float(np.max(span[area])), P, max_window_samples)
            rows = np.flatnonzero(area)
            per_chunk = max(1, AREA_CHUNK_SAMPLES // (s * P))
            for k in range(0, rows.size, per_chunk):  # loop over chunks of windows (bounded memory)
                sel = rows[k:k + per_chunk]
                ang_a = cutout_sample_angles(rc[sel], phic[sel], cfg, num_samples=s * P)
                fi_a, _ = frac_index(ang_a)
                near = np.rint(fi_a).astype(np.int64)
                near = np.mod(near, n) if periodic else np.clip(near, 0, n - 1)
                ct[sel] = rr[near].reshape(-1, P, s).mean(axis=2)

    ct[outbound] = cfg.padding
    lo_b = (rc - cfg.window_depth)[:, None]
    hi_b = (rc + cfg.window_depth)[:, None]
    ct = np.minimum(np.maximum(ct, lo_b), hi_b)
    ct = (ct - rc[:, None]) / cfg.window_depth
    return np.ascontiguousarray(ct, dtype=np.float32)


def sequence_cutouts(
    ranges_seq: Any,
    angles: Any,
    stride: int = 1,
    cfg: CutoutConfig = PUBLISHED_CUTOUT,
    fixed: bool = True,
    max_window_samples: Optional[int] = MAX_WINDOW_SAMPLES,
) -> np.ndarray:
    """Cutouts of ``T`` consecutive scans of one scanner: shape ``(n_centres, T, P)``.

    ``ranges_seq`` is ``(T, N)`` oldest first. ``fixed=True`` (published DR-SPAAM setting): every
    scan is cut around its own points. ``fixed=False`` (published DROW3 temporal setting): every
    scan is cut at the latest scan's windows.
    """
    seq = np.asarray(ranges_seq, dtype=np.float64)
    if seq.ndim != 2:
        raise ValueError("ranges_seq must be (T, N)")
    cen = None if fixed else seq[-1]
    return np.stack([scan_cutouts(s, angles, stride, cfg, center_ranges=cen, max_window_samples=max_window_samples)
                     for s in seq], axis=1)
