"""The one perception pipeline (perception/pipeline.py): configuration, stages, split processing."""
from __future__ import annotations

import numpy as np
import pytest

from social_active_perception.navigation.grid import OccupancyGrid
from social_active_perception.perception import leg_classifier as lc
from social_active_perception.perception.pipeline import (
    PerceptionPipeline,
    PipelineConfig,
    PipelineConfigError,
    pipeline_names,
)
from social_active_perception.sim.geometry.raycast import wall_and_circles_ranges

A = -0.5 * 625 * 0.00577401509508 + 0.00577401509508 * np.arange(626)
LEGS = [(2.0, 0.15, 0.06), (2.0, -0.15, 0.06)]


class Fixed:
    """A stand-in network: the same detections for every scan; counts its calls."""

    def __init__(self, xy, conf):
        self.xy, self.conf = np.asarray(xy, float).reshape(-1, 2), np.asarray(conf, float)
        self.calls = 0
        self.last_error = None

    def detect(self, r, a, rmin=None, rmax=None):
        self.calls += 1
        return self.xy, self.conf

    def reset(self):
        pass


def test_named_composed_and_modified_pipelines_resolve():
    names = pipeline_names()
    for n in ("dr_spaam", "geometric", "leg_pairs", "thesis", "veto_denoised", "template_approach"):
        assert n in names
    c = PipelineConfig.from_config("gated_adaptive")
    assert c.classifier == "adaptive" and c.fusion["kind"] == "gate" and c.detector["input"] == "raw"
    h = PipelineConfig.from_config("hybrid_thesis")
    assert h.detector["input"] == "likely" and h.classifier == "thesis"
    m = PipelineConfig.from_config("geometric+static+track")
    assert m.static_scene["enabled"] and m.tracker["enabled"] and m.output == "tracks" and m.needs_pose
    assert not PipelineConfig.from_config("geometric").needs_pose
    o = PipelineConfig.from_config("dr_spaam", overrides={"conf_thresh": 0.5, "detector": {"stride": 2}})
    assert o.conf_thresh == 0.5 and o.detector["stride"] == 2 and o.detector["kind"] == "dr_spaam"


@pytest.mark.parametrize("name,overrides,match", [
    ("nope", None, "unknown perception pipeline 'nope'"),
    ("geometric+fast", None, r"unknown pipeline modifier \+fast"),
    ("geometric", {"conf_thresh": 2.0}, "conf_thresh must be in"),
    ("geometric", {"output": "tracks"}, "tracks needs tracker/enabled"),
    ("dr_spaam", {"detector": {"nms_radius": -1}}, "detector/nms_radius must be > 0"),
    ("dr_spaam", {"detector": {"stride": 0}}, "detector/stride"),
    ("dr_spaam", {"detector": {"kind": "yolo"}}, "detector/kind"),
    ("geometric", {"detector": {"geometric": {"min_points": 0}}}, "detector/geometric"),
    ("geometric", {"classifier": "best"}, "classifier must be one of"),
    ("geometric", {"fusion": {"kind": "veto", "extent": 0}}, "fusion/extent"),
    ("geometric", {"map_prior": {"weight": 1.5}}, "map_prior/weight"),
    ("dr_spaam", {"fusion": {"kind": "geometric", "weight": 1.5}}, "fusion/weight"),
    ("geometric", {"colour": "red"}, "unknown key"),
])
def test_bad_configurations_name_the_key(name, overrides, match):
    with pytest.raises(PipelineConfigError, match=match):
        PipelineConfig.from_config(name, overrides=overrides)


def test_geometric_pipeline_gives_the_leg_pair_and_classifier_points():
    p = PerceptionPipeline.from_config("geometric")
    r = wall_and_circles_ranges(A, 5.0, LEGS)
    res = p.process(r, A, 0.05, 25.0)
    assert res.people_xy.shape == (1, 2) and res.people_conf.tolist() == [0.9]
    assert len(res.likely) + len(res.undefined) > 0  # the denoised classifier sees the legs
    skip = p.process(r, A, 0.05, 25.0, points=False)
    assert skip.likely.shape == (0, 2) and skip.classified is None
    np.testing.assert_array_equal(skip.people_xy, res.people_xy)


def test_threshold_keeps_candidates_for_ap_and_publishes_the_confident():
    det = Fixed([[2.0, 0.0], [3.0, 1.0]], [0.9, 0.2])
    p = PerceptionPipeline.from_config("dr_spaam", detector=det)
    res = p.process(wall_and_circles_ranges(A, 5.0, LEGS), A, 0.05, 25.0)
    assert res.candidates_conf.tolist() == [0.9, 0.2] and res.people_conf.tolist() == [0.9]


def test_begin_finish_with_the_network_output_injected_equals_process():
    det = Fixed([[2.0, 0.0], [4.9, 1.0]], [0.9, 0.8])  # on the legs, on the wall
    p = PerceptionPipeline.from_config("veto_denoised", detector=det)
    r = wall_and_circles_ranges(A, 5.0, LEGS)
    whole = p.process(r, A, 0.05, 25.0)
    stage = p.begin(r, A, 0.05, 25.0)
    np.testing.assert_array_equal(stage.detector_input, r)  # raw input
    split = p.finish(stage, (det.xy, det.conf))
    np.testing.assert_array_equal(split.people_xy, whole.people_xy)
    assert whole.people_xy.tolist() == [[2.0, 0.0]]  # the wall detection is vetoed
    hybrid = PerceptionPipeline.from_config("hybrid_denoised", detector=det)
    st = hybrid.begin(r, A, 0.05, 25.0)
    np.testing.assert_array_equal(st.detector_input, st.classified.likely_ranges)
    assert PerceptionPipeline.from_config("geometric").begin(r, A, 0.05, 25.0).detector_input is None


def test_leg_pairs_equals_the_classifier_pairing():
    p = PerceptionPipeline.from_config("leg_pairs", overrides={"classifier": "adaptive"})
    r = wall_and_circles_ranges(A, 5.0, LEGS)
    cs = lc.classify_scan(r, float(A[0]), float(A[1] - A[0]), 0.05, 25.0, lc.PRESETS["adaptive"])
    legs = cs.group_labels == lc.LABEL_LIKELY
    xy, conf = lc.pair_legs(cs.centers[legs], cs.scores[legs], lc.PRESETS["adaptive"].template)
    res = p.process(r, A, 0.05, 25.0)
    np.testing.assert_allclose(res.candidates_xy, xy, atol=1e-9)
    np.testing.assert_allclose(res.candidates_conf, conf)


def test_map_prior_scales_detections_on_occupied_cells():
    data = np.zeros((100, 100), dtype=np.int8)  # 5 m x 5 m from (0, 0), 0.05 m cells
    data[40:60, 60:80] = 100  # a block x 3.0-4.0, y 2.0-3.0
    grid = OccupancyGrid(data, 0.05, (0.0, 0.0))
    det = Fixed([[3.5, 2.5], [1.0, 1.0], [2.95, 2.5]], [0.9, 0.9, 0.9])  # inside, free, at the edge
    p = PerceptionPipeline.from_config("dr_spaam+map", detector=det)
    p.set_map(grid)
    r = wall_and_circles_ranges(A, 5.0, LEGS)
    res = p.process(r, A, 0.05, 25.0, map_pose=(0.0, 0.0, 0.0))
    c = res.candidates_conf
    assert c[0] == pytest.approx(0.0) and c[1] == pytest.approx(0.9) and 0.0 < c[2] < 0.9
    # without a map pose (no localisation) the prior does nothing
    assert p.process(r, A, 0.05, 25.0).candidates_conf.tolist() == [0.9, 0.9, 0.9]
    # a pipeline without the map prior ignores a map it is handed (the experiments hand it to every pipeline)
    off = PerceptionPipeline.from_config("dr_spaam", detector=Fixed(det.xy, det.conf))
    off.set_map(grid)
    assert off.process(r, A, 0.05, 25.0, map_pose=(0.0, 0.0, 0.0)).candidates_conf.tolist() == [0.9, 0.9, 0.9]


def test_bad_scans_give_empty_outputs_with_a_reason():
    p = PerceptionPipeline.from_config("geometric")
    res = p.process(np.zeros(1), np.zeros(1), 0.05, 25.0)
    assert res.error and res.people_xy.shape == (0, 2)
    res2 = p.process(np.full(626, np.nan), A, 0.05, 25.0)
    assert res2.people_xy.shape == (0, 2)


def test_missing_checkpoint_is_a_configuration_error():
    with pytest.raises(PipelineConfigError, match="detector/checkpoint"):
        PerceptionPipeline.from_config("dr_spaam", overrides={"detector": {"checkpoint": "models/none.safetensors"}})


def test_fused_output_keeps_every_detection_and_averages_with_its_track():
    det = Fixed([[2.0, 0.0], [3.0, 1.0]], [0.9, 0.1])  # the second is below the tracker's birth confidence
    fused = PerceptionPipeline.from_config("dr_spaam+fuse", detector=det)
    tracked = PerceptionPipeline.from_config("dr_spaam+track", detector=Fixed(det.xy, det.conf))
    r = wall_and_circles_ranges(A, 5.0, LEGS)
    for k in range(5):  # a steady detection: its track's confidence rises above the detector's
        res = fused.process(r, A, 0.05, 25.0, stamp=0.1 * k, laser_pose=np.zeros(3))
        trk = tracked.process(r, A, 0.05, 25.0, stamp=0.1 * k, laser_pose=np.zeros(3))
    assert len(res.candidates_conf) == 2 and len(trk.candidates_conf) == 1  # tracks drop the unborn one
    t = trk.candidates_conf[0]
    np.testing.assert_allclose(res.candidates_conf, [0.5 * (0.9 + t), 0.1])
    np.testing.assert_array_equal(res.candidates_xy, det.xy)


def test_fuse_with_geometric_weights_agreement_and_keeps_the_floors_recall():
    from social_active_perception.perception.fusion import fuse_with_geometric

    net = np.array([[2.0, 0.0], [4.0, 1.0]])
    geo = np.array([[2.1, 0.05], [6.0, -1.0]])
    xy, conf = fuse_with_geometric(net, [0.8, 0.6], geo, [0.9, 0.4], radius=0.3, weight=0.3)
    np.testing.assert_allclose(xy, [[2.0, 0.0], [4.0, 1.0], [6.0, -1.0]])
    np.testing.assert_allclose(conf, [0.7 * 0.8 + 0.3 * 0.9, 0.7 * 0.6, 0.3 * 0.4])
    xy, conf = fuse_with_geometric(np.zeros((0, 2)), [], geo, [0.9, 0.4], weight=0.3)
    np.testing.assert_allclose(conf, [0.27, 0.12])
    xy, conf = fuse_with_geometric(net, [0.8, 0.6], np.zeros((0, 2)), [], weight=0.3)
    np.testing.assert_allclose(conf, [0.56, 0.42])


def test_geometric_fusion_in_the_pipeline_adds_what_the_network_missed():
    r = wall_and_circles_ranges(A, 5.0, LEGS)
    net = Fixed([[3.0, 1.0]], [0.8])  # the network sees something else, not the leg pair at 2 m
    p = PerceptionPipeline.from_config("dr_spaam", overrides={"fusion": {"kind": "geometric", "weight": 0.5},
                                                              "conf_thresh": 0.1}, detector=net)
    assert not p.needs_classifier
    res = p.process(r, A, 0.05, 25.0, points=False)
    assert res.people_xy.shape == (2, 2)
    np.testing.assert_allclose(sorted(res.people_conf), [0.4, 0.45])  # 0.5 x 0.8; 0.5 x the floor's 0.9
    empty = PerceptionPipeline.from_config("dr_spaam", overrides={"fusion": {"kind": "geometric"}, "conf_thresh": 0.1},
                                           detector=Fixed(np.zeros((0, 2)), []))
    assert empty.process(r, A, 0.05, 25.0, points=False).people_xy.shape == (1, 2)


def test_people_carry_their_track_id_with_a_tracker_and_minus_one_without():
    det = Fixed([[2.0, 0.0], [3.0, 1.0]], [0.9, 0.95])
    r = wall_and_circles_ranges(A, 5.0, LEGS)
    plain = PerceptionPipeline.from_config("dr_spaam", detector=Fixed(det.xy, det.conf))
    assert plain.process(r, A, 0.05, 25.0).people_track_id.tolist() == [-1, -1]
    for name in ("dr_spaam+fuse", "dr_spaam+track"):
        pipe = PerceptionPipeline.from_config(name, detector=Fixed(det.xy, det.conf))
        ids = [pipe.process(r, A, 0.05, 25.0, stamp=0.1 * k, laser_pose=np.zeros(3)).people_track_id.tolist()
               for k in range(3)]
        assert ids[0] == ids[1] == ids[2] and sorted(ids[0]) == [1, 2]  # ids start at 1, stay with their person
