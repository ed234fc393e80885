"""``detect_bag`` / ``evaluate_detector BAG``: the documented JSON-lines format, zipped bags."""
from __future__ import annotations

import json
import zipfile

import numpy as np

from social_active_perception.perception.dr_spaam import evaluate_cli
from social_active_perception.sim.bag_writer import simulate_to_bag
from social_active_perception.sim.simulator import Simulator


def _bag(tmp_path):
    sim = Simulator.from_world("lab_group_vs_single", seed=3)
    path = str(tmp_path / "run.bag")
    counts = simulate_to_bag(sim, path, duration=0.5)
    with zipfile.ZipFile(str(tmp_path / "run.bag.zip"), "w") as zf:
        zf.write(path, "run.bag")
    return path, counts


def test_detect_bag_writes_one_line_per_scan_from_bag_and_zip(tmp_path):
    path, counts = _bag(tmp_path)
    n_scans = counts["/scan_raw"]
    assert n_scans >= 4
    out = [str(tmp_path / "a.jsonl"), str(tmp_path / "b.jsonl")]
    for src, dst in zip([path, path + ".zip"], out):
        evaluate_cli.detect_main([src, "--scan-topic", "/scan_raw", "--pipeline", "template",
                                  "--classifier", "adaptive", "--out", dst])
    a = [json.loads(line) for line in open(out[0], encoding="utf-8")]
    b = [json.loads(line) for line in open(out[1], encoding="utf-8")]
    assert len(a) == n_scans and a == b  # the zip holds the same bag
    for rec in a:
        assert set(rec) == {"stamp", "frame_id", "detections"}
        assert isinstance(rec["stamp"], float) and rec["frame_id"]
        d = np.asarray(rec["detections"], dtype=float).reshape(-1, 3)
        assert np.all((d[:, 2] >= 0) & (d[:, 2] <= 1)) and np.all(np.hypot(d[:, 0], d[:, 1]) < 30)
    stamps = [r["stamp"] for r in a]
    assert stamps == sorted(stamps)
    assert sum(len(r["detections"]) for r in a) > 0  # three people stand in front of the robot


def test_detect_bag_gives_a_tracking_pipeline_each_scans_stamp_and_pose(tmp_path):
    from social_active_perception.perception.dr_spaam import data

    path, _ = _bag(tmp_path)
    out = str(tmp_path / "t.jsonl")
    evaluate_cli.detect_main([path, "--scan-topic", "/scan_raw", "--pipeline", "geometric+track", "--out", out])
    got = [json.loads(line) for line in open(out, encoding="utf-8")]
    scans = list(data.iter_scans(path, "/scan_raw"))
    poses, source = data.laser_poses(path, scans)
    assert "tf" in source and poses.shape == (len(scans), 3)
    p = evaluate_cli.make_pipeline("geometric+track")
    for rec, s, pose in zip(got, scans, poses):  # the same as the pipeline run by hand with stamp and pose
        p.set_pose(pose, s.stamp)
        xy, conf = p(s.ranges, s.angles, s.range_min, s.range_max)
        np.testing.assert_allclose(np.asarray(rec["detections"], dtype=float).reshape(-1, 3)[:, 2],
                                   np.round(conf, 4), atol=1e-4)
    assert sum(len(r["detections"]) for r in got) > 0
