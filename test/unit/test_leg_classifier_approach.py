"""Leg classifier options for a noisy scanner (median smoothing, geometric circle, likely_min_points)
and the presets ``denoised`` / ``approach`` beside the thesis' (Alg 5-13 stay as written)."""
from __future__ import annotations

import dataclasses
import math
import os

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from test_leg_classifier import ANGLE_INC, ANGLE_MIN, N_BEAMS, RANGE_MAX, RANGE_MIN, render

from social_active_perception.perception import leg_classifier as lc

CONFIG = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "config", "leg_classifier.yaml")


def classify(ranges, preset):
    return lc.classify_scan(ranges, ANGLE_MIN, ANGLE_INC, RANGE_MIN, RANGE_MAX, lc.PRESETS[preset])


# ---------------------------------------------------------------- the thesis preset is untouched
def test_thesis_preset_is_the_thesis():
    t = lc.PRESETS["thesis"]
    assert t == lc.ClassifierParams()
    assert (t.template.mu_r, t.template.sigma_r, t.template.norm_factor) == (0.0666, 0.0541, 0.1)
    assert (t.template.likely_sigmas, t.template.undefined_sigmas, t.template.likely_min_points) == (0.5, 1.0, 0)
    assert (t.grouping.mode, t.grouping.min_distance, t.grouping.min_points) == ("fixed", 0.01, 2)
    assert t.circle_fit == "thesis" and t.smoothing.mode == "none"


def test_new_presets_keep_the_thesis_template():
    for name in ("denoised", "approach"):
        p = lc.PRESETS[name]
        assert (p.template.mu_r, p.template.sigma_r, p.template.likely_sigmas) == (0.0666, 0.0541, 0.5)
        assert p.smoothing == lc.SmoothingParams(mode="median", extent=0.1, max_half_window=10)
        assert p.circle_fit == "geometric" and p.grouping.adaptive_base == 0.1
    assert lc.PRESETS["approach"].template.likely_min_points == 8
    assert lc.PRESETS["denoised"].template.likely_min_points == 0


# ---------------------------------------------------------------- median smoothing
def test_median_window_is_range_adaptive_and_removes_a_spike():
    sm = lc.SmoothingParams(mode="median", extent=0.06, max_half_window=5)
    # h = floor(0.06 / (2 * r * 0.01)): 3 beams each side at 1 m, 1 at 2 m, 0 at 10 m
    r = np.ones(30)
    r[10] = 0.5  # a noisy beam in front (h = 5) and one behind (1.1 m: h = 2)
    r[20] = 1.1
    out = lc.median_smooth(r, np.ones(30, dtype=bool), 0.01, sm)
    np.testing.assert_array_equal(out, np.ones(30))
    jumped = np.ones(30)
    jumped[10] = 5.0  # h is the beam's own range's: at 5 m h = 0, the beam is left as it is
    np.testing.assert_array_equal(lc.median_smooth(jumped, np.ones(30, dtype=bool), 0.01, sm), jumped)
    far = np.full(30, 10.0)
    far[10] = 12.0
    np.testing.assert_array_equal(lc.median_smooth(far, np.ones(30, dtype=bool), 0.01, sm), far)
    assert lc.median_smooth(r, np.ones(30, dtype=bool), 0.01, lc.SmoothingParams()) is not r  # a copy
    np.testing.assert_array_equal(lc.median_smooth(r, np.ones(30, dtype=bool), 0.01, lc.SmoothingParams()), r)


def test_median_keeps_steps_and_wide_pulses_and_erases_narrow_ones():
    sm = lc.SmoothingParams(mode="median", extent=0.06, max_half_window=5)  # h = 3 at 1 m
    step = np.r_[np.ones(15), np.full(15, 2.0)]
    np.testing.assert_array_equal(lc.median_smooth(step, np.ones(30, dtype=bool), 0.01, sm), step)
    bg = np.ones(40)
    wide = bg.copy()
    wide[10:14] = 0.9  # 4 = h + 1 beams: kept exactly
    np.testing.assert_array_equal(lc.median_smooth(wide, np.ones(40, dtype=bool), 0.01, sm), wide)
    narrow = bg.copy()
    narrow[10:13] = 0.9  # 3 beams < h + 1: erased (a thin pole narrower than extent / 2)
    np.testing.assert_array_equal(lc.median_smooth(narrow, np.ones(40, dtype=bool), 0.01, sm), bg)


def test_median_leaves_invalid_beams_and_invalidates_a_lone_point():
    sm = lc.SmoothingParams(mode="median", extent=0.06, max_half_window=5)
    r = np.full(20, np.inf)
    r[5] = 1.0  # alone among invalid beams: its window is mostly +inf
    r[12] = np.nan
    valid = lc.valid_mask(r, RANGE_MIN, RANGE_MAX)
    out = lc.median_smooth(r, valid, 0.01, sm)
    assert np.isinf(out[5]) and np.isnan(out[12]) and np.all(np.isinf(np.delete(out, [12])))


# ---------------------------------------------------------------- geometric circle
def test_geometric_circle_exact_on_two_batched_arcs_and_degenerate_group():
    a1 = np.linspace(2.0, 4.0, 12)
    a2 = np.linspace(2.5, 3.5, 5)
    g1 = np.stack([2.0 + 0.07 * np.cos(a1), 0.5 + 0.07 * np.sin(a1)], axis=1)
    g2 = np.stack([1.0 + 0.11 * np.cos(a2), -1.0 + 0.11 * np.sin(a2)], axis=1)
    line = np.stack([np.full(4, 3.0), np.arange(4.0)], axis=1)  # collinear: no circle
    pts = np.vstack([g1, g2, line])
    gid = np.r_[np.zeros(12), np.ones(5), np.full(4, 2)].astype(np.int64)
    c, r = lc.circle_geometric(pts, gid, 3)
    assert r[:2] == pytest.approx([0.07, 0.11], abs=1e-9)
    np.testing.assert_allclose(c[:2], [[2.0, 0.5], [1.0, -1.0]], atol=1e-9)
    assert not np.isfinite(r[2])


def test_geometric_circle_removes_most_of_the_algebraic_fits_noise_bias():
    # A 0.11 m cone seen over +-69 deg with N(0, 0.02 m) range noise, 300 draws (seeded).
    rng = np.random.default_rng(1)
    ang = np.linspace(math.pi - 1.2, math.pi + 1.2, 15)
    clean = np.stack([2.0 + 0.11 * np.cos(ang), 0.11 * np.sin(ang)], axis=1)
    kasa, geo = [], []
    gid = np.zeros(15, dtype=np.int64)
    for _ in range(300):  # loop over draws
        rr = np.hypot(clean[:, 0], clean[:, 1])
        pts = clean * ((rr + rng.normal(0.0, 0.02, 15)) / rr)[:, None]
        kasa.append(lc.circle_least_squares(pts, gid, 1)[1][0])
        geo.append(lc.circle_geometric(pts, gid, 1)[1][0])
    assert np.median(kasa) < 0.095  # algebraic: ~15 % too small
    assert abs(np.median(geo) - 0.11) < 0.008
    assert abs(np.median(geo) - 0.11) < 0.5 * abs(np.median(kasa) - 0.11)


# ---------------------------------------------------------------- likely_min_points
def test_likely_min_points_caps_small_groups_at_undefined():
    t = lc.TemplateParams(likely_min_points=8)
    r = np.array([0.0666, 0.0666, 0.0666, 0.11, 0.5])
    sizes = np.array([7, 8, 20, 3, 30])
    assert lc.assign_class(r, t, sizes).tolist() == [1, 2, 2, 1, 0]
    assert lc.assign_class(r, t).tolist() == [2, 2, 2, 1, 0]  # without sizes: the thesis' rule
    assert lc.assign_class(r, lc.TemplateParams(), sizes).tolist() == [2, 2, 2, 1, 0]
    with pytest.raises(ValueError):
        lc.TemplateParams(likely_min_points=-1)
    with pytest.raises(ValueError):
        lc.TemplateParams(likely_min_points=2.5)


# ---------------------------------------------------------------- presets on analytic scenes
def test_noiseless_leg_at_1_m_and_4_m():
    # r = 0.06 m: 20 beams hit it at 1 m, 6 at 4 m (0.33 deg/beam).
    near, far = render(circles=[(1.0, 0.0, 0.06)]), render(circles=[(4.0, 0.0, 0.06)])
    assert np.isfinite(near).sum() == 20 and np.isfinite(far).sum() == 6
    for preset in ("denoised", "approach"):
        out = classify(near, preset)
        assert out.group_size.tolist() == [20] and out.group_labels.tolist() == [lc.LABEL_LIKELY]
        # the median flattens the two edge beams a little: 0.0665 instead of 0.06
        assert out.radii[0] == pytest.approx(0.06, abs=0.007)
        assert np.count_nonzero(out.labels == lc.LABEL_LIKELY) == 20
        np.testing.assert_array_equal(out.likely_ranges[np.isfinite(near)], near[np.isfinite(near)].astype(np.float32))
    d4 = classify(far, "denoised")
    assert d4.group_size.tolist() == [6] and d4.group_labels.tolist() == [lc.LABEL_LIKELY]
    assert d4.radii[0] == pytest.approx(0.06, abs=0.007)
    a4 = classify(far, "approach")  # 6 points < likely_min_points 8: the far leg is UNDEFINED
    assert a4.group_size.tolist() == [6] and a4.group_labels.tolist() == [lc.LABEL_UNDEFINED]
    assert np.count_nonzero(a4.labels == lc.LABEL_UNDEFINED) == 6
    a2 = classify(render(circles=[(2.0, 0.0, 0.06)]), "approach")  # 10 points: LIKELY again
    assert a2.group_size.tolist() == [10] and a2.group_labels.tolist() == [lc.LABEL_LIKELY]


def _leg_shares(d, preset, draws=50):
    clean = render(circles=[(d, 0.0, 0.0666)], walls=[d + 2.0])
    leg = np.isfinite(render(circles=[(d, 0.0, 0.0666)]))
    rng = np.random.default_rng(0)
    likely = undefined = wall = 0
    for _ in range(draws):  # loop over noisy scans
        out = classify(clean + rng.normal(0.0, 0.06, clean.shape), preset)
        likely += int((out.labels[leg] == lc.LABEL_LIKELY).sum())
        undefined += int((out.labels[leg] == lc.LABEL_UNDEFINED).sum())
        wall += int((out.labels[~leg] == lc.LABEL_LIKELY).sum())
    n = draws * leg.sum()
    return likely / n, undefined / n, wall / draws


def test_under_006_noise_adaptive_goes_the_wrong_way_and_approach_rises():
    # A 0.0666 m leg 2 m in front of a wall, N(0, 0.06 m) range noise (the simulator's default).
    ad_near, _, ad_wall = _leg_shares(1.0, "adaptive")
    ad_far, _, _ = _leg_shares(5.0, "adaptive")
    assert ad_near < 0.15 < 0.4 < ad_far  # measured 0.07 at 1 m, 0.50 at 5 m: fragments near
    assert ad_wall > 50  # the noisy wall breaks into LIKELY fragments (measured 107 points/scan)
    ap_near, _, ap_wall = _leg_shares(1.0, "approach")
    ap_mid, _, _ = _leg_shares(3.0, "approach")
    ap_far, ap_far_u, _ = _leg_shares(5.0, "approach")
    assert ap_far == 0.0 and ap_far_u > 0.7  # 4 beams: UNDEFINED
    assert ap_mid > 0.7 and ap_near > 0.9  # measured 0.80 at 3 m, 0.98 at 1 m
    assert ap_wall <= 1.0


# ---------------------------------------------------------------- parameters and config
def test_from_dict_smoothing_and_errors():
    p = lc.ClassifierParams.from_dict({"preset": "approach"})
    assert p == lc.PRESETS["approach"]
    q = lc.ClassifierParams.from_dict({"preset": "approach", "smoothing": {"extent": 0.2},
                                       "template": {"likely_min_points": 5}})
    assert q.smoothing.extent == 0.2 and q.smoothing.mode == "median" and q.template.likely_min_points == 5
    with pytest.raises(ValueError, match="bad leg classifier parameter"):
        lc.ClassifierParams.from_dict({"smoothing": {"window": 3}})
    with pytest.raises(ValueError):
        lc.SmoothingParams(mode="gauss")
    with pytest.raises(ValueError):
        lc.SmoothingParams(extent=-0.1)
    with pytest.raises(ValueError):
        lc.SmoothingParams(max_half_window=1.5)
    with pytest.raises(ValueError):
        lc.ClassifierParams(circle_fit="ransac")


def test_node_config_does_not_override_the_preset():
    # perception.launch loads config/leg_classifier.yaml and then sets ~classifier/preset from its
    # arg: the file's own keys must not silently turn the preset back into the thesis values
    # (they did: grouping/mode fixed and circle_fit thesis made `preset:=adaptive` the thesis).
    with open(CONFIG, encoding="utf-8") as f:
        cfg = yaml.safe_load(f)["classifier"]
    assert lc.ClassifierParams.from_dict(cfg) == lc.PRESETS[cfg["preset"]]
    for name in lc.PRESETS:
        assert lc.ClassifierParams.from_dict(dict(cfg, preset=name)) == lc.PRESETS[name]


def test_all_fits_with_smoothing_handle_bad_ranges():
    r = render(circles=[(1.0, 0.0, 0.06), (2.0, 0.5, 0.11)], walls=[3.0])
    r[::7] = np.nan
    r[3::11] = 0.0
    for fit in lc.CIRCLE_FITS:
        p = dataclasses.replace(lc.PRESETS["approach"], circle_fit=fit)
        out = lc.classify_scan(r, ANGLE_MIN, ANGLE_INC, RANGE_MIN, RANGE_MAX, p)
        assert np.all(out.labels[~lc.valid_mask(r, RANGE_MIN, RANGE_MAX)] == lc.LABEL_NONE)
        assert np.all(out.group_size >= 2)
        np.testing.assert_array_equal(np.isfinite(out.points[:, 0]), lc.valid_mask(r, RANGE_MIN, RANGE_MAX))


# ---------------------------------------------------------------- pinned outputs on analytic scenes
def _median_per_window_size(r, valid, inc, sm):
    """Reference median: one np.median per half-window size h (the filter's definition, loop over sizes)."""
    rv = np.where(valid, r, np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        h = np.floor(sm.extent / (2.0 * rv * abs(inc)))
    h = np.where(valid & np.isfinite(h), np.minimum(h, sm.max_half_window), 0).astype(int)
    out = np.array(r, dtype=float)
    padded = np.pad(rv, sm.max_half_window, mode="edge")
    for k in range(1, sm.max_half_window + 1):  # loop over window sizes, not beams
        sel = np.flatnonzero(h == k)
        idx = sel[:, None] + sm.max_half_window + np.arange(-k, k + 1)[None, :]
        out[sel] = np.median(padded[idx], axis=1)
    return out


def test_denoised_and_approach_pin_a_ring_arc_and_a_far_leg():
    # Two objects the median leaves exactly as they are, so the fits are pure geometry:
    # - beams 100..159 at exactly 2 m: an arc of the circle of radius 2 m round the laser (a window
    #   of constant ranges has that range as its median; h = 4 at 2 m, 60 beams >> h + 1);
    # - a leg (r = mu_r = 0.0666 m) at 9.5 m centred on beam 400: h = floor(0.1 / (2 * 9.5 * inc)) = 0,
    #   so no smoothing; it subtends +-asin(0.0666 / 9.5) = +-0.0070 rad, i.e. beams 399..401.
    ranges = np.full(N_BEAMS, np.inf)
    ranges[100:160] = 2.0
    a400 = ANGLE_MIN + 400 * ANGLE_INC
    leg = render(circles=[(9.5 * math.cos(a400), 9.5 * math.sin(a400), 0.0666)])
    assert np.flatnonzero(np.isfinite(leg)).tolist() == [399, 400, 401]
    ranges[399:402] = leg[399:402]
    t = lc.PRESETS["denoised"].template
    peak = t.norm_factor / (t.sigma_r * math.sqrt(2.0 * math.pi))  # Eq 4.5 at r = mu_r
    for preset, leg_label in (("denoised", lc.LABEL_LIKELY), ("approach", lc.LABEL_UNDEFINED)):  # 3 < 8 points
        out = classify(ranges, preset)
        assert out.group_start.tolist() == [100, 399] and out.group_end.tolist() == [159, 401]
        assert out.group_size.tolist() == [60, 3]
        assert out.radii[0] == pytest.approx(2.0, abs=1e-9)
        np.testing.assert_allclose(out.centers[0], [0.0, 0.0], atol=1e-9)
        assert out.radii[1] == pytest.approx(0.0666, abs=1e-6)
        np.testing.assert_allclose(out.centers[1], [9.5 * math.cos(a400), 9.5 * math.sin(a400)], atol=1e-6)
        assert out.group_labels.tolist() == [lc.LABEL_REJECTED, leg_label]
        assert out.scores[1] == pytest.approx(peak, rel=1e-6)
        assert out.scores[0] == pytest.approx(lc.template_score(np.array([2.0]), t)[0], rel=1e-6)
        assert np.all(out.labels[100:160] == lc.LABEL_REJECTED) and np.all(out.labels[399:402] == leg_label)
        kept = out.likely_ranges if leg_label == lc.LABEL_LIKELY else out.undefined_ranges
        np.testing.assert_array_equal(kept[399:402], leg[399:402].astype(np.float32))
        assert np.isinf(np.delete(kept, [399, 400, 401])).all()


def test_denoised_fit_of_a_noiseless_leg_at_2_m_without_smoothing_is_the_circle():
    # The preset's grouping + geometric fit on the 12 exact points of a 0.0666 m leg at 2 m (the
    # median alone moves the edge beams, see test_noiseless_leg_at_1_m_and_4_m).
    scan = render(circles=[(2.0, 0.3, 0.0666)])
    p = dataclasses.replace(lc.PRESETS["denoised"], smoothing=lc.SmoothingParams())
    out = lc.classify_scan(scan, ANGLE_MIN, ANGLE_INC, RANGE_MIN, RANGE_MAX, p)
    assert out.group_size.tolist() == [np.isfinite(scan).sum()] and out.group_size[0] >= 10
    assert out.radii[0] == pytest.approx(0.0666, abs=1e-6)
    np.testing.assert_allclose(out.centers[0], [2.0, 0.3], atol=1e-6)
    assert out.group_labels.tolist() == [lc.LABEL_LIKELY]


@settings(max_examples=60, deadline=None)
@given(
    arrays(np.float64, 80, elements=st.one_of(st.floats(0.0, 12.0), st.sampled_from([np.inf, np.nan, 0.0]))),
    st.floats(0.0, 0.4),
    st.integers(0, 10),
)
def test_one_pass_median_equals_the_per_window_size_median(r, extent, max_half):
    sm = lc.SmoothingParams(mode="median", extent=extent, max_half_window=max_half)
    valid = lc.valid_mask(r, RANGE_MIN, RANGE_MAX)
    np.testing.assert_array_equal(lc.median_smooth(r, valid, ANGLE_INC, sm), _median_per_window_size(r, valid, ANGLE_INC, sm))


def test_geometric_and_least_squares_fits_do_not_need_sorted_group_ids():
    rng = np.random.default_rng(3)
    pts = rng.normal(size=(40, 2))
    gid = np.repeat(np.arange(5), 8)
    perm = rng.permutation(40)
    for fit in (lc.circle_geometric, lc.circle_least_squares):
        c, r = fit(pts, gid, 5)
        c2, r2 = fit(pts[perm], gid[perm], 5)
        np.testing.assert_allclose(r2, r, rtol=1e-9)
        np.testing.assert_allclose(c2, c, rtol=1e-9, atol=1e-12)
