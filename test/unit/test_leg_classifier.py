"""Template leg classifier (thesis Alg 5-13, Eq 4.1-4.5): exact values and analytic scenes."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from social_active_perception.perception import leg_classifier as lc

# TIAGo base laser, thesis Listing 5.1.
ANGLE_MIN, ANGLE_MAX, ANGLE_INC = -1.80437970161, 1.80437970161, 0.00577401509508
N_BEAMS = 626
RANGE_MIN, RANGE_MAX = 0.05, 25.0


def render(circles=(), walls=(), n=N_BEAMS, angle_min=ANGLE_MIN, inc=ANGLE_INC, max_range=RANGE_MAX):
    """Analytic ranges of circles (cx, cy, r) and infinite lines x = c (walls) seen from the origin."""
    a = angle_min + inc * np.arange(n)
    d = np.stack([np.cos(a), np.sin(a)], axis=1)
    out = np.full(n, np.inf)
    for cx, cy, r in circles:
        b = d @ np.array([cx, cy])
        disc = b * b - (cx * cx + cy * cy - r * r)
        t = b - np.sqrt(np.where(disc >= 0, disc, np.nan))
        hit = (disc >= 0) & (t > 0)
        out = np.where(hit & (t < out), t, out)
    for c in walls:
        with np.errstate(divide="ignore"):
            t = c / d[:, 0]
        hit = t > 0
        out = np.where(hit & (t < out), t, out)
    out[out > max_range] = np.inf
    return out


# ---------------------------------------------------------------- Eq 4.1-4.4 (Alg 5)
def test_thesis_circle_hand_computed_asymmetric_case():
    # P1=(0,0), PC=(1,0), P2=(3,1): m_CM = -3, x_M = (0+0-1-0)/(2(0-1-0)) = 0.5, y_M = -3(0.5-1)+0 = 1.5
    c, r = lc.circle_thesis(np.array([[0.0, 0.0]]), np.array([[1.0, 0.0]]), np.array([[3.0, 1.0]]))
    assert c[0] == pytest.approx([0.5, 1.5], abs=1e-12)
    assert r[0] == pytest.approx(math.sqrt(2.5), abs=1e-12)
    # The exact circle through the same three points: centre (0.5, 3.5), r = sqrt(12.5).
    c2, r2 = lc.circle_circumcircle(np.array([[0.0, 0.0]]), np.array([[1.0, 0.0]]), np.array([[3.0, 1.0]]))
    assert c2[0] == pytest.approx([0.5, 3.5], abs=1e-12)
    assert r2[0] == pytest.approx(math.sqrt(12.5), abs=1e-12)


@pytest.mark.parametrize("fit", ["thesis", "circumcircle"])
def test_symmetric_arc_recovers_true_circle(fit):
    cx, cy, rad = 2.0, 0.3, 0.1
    ang = np.radians([150.0, 180.0, 210.0]) + math.atan2(cy, cx)
    pts = np.stack([cx + rad * np.cos(ang), cy + rad * np.sin(ang)], axis=1)
    f = lc.circle_thesis if fit == "thesis" else lc.circle_circumcircle
    c, r = f(pts[:1], pts[1:2], pts[2:])
    assert r[0] == pytest.approx(rad, abs=1e-9)
    assert c[0] == pytest.approx([cx, cy], abs=1e-9)


def test_thesis_circle_degenerate_chord_gives_non_finite():
    # y1 == y2 makes m_CM infinite (Eq 4.3): the radius is not finite and the group gets inf (Alg 12).
    c, r = lc.circle_thesis(np.array([[0.0, 1.0]]), np.array([[1.0, 0.0]]), np.array([[2.0, 1.0]]))
    assert not np.isfinite(r[0])


def test_least_squares_circle_on_noisy_arc():
    rng = np.random.default_rng(0)
    ang = np.linspace(2.5, 3.8, 40)
    pts = np.stack([1.5 + 0.07 * np.cos(ang), -0.4 + 0.07 * np.sin(ang)], axis=1) + rng.normal(0, 1e-4, (40, 2))
    c, r = lc.circle_least_squares(pts, np.zeros(40, dtype=np.int64), 1)
    assert r[0] == pytest.approx(0.07, abs=2e-3)
    assert c[0] == pytest.approx([1.5, -0.4], abs=3e-3)


# ---------------------------------------------------------------- Eq 4.5 and the classes (Alg 12)
def test_template_score_peak_and_inf():
    t = lc.TemplateParams()
    # 0.1 / (0.0541 * sqrt(2 pi))
    assert lc.template_score(np.array([0.0666]), t)[0] == pytest.approx(0.737416414790079, rel=1e-12)
    one_sigma = lc.template_score(np.array([0.0666 + 0.0541]), t)[0]
    assert one_sigma == pytest.approx(0.737416414790079 * math.exp(-0.5), rel=1e-12)
    assert lc.template_score(np.array([np.inf]), t)[0] == 0.0


def test_class_thresholds_thesis_values():
    t = lc.TemplateParams()  # mu 0.0666, sigma 0.0541: LIKELY [0.03955, 0.09365], UNDEFINED up to 0.1207
    r = np.array([0.0666, 0.0396, 0.0936, 0.0394, 0.0938, 0.0126, 0.1206, 0.0124, 0.1208, np.inf, np.nan, -1.0])
    expected = [2, 2, 2, 1, 1, 1, 1, 0, 0, 0, 0, 0]
    assert lc.assign_class(r, t).tolist() == expected


def test_bad_template_parameters_fail_loudly():
    with pytest.raises(ValueError):
        lc.TemplateParams(sigma_r=0.0)
    with pytest.raises(ValueError):
        lc.TemplateParams(likely_sigmas=2.0, undefined_sigmas=1.0)
    with pytest.raises(ValueError, match="unknown"):
        lc.ClassifierParams.from_dict({"template": {"mu_r": 0.06}, "typo": 1})
    with pytest.raises(ValueError, match="preset"):
        lc.ClassifierParams.from_dict({"preset": "nope"})
    assert lc.ClassifierParams.from_dict({"preset": "adaptive"}).grouping.mode == "adaptive"


# ---------------------------------------------------------------- Alg 7: grouping
def test_grouping_min_two_points_and_threshold():
    pts = np.array([[1.0, 0.0], [1.0, 0.005], [1.0, 0.009], [1.0, 0.5], [1.0, 0.505], [1.0, 1.2]])
    gid, n = lc.group_points(pts, np.arange(6), np.ones(6), ANGLE_INC, lc.GroupingParams())
    assert gid.tolist() == [0, 0, 0, 1, 1, 2]
    assert n == 3


def test_split_on_invalid_option():
    # Two close points either side of an invalid beam: one group in the thesis, two with the option.
    pts = np.array([[1.0, 0.0], [1.0, 0.004], [1.0, 0.008], [1.0, 0.012]])
    beams = np.array([0, 1, 3, 4])
    g_thesis, _ = lc.group_points(pts, beams, np.ones(4), ANGLE_INC, lc.GroupingParams())
    g_split, _ = lc.group_points(pts, beams, np.ones(4), ANGLE_INC, lc.GroupingParams(split_on_invalid=True))
    assert g_thesis.tolist() == [0, 0, 0, 0]
    assert g_split.tolist() == [0, 0, 1, 1]


# ---------------------------------------------------------------- Alg 9-13 on analytic scenes
def test_leg_at_one_metre_is_likely_and_output_scans_follow_alg_10_11():
    ranges = render(circles=[(1.0, 0.0, 0.06)])
    out = lc.classify_scan(ranges, ANGLE_MIN, ANGLE_INC, RANGE_MIN, RANGE_MAX)
    assert len(out.radii) == 1
    # Eq 4.2-4.3 put the centre on the normal through the middle point: biased when the middle
    # point does not bisect the arc (here by half a beam), the exact circumcircle is not.
    assert out.radii[0] == pytest.approx(0.06, abs=0.008)
    exact = lc.classify_scan(ranges, ANGLE_MIN, ANGLE_INC, RANGE_MIN, RANGE_MAX, lc.ClassifierParams(circle_fit="circumcircle"))
    assert exact.radii[0] == pytest.approx(0.06, abs=1e-9)
    assert out.group_labels.tolist() == [lc.LABEL_LIKELY]
    assert out.centers[0] == pytest.approx([1.0, 0.0], abs=0.01)
    hit = np.isfinite(ranges)
    likely = out.labels == lc.LABEL_LIKELY
    # The grazing edge points are > 0.01 m from their neighbours: singletons, dropped (Alg 7).
    assert hit.sum() == 20 and likely.sum() == 18 and not (likely & ~hit).any()
    np.testing.assert_array_equal(out.likely_ranges[likely], ranges[likely].astype(np.float32))
    assert np.all(np.isinf(out.likely_ranges[~likely]))
    assert np.all(np.isinf(out.undefined_ranges))
    assert out.likely_ranges.dtype == np.float32 and out.likely_ranges.shape == (N_BEAMS,)


def test_thin_pole_is_undefined_and_big_drum_rejected():
    ranges = render(circles=[(1.0, 0.5, 0.02), (1.2, -0.6, 0.30)])
    out = lc.classify_scan(ranges, ANGLE_MIN, ANGLE_INC, RANGE_MIN, RANGE_MAX)
    by_y = {round(float(c[1]), 1): int(lab) for c, lab in zip(out.centers, out.group_labels)}
    assert by_y[0.5] == lc.LABEL_UNDEFINED  # r = 0.02 lies in [mu - sigma, mu - 0.5 sigma)
    assert by_y[-0.6] == lc.LABEL_REJECTED  # r = 0.30 far above mu + sigma
    assert np.isfinite(out.undefined_ranges).sum() > 0


def test_fixed_threshold_loses_far_objects_adaptive_keeps_them():
    # The thesis' 0.01 m threshold is below the beam spacing (r * 0.00577 rad) beyond ~1.73 m.
    assert 0.01 / ANGLE_INC == pytest.approx(1.7319, abs=1e-3)
    ranges = render(circles=[(3.0, 0.0, 0.07)])
    thesis = lc.classify_scan(ranges, ANGLE_MIN, ANGLE_INC, RANGE_MIN, RANGE_MAX, lc.PRESETS["thesis"])
    adaptive = lc.classify_scan(ranges, ANGLE_MIN, ANGLE_INC, RANGE_MIN, RANGE_MAX, lc.PRESETS["adaptive"])
    # At 3 m the leg's neighbouring points are 17 mm apart only near the middle, further at the edges.
    assert np.count_nonzero(thesis.labels == lc.LABEL_LIKELY) < np.count_nonzero(np.isfinite(ranges))
    assert adaptive.group_labels.tolist() == [lc.LABEL_LIKELY]
    assert adaptive.radii[0] == pytest.approx(0.07, abs=0.01)


def test_wall_is_rejected_with_adaptive_grouping():
    ranges = render(walls=[1.0])
    out = lc.classify_scan(ranges, ANGLE_MIN, ANGLE_INC, RANGE_MIN, RANGE_MAX, lc.PRESETS["adaptive"])
    assert np.count_nonzero(out.labels == lc.LABEL_LIKELY) == 0
    assert np.count_nonzero(out.labels == lc.LABEL_UNDEFINED) == 0


def test_non_physical_ranges_are_ignored():
    ranges = render(circles=[(1.0, 0.0, 0.06)])
    dirty = ranges.copy()
    dirty[:50] = np.nan
    dirty[50:60] = 0.0
    dirty[60:70] = 0.01  # below range_min
    dirty[70:80] = 30.0  # above range_max
    dirty[80:90] = -np.inf
    out = lc.classify_scan(dirty, ANGLE_MIN, ANGLE_INC, RANGE_MIN, RANGE_MAX)
    assert np.all(out.labels[:90] == lc.LABEL_NONE)
    assert out.group_labels.tolist() == [lc.LABEL_LIKELY]


def test_empty_scan():
    out = lc.classify_scan(np.zeros(0), ANGLE_MIN, ANGLE_INC, RANGE_MIN, RANGE_MAX)
    assert out.labels.shape == (0,) and out.radii.shape == (0,) and out.likely_ranges.shape == (0,)


@settings(max_examples=60, deadline=None)
@given(
    arrays(
        np.float64,
        st.integers(0, 700),
        elements=st.one_of(
            st.floats(-5, 40, allow_nan=False), st.just(np.nan), st.just(np.inf), st.just(-np.inf), st.just(0.0)
        ),
    ),
    st.sampled_from(sorted(lc.PRESETS)),
    st.sampled_from(lc.CIRCLE_FITS),
)
def test_any_ranges_never_crash_and_outputs_are_consistent(ranges, preset, fit):
    params = dataclasses.replace(lc.PRESETS[preset], circle_fit=fit)
    out = lc.classify_scan(ranges, ANGLE_MIN, ANGLE_INC, RANGE_MIN, RANGE_MAX, params)
    n = len(ranges)
    assert out.labels.shape == (n,) and out.likely_ranges.shape == (n,) and out.undefined_ranges.shape == (n,)
    assert set(np.unique(out.labels)).issubset({-1, 0, 1, 2})
    both = np.isfinite(out.likely_ranges) & np.isfinite(out.undefined_ranges)
    assert not both.any()
    valid = lc.valid_mask(ranges, RANGE_MIN, RANGE_MAX)
    assert np.all(out.labels[~valid] == lc.LABEL_NONE)
    assert np.all(np.isinf(out.likely_ranges[~valid]))
    assert np.all(out.group_size >= 2)
    assert np.all((out.radii > 0) | np.isinf(out.radii) | (out.radii == 0))


# ---------------------------------------------------------------- Alg 6, 8: template calibration
def test_template_parameters_population_std():
    mu, sigma = lc.template_parameters(np.array([0.05, 0.07, 0.09, np.inf]))
    assert mu == pytest.approx(0.07, abs=1e-15)
    assert sigma == pytest.approx(math.sqrt((0.02**2 * 2) / 3), abs=1e-15)
    with pytest.raises(ValueError):
        lc.template_parameters(np.array([np.inf]))


def test_calibration_recovers_rendered_leg_radii():
    rng = np.random.default_rng(3)
    radii = rng.uniform(0.05, 0.09, 30)
    found = []
    for rad in radii:
        ranges = render(circles=[(1.0, rng.uniform(-0.5, 0.5), rad)])
        found.append(lc.group_radii(ranges, ANGLE_MIN, ANGLE_INC, RANGE_MIN, RANGE_MAX))
    mu, sigma = lc.template_parameters(np.concatenate(found))
    assert mu == pytest.approx(radii.mean(), abs=0.004)
    assert sigma == pytest.approx(radii.std(), abs=0.004)


def test_pair_legs_midpoints_and_confidences():
    t = lc.TemplateParams()
    peak = lc.template_score(np.array([t.mu_r]), t)[0]
    centers = np.array([[1.0, 0.0], [1.0, 0.3], [3.0, 2.0]])
    scores = np.array([peak, 0.5 * peak, peak])
    xy, conf = lc.pair_legs(centers, scores, t, max_leg_distance=0.6)
    np.testing.assert_allclose(xy, [[1.0, 0.15], [3.0, 2.0]])
    np.testing.assert_allclose(conf, [0.75, 0.5])
    xy0, conf0 = lc.pair_legs(np.zeros((0, 2)), np.zeros(0), t)
    assert xy0.shape == (0, 2) and conf0.shape == (0,)
