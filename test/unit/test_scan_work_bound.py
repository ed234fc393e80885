"""The work per scan is bounded (issue 16: one 100,000-beam scan stalled dr_spaam_node for 43.5 s at
15 GB): the cutouts' memory is linear in the beam count, the detector refuses scans of more than
``max_beams`` beams, the footprint and the leg pairing are bounded too, and normal scans give the
same outputs, bit for bit, as the unbounded code."""
from __future__ import annotations

import math
import tracemalloc

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from social_active_perception.perception import footprint as fp
from social_active_perception.perception import leg_classifier as lc
from social_active_perception.perception.dr_spaam import cutouts
from social_active_perception.perception.dr_spaam.cutouts import (
    MAX_BEAMS,
    MAX_WINDOW_SAMPLES,
    PUBLISHED_CUTOUT,
    area_oversampling,
    check_scan_size,
    cutout_half_angles,
    sanitize_ranges,
    scan_cutouts,
)
from social_active_perception.perception.dr_spaam.detector import Detector
from social_active_perception.sim.simulator import Simulator

P = PUBLISHED_CUTOUT.num_points


def _scan(n, fov, near_share, rng):
    """n beams over fov rad; a share of the beams at 1-10 cm (the widest windows), the rest 0.5-20 m."""
    a = np.linspace(-0.5 * fov, 0.5 * fov, n, endpoint=fov < 2 * math.pi - 1e-9)
    r = rng.uniform(0.5, 20.0, n)
    near = rng.random(n) < near_share
    r[near] = rng.uniform(0.01, 0.1, int(near.sum()))
    return r.astype(np.float32), a


def _widest_span(r, a):
    inc = (a[-1] - a[0]) / (len(a) - 1)
    return float(np.max(2.0 * cutout_half_angles(r, PUBLISHED_CUTOUT.window_width) / inc))


@settings(max_examples=60, deadline=None)
@given(span=st.floats(0.0, 1e6), limit=st.integers(P, 100000))
def test_property_area_oversampling_is_capped(span, limit):
    s = area_oversampling(span, P, limit)
    assert 1 <= s and s * P <= max(limit, P)
    if math.ceil(span / P) * P <= limit:  # a window within the cap keeps the published sampling
        assert s == max(1, math.ceil(span / P))


@settings(max_examples=12, deadline=None)
@given(n=st.integers(2, 12000), fov=st.floats(0.5, 2 * math.pi), near=st.floats(0.0, 1.0), seed=st.integers(0, 99))
def test_property_cutout_memory_is_linear_in_the_beams(n, fov, near, seed):
    r, a = _scan(n, fov, near, np.random.default_rng(seed))
    tracemalloc.start()
    try:
        ct = scan_cutouts(r, a)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert ct.shape == (n, P) and ct.dtype == np.float32 and np.all(np.abs(ct) <= 1.0)
    # ~10 arrays of (n, P) float64 plus one chunk of area windows (AREA_CHUNK_SAMPLES samples)
    bound = 12 * 8 * P * n + 48 * cutouts.AREA_CHUNK_SAMPLES
    assert peak <= bound, (peak, bound)


@settings(max_examples=25, deadline=None)
@given(n=st.integers(2, 2000), fov=st.floats(0.5, 2 * math.pi), near=st.floats(0.0, 0.3), seed=st.integers(0, 99),
       stride=st.integers(1, 4))
def test_property_scans_within_the_cap_are_bit_identical_to_the_unbounded_cutouts(n, fov, near, seed, stride):
    r, a = _scan(n, fov, near, np.random.default_rng(seed))
    within = math.ceil(_widest_span(r, a) / P) * P <= MAX_WINDOW_SAMPLES
    bounded = scan_cutouts(r, a, stride=stride)
    unbounded = scan_cutouts(r, a, stride=stride, max_window_samples=None)
    assert bounded.shape == unbounded.shape
    if within:
        assert bounded.tobytes() == unbounded.tobytes()


def test_chunking_changes_nothing(monkeypatch):
    r, a = _scan(3000, 2 * math.pi, 0.5, np.random.default_rng(3))
    whole = scan_cutouts(r, a)
    monkeypatch.setattr(cutouts, "AREA_CHUNK_SAMPLES", 5000)  # many small chunks
    assert scan_cutouts(r, a).tobytes() == whole.tobytes()


def test_tiago_and_real_layouts_never_reach_the_cap():
    # the widest window of a scan is a centre at range_min: TIAGo (626 beams, 0.05 m), the real
    # bags (768 beams over 270 deg, 0.03 m), a 4096-beam 360 deg scanner at 0.05 m
    for n, fov, rmin in ((626, 3.6088, 0.05), (768, 4.7063, 0.03), (4096, 2 * math.pi, 0.05)):
        a = np.linspace(-0.5 * fov, 0.5 * fov, n)
        span = _widest_span(np.array([rmin]), a)
        assert math.ceil(span / P) * P <= MAX_WINDOW_SAMPLES, (n, span)


def test_the_shipped_detector_is_unchanged_on_simulated_scans():
    # detections with the bound equal those with the published, unbounded cutouts
    sim = Simulator.from_world("lab_occlusion_target", seed=2)
    bounded = Detector(checkpoint="models/dr_spaam_w0125_s4.safetensors")
    unbounded = Detector(checkpoint="models/dr_spaam_w0125_s4.safetensors", max_window_samples=None)
    angles = sim.laser.config.angles()
    for k in range(6):
        sim.set_cmd(0.2, 0.4)
        sim.step()
        r = sim.scan()
        r[:20] = 0.06  # something right at the laser: the widest windows
        xy0, c0 = unbounded.detect(r, angles, 0.05, 25.0)
        xy1, c1 = bounded.detect(r, angles, 0.05, 25.0)
        assert xy0.tobytes() == xy1.tobytes() and c0.tobytes() == c1.tobytes(), k


def test_detector_refuses_a_scan_over_max_beams_and_keeps_its_memory():
    det = Detector(network={"width": 0.125}, stride=4, max_beams=1000)
    a = np.linspace(-2.0, 2.0, 1000)
    det.detect(np.full(1000, 3.0), a)
    assert det.last_error is None and det._layout is not None
    layout = det._layout
    xy, conf = det.detect(np.full(100000, 3.0), np.linspace(-3.0, 3.0, 100000))
    assert xy.shape == (0, 2) and conf.shape == (0,)
    assert det.last_error == "scan has 100000 beams > max_beams 1000: skipped"
    assert det._layout == layout  # the DR-SPAAM memory was not touched
    assert Detector().max_beams == MAX_BEAMS == 4096
    assert check_scan_size(4096) is None and check_scan_size(4097) == "scan has 4097 beams > max_beams 4096: skipped"


def test_detector_from_config_reads_the_limits():
    det = Detector.from_config({"network": {"width": 0.125}, "max_beams": 512, "max_window_samples": 1024})
    assert (det.max_beams, det.max_window_samples) == (512, 1024)
    det.detect(np.full(513, 2.0), np.linspace(-1, 1, 513))
    assert det.last_error == "scan has 513 beams > max_beams 512: skipped"


def _outline_reference(pts, labels, centre, config):
    """The pre-issue-16 outline (all K x K distances of every trial), the oracle of the bounded one."""
    dist = np.hypot(pts[:, 0] - centre[0], pts[:, 1] - centre[1])
    near = dist <= config.radius
    if not np.any(near):
        return np.zeros(len(pts), dtype=bool)
    segs = np.unique(labels[near])
    order = np.argsort([dist[labels == k].min() for k in segs])
    member = np.zeros(len(pts), dtype=bool)
    for k in segs[order]:
        trial = member | (labels == k)
        p = pts[trial]
        side = np.ptp(p, axis=0)
        if side.max() > 1.0:
            extent = float(side.max())
        else:
            d = p[:, None, :] - p[None, :, :]
            extent = float(np.sqrt((d ** 2).sum(axis=2).max()))
        if extent <= config.max_extent:
            member = trial
        elif not member.any():
            return None
    return member


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10**6), n=st.integers(20, 600), noise=st.floats(0.0, 0.1))
def test_property_bounded_outline_equals_the_all_pairs_outline(seed, n, noise):
    rng = np.random.default_rng(seed)
    a = np.linspace(-1.0, 1.0, n)
    r = 1.0 + 0.5 * np.sin(7 * a) + rng.normal(0, noise, n) + (rng.random(n) < 0.2) * rng.uniform(0, 1.5, n)
    pts = np.column_stack([r * np.cos(a), r * np.sin(a)])
    cfg = fp.FootprintConfig()
    labels = fp.segment_labels(pts, cfg.jump)
    for centre in pts[rng.integers(0, n, 3)] + rng.normal(0, 0.1, (3, 2)):
        got, want = fp._outline(pts, labels, centre, cfg), _outline_reference(pts, labels, centre, cfg)
        assert (got is None and want is None) or np.array_equal(got, want)


def test_footprint_over_max_beams_is_unknown_and_fast():
    n = 100000
    a = np.linspace(-math.pi, math.pi, n, endpoint=False)
    r = np.full(n, 1.0) + np.random.default_rng(0).normal(0, 0.06, n)
    out = fp.footprint_fit(r, a, [[1.0, 0.0]])
    assert out.shape == (1, 2) and np.all(np.isnan(out))
    small = fp.footprint_fit(r[::40], a[::40], [[1.0, 0.0]], fp.FootprintConfig())
    assert small.shape == (1, 2)


def test_pair_legs_is_bounded_and_unchanged_below_the_bound():
    rng = np.random.default_rng(1)
    t = lc.TemplateParams()
    c = rng.uniform(-5, 5, (200, 2))
    s = rng.uniform(0, 0.7, 200)
    xy, conf = lc.pair_legs(c, s, t)
    pairs = len(c) - len(xy)
    assert 0 < pairs <= 100 and len(conf) == len(xy)
    big = rng.uniform(-1, 1, (5000, 2))  # 5000 legs within 2 m: at most MAX_PAIRED_LEGS take part
    xy, conf = lc.pair_legs(big, rng.uniform(0, 0.7, 5000), t)
    assert len(xy) >= 5000 - lc.MAX_PAIRED_LEGS // 2 and np.all(np.isfinite(conf))


def test_median_smoothing_window_is_bounded():
    with pytest.raises(ValueError, match="max_half_window"):
        lc.SmoothingParams(mode="median", max_half_window=lc.MAX_HALF_WINDOW + 1)
    assert lc.SmoothingParams(mode="median", max_half_window=lc.MAX_HALF_WINDOW)


def test_sanitised_huge_scan_cutouts_are_linear():
    # the 100,000-beam scan of the issue, everything at 5 cm (every window area-sampled)
    n = 100000
    a = np.linspace(-math.pi, math.pi, n, endpoint=False)
    r = sanitize_ranges(np.full(n, 0.05))
    tracemalloc.start()
    try:
        ct = scan_cutouts(r, a, stride=50)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert ct.shape == (2000, P)
    assert peak < 200e6  # unbounded: 2000 windows x ~50,000 samples x 32 B = 3.2 GB
