"""Real composites (perception/dr_spaam/composites.py): cut, paste by whole beams, occlusion, sequences."""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from social_active_perception.perception.dr_spaam import composites as cp
from social_active_perception.sim.geometry.raycast import wall_and_circles_ranges

INC = 0.006135923322290182  # the real 768-beam / 270 deg scanners
A = -2.356194496154785 + INC * np.arange(768)
LEGS = np.array([[2.0, 0.12], [2.0, -0.12]])


def _source():
    r = wall_and_circles_ranges(A, 6.0, [(x, y, 0.06) for x, y in LEGS])
    return r.astype(np.float64)


def test_cut_keeps_the_person_beams_and_makes_the_rest_of_its_span_transparent():
    r = _source()
    cuts = cp.cut_people(r, A, 0.03, 11.0, LEGS)
    assert len(cuts) == 1
    c = cuts[0]
    np.testing.assert_allclose(c.center, [2.0, 0.0])
    span = slice(c.first_beam, c.first_beam + c.ranges.size)
    mine = np.isfinite(c.ranges)
    np.testing.assert_array_equal(c.ranges[mine], r[span][mine])  # exact ranges, beam order kept
    assert (r[span][~mine] > 5.0).all()  # the gap between the legs shows the wall: not the person's
    pts = np.stack([r[span] * np.cos(A[span]), r[span] * np.sin(A[span])], 1)[mine]
    assert np.min(np.hypot(pts[:, None, 0] - LEGS[None, :, 0], pts[:, None, 1] - LEGS[None, :, 1]), 1).max() <= 0.2
    assert c.n_points >= 2 * 3
    # legs 1.0 m apart are two people
    far = np.array([[2.0, 0.5], [2.0, -0.5]])
    r2 = wall_and_circles_ranges(A, 6.0, [(x, y, 0.06) for x, y in far])
    assert len(cp.cut_people(r2, A, 0.03, 11.0, far)) == 2


def test_paste_rotates_by_whole_beams_at_the_same_range_and_occludes_the_background():
    cut = cp.cut_people(_source(), A, 0.03, 11.0, LEGS)[0]
    target = wall_and_circles_ranges(A, 8.0, [])  # a far wall
    shift = 200
    out, center, visible = cp.paste(target, A, 0.03, 11.0, cut, shift)
    seg = slice(cut.first_beam + shift, cut.first_beam + shift + cut.ranges.size)
    mine = np.isfinite(cut.ranges)
    np.testing.assert_array_equal(out[seg][mine], cut.ranges[mine].astype(np.float32))  # same pattern
    np.testing.assert_array_equal(out[seg][~mine], target[seg][~mine].astype(np.float32))  # background between legs
    outside = np.ones(768, bool)
    outside[seg] = False
    np.testing.assert_array_equal(out[outside], target[outside].astype(np.float32))
    assert visible == int(mine.sum())
    ang = shift * INC
    np.testing.assert_allclose(center, [2.0 * math.cos(ang), 2.0 * math.sin(ang)], atol=1e-12)
    assert np.hypot(*center) == pytest.approx(2.0)  # same range


def test_what_lies_in_front_occludes_the_pasted_person():
    cut = cp.cut_people(_source(), A, 0.03, 11.0, LEGS)[0]
    # a pole at 1.0 m in front of one leg (bearing of the +0.12 m leg), the wall far behind
    b = math.atan2(0.12, 2.0)
    target = wall_and_circles_ranges(A, 8.0, [(1.0 * math.cos(b), 1.0 * math.sin(b), 0.03)])
    out, _, visible = cp.paste(target, A, 0.03, 11.0, cut, 0)
    hidden = np.isfinite(cut.ranges) & (target[cut.first_beam:cut.first_beam + cut.ranges.size] < cut.ranges)
    assert hidden.sum() >= 2
    seg = out[cut.first_beam:cut.first_beam + cut.ranges.size]
    np.testing.assert_allclose(seg[hidden], target[cut.first_beam:cut.first_beam + cut.ranges.size][hidden], rtol=1e-6)
    assert visible == int(np.isfinite(cut.ranges).sum() - hidden.sum())


def test_refused_placements():
    cut = cp.cut_people(_source(), A, 0.03, 11.0, LEGS)[0]
    wall_near = wall_and_circles_ranges(A, 1.0, [])  # a wall at 1 m: the person at 2 m is behind it
    assert cp.paste(wall_near, A, 0.03, 11.0, cut, 0) is None
    inside = wall_and_circles_ranges(A, 2.1, [])  # a wall through the person's disc
    assert cp.paste(inside, A, 0.03, 11.0, cut, 0) is None
    assert cp.paste(wall_and_circles_ranges(A, 8.0, []), A, 0.03, 11.0, cut, 10_000) is None  # off the scan
    a2 = np.linspace(-1.8, 1.8, 626)  # another beam layout: no whole-beam rotation possible
    assert cp.paste(wall_and_circles_ranges(a2, 8.0, []), a2, 0.03, 11.0, cut, 0) is None


def test_sequences_follow_the_person_and_paste_with_one_shift():
    scans, legs = [], []
    for k in range(5):  # a person walking 0.1 m per scan along +y
        lg = LEGS + np.array([0.0, 0.1 * k])
        legs.append(lg)
        scans.append(SimpleNamespace(ranges=wall_and_circles_ranges(A, 6.0, [(x, y, 0.06) for x, y in lg]),
                                     angles=A, range_min=0.03, range_max=11.0))
    chain = cp.cut_sequence(scans, legs, end=4, seq_len=3)
    assert chain is not None and len(chain) == 3
    np.testing.assert_allclose([c.center[1] for c in chain], [0.2, 0.3, 0.4])
    targets = np.stack([wall_and_circles_ranges(A, 9.0, [])] * 3)
    res = cp.paste_sequence(targets, A, 0.03, 11.0, chain, -100)
    assert res is not None
    out, center = res
    np.testing.assert_allclose(center, cp.rotate(chain[-1].center[None], -100 * INC)[0])
    assert (out != targets.astype(np.float32)).any(axis=1).all()  # pasted into every scan
    assert cp.cut_sequence(scans, legs, end=1, seq_len=3) is None  # not enough scans before


def test_composite_samples_are_reproducible_and_labelled():
    src = cp.LabelledSequence([SimpleNamespace(ranges=_source(), angles=A, range_min=0.03, range_max=11.0)] * 3,
                              [np.array([[2.0, 0.0]])] * 3, "src", [LEGS] * 3)
    tgt = cp.LabelledSequence([SimpleNamespace(ranges=wall_and_circles_ranges(A, 9.0, []), angles=A, range_min=0.03,
                                               range_max=11.0)] * 4, [np.zeros((0, 2))] * 4, "tgt")
    a = cp.composite_sample(np.random.default_rng(5), [src], [tgt], seq_len=2, max_people=2)
    b = cp.composite_sample(np.random.default_rng(5), [src], [tgt], seq_len=2, max_people=2)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[2], b[2])
    assert a[0].shape == (2, 768) and 1 <= len(a[2]) <= 2
    assert np.allclose(np.hypot(a[2][:, 0], a[2][:, 1]), 2.0)  # pasted at the source's range


def test_real_split_is_disjoint_and_the_tune_protocol_is_labelled(shared_data):
    from social_active_perception.perception.dr_spaam import real_sets

    assert not set(real_sets.TRAIN_POSITIVE) & set(real_sets.TUNE_POSITIVE)
    train = real_sets.negative_sequences("train", shared_data)
    tune = real_sets.negative_sequences("tune", shared_data)
    for a, b in zip(train, tune):
        assert a.name == b.name and a.scans[-1].stamp < b.scans[0].stamp  # a time split per scanner
        n = len(a.scans) + len(b.scans)
        assert len(b.scans) == n - int(round(n * (1.0 - real_sets.NEGATIVE_TUNE_SHARE)))
    sets = real_sets.tune_sequences(shared_data, episodes_per_scanner=2, length=5)
    assert len(sets["composite"]) == 6 and all(len(s.scans) == 5 for s in sets["composite"])
    assert sum(len(g) for s in sets["composite"] for g in s.gts) > 0
    assert {s.name for s in sets["positive"]} == {"positive_6", "positive_7"}
    assert all(len(g) == 0 for s in sets["negative"] for g in s.gts)
    for s in sets["composite"]:  # composites are made only of held-out data
        assert "positive_6" in s.name or "positive_7" in s.name or s.name.endswith(":")


def test_farther_keeps_the_outline_seen_from_k_times_the_range():
    """A person cut at 2 m and moved to 4 m looks like the person ray-cast at 4 m (same outline, half the beams)."""
    near = cp.cut_people(_source(), A, 0.03, 11.0, LEGS)[0]
    far = cp.farther(near, 2)
    legs4 = LEGS + np.array([2.0, 0.0])
    truth = cp.cut_people(wall_and_circles_ranges(A, 9.0, [(x, y, 0.06) for x, y in legs4]), A, 0.03, 11.0, legs4)[0]
    np.testing.assert_allclose(far.center, [4.0, 0.0])
    assert abs(far.n_points - truth.n_points) <= 2  # about half the beams of the near cut
    assert far.n_points <= near.n_points // 2 + 1
    # the same depth profile: each kept beam is 2 m farther than its near beam
    assert np.nanmin(far.ranges[np.isfinite(far.ranges)]) == pytest.approx(np.nanmin(near.ranges[np.isfinite(near.ranges)]) + 2.0, abs=0.02)
    # centred on the same bearing, and pasteable
    mid = far.first_beam + 0.5 * (far.ranges.size - 1)
    assert abs(mid - (near.first_beam + 0.5 * (near.ranges.size - 1))) <= 0.5
    assert cp.paste(wall_and_circles_ranges(A, 9.0, []), A, 0.03, 11.0, far, 50) is not None
    assert cp.farther(near, 1) is near
    with pytest.raises(ValueError):
        cp.farther(near, 0)


def test_far_factor_keeps_the_cut_within_the_range_cap():
    near = cp.cut_people(_source(), A, 0.03, 11.0, LEGS)[0]  # at 2 m
    rng = np.random.default_rng(0)
    ks = {cp.far_factor(rng, near, (2, 3)) for _ in range(50)}
    assert ks == {2, 3}  # 2 x 2 m and 3 x 2 m are within 8 m
    assert {cp.far_factor(rng, near, (2, 3), max_range=5.0) for _ in range(20)} == {2}
    assert cp.far_factor(rng, near, (2, 3), max_range=3.0) == 1  # not even 2 x fits: as recorded


def test_far_composites_paste_people_farther_and_leave_the_near_draws_alone():
    src = cp.LabelledSequence([SimpleNamespace(ranges=_source(), angles=A, range_min=0.03, range_max=11.0)] * 3,
                              [np.array([[2.0, 0.0]])] * 3, "src", [LEGS] * 3)
    tgt = cp.LabelledSequence([SimpleNamespace(ranges=wall_and_circles_ranges(A, 9.0, []), angles=A, range_min=0.03,
                                               range_max=11.0)] * 4, [np.zeros((0, 2))] * 4, "tgt")
    far = cp.composite_sample(np.random.default_rng(5), [src], [tgt], seq_len=2, max_people=2, far_share=1.0)
    r = np.hypot(far[2][:, 0], far[2][:, 1])
    assert len(r) >= 1 and np.all(np.isclose(r, 4.0) | np.isclose(r, 6.0))
    # episodes: far=None draws exactly what it drew before (the tune set stays the same)
    a = cp.composite_episode(np.random.default_rng(3), [src], tgt, 0, 3, n_people=1)
    b = cp.composite_episode(np.random.default_rng(3), [src], tgt, 0, 3, n_people=1, far=None)
    np.testing.assert_array_equal(np.stack(a[0]), np.stack(b[0]))
    c = cp.composite_episode(np.random.default_rng(3), [src], tgt, 0, 3, n_people=1, far=(2, 2))
    assert all(np.allclose(np.hypot(p[:, 0], p[:, 1]), 4.0) for p in c[1] if len(p))
    assert sum(len(p) for p in c[1]) > 0


def test_pooled_composites_take_near_then_far_each_cut_to_the_limit():
    from social_active_perception.perception.dr_spaam import real_sets

    sets = {"composite": ["n1", "n2", "n3"], "composite_far": ["f1", "f2"], "positive": ["p"]}
    assert real_sets.pooled_composites(sets) == ["n1", "n2", "n3", "f1", "f2"]
    assert real_sets.pooled_composites(sets, 1) == ["n1", "f1"]
    assert real_sets.pooled_composites({"composite": ["n1"]}) == ["n1"]
