"""Cutout geometry (DROW / DR-SPAAM metric windows), sanitising, resolution independence."""
from __future__ import annotations

import math

import numpy as np
import pytest

from social_active_perception.perception.dr_spaam.cutouts import (
    FAR_RANGE,
    PUBLISHED_CUTOUT,
    CutoutConfig,
    center_indices,
    cutout_half_angles,
    cutout_sample_angles,
    sanitize_ranges,
    scan_angles,
    scan_cutouts,
    sequence_cutouts,
    valid_mask,
)


def raycast(angles: np.ndarray, boxes) -> np.ndarray:
    """Ranges of rays from the origin against a wall x = 3 m and front faces x = xb, |y - yc| <= h."""
    a = np.asarray(angles, dtype=np.float64)
    r = np.full(a.shape, np.inf)
    c = np.cos(a)
    with np.errstate(divide="ignore", invalid="ignore"):
        wall = np.where(c > 1e-9, 3.0 / c, np.inf)
        r = np.minimum(r, wall)
        for xb, yc, h in boxes:
            t = np.where(c > 1e-9, xb / c, np.inf)
            y = t * np.sin(a)
            hit = np.abs(y - yc) <= h
            r = np.where(hit, np.minimum(r, t), r)
    return r


def test_published_defaults():
    assert PUBLISHED_CUTOUT.num_points == 56
    assert PUBLISHED_CUTOUT.window_width == 1.0
    assert PUBLISHED_CUTOUT.window_depth == 0.5
    assert PUBLISHED_CUTOUT.padding == pytest.approx(29.99)
    assert PUBLISHED_CUTOUT.area_mode is True


def test_window_spans_one_metre_at_the_centre_range():
    for r in (0.5, 2.0, 7.3):
        ang = cutout_sample_angles(np.array([r]), np.array([0.3]))[0]
        half = math.atan(0.5 / r)
        assert ang.shape == (56,)
        assert ang[0] == pytest.approx(0.3 - half, abs=1e-12)
        assert ang[-1] == pytest.approx(0.3 + half, abs=1e-12)
        # chord at depth r between the two edge rays = 2 r tan(half) = window_width
        assert 2 * r * math.tan(0.5 * (ang[-1] - ang[0])) == pytest.approx(1.0, abs=1e-12)
        assert np.allclose(np.diff(ang), 2 * half / 55)


def test_half_angle_clamps_range_at_1cm():
    assert cutout_half_angles(np.array([0.0]))[0] == pytest.approx(math.atan(50.0))


@pytest.mark.parametrize("area_mode", [True, False])
def test_known_window_values(area_mode):
    # 0.05 deg beams over +-90 deg; wall at 3 m; a box face at 2.8 m for angles in [0.05, 0.10] rad
    angles = np.radians(np.arange(-90.0, 90.0 + 1e-9, 0.05))
    ranges = np.full(angles.shape, 3.0)
    box = (angles >= 0.05) & (angles <= 0.10)
    ranges[box] = 2.8
    i0 = int(np.argmin(np.abs(angles)))  # centre beam at angle 0, range 3
    cfg = CutoutConfig(area_mode=area_mode)
    ct = scan_cutouts(ranges, angles, cfg=cfg)
    assert ct.shape == (angles.size, 56) and ct.dtype == np.float32
    samp = cutout_sample_angles(np.array([3.0]), np.array([angles[i0]]), cfg)[0]
    step = math.radians(0.05) + (samp[1] - samp[0])
    inside = (samp > 0.05 + step) & (samp < 0.10 - step)
    outside = (samp < 0.05 - step) | (samp > 0.10 + step)
    assert inside.sum() >= 5 and outside.sum() >= 40
    assert np.allclose(ct[i0][inside], (2.8 - 3.0) / 0.5, atol=1e-6)
    assert np.allclose(ct[i0][outside], 0.0, atol=1e-6)


def test_clipping_and_padding():
    angles = np.radians(np.arange(-45.0, 45.0 + 1e-9, 0.25))
    ranges = np.full(angles.shape, 3.0)
    ranges[np.abs(angles) < 0.02] = 0.5  # much nearer than the window depth
    ct = scan_cutouts(ranges, angles, cfg=CutoutConfig(area_mode=False))
    i_near = int(np.argmin(np.abs(angles - 0.05)))  # centre at 3 m beside the near object
    samp = cutout_sample_angles(np.array([3.0]), np.array([angles[i_near]]))[0]
    assert np.all(ct[i_near][np.abs(samp) < 0.01] == -1.0)  # clipped to centre - depth
    # first beam: the left half of its window lies outside the field of view -> padding -> +1
    samp0 = cutout_sample_angles(np.array([3.0]), np.array([angles[0]]))[0]
    out = samp0 < angles[0]
    assert out.sum() == 28  # 56 samples symmetric about the centre: 28 on each side
    assert np.all(ct[0][out] == 1.0)
    assert np.all(np.abs(ct) <= 1.0)


def test_stride_selects_every_kth_centre():
    angles = scan_angles(-1.0, 0.01, 201)
    ranges = 2.0 + np.sin(np.arange(201) * 0.1)
    full = scan_cutouts(ranges, angles, stride=1)
    s3 = scan_cutouts(ranges, angles, stride=3)
    assert np.array_equal(center_indices(201, 3), np.arange(0, 201, 3))
    assert s3.shape == (67, 56)
    assert np.array_equal(full[::3], s3)


def test_decreasing_angles_give_the_same_cutouts():
    angles = scan_angles(-1.0, 0.01, 201)
    ranges = raycast(angles, [(2.0, 0.3, 0.1)])
    up = scan_cutouts(ranges, angles)
    down = scan_cutouts(ranges[::-1], angles[::-1])
    assert np.allclose(up[::-1], down, atol=1e-6)


def test_periodic_scan_wraps():
    n = 720
    angles = scan_angles(-math.pi, 2 * math.pi / n, n)
    ranges = np.full(n, 4.0)
    ranges[:3] = 3.8  # object right after the seam
    ct = scan_cutouts(ranges, angles)
    # the last beam's window wraps over the seam and sees the object (no padding)
    assert np.all(ct[-1] <= 0.0)
    assert ct[-1].min() == pytest.approx(-0.4, abs=1e-6)


@pytest.mark.parametrize("n,fov_deg", [(768, 270.0), (626, 207.0), (512, 180.0), (1440, 360.0 - 0.25)])
def test_cutouts_are_metric_across_resolutions(n, fov_deg):
    """The same scene at different beam counts / FoVs gives the same cutout at the same angle."""
    inc = math.radians(fov_deg) / (n - 1) if fov_deg < 359 else 2 * math.pi / n
    half = n // 2
    angles = (np.arange(n) - half) * inc  # beam ``half`` points straight ahead
    boxes = [(2.5, 0.15, 0.06), (2.5, -0.2, 0.06)]  # two 'legs' in front of a wall
    ranges = sanitize_ranges(raycast(angles, boxes))
    ct = scan_cutouts(ranges, angles)[half]
    # analytic cutout: the true range at each sample angle, clipped and normalised
    samp = cutout_sample_angles(np.array([ranges[half]]), np.array([0.0]))[0]
    truth = (np.clip(sanitize_ranges(raycast(samp, boxes)), ranges[half] - 0.5, ranges[half] + 0.5) - ranges[half]) / 0.5
    # away from depth edges (one beam + one sample spacing) the cutout equals the scene
    edges = np.flatnonzero(np.abs(np.diff(truth)) > 0.05)
    near_edge = np.zeros(56, dtype=bool)
    tol_ang = inc + (samp[1] - samp[0])
    for e in edges:
        near_edge |= np.abs(samp - 0.5 * (samp[e] + samp[e + 1])) <= tol_ang
    assert (~near_edge).sum() >= 30
    assert np.max(np.abs(ct[~near_edge] - truth[~near_edge])) < 0.01


def test_sanitize_replaces_non_physical_ranges():
    r = [1.0, np.inf, -np.inf, np.nan, 0.0, -2.0, 0.02, 30.0, 5.0]
    out = sanitize_ranges(r, range_min=0.05, range_max=25.0)
    assert out.dtype == np.float32
    assert np.allclose(out, [1.0, FAR_RANGE, FAR_RANGE, FAR_RANGE, FAR_RANGE, FAR_RANGE, FAR_RANGE, FAR_RANGE, 5.0])
    assert valid_mask(r, 0.05, 25.0).tolist() == [True, False, False, False, False, False, False, False, True]
    assert sanitize_ranges(r, fill=25.0)[1] == 25.0


def test_sequence_cutouts_fixed_and_latest_centred():
    angles = scan_angles(-0.5, 0.01, 101)
    s0 = np.full(101, 2.0)
    s1 = np.full(101, 3.0)
    fixed = sequence_cutouts(np.stack([s0, s1]), angles, fixed=True)
    latest = sequence_cutouts(np.stack([s0, s1]), angles, fixed=False)
    assert fixed.shape == latest.shape == (101, 2, 56)
    inner = slice(30, -30)  # windows inside the field of view (no padding)
    assert np.allclose(fixed[inner], 0.0)  # each scan about its own (flat) points
    assert np.allclose(latest[inner, 0, :], -1.0)  # older scan 1 m nearer than the latest: clipped
    assert np.allclose(latest[inner, 1, :], 0.0)


def test_non_finite_ranges_are_treated_as_padding():
    angles = scan_angles(-0.5, 0.01, 101)
    r = np.full(101, 2.0)
    r[40:45] = np.inf
    r[60] = np.nan
    ct = scan_cutouts(r, angles)
    assert np.all(np.isfinite(ct))
    assert np.allclose(ct, scan_cutouts(sanitize_ranges(r), angles), atol=1e-6)


def test_empty_and_mismatched_input():
    assert scan_cutouts([], []).shape == (0, 56)
    with pytest.raises(ValueError):
        scan_cutouts([1.0, 2.0], [0.0])
    one = scan_cutouts([2.0], [0.0])
    assert one.shape == (1, 56)
    assert np.all(np.abs(one) <= 1.0)
