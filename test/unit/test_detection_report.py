"""The detection report's pure parts: cache keys and entries, the runner, scoring, goals, tables."""
from __future__ import annotations

import math
import shutil

import numpy as np
import pytest

from social_active_perception.config_checks import ConfigError
from social_active_perception.io_utils import package_path
from social_active_perception.perception.dr_spaam import evaluation, report
from social_active_perception.perception.dr_spaam import report_cache as rc
from social_active_perception.perception.dr_spaam.evaluate_cli import parse_ablation
from social_active_perception.perception.pipeline import PerceptionPipeline

ANGLES = np.linspace(-1.0, 1.0, 201)


def _scan(k: int) -> np.ndarray:
    """A wall at 4 m with two 0.12 m legs 0.3 m apart at 2 m, moving 1 beam per scan."""
    r = np.full(ANGLES.size, 4.0)
    for c in (90 + k, 99 + k):
        r[c:c + 4] = 2.0
    return r


def _seq(n: int = 4, name: str = "s") -> rc.RunSequence:
    return rc.RunSequence(name, [(_scan(k), ANGLES, 0.05, 10.0) for k in range(n)], 0.1 * np.arange(n), np.zeros((n, 3)))


class _Counting:
    """A fake network: one detection at (2, 0) with confidence 0.8 + 0.01 k on the k-th call."""

    def __init__(self) -> None:
        self.calls = 0

    def detect(self, r, a, rmin=None, rmax=None):
        self.calls += 1
        return np.array([[2.0, 0.0]]), np.array([0.8 + 0.01 * self.calls])

    def reset(self) -> None:
        pass


# --------------------------------------------------------------------------- names
def test_modifiers_go_before_the_tracker_and_are_not_repeated():
    assert report.with_modifier("dr_spaam", "track") == "dr_spaam+track"
    assert report.with_modifier("dr_spaam+track", "map") == "dr_spaam+map+track"
    assert report.with_modifier("dr_spaam+map", "map") == "dr_spaam+map"
    assert report.default_pipelines("dr_spaam") == ["dr_spaam", "dr_spaam+track", "geometric", "geometric+track",
                                                    "veto_denoised"]
    assert report.default_pipelines("veto_denoised+track") == ["veto_denoised+track", "geometric", "geometric+track",
                                                               "veto_denoised"]


def test_the_old_best_keeps_its_own_network():
    own = package_path(report.OLD_BEST_CHECKPOINT)
    assert report.report_checkpoint("veto_denoised", "/x/final.safetensors") == own
    assert report.report_checkpoint("veto_denoised+map", "/x/final.safetensors") == own
    assert report.report_checkpoint("dr_spaam", "/x/final.safetensors") == "/x/final.safetensors"
    assert report.report_checkpoint("veto_denoised+track", None) is None  # another pipeline than the old best


def test_parse_ablation_needs_label_and_an_existing_file(tmp_path):
    f = tmp_path / "a.safetensors"
    f.write_bytes(b"x")
    assert parse_ablation(["e0=%s" % f]) == [("e0", str(f))]
    with pytest.raises(ConfigError, match="LABEL=PATH"):
        parse_ablation([str(f)])
    with pytest.raises(ConfigError, match="no such checkpoint"):
        parse_ablation(["e0=%s" % (tmp_path / "missing")])


# --------------------------------------------------------------------------- cache keys and entries
def test_pack_unpack_round_trip_keeps_empty_scans_and_sequence_lengths():
    outs = [[(np.array([[1.0, 2.0], [3.0, 4.0]]), np.array([0.5, 0.25])), (np.zeros((0, 2)), np.zeros(0))],
            [(np.array([[5.0, 6.0]]), np.array([0.75]))]]
    back = rc.unpack(rc.pack(outs))
    assert [len(s) for s in back] == [2, 1]
    np.testing.assert_array_equal(back[0][0][0], [[1.0, 2.0], [3.0, 4.0]])
    np.testing.assert_array_equal(back[0][0][1], [0.5, 0.25])
    assert back[0][1][0].shape == (0, 2) and back[0][1][1].shape == (0,)
    np.testing.assert_array_equal(back[1][0][0], [[5.0, 6.0]])
    assert rc.unpack(rc.pack([])) == []


def test_data_key_follows_the_content_of_ranges_poses_and_stamps():
    a, b = _seq(), _seq()
    assert rc.data_key([a]) == rc.data_key([b])
    b.scans[2][0][7] = 3.9
    assert rc.data_key([a]) != rc.data_key([b])
    c = _seq()
    c.poses[1, 0] = 0.01
    assert rc.data_key([a]) != rc.data_key([c])
    d = _seq()
    d.stamps[3] += 1e-3
    assert rc.data_key([a]) != rc.data_key([d])
    assert rc.data_key([a, _seq(2)]) != rc.data_key([_seq(2), a])


def test_pipeline_key_ignores_the_name_and_follows_the_config_and_the_checkpoint_content(tmp_path):
    g = PerceptionPipeline.from_config("geometric")
    g2 = PerceptionPipeline.from_config("geometric", overrides={"detector": {"checkpoint": "whatever.pt"}})
    assert rc.pipeline_key(g, "c") == rc.pipeline_key(g2, "c")  # a geometric detector has no checkpoint
    assert rc.pipeline_key(g, "c") != rc.pipeline_key(PerceptionPipeline.from_config("geometric+track"), "c")
    assert rc.pipeline_key(g, "c") != rc.pipeline_key(g, "other code")
    src = package_path("models", "dr_spaam_w0125_s4.safetensors")
    a, b = tmp_path / "a.safetensors", tmp_path / "b.safetensors"
    shutil.copy(src, a)
    shutil.copy(src, b)
    fake = _Counting()
    pa = PerceptionPipeline.from_config("dr_spaam", overrides={"detector": {"checkpoint": str(a)}}, detector=fake)
    pb = PerceptionPipeline.from_config("dr_spaam", overrides={"detector": {"checkpoint": str(b)}}, detector=fake)
    assert rc.pipeline_key(pa, "c") == rc.pipeline_key(pb, "c")  # same content, other path
    assert rc.network_key(pa, "c") == rc.network_key(PerceptionPipeline.from_config(
        "veto_denoised", overrides={"detector": {"checkpoint": str(a)}}, detector=fake), "c")  # same network input
    with open(b, "r+b") as f:  # one byte of the checkpoint changes
        f.seek(-1, 2)
        last = f.read(1)
        f.seek(-1, 2)
        f.write(bytes([last[0] ^ 1]))
    assert rc.pipeline_key(pa, "c") != rc.pipeline_key(pb, "c")
    assert rc.network_key(pa, "c") != rc.network_key(pb, "c")
    assert rc.network_key(g, "c") is None


# --------------------------------------------------------------------------- the runner
def test_run_pipeline_equals_the_pipeline_called_scan_by_scan_and_reads_the_cache(tmp_path):
    seqs = [_seq(5, "a"), _seq(3, "b")]
    p = PerceptionPipeline.from_config("geometric")
    direct = []
    for s in seqs:
        p.reset()
        direct.append([p(r, a, lo, hi) for r, a, lo, hi in s.scans])
    cache = rc.OutputCache(str(tmp_path))
    done = []
    first = rc.run_pipeline(p, seqs, cache, progress=done.append)
    assert sum(done) == 8 and cache.misses == 1 and cache.hits == 0
    assert [len(o) for o in first] == [5, 3]
    for got, want in zip([o for s in first for o in s], [o for s in direct for o in s]):
        np.testing.assert_allclose(got[0], want[0])
        np.testing.assert_allclose(got[1], want[1])
    assert len(first[0][0][1]) >= 1  # the leg pair is found
    again = rc.run_pipeline(PerceptionPipeline.from_config("geometric"), seqs, cache)
    assert cache.hits == 1
    np.testing.assert_array_equal(again[1][2][0], first[1][2][0])
    for f in tmp_path.iterdir():  # a damaged entry is recomputed, not read
        f.write_bytes(b"not an npz")
    third = rc.run_pipeline(p, seqs, cache)
    assert cache.misses == 2
    np.testing.assert_array_equal(third[0][4][1], first[0][4][1])


def test_pipelines_sharing_a_network_run_it_once_per_data_set(tmp_path):
    seqs = [_seq(4)]
    cache = rc.OutputCache(str(tmp_path))
    net = _Counting()
    a = PerceptionPipeline.from_config("dr_spaam", detector=net)
    out_a = rc.run_pipeline(a, seqs, cache)
    assert net.calls == 4
    np.testing.assert_allclose([o[1][0] for o in out_a[0]], [0.81, 0.82, 0.83, 0.84])
    t = PerceptionPipeline.from_config("dr_spaam+track", detector=net)
    out_t = rc.run_pipeline(t, seqs, cache)
    assert net.calls == 4  # the tracker ran on the cached network output
    assert cache.counts["network"] == [1, 1] and cache.counts["pipeline"] == [0, 2]
    assert [len(o[1]) for o in out_t[0]] == [1, 1, 1, 1]
    v = PerceptionPipeline.from_config("veto_denoised", detector=net)
    out_v = rc.run_pipeline(v, seqs, cache)
    assert net.calls == 4
    np.testing.assert_allclose([o[1][0] for o in out_v[0]], [0.81, 0.82, 0.83, 0.84])  # legs: no veto


# --------------------------------------------------------------------------- scoring and goals
def test_ratio_and_floor_ratios():
    assert report.ratio(0.6, 0.4) == pytest.approx(1.5)
    assert math.isnan(report.ratio(0.6, 0.0)) and math.isnan(report.ratio(float("nan"), 0.4))
    assert math.isnan(report.ratio(None, 0.4))
    real = {"geometric": {"whole": {"voc_ap_0.5": 0.25}, "span": {"voc_ap_0.5": 0.4}},
            "dr_spaam": {"whole": {"voc_ap_0.5": 0.3}, "span": {"voc_ap_0.5": 0.6}}}
    report.add_floor_ratios(real)
    assert real["dr_spaam"]["whole"]["ratio_to_floor"] == pytest.approx(1.2)
    assert real["dr_spaam"]["span"]["ratio_to_floor"] == pytest.approx(1.5)
    assert real["geometric"]["span"]["ratio_to_floor"] == pytest.approx(1.0)


def _numbers():
    return {"real": {"bag": "b", "fov_deg": [-80.0, 12.0], "span": [3, 9], "scans": {"whole": 20, "span": 7},
                     "pipelines": {"p": {"whole": {"voc_ap_0.5": 0.26, "ratio_to_floor": 1.04},
                                         "span": {"voc_ap_0.5": 0.6, "ratio_to_floor": 1.5}}}},
            "sim": {"plain/tiago": {"worlds": ["w"], "episodes": 2, "seeds": [5], "pipelines": {"p": {"voc_ap_0.5": 0.95}}},
                    "plain/leg_tracker": {"worlds": ["w"], "episodes": 2, "seeds": [5],
                                          "pipelines": {"p": {"voc_ap_0.5": 0.89}}}},
            "clutter": {"worlds": ["gen_lab_20000"], "episodes": 1,
                        "pipelines": {"p": {"cone": {"trials": 0, "false": 0, "share": float("nan")},
                                            "table_leg": {"trials": 20, "false": 1, "share": 0.05},
                                            "bin": {"trials": 10, "false": 1, "share": 0.1}}}}}


def test_goal_rows_check_each_goal_of_the_issue():
    g = {r["id"]: r for r in report.goal_rows(_numbers(), "p")}
    assert g["real_span_vs_floor"]["met"] is True  # 1.5 >= 1.5
    assert g["real_span_stretch"]["met"] is False  # 0.6 < 0.75
    assert g["real_whole_vs_floor"]["met"] is True and g["real_whole_vs_floor"]["op"] == ">"
    assert g["sim_plain_tiago"]["met"] is True and g["sim_plain_leg_tracker"]["met"] is False
    assert g["clutter_table_leg"]["met"] is True and g["clutter_bin"]["met"] is False
    assert "clutter_cone" not in g  # no trial: no goal row
    n = _numbers()
    n["real"]["pipelines"]["p"]["span"]["ratio_to_floor"] = float("nan")
    assert {r["id"]: r for r in report.goal_rows(n, "p")}["real_span_vs_floor"]["met"] is None
    assert report.goal_rows(n, "unknown") == []


def test_clutter_counts_a_detection_on_a_part_but_not_one_near_a_person():
    def frame(scored=True):
        return evaluation.ClutterFrame(np.zeros(3), 0.0, np.zeros(3), np.array([[2.0, 0.0], [3.0, 1.0]]),
                                       ["cone", "bin"], np.array([[3.2, 1.0]]), scored)

    eps = [[frame(), frame(), frame(False)]]
    people = [[np.array([[2.1, 0.1]]), np.array([[3.0, 1.1]]), np.array([[2.0, 0.0]])]]
    c = evaluation.clutter_counts(people, eps)
    assert c["cone"] == {"trials": 2, "false": 1, "share": 0.5}  # scan 0 on the cone; scan 2 not scored
    assert c["bin"]["trials"] == 2 and c["bin"]["false"] == 0  # the one on the bin is 0.2 m from a person
    assert c["pole"]["trials"] == 0 and math.isnan(c["pole"]["share"])


def test_score_episodes_drops_detections_near_dont_care_people_and_skips_unscored_frames():
    f0 = evaluation.Frame(np.zeros(3), False, np.zeros((0, 2)), np.zeros((0, 2)))
    f1 = evaluation.Frame(np.zeros(3), True, np.array([[1.0, 0.0]]), np.array([[3.0, 0.0]]))
    ep = evaluation.Episode("w", 1, ANGLES, 0.05, 10.0, [f0, f1])
    outs = [[(np.array([[5.0, 5.0]]), np.array([0.9])), (np.array([[1.0, 0.1], [3.1, 0.0]]), np.array([0.9, 0.8]))]]
    sc = report.score_episodes(outs, [ep])
    assert len(sc.gts) == 1
    np.testing.assert_allclose(sc.dets[0], [[1.0, 0.1]])
    r = report.metric_row(sc, 0.35)
    assert r["voc_ap_0.5"] == pytest.approx(1.0) and r["precision"] == pytest.approx(1.0) and r["scans"] == 1


# --------------------------------------------------------------------------- tables and the section
def test_tables_format_the_numbers():
    n = _numbers()
    real = report.real_table(n["real"])
    assert real[2] == "| p | whole bag | **0.260** | 1.04 | n/a | n/a | n/a | n/a | n/a | n/a |"
    assert real[3].startswith("| p | annotated span | **0.600** | 1.50 |")
    clutter = report.clutter_table(n["clutter"])
    assert clutter[2] == "| p | n/a (0/0) | 5.0 % (1/20) | 10.0 % (1/10) | n/a (0/0) | n/a (0/0) |"
    abl = report.ablation_table({"rows": [{"label": "e0", "checkpoint": "/x/e0.safetensors", "sha256": "abcdef123",
                                           "real_span_voc_ap_0.5": 0.5, "tune_composite_voc_ap_0.5": 0.25},
                                          {"label": "floor", "checkpoint": "", "sha256": "", "real_span_voc_ap_0.5": 0.4}]})
    assert abl[0] == "| step | checkpoint | real span VOC AP0.5 | tune composite VOC AP0.5 |"
    assert abl[2] == "| e0 | `e0.safetensors` (abcdef12) | 0.500 | 0.250 |"
    assert abl[3] == "| floor | - | 0.400 | n/a |"
    th = report.thesis_table({"pipelines": {"p": {"tp": 7, "fp": 1, "fn": 2, "precision": 0.875, "recall": 7 / 9,
                                                  "accuracy": 0.7, "fp_per_scan": 0.05, "voc_ap_0.5": 0.8}}})
    assert th[2] == "| p | 7 | 1 | 2 | 0.88 | 0.78 | 0.70 | 0.05 | 0.800 |"
    goals = report.goals_table(report.goal_rows(n, "p"))
    assert any(line.startswith("| test worlds: share of scans with a detection on a bin | p | 10.0 % | <= 5 % | no |")
               for line in goals)


def test_section_names_its_sets_and_command():
    n = _numbers()
    n.update(default_pipeline="p", goal_pipeline="p", goals=report.goal_rows(n, "p"), seconds=12.0, date="2026-01-01",
             sizes={"thesis_duration": 8.0}, thesis={"no_people": {"episodes": 2, "pipelines": {"p": {"fp": 3}}}})
    text = "\n".join(report.section_lines(n, "scripts/evaluate_detector --x"))
    assert text.startswith("## Detection\n")
    assert "`scripts/evaluate_detector --x` (12 s" in text
    for head in ("### Goals of issue 15", "### Which set every number comes from", "### Real data: b",
                 "### Simulated, held-out worlds", "### Leg-like clutter on generated test worlds"):
        assert head in text
    assert "scans 3-9 (7 scans" in text
    assert "#### 4.4.2 (no people): `no_people`, 2 episodes" in text and "8.0 s per episode" in text
    assert [line for line in text.splitlines() if line.startswith("## ")] == ["## Detection"]  # one section only
