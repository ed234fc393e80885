"""Attribution of unconfirmed people and false people from recorded snapshots (evaluation/attribution.py), and
the offline re-merge of a window's recorded detections (evaluation/episode.rewindow)."""
from __future__ import annotations

import numpy as np
import pytest

from social_active_perception.evaluation import attribution as at
from social_active_perception.evaluation.episode import rewindow, score_snapshots
from social_active_perception.perception.window import WindowConfig
from social_active_perception.policy.confirmation import ConfirmationConfig

RULE = ConfirmationConfig(rule="tracked", fov_margin=0.0, min_footprint_share=0.0, min_moving_windows=0)


def rec(k, robot, people, conf, truth, ids, moving=None):
    return {"action_index": k, "sim_time": 10.0 * k, "robot": list(robot), "people": people, "conf": conf,
            "truth": truth, "truth_ids": ids, "moving": moving}


def test_missed_people_get_the_first_failed_condition():
    truth = [[3.0, 0.0], [3.0, 2.0], [4.0, -1.5]]
    snaps = [
        # person 0 seen once; person 1 twice from the same place (no baseline); person 2 twice, 1 m apart (two tracks)
        rec(0, (0, 0, 0), [[3.0, 0.0], [3.0, 2.0], [4.0, -1.5]], [0.9, 0.9, 0.9], truth, [0, 1, 2]),
        rec(1, (0, 0, 0), [[3.0, 2.05], [4.0, -0.6]], [0.9, 0.9], [truth[0], truth[1], [4.0, -0.6]], [0, 1, 2]),
    ]
    a = at.attribute_run(snaps, RULE, walking_ids=[2])
    assert a["people"] == 3 and a["found"] == 3 and a["confirmed"] == 0 and a["false_people"] == 0
    assert sorted(a["missed"]) == [("one window", False, True), ("split over tracks", True, True),
                                   ("viewpoint baseline", False, True)]


def test_false_people_are_named_by_what_is_near_them():
    rule = ConfirmationConfig(rule="tracked", min_snapshots=1, min_baseline=0.0, min_hit_ratio=0.0, fov_margin=0.0,
                              min_footprint_share=0.0, min_moving_windows=0)
    truth = [[3.0, 0.0], [3.0, 3.0]]
    snaps = [rec(0, (0, 0, 0), [[3.0, 0.0], [2.2, 0.0], [3.0, 3.7], [0.0, 6.0]], [0.9] * 4, truth, [5, 6])]
    a = at.attribute_run(snaps, rule, walking_ids=[5])
    # the walker 5 matched and a second detection 0.8 m behind it; 0.7 m off person 6 (not matched); far from anyone
    assert sorted(a["false"]) == ["free space", "person offset", "walker duplicate"]
    assert a["false_people"] == len(a["false"]) == score_snapshots(snaps, rule).false_people == 3


def test_attribute_records_pools_families_and_counts_alone():
    truth = [[3.0, 0.0]]
    snaps = [rec(0, (0, 0, 0), [[3.0, 0.0]], [0.9], truth, [0]), rec(1, (0, 0, 0), [[3.0, 0.0]], [0.9], truth, [0])]
    records = [{"suite": "gen", "family": f, "world": "w", "snapshots": snaps, "walking_ids": []}
               for f in ("lab", "hall")]
    res = at.attribute_records(records, RULE.to_dict())
    assert res["all"]["runs"] == 2 and res["lab"]["missed"] == {"viewpoint baseline": [1, 0, 1]}
    assert res["all"]["missed"]["viewpoint baseline"] == [2, 0, 2]
    md = "\n".join(at.attribution_markdown(res, "tune"))
    assert "| viewpoint baseline | 2 | 0 | 2 |" in md
    # switching the failed condition off confirms the person: nothing is missed any more
    off = at.attribute_records(records, RULE.to_dict(), {"min_baseline": 0.0})
    assert off["all"]["missed"] == {} and off["all"]["confirmed"] == 2


def test_rewindow_reproduces_the_radius_merge_and_moves_a_walker_to_its_last_detection():
    xy = np.stack([1.0 + 1.3 * np.arange(15) / 15.0, np.zeros(15)], axis=1)
    r = rec(0, (0, 0, 0), [[1.2167, 0.0], [1.7367, 0.0], [2.1267, 0.0]], [0.8, 0.8, 0.8], [[2.21, 0.0]], [3],
            moving=[True, True, True])
    r.update(footprint=[None, None, 0.035], outline_radius=[None, None, 0.1], support=[5, 5, 5],
             detections={"xy": xy.tolist(), "conf": [0.8] * 15, "moving": [1] * 15, "track": [4] * 15,
                         "scan": list(range(15))})
    same = rewindow(r, WindowConfig("radius"), 0.75)
    np.testing.assert_allclose(same["people"], r["people"], atol=1e-3)
    last = rewindow(r, WindowConfig("track", 0.5, "last"), 0.75)
    np.testing.assert_allclose(last["people"], [xy[-1]], atol=1e-3)
    assert last["support"] == [15] and last["moving"] == [True]
    assert last["footprint"] == [0.035] and last["outline_radius"] == [0.1]  # from the recorded person 0.07 m away
    assert rewindow(r, WindowConfig("track"), 0.85)["people"] == []  # the threshold applies again
    plain = dict(r)
    del plain["detections"]
    assert rewindow(plain, WindowConfig("track"), 0.75) is plain


@pytest.mark.parametrize("reason", at.MISS_REASONS)
def test_every_miss_reason_sorts_before_unknown_names(reason):
    assert at._sort_key(at.MISS_REASONS, reason) < at._sort_key(at.MISS_REASONS, "zzz")


def test_cumulative_applies_each_step_on_top_of_the_previous_ones():
    xy = np.stack([1.0 + 1.3 * np.arange(15) / 15.0, np.zeros(15)], axis=1)
    det = {"xy": xy.tolist(), "conf": [0.8] * 15, "moving": [1] * 15, "track": [4] * 15, "scan": list(range(15))}

    def walker_window(k, dx):
        r = rec(k, (0.0, 0.0, 0.0), [[1.2167 + dx, 0.0], [1.7367 + dx, 0.0], [2.1267 + dx, 0.0]], [0.8] * 3,
                [[2.2133 + dx, 0.0]], [3], moving=[True] * 3)
        d = dict(det, xy=(xy + [dx, 0.0]).tolist())
        r.update(footprint=[None] * 3, outline_radius=[None] * 3, support=[5] * 3, detections=d)
        return r

    records = [{"suite": "gen", "family": "corridor", "world": "w", "walking_ids": [3],
                "snapshots": [walker_window(0, 0.0), walker_window(1, 0.1)]}]
    rule = dict(RULE.to_dict(), min_moving_windows=2)
    rows = at.cumulative(records, rule, {"merge": "radius"},
                         [("track", {}, {"merge": "track", "moving_position": "mean"}),
                          ("last", {}, {"moving_position": "last"})], 0.75)
    assert [n for n, _ in rows] == ["as run", "track", "last"]
    # radius: three entries per window, the walker matched by the last one, the two behind it false;
    # track + mean: one entry 0.6 m behind the walker (a false person, the walker missed); track + last: the walker
    assert [a["false_people"] for _, a in rows] == [2, 1, 0]
    assert [a["confirmed"] for _, a in rows] == [1, 0, 1]
    md = "\n".join(at.cumulative_markdown(rows))
    assert "| **false people** | **2** | **1** | **0** |" in md


def test_attribute_records_leaves_out_the_baselines():
    truth = [[3.0, 0.0]]
    snaps = [rec(0, (0, 0, 0), [[3.0, 0.0]], [0.9], truth, [0]), rec(1, (0, 0, 0), [[3.0, 0.0]], [0.9], truth, [0])]
    mine = {"suite": "gen", "family": "hall", "world": "w", "snapshots": snaps, "walking_ids": [],
            "policy": "deterministic"}
    res = at.attribute_records([mine, dict(mine, policy="static")], RULE.to_dict())
    assert res["all"]["runs"] == 1 and res["hall"]["missed"] == {"viewpoint baseline": [1, 0, 1]}
