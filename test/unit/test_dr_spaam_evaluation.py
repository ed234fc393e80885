"""Evaluation protocol: bearing window, don't-care people, report section, pipelines."""
from __future__ import annotations

import math

import numpy as np
import pytest

from social_active_perception.perception import fusion
from social_active_perception.perception.dr_spaam import data, evaluation
from social_active_perception.perception.dr_spaam.detector import Detector
from social_active_perception.perception.dr_spaam.evaluate_cli import replace_section
from social_active_perception.sim.geometry.raycast import wall_and_circles_ranges


def test_apply_fov_keeps_bearings_inside_the_window():
    xy = np.array([[1.0, 0.0], [1.0, 1.0], [1.0, -1.0], [0.0, -1.0], [1.0, math.tan(math.radians(12.5))]])
    conf = np.arange(5, dtype=float)
    p, c = evaluation.apply_fov(xy, conf, data.EVAL_FOV_DEG)  # -80 .. +12 deg
    np.testing.assert_array_equal(c, [0.0, 2.0])  # 0 deg, -45 deg; +45, -90 and +12.5 deg are out
    p2, c2 = evaluation.apply_fov(xy, conf, None)
    assert len(c2) == 5


def test_drop_dont_care_removes_detections_near_ignored_people():
    xy = np.array([[1.0, 0.0], [3.0, 0.0]])
    p, c = evaluation.drop_dont_care(xy, np.array([0.9, 0.8]), np.array([[3.2, 0.1]]), 0.5)
    np.testing.assert_array_equal(p, [[1.0, 0.0]])


class _Fixed:
    """A fake detector that returns the same detections on every scan."""

    def __init__(self, xy, conf):
        self.xy, self.conf = np.asarray(xy, float), np.asarray(conf, float)
        self.resets = 0

    def detect(self, r, a, rmin=None, rmax=None):
        return self.xy, self.conf

    def reset(self):
        self.resets += 1


def _item(gt):
    s = data.Scan(0.0, 0.0, "laser", -2.0, 0.01, 0.01, 10.0, np.full(400, 3.0, np.float32))
    return data.LabelledScan(s, np.asarray(gt, float).reshape(-1, 2))


def test_real_protocol_restricts_detections_and_ground_truth_to_the_window():
    # GT: one person inside the window, one at +45 deg (outside); detections on both
    det = _Fixed([[2.0, 0.0], [2.0, 2.0]], [0.9, 0.8])
    p = evaluation.Pipeline("dr_spaam", det)
    res = evaluation.evaluate_real_bag([p], [_item([[2.0, 0.1], [2.0, 2.0]])], data.EVAL_FOV_DEG)["dr_spaam"]
    s = res.summary()
    assert s["gt"] == 1 and s["table"]["tp"] == 1 and s["table"]["fp"] == 0
    assert s["ap_0.5"] == pytest.approx(1.0)
    assert det.resets == 1
    # without the window the outside person counts too
    s2 = evaluation.evaluate_real_bag([p], [_item([[2.0, 0.1], [2.0, 2.0]])], None)["dr_spaam"].summary()
    assert s2["gt"] == 2 and s2["table"]["tp"] == 2


def test_thesis_table_counts_at_conf_thresh():
    det = _Fixed([[2.0, 0.0], [4.0, 0.0]], [0.9, 0.2])  # the second is below 0.35
    p = evaluation.Pipeline("dr_spaam", det)
    s = evaluation.evaluate_real_bag([p], [_item([[2.0, 0.0], [5.0, 0.0]])], None)["dr_spaam"].summary()
    t = s["table"]
    assert (t["tp"], t["fp"], t["fn"], t["tn"]) == (1, 0, 1, 0)
    assert t["precision"] == 1.0 and t["recall"] == 0.5 and t["accuracy"] == 0.5  # TN = 0 (thesis)


def test_hybrid_and_template_pipelines_run_on_a_bad_scan():
    det = Detector(network={"model": "drow3", "width": 0.125}, stride=4)
    a = np.linspace(-1.8, 1.8, 626)
    for kind in ("hybrid", "template"):
        p = evaluation.Pipeline(kind, det if kind == "hybrid" else None, classifier="adaptive")
        xy, c = p(np.full(626, np.inf, np.float32), a, 0.05, 25.0)
        assert xy.shape == (0, 2) and c.shape == (0,)


def test_sim_episodes_score_visible_people_only():
    eps = evaluation.sim_episodes("lab_group_vs_single", [100001], duration=1.0, eval_every=5, warmup=0)
    frames = [f for f in eps[0].frames if f.scored]
    assert len(eps[0].frames) == 10 and len(frames) == 2
    for f in frames:
        assert len(f.gt) + len(f.ignore) == 3
        assert len(f.gt) >= 1


def test_replace_section_keeps_other_sections():
    text = "# Results\n\n## A\na\n\n## Detection\nold\n\n## B\nb\n"
    out = replace_section(text, "## Detection", "## Detection\nnew\n")
    assert out == "# Results\n\n## A\na\n\n## Detection\nnew\n\n## B\nb\n"
    out2 = replace_section("# Results\n\n## A\na\n", "## Detection", "## Detection\nx\n")
    assert out2.endswith("## A\na\n\n## Detection\nx\n")
    assert replace_section("", "## Detection", "## Detection\nx").startswith("# Results")


def test_static_scene_pipeline_suppresses_a_detection_on_static_scene():
    """A detection on the wall the scanner has seen for 3 s is scaled to 0; the fixed-frame pose is used."""
    det = _Fixed([[3.0, 0.0]], [0.9])  # on the wall of _item's scan (all ranges 3 m)
    p = evaluation.StaticScenePipeline(evaluation.Pipeline("dr_spaam", det))
    assert p.name == "dr_spaam+static"
    items = []
    for k in range(31):
        it = _item([])
        it.scan.stamp = 0.1 * k
        items.append(it)
    poses = np.tile([5.0, -2.0, 0.3], (len(items), 1))
    with pytest.raises(ValueError, match="needs the scan poses"):
        evaluation.evaluate_real_bag([p], items, None)
    res = evaluation.evaluate_real_bag([p], items, None, poses)["dr_spaam+static"]
    assert res.confs[0][0] == pytest.approx(0.9)  # new scene: nothing is static yet
    assert res.confs[-1][0] == pytest.approx(0.0)
    np.testing.assert_allclose(res.dets[-1], [[3.0, 0.0]])  # detections stay in the scan frame


def test_gate_detections_keeps_only_detections_near_leg_points():
    xy, c = fusion.gate_detections([[1.0, 0.0], [3.0, 0.0]], [0.9, 0.8], [[1.2, 0.1], [5.0, 5.0]], radius=0.3)
    np.testing.assert_array_equal(xy, [[1.0, 0.0]])  # 0.224 m from a leg point; the other is 2.0 m away
    np.testing.assert_array_equal(c, [0.9])
    xy0, c0 = fusion.gate_detections([[1.0, 0.0]], [0.9], np.zeros((0, 2)))
    assert xy0.shape == (0, 2) and c0.shape == (0,)
    xy1, c1 = fusion.gate_detections(np.zeros((0, 2)), [], [[1.0, 0.0]])
    assert xy1.shape == (0, 2) and c1.shape == (0,)


def _leg_in_front_of_wall(n=626, inc=0.005774, leg=(1.5, 0.0), radius=0.07, wall_x=4.0):
    """Ranges (n,) and angles of a wall x = wall_x and one leg circle in front of it (exact ray casts)."""
    a = -0.5 * (n - 1) * inc + inc * np.arange(n)
    return wall_and_circles_ranges(a, wall_x, [(leg[0], leg[1], radius)]), a


def test_gated_pipeline_vetoes_a_detection_on_the_wall():
    r, a = _leg_in_front_of_wall()
    det = _Fixed([[1.5, 0.0], [4.0, 1.0]], [0.9, 0.8])  # on the leg, on the wall
    p = evaluation.Pipeline("gated", det, classifier="adaptive")
    assert p.name == "gated_adaptive"
    xy, c = p(r, a, 0.05, 25.0)
    np.testing.assert_allclose(xy, [[1.5, 0.0]])
    np.testing.assert_allclose(c, [0.9])
    raw = evaluation.Pipeline("dr_spaam", det)(r, a, 0.05, 25.0)
    assert len(raw[0]) == 2
    with pytest.raises(ValueError):
        evaluation.Pipeline("late", det)


def test_veto_pipeline_drops_only_detections_on_long_groups():
    from social_active_perception.perception import leg_classifier as lc

    r, a = _leg_in_front_of_wall()
    cs = lc.classify_scan(r, float(a[0]), float(a[1] - a[0]), 0.05, 25.0, lc.PRESETS["denoised"])
    long_ = fusion.long_group_beams(cs)
    leg_beams = np.abs(a) < math.atan2(0.07, 1.5)  # the leg subtends +-2.7 deg at 1.5 m
    assert not long_[leg_beams].any()  # the leg's beams: a short group
    assert long_[(np.abs(a) > 0.3) & (np.abs(a) < 1.0)].all()  # the wall in front: long groups
    # (at grazing angles the beam spacing on the wall exceeds the grouping distance: short fragments)
    det = _Fixed([[1.5, 0.0], [4.0, 1.0], [2.5, 1.0]], [0.9, 0.8, 0.7])  # leg, wall, free space
    p = evaluation.Pipeline("veto", det, classifier="denoised")
    assert p.name == "veto_denoised"
    xy, c = p(r, a, 0.05, 25.0)
    np.testing.assert_allclose(xy, [[1.5, 0.0]])
    np.testing.assert_allclose(c, [0.9])
    # with a huge extent nothing is long: the wall detection survives, free space still has no support
    xy2, _ = fusion.gate_detections(det.xy, det.conf,
                                        cs.points[np.all(np.isfinite(cs.points), 1) & ~fusion.long_group_beams(cs, 1e9)])
    np.testing.assert_allclose(xy2, [[1.5, 0.0], [4.0, 1.0]])
