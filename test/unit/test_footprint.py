"""Footprint (outline) shape of a detection in a still window's median scan: perception/footprint.py."""
from __future__ import annotations

import math

import numpy as np
import pytest

from social_active_perception.perception.footprint import (
    FootprintConfig,
    circle_fit,
    footprint_fit,
    footprint_rms,
    median_ranges,
    segment_labels,
)
from social_active_perception.sim.geometry.raycast import wall_and_circles_ranges

# the TIAGo laser of the simulator: 626 beams over +-1.804 rad
ANGLES = np.linspace(-1.80437970161, 1.80437970161, 626)
CFG = FootprintConfig()


def two_legs(centre, spacing=0.2, radius=0.0666, across=True):
    """Two leg circles ``spacing`` apart, side by side as seen from the laser (``across``) or one behind the other."""
    cx, cy = centre
    bearing = math.atan2(cy, cx)
    if across:
        ux, uy = -math.sin(bearing), math.cos(bearing)
    else:
        ux, uy = math.cos(bearing), math.sin(bearing)
    h = 0.5 * spacing
    return np.array([[cx + h * ux, cy + h * uy, radius], [cx - h * ux, cy - h * uy, radius]])


def rms_at(ranges, centre, cfg=CFG, agreement=None):
    return float(footprint_rms(ranges, ANGLES, np.array([centre]), cfg, agreement)[0])


# ---------------------------------------------------------------- median scan
def test_median_ranges_is_the_per_beam_median_and_needs_half_of_the_returns():
    scans = np.array([[1.0, np.inf, 2.0, np.inf],
                      [1.2, np.inf, np.inf, 3.0],
                      [1.1, 5.0, 2.2, np.inf]])
    med, agreement = median_ranges(scans, agree=0.15)
    # beam 0: median of 1.0, 1.2, 1.1; beam 2: 2 of 3 returns -> median 2.1; beams 1, 3: 1 of 3 -> a miss
    assert med[0] == pytest.approx(1.1) and med[2] == pytest.approx(2.1)
    assert np.isinf(med[1]) and np.isinf(med[3])
    assert agreement[0] == pytest.approx(1.0)  # all within 0.15 m of 1.1
    assert agreement[2] == pytest.approx(2.0 / 3.0)  # the miss does not agree
    assert agreement[1] == 0.0


def test_median_ranges_rejects_a_single_scan_vector():
    with pytest.raises(ValueError):
        median_ranges(np.ones(10))


def test_median_of_noisy_scans_cuts_the_noise_by_about_sqrt_s():
    rng = np.random.default_rng(0)
    truth = np.full(2000, 3.0)
    scans = truth[None, :] + rng.normal(0.0, 0.06, size=(10, 2000))
    med, agreement = median_ranges(scans)
    # the median of 10 Gaussian samples has a standard deviation ~ 1.25 sigma / sqrt(10) = 0.024 m
    assert 0.018 < float(np.std(med - truth)) < 0.030
    assert float(agreement.mean()) > 0.97  # 0.15 m is 2.5 sigma


# ---------------------------------------------------------------- geometry helpers
def test_circle_fit_recovers_an_exact_circle():
    t = np.linspace(-1.0, 1.0, 20)
    pts = np.column_stack([2.0 + 0.11 * np.cos(t + math.pi), 0.5 + 0.11 * np.sin(t + math.pi)])
    cx, cy, r, rms = circle_fit(pts)
    assert (cx, cy, r) == pytest.approx((2.0, 0.5, 0.11), abs=1e-9)
    assert rms < 1e-9


def test_circle_fit_needs_three_points():
    with pytest.raises(ValueError):
        circle_fit(np.zeros((2, 2)))


def test_segment_labels_split_at_gaps():
    pts = np.array([[1.0, 0.0], [1.0, 0.05], [1.0, 0.10], [1.0, 0.5], [1.0, 0.55]])
    assert segment_labels(pts, 0.15).tolist() == [0, 0, 0, 1, 1]
    assert segment_labels(np.zeros((0, 2)), 0.15).tolist() == []


# ---------------------------------------------------------------- footprint
def test_a_cone_is_one_clean_circle():
    ranges = wall_and_circles_ranges(ANGLES, wall_x=6.0, circles=[[2.0, 0.3, 0.11]]).astype(float)
    assert rms_at(ranges, (2.0, 0.3)) < 1e-6


def test_two_legs_side_by_side_are_not_a_circle():
    ranges = wall_and_circles_ranges(ANGLES, wall_x=6.0, circles=two_legs((2.0, 0.3))).astype(float)
    value = rms_at(ranges, (2.0, 0.3))
    # two arcs 0.2 m apart: well above the median-scan noise (~0.02 m) and inside the default band
    assert 0.03 <= value <= 0.045


def test_legs_in_line_hide_each_other_and_look_round():
    # seen exactly from the side, the nearer leg hides the other one: one circle, as a cone
    ranges = wall_and_circles_ranges(ANGLES, wall_x=6.0, circles=two_legs((2.0, 0.0), across=False)).astype(float)
    assert rms_at(ranges, (2.0, 0.0)) < 1e-6


def test_footprint_fit_gives_the_circle_radius_when_the_rms_is_a_number():
    circles = np.vstack([[[2.0, 0.6, 0.11]], two_legs((2.5, -0.5), across=False)])
    ranges = wall_and_circles_ranges(ANGLES, wall_x=3.0, circles=circles).astype(float)
    fit = footprint_fit(ranges, ANGLES, np.array([[2.0, 0.6], [2.5, -0.5], [3.0, 1.5], [1.0, -1.5]]))
    assert fit.shape == (4, 2)
    assert fit[0] == pytest.approx([0.0, 0.11], abs=1e-6)  # a cone: exact circle of its radius
    assert fit[1] == pytest.approx([0.0, 0.0666], abs=1e-6)  # legs in line: the nearer leg's radius
    assert math.isinf(fit[2, 0]) and math.isnan(fit[2, 1])  # on the wall: no radius
    assert np.isnan(fit[3]).all()  # nothing there: unknown
    np.testing.assert_array_equal(footprint_rms(ranges, ANGLES, np.array([[2.0, 0.6]])), fit[:1, 0])


def test_noisy_median_scan_tells_one_leg_from_a_cone_and_a_pole_by_radius():
    # noise-free objects seen through 10-scan windows of the simulator's noise (0.06 m), 100 windows each:
    # the Kasa radius is biased low by the noise, but one leg (0.0666 m), a cone (0.11 m) and a pole
    # (0.03 m) stay apart at 1.5-3 m - the band [0.04, 0.06] of config/policy.yaml
    rng = np.random.default_rng(2)
    for distance in (1.5, 3.0):
        radii = {}
        for name, r in (("leg", 0.0666), ("cone", 0.11), ("pole", 0.03)):
            clean = wall_and_circles_ranges(ANGLES, wall_x=6.0, circles=[[distance, 0.0, r]]).astype(float)
            values = []
            for _ in range(100):
                med, agreement = median_ranges(clean[None, :] + rng.normal(0.0, 0.06, size=(10, len(ANGLES))))
                values.append(footprint_fit(med, ANGLES, np.array([[distance, 0.0]]), CFG, agreement)[0, 1])
            v = np.array(values)
            radii[name] = v[np.isfinite(v)]
        leg_in = np.mean((radii["leg"] >= 0.04) & (radii["leg"] <= 0.06))
        assert leg_in > 0.8, (distance, leg_in)
        assert np.mean((radii["cone"] >= 0.04) & (radii["cone"] <= 0.06)) < 0.05
        if len(radii["pole"]) > 10:  # at 3 m a pole has < 5 beams: unknown
            assert np.mean((radii["pole"] >= 0.04) & (radii["pole"] <= 0.06)) < 0.1


def test_a_detection_on_a_wall_is_larger_than_a_person():
    ranges = wall_and_circles_ranges(ANGLES, wall_x=3.0).astype(float)
    assert math.isinf(rms_at(ranges, (3.0, 0.2)))


def test_a_person_beside_a_pole_keeps_only_its_legs():
    legs = two_legs((2.0, 0.0))
    pole = [[2.0, 0.42, 0.03]]  # 0.42 m from the centre: inside the 0.3 m radius of the detection's side
    ranges = wall_and_circles_ranges(ANGLES, wall_x=6.0, circles=np.vstack([legs, pole])).astype(float)
    alone = wall_and_circles_ranges(ANGLES, wall_x=6.0, circles=legs).astype(float)
    assert rms_at(ranges, (2.0, 0.15)) == pytest.approx(rms_at(alone, (2.0, 0.15)))


def test_a_leg_hidden_whole_leaves_a_clean_circle():
    # documented limitation: a pole that hides the left leg whole, with background between its shadow
    # and the right leg, leaves one round leg - it counts as round, against the person (conservative)
    ranges = wall_and_circles_ranges(ANGLES, wall_x=6.0,
                                     circles=np.vstack([two_legs((2.5, 0.0)), [[1.5, 0.06, 0.05]]])).astype(float)
    assert rms_at(ranges, (2.5, 0.0)) < 1e-6


def test_unknown_when_far_hidden_cut_or_smeared():
    # farther than max_range
    far = wall_and_circles_ranges(ANGLES, wall_x=9.0, circles=two_legs((4.0, 0.0))).astype(float)
    assert math.isnan(rms_at(far, (4.0, 0.0)))
    # a nearer pole right beside the visible outline cuts it
    hidden = wall_and_circles_ranges(ANGLES, wall_x=6.0,
                                     circles=np.vstack([two_legs((2.5, 0.0)), [[1.5, 0.0, 0.05]]])).astype(float)
    assert math.isnan(rms_at(hidden, (2.5, 0.0)))
    # at the edge of the field of view
    edge_angle = ANGLES[-1]
    centre = (2.0 * math.cos(edge_angle), 2.0 * math.sin(edge_angle))
    cut = wall_and_circles_ranges(ANGLES, circles=[[centre[0], centre[1], 0.11]]).astype(float)
    assert math.isnan(rms_at(cut, centre))
    # the beams disagreed over the window (something moved through)
    ranges = wall_and_circles_ranges(ANGLES, wall_x=6.0, circles=two_legs((2.0, 0.3))).astype(float)
    assert math.isnan(rms_at(ranges, (2.0, 0.3), agreement=np.full(len(ANGLES), 0.5)))
    assert not math.isnan(rms_at(ranges, (2.0, 0.3), agreement=np.ones(len(ANGLES))))
    # nothing near the centre
    assert math.isnan(rms_at(ranges, (1.0, -1.0)))


def test_bad_input():
    ranges = np.full(len(ANGLES), np.inf)
    assert math.isnan(rms_at(ranges, (2.0, 0.0)))  # no returns at all
    assert footprint_rms(ranges, ANGLES, np.zeros((0, 2))).shape == (0,)
    assert math.isnan(rms_at(wall_and_circles_ranges(ANGLES, wall_x=3.0).astype(float), (np.nan, 0.0)))
    with pytest.raises(ValueError):
        footprint_rms(ranges[:-1], ANGLES, np.zeros((1, 2)))
    with pytest.raises(ValueError):
        FootprintConfig(radius=0.0)
    with pytest.raises(ValueError):
        FootprintConfig(min_points=2)
    with pytest.raises(ValueError):
        FootprintConfig(min_agreement=1.5)


def test_noisy_median_scan_separates_a_cone_from_two_legs():
    # the simulator's noise (0.06 m) over a 10-scan window, 200 windows each
    rng = np.random.default_rng(1)
    cone = wall_and_circles_ranges(ANGLES, wall_x=6.0, circles=[[2.5, 0.0, 0.11]]).astype(float)
    legs = wall_and_circles_ranges(ANGLES, wall_x=6.0, circles=two_legs((2.5, 0.0))).astype(float)
    values = {"cone": [], "legs": []}
    for _ in range(200):
        for name, clean in (("cone", cone), ("legs", legs)):
            med, agreement = median_ranges(clean[None, :] + rng.normal(0.0, 0.06, size=(10, len(ANGLES))))
            values[name].append(rms_at(med, (2.5, 0.0), agreement=agreement))
    cone_v, legs_v = np.array(values["cone"]), np.array(values["legs"])
    assert np.isfinite(cone_v).mean() > 0.9 and np.isfinite(legs_v).mean() > 0.9
    in_band = lambda v: float(np.mean((v >= 0.03) & (v <= 0.045)))  # noqa: E731
    assert in_band(legs_v[np.isfinite(legs_v)]) > 0.5
    assert in_band(cone_v[np.isfinite(cone_v)]) < 0.05
