"""Confirmation rules (policy/confirmation.py) and the people-first option of the policy."""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from social_active_perception.io_utils import load_yaml, package_path
from social_active_perception.perception.window import LaserView
from social_active_perception.policy import PRESETS, Action, DeterministicPolicy
from social_active_perception.policy.confirmation import (
    THESIS,
    ConfirmationConfig,
    PersonTracker,
    confirmation_from_mapping,
    in_field_of_view,
    load_confirmation_config,
)

TRACKED = ConfirmationConfig(rule="tracked")
# the tracked rule without the leg-footprint veto and the field-of-view margin (before session 4)
PLAIN = ConfirmationConfig(rule="tracked", min_footprint_share=0.0, fov_margin=0.0)
PERSON = np.array([[3.0, 0.0]])


def test_thesis_rule_confirms_every_detection_at_once():
    # Algorithm 13 / Eq 6.2: one detection with confidence >= the detector threshold is a person
    t = PersonTracker(THESIS)
    assert t.update([0, 0, 0], PERSON, [0.36], 0.0).tolist() == [True]
    assert t.tracks[0].confirmed_at == 0


def test_thesis_rule_has_no_field_of_view_margin():
    # Eq 6.2 counts any detection >= the threshold, also one at the edge of the field of view
    # (the margin of the tracked rule must not leak into it through the shared defaults)
    edge = np.array([[3.0 * math.cos(1.75), 3.0 * math.sin(1.75)]])  # 1.75 rad off the heading, inside +-1.804
    assert THESIS.fov_margin > 0  # the dataclass default, meant for the tracked rule
    assert PersonTracker(THESIS).update([0, 0, 0], edge, [0.4], 0.0).tolist() == [True]
    assert PersonTracker(ConfirmationConfig(rule="any", fov_margin=0.5)).update([0, 0, 0], edge, [0.4], 0.0).tolist() == [True]


def test_tracked_rule_needs_a_second_viewpoint():
    t = PersonTracker(TRACKED)
    assert t.update([0, 0, 0], PERSON, [0.9], 0.0).tolist() == [False]  # one window
    assert t.update([0.0, 0.4, 0.0], PERSON, [0.9], 1.0).tolist() == [False]  # moved 0.4 < 0.5 m
    assert t.update([1.0, 0.0, 0.0], PERSON, [0.9], 2.0).tolist() == [True]  # 1.0 m baseline
    assert t.tracks[0].confirmed_at == 2 and t.tracks[0].baseline() == pytest.approx(math.hypot(1.0, 0.4))
    # once confirmed it stays confirmed, even from the same place
    assert t.update([1.0, 0.0, 0.0], PERSON, [0.9], 3.0).tolist() == [True]


def test_staring_from_one_pose_never_confirms():
    t = PersonTracker(TRACKED)
    for k in range(10):
        assert not t.update([0, 0, 0], PERSON, [0.99], float(k)).any()
    assert len(t.tracks) == 1 and t.tracks[0].hits == 10


def test_a_low_median_confidence_is_a_true_negative():
    # a pole detected at 0.6 from every viewpoint (thesis 6.2 (5)) is never confirmed
    t = PersonTracker(TRACKED)
    for k in range(6):
        assert not t.update([0.5 * k, 0, 0], PERSON, [0.6], float(k)).any()
    # medians 0.6, 0.6 (0.6, 0.6, 0.9), then 0.75 (0.6, 0.6, 0.9, 0.9) >= 0.7: confirmed at the 4th window
    t = PersonTracker(TRACKED)
    out = [bool(t.update([0.5 * k, 0, 0], PERSON, [c], float(k))[0]) for k, c in enumerate([0.6, 0.6, 0.9, 0.9])]
    assert out == [False, False, False, True]


def test_hit_ratio_counts_windows_in_view():
    # in view in 4 windows, detected in the 1st and the 4th: ratio 2/4
    cfg = replace(TRACKED, min_hit_ratio=0.5)
    t = PersonTracker(cfg)
    poses = [[0, 0, 0], [0.2, 0, 0], [0.4, 0, 0], [1.0, 0, 0]]
    dets = [PERSON, np.zeros((0, 2)), np.zeros((0, 2)), PERSON]
    out = [t.update(p, d, [0.9] * len(d), float(k)) for k, (p, d) in enumerate(zip(poses, dets))]
    assert out[3].tolist() == [True] and t.tracks[0].hit_ratio() == pytest.approx(0.5)
    t = PersonTracker(replace(TRACKED, min_hit_ratio=0.6))
    out = [t.update(p, d, [0.9] * len(d), float(k)) for k, (p, d) in enumerate(zip(poses, dets))]
    assert out[3].tolist() == [False]
    # windows facing away do not count against it
    t = PersonTracker(replace(TRACKED, min_hit_ratio=0.6))
    poses = [[0, 0, 0], [0.2, 0, math.pi], [0.4, 0, math.pi], [1.0, 0, 0]]
    out = [t.update(p, d, [0.9] * len(d), float(k)) for k, (p, d) in enumerate(zip(poses, dets))]
    assert out[3].tolist() == [True] and t.tracks[0].in_view == 2


def _view(laser_pose, occluder_range=None, half=0.2, n=361):
    """A LaserView from ``laser_pose`` (map): 6 m everywhere, ``occluder_range`` m within +-``half`` rad of the heading."""
    a = np.linspace(-1.8, 1.8, n)
    r = np.full(n, 6.0)
    if occluder_range is not None:
        r[np.abs(a) <= half] = occluder_range
    return LaserView(np.asarray(laser_pose, dtype=float), a, r)


def test_laser_view_occlusion_geometry():
    v = _view([0.0, 0.0, 0.0], occluder_range=2.0)
    # behind the occluder (2 m) on the heading; in front of it; beside it (bearing 0.64 rad, beam 6 m);
    # just behind the occluder (within the margin); outside the beams' span (bearing pi)
    pts = np.array([[4.0, 0.0], [1.5, 0.0], [4.0, 3.0], [2.2, 0.0], [-3.0, 0.0]])
    assert v.occluded(pts, 0.3).tolist() == [True, False, False, False, False]
    assert v.occluded(pts, 2.5).tolist() == [False] * 5
    # the laser's pose is applied: the same scene seen from (1, 1) facing +y
    v2 = _view([1.0, 1.0, math.pi / 2], occluder_range=2.0)
    assert v2.occluded([[1.0, 5.0], [1.0, 2.5]], 0.3).tolist() == [True, False]
    back = LaserView.from_json(v.to_json())
    np.testing.assert_allclose(back.angles, v.angles, atol=1e-12)
    np.testing.assert_allclose(back.ranges, v.ranges)
    inf = LaserView(np.zeros(3), np.array([-0.1, 0.0, 0.1]), np.array([np.inf, np.inf, np.inf]))
    assert LaserView.from_json(inf.to_json()).ranges.tolist() == [math.inf] * 3
    assert not inf.occluded([[3.0, 0.0]], 0.3).any()  # no return: nothing in front
    assert LaserView.from_json(None) is None and LaserView.from_json(v) is v


def test_hidden_windows_do_not_count_against_the_hit_ratio():
    # detected, then in view in four windows in which someone stands in front of the person (the
    # beam returns at 1.5 m, the person is at 3 m), then detected again from 1 m further on
    windows = [([0, 0, 0], PERSON, None)]
    windows += [([0.1 * k, 0, 0], np.zeros((0, 2)), _view([0.202 + 0.1 * k, 0, 0], 1.5)) for k in range(4)]
    windows += [([1.0, 0, 0], PERSON, None)]

    def run(cfg):
        t = PersonTracker(cfg)
        out = [t.update(p, d, [0.9] * len(d), float(k), view=v) for k, (p, d, v) in enumerate(windows)]
        return t.tracks[0], out[-1].tolist()

    track, last = run(PLAIN)  # occlusion_margin 0.3 (the default)
    assert track.in_view == 2 and last == [True]
    track, last = run(replace(PLAIN, occlusion_margin=0.0))  # occlusion ignored: 2 hits in 6 windows
    assert track.in_view == 6 and last == [False]
    # unobstructed views in which the person was missed still count against it
    windows[1:4] = [([0.0, 0, 0], np.zeros((0, 2)), _view([0.202, 0, 0], None))] * 3
    track, last = run(PLAIN)
    assert track.in_view == 5 and last == [False]


def test_field_of_view_geometry():
    cfg = TRACKED  # +-1.804 rad, 8 m, laser 0.202 m ahead
    pts = np.array([[2.0, 0.0], [-2.0, 0.0], [8.5, 0.0], [0.0, 2.0], [7.9, 0.0]])
    assert in_field_of_view([0, 0, 0], pts, cfg).tolist() == [True, False, False, True, True]
    # rotated robot: the point behind becomes ahead
    assert in_field_of_view([0, 0, math.pi], pts[:2], cfg).tolist() == [False, True]


def test_two_close_people_keep_two_tracks_one_to_one():
    t = PersonTracker(TRACKED)
    two = np.array([[3.0, 0.0], [3.0, 0.3]])
    for k, x in enumerate([0.0, 1.0]):
        out = t.update([x, 0, 0], two, [0.9, 0.9], float(k))
    assert len(t.tracks) == 2 and out.tolist() == [True, True]


def test_gate_grows_with_time_only_with_max_speed():
    moved = np.array([[4.0, 0.0]])
    t = PersonTracker(TRACKED)  # max_speed 0: 1 m away after 2 s is another track
    t.update([0, 0, 0], PERSON, [0.9], 0.0)
    t.update([0, 0, 0], moved, [0.9], 2.0)
    assert len(t.tracks) == 2
    t = PersonTracker(replace(TRACKED, max_speed=0.5))  # gate 0.35 + 0.5 * 2 = 1.35 m
    t.update([0, 0, 0], PERSON, [0.9], 0.0)
    t.update([0, 0, 0], moved, [0.9], 2.0)
    assert len(t.tracks) == 1 and t.tracks[0].hits == 2


def test_track_position_mean_or_last():
    t = PersonTracker(TRACKED)
    t.update([0, 0, 0], [[3.0, 0.0]], [0.9], 0.0)
    t.update([0, 0, 0], [[3.2, 0.0]], [0.9], 1.0)
    assert t.tracks[0].xy.tolist() == pytest.approx([3.1, 0.0])
    t = PersonTracker(replace(TRACKED, position="last"))
    t.update([0, 0, 0], [[3.0, 0.0]], [0.9], 0.0)
    t.update([0, 0, 0], [[3.2, 0.0]], [0.9], 1.0)
    assert t.tracks[0].xy.tolist() == pytest.approx([3.2, 0.0])


def test_config_yaml_matches_the_code_and_rejects_bad_values():
    raw = load_yaml(package_path("config", "policy.yaml"))["confirmation"]
    # the shipped block = the code's tracked rule with the footprint veto off (chosen on the tune range)
    assert load_confirmation_config() == ConfirmationConfig(**raw) == replace(TRACKED, min_footprint_share=0.0)
    assert load_confirmation_config(overrides={"rule": "any"}).rule == "any"
    with pytest.raises(ValueError):
        confirmation_from_mapping({"rule": "sometimes"})
    with pytest.raises(ValueError):
        confirmation_from_mapping({"min_snapshot": 2})  # typo
    with pytest.raises(ValueError):
        ConfirmationConfig(min_hit_ratio=1.5)
    with pytest.raises(ValueError):
        PersonTracker(TRACKED).update([0, 0, 0], PERSON, [0.9, 0.8], 0.0)


# ---------------------------------------------------------------------------- people_first
def _scene():
    rng = np.random.default_rng(0)
    likely = np.array([3.0, 0.1]) + rng.normal(0, 0.05, (6, 2))  # legs near the person
    undefined = np.array([-3.0, 0.0]) + rng.normal(0, 0.05, (40, 2))  # a big UNDEFINED group
    return likely, undefined


def test_people_first_approaches_an_unconfirmed_person_in_danger_only():
    likely, undefined = _scene()
    cfg = replace(PRESETS["social_confirm"], feasible_goals=False)
    robot = np.array([0.0, 0.0, 0.0])
    danger = DeterministicPolicy("DANGER", cfg)
    d = danger.decide(robot, likely, undefined, PERSON, [0.8], 0.0)
    assert d.target_kind == "PERSON" and d.action == Action.GO_LIKELY and d.fallback == "people_first"
    assert d.thesis_action == Action.GO_UNDEFINED  # Eq 5.18 argmax: the 40-point group wins
    assert float(np.hypot(*(d.goal[:2] - PERSON[0]))) == pytest.approx(cfg.people_approach_distance)
    assert len(d.target_ids) == 6  # the LIKELY points on the person enter the memory list
    discover = DeterministicPolicy("DISCOVER", cfg)
    d2 = discover.decide(robot, likely, undefined, PERSON, [0.8], 0.0)
    assert d2.target_kind == "UNDEFINED" and d2.action == d2.thesis_action == Action.GO_UNDEFINED
    # the thesis presets never do it
    d3 = DeterministicPolicy("DANGER", PRESETS["social"]).decide(robot, likely, undefined, PERSON, [0.8], 0.0)
    assert d3.target_kind != "PERSON" and d3.action == d3.thesis_action


def test_people_first_gives_up_after_its_attempts_and_skips_confirmed_people():
    likely, undefined = _scene()
    cfg = replace(PRESETS["social_confirm"], feasible_goals=False, people_first_attempts=2)
    p = DeterministicPolicy("DANGER", cfg)
    robot = np.array([0.0, 0.0, 0.0])
    kinds = [p.decide(robot, likely, undefined, PERSON, [0.8], float(k)).target_kind for k in range(3)]
    assert kinds == ["PERSON", "PERSON", "UNDEFINED"]  # staring never confirms; 2 attempts, then Eq 5.18
    q = DeterministicPolicy("DANGER", cfg)
    q.decide(robot, likely, undefined, PERSON, [0.9], 0.0)
    d = q.decide(np.array([1.5, 0.0, 0.0]), likely, undefined, PERSON, [0.9], 1.0)  # confirmed now (1.5 m)
    assert d.target_kind != "PERSON"


def test_people_first_feasible_goal_is_a_new_viewpoint():
    from social_active_perception.navigation.grid import OccupancyGrid

    likely, undefined = _scene()
    grid = OccupancyGrid(np.zeros((200, 200), dtype=np.int8), 0.05, (-5.0, -5.0))
    p = DeterministicPolicy("DANGER", PRESETS["social_confirm"])
    p.set_map(grid)
    robot = np.array([0.0, 0.0, 0.0])
    d = p.decide(robot, likely, undefined, PERSON, [0.8], 0.0)
    assert d.target_kind == "PERSON"
    goal = d.goal
    bearing_now = math.atan2(robot[1] - PERSON[0, 1], robot[0] - PERSON[0, 0])
    bearing_goal = math.atan2(goal[1] - PERSON[0, 1], goal[0] - PERSON[0, 0])
    change = abs((bearing_goal - bearing_now + math.pi) % (2 * math.pi) - math.pi)
    assert change >= PRESETS["social_confirm"].people_view_change - 1e-9
    assert float(np.hypot(*(goal[:2] - robot[:2]))) >= TRACKED.min_baseline
    assert float(np.hypot(*(goal[:2] - PERSON[0]))) >= PRESETS["social_confirm"].personal_space_radius


def test_people_first_view_hops_to_the_pose_that_sees_most_unconfirmed_people():
    likely, undefined = _scene()
    cfg = replace(PRESETS["social_confirm_view"], feasible_goals=False, view_step=1.0, view_range=6.0,
                  people_first_attempts=1)
    assert cfg.people_first_active  # both scenarios
    people = np.array([[3.0, 0.0], [3.0, 1.5], [-4.0, 0.0]])  # two ahead, one behind
    p = DeterministicPolicy("DISCOVER", cfg)
    robot = np.array([0.0, 0.0, 0.0])
    d = p.decide(robot, likely, undefined, people, [0.9, 0.9, 0.9], 0.0)
    assert d.target_kind == "PERSON" and d.fallback == "people_first"
    assert float(np.hypot(*(d.goal[:2] - robot[:2]))) == pytest.approx(1.0)  # a hop of view_step
    # the chosen pose faces the centroid of the three and keeps all of them within range and +-1.75 rad
    c = people.mean(axis=0)
    assert d.goal[2] == pytest.approx(math.atan2(c[1] - d.goal[1], c[0] - d.goal[0]))
    rel = people - d.goal[:2]
    bearing = np.abs((np.arctan2(rel[:, 1], rel[:, 0]) - d.goal[2] + math.pi) % (2 * math.pi) - math.pi)
    assert np.all((np.hypot(rel[:, 0], rel[:, 1]) <= 6.0) & (bearing <= 1.75))
    # one attempt each: the same people from the same place are left to the thesis choice next time
    d2 = p.decide(robot, likely, undefined, people, [0.9, 0.9, 0.9], 1.0)
    assert d2.target_kind != "PERSON"
    with pytest.raises(ValueError):
        replace(cfg, people_first_mode="sweep")


def test_people_first_crowd_mode_hops_in_a_crowd_and_approaches_one_person_otherwise():
    likely, undefined = _scene()
    cfg = replace(PRESETS["social_confirm_auto"], feasible_goals=False, crowd_size=3)
    assert cfg.people_first_mode == "crowd" and cfg.people_first_active
    robot = np.array([0.0, 0.0, 0.0])
    crowd = np.array([[3.0, 0.0], [3.0, 1.5], [4.0, -1.0]])
    few = crowd[:2]
    for scenario in ("DANGER", "DISCOVER"):  # a crowd: the re-viewing hop in both scenarios
        d = DeterministicPolicy(scenario, cfg).decide(robot, likely, undefined, crowd, [0.9] * 3, 0.0)
        assert d.fallback == "people_first" and float(np.hypot(*d.goal[:2])) == pytest.approx(cfg.view_step)
    # few people: DANGER approaches one of them (people_approach_distance), DISCOVER keeps the thesis choice
    d = DeterministicPolicy("DANGER", cfg).decide(robot, likely, undefined, few, [0.9] * 2, 0.0)
    assert d.fallback == "people_first"
    assert float(np.hypot(*(d.goal[:2] - d.target_centroid))) == pytest.approx(cfg.people_approach_distance)
    d = DeterministicPolicy("DISCOVER", cfg).decide(robot, likely, undefined, few, [0.9] * 2, 0.0)
    assert d.target_kind != "PERSON" and d.fallback != "people_first"
    # low-confidence detections do not make a crowd
    d = DeterministicPolicy("DISCOVER", cfg).decide(robot, likely, undefined, crowd, [0.9, 0.9, 0.5], 0.0)
    assert d.fallback != "people_first"
    with pytest.raises(ValueError):
        replace(cfg, crowd_size=0)


# ---------------------------------------------------------------- leg-footprint veto and field-of-view margin
VETO = replace(PLAIN, min_footprint_share=0.34, min_footprint_rms=0.03, max_footprint_rms=0.045)
# three viewpoints 0.6 m apart, all looking at PERSON (3, 0) from the -x side
VIEWS = [[0.0, 0.0, 0.0], [0.0, 0.6, 0.0], [0.0, -0.6, 0.0]]


def feed(tracker, footprints, xy=PERSON, views=VIEWS):
    return [tracker.update(v, xy, [0.9], float(k), footprint=[f]).tolist()[0]
            for k, (v, f) in enumerate(zip(views, footprints))]


def test_footprint_veto_keeps_a_round_track_unconfirmed():
    # a cone: one clean circle from every viewpoint
    assert feed(PersonTracker(VETO), [0.015, 0.012, 0.018]) == [False, False, False]
    # the same detections without the veto are confirmed at the second viewpoint
    assert feed(PersonTracker(PLAIN), [0.015, 0.012, 0.018]) == [False, True, True]


def test_footprint_veto_confirms_two_legs_seen_in_a_share_of_the_views():
    t = PersonTracker(VETO)
    # view 2 completes the tracked rule, and 1 of 2 measured views (50% >= 34%) is in the band
    assert feed(t, [0.012, 0.035, 0.014]) == [False, True, True]
    assert t.tracks[0].footprint_share(0.03, 0.045) == pytest.approx(1.0 / 3.0)


def test_footprint_share_boundaries_and_inf():
    t = PersonTracker(VETO)
    feed(t, [0.03, 0.045, float("inf")])  # both band edges count; "on a wall" is measured, outside the band
    assert t.tracks[0].footprint_share(0.03, 0.045) == pytest.approx(2.0 / 3.0)
    t2 = PersonTracker(VETO)
    assert feed(t2, ["inf", "inf", "inf"]) == [False, False, False]  # JSON logs write "inf"
    assert feed(PersonTracker(VETO), [None, None, None]) == [False, True, True]  # never measured: no veto


def test_a_rough_outline_too_small_for_two_legs_is_not_a_pair():
    # a cone whose outline fits RMS 0.031 (inside the two-leg band) over a 0.069 m circle
    def run(cfg, radius):
        t = PersonTracker(cfg)
        return [t.update(v, PERSON, [0.9], float(k), footprint=[0.031], outline_radius=[radius]).tolist()[0]
                for k, v in enumerate(VIEWS)]

    pair = replace(VETO, min_pair_radius=0.09)
    assert run(pair, 0.069) == [False, False, False]
    assert run(pair, 0.11) == [False, True, True]  # two legs side by side: a circle of >= 0.10 m
    assert run(pair, float("nan")) == [False, True, True]  # radius unknown: not checked
    assert run(replace(pair, min_pair_radius=0.0), 0.069) == [False, True, True]  # check off
    t = PersonTracker(pair)
    t.update(VIEWS[0], PERSON, [0.9], 0.0, footprint=[0.031], outline_radius=[0.069])
    t.update(VIEWS[1], PERSON, [0.9], 1.0, footprint=[0.035], outline_radius=[0.12])
    assert t.tracks[0].footprint_share(0.03, 0.045, 0.04, 0.06, 0.09) == pytest.approx(0.5)
    assert t.tracks[0].footprint_share(0.03, 0.045, 0.04, 0.06, 0.0) == pytest.approx(1.0)


def test_min_footprint_views_vetoes_a_still_track_that_was_never_measured():
    cfg = replace(VETO, min_footprint_views=1)
    assert feed(PersonTracker(cfg), [None, None, None]) == [False, False, False]
    assert feed(PersonTracker(cfg), [None, 0.035, None]) == [False, True, True]


def test_a_moving_track_is_exempt_from_the_veto():
    cfg = replace(VETO, min_footprint_views=1, gate=1.0)
    walker = [np.array([[3.0 + 0.3 * k, 0.0]]) for k in range(3)]  # detections spread 0.6 m > moving_spread 0.5
    t = PersonTracker(cfg)
    out = [t.update(v, xy, [0.9], float(k), footprint=[0.01]).tolist()[0]
           for k, (v, xy) in enumerate(zip(VIEWS, walker))]
    assert out == [False, False, True]  # at the third window the spread exceeds 0.5 m
    assert t.tracks[0].spread() == pytest.approx(0.6)


def test_fov_margin_confirms_only_away_from_the_edge_of_the_view():
    cfg = replace(PLAIN, fov_margin=0.25)
    person = np.array([[0.5, 2.0]])  # bearing ~1.33 rad from the first pose: inside the 1.80 - 0.25 margin
    t = PersonTracker(cfg)
    # second window from a pose that sees it at ~1.70 rad: the tracked rule holds, but it is at the edge
    edge_pose = [0.6, -0.5, -0.07]
    assert t.update([0.0, 0.0, 0.0], person, [0.9], 0.0).tolist() == [False]
    assert t.update(edge_pose, person, [0.9], 1.0).tolist() == [False]
    assert t.tracks[0].hits == 2 and t.tracks[0].baseline() > 0.5  # the edge detection still counts as a hit
    # the same second window without the margin confirms
    t0 = PersonTracker(PLAIN)
    t0.update([0.0, 0.0, 0.0], person, [0.9], 0.0)
    assert t0.update(edge_pose, person, [0.9], 1.0).tolist() == [True]
    # a third window that sees it centrally confirms
    assert t.update([0.0, 1.0, 1.57], person, [0.9], 2.0).tolist() == [True]


def test_one_round_leg_counts_as_a_person_but_a_cone_or_pole_does_not():
    views = [0.012, 0.015, 0.011]  # round from every viewpoint
    def run(radii, cfg=VETO):
        t = PersonTracker(cfg)
        return [t.update(v, PERSON, [0.9], float(k), footprint=[f], outline_radius=[r]).tolist()[0]
                for k, (v, f, r) in enumerate(zip(VIEWS, views, radii))]
    assert VETO.min_leg_radius == 0.04 and VETO.max_leg_radius == 0.06
    # the Kasa radius of one 0.067 m leg in the median scan (~0.05 m): a person seen side-on
    assert run([0.05, 0.052, 0.048]) == [False, True, True]
    assert run([0.085, 0.09, 0.08]) == [False, False, False]  # a cone (r 0.11 m fits ~0.085)
    assert run([0.028, 0.03, 0.025]) == [False, False, False]  # a pole
    assert run([None, None, None]) == [False, False, False]  # radius unknown: the RMS alone decides
    assert run([0.05, 0.052, 0.048], replace(VETO, max_leg_radius=0.0)) == [False, False, False]  # band off
    # both band edges count; a two-leg RMS counts whatever its radius
    t = PersonTracker(VETO)
    for k, (f, r) in enumerate([(0.012, 0.04), (0.012, 0.06), (0.035, 0.2), (0.012, 0.07)]):
        t.update(VIEWS[k % 3], PERSON, [0.9], float(k), footprint=[f], outline_radius=[r])
    assert t.tracks[0].footprint_share(0.03, 0.045, 0.04, 0.06) == pytest.approx(0.75)
    assert t.tracks[0].footprint_share(0.03, 0.045) == pytest.approx(0.25)


def test_footprint_length_must_match_and_parameters_are_checked():
    with pytest.raises(ValueError):
        PersonTracker(VETO).update([0, 0, 0], PERSON, [0.9], 0.0, footprint=[0.01, 0.02])
    with pytest.raises(ValueError):
        PersonTracker(VETO).update([0, 0, 0], PERSON, [0.9], 0.0, footprint=[0.01], outline_radius=[0.05, 0.05])
    for bad in ({"min_footprint_share": 1.5}, {"min_footprint_views": -1}, {"fov_margin": -0.1},
                {"min_footprint_rms": -0.01}, {"moving_spread": -1.0}, {"min_leg_radius": 0.07},
                {"min_leg_radius": -0.01, "max_leg_radius": 0.0}):
        with pytest.raises(ValueError):
            ConfirmationConfig(rule="tracked", **bad)


def test_shipped_tracked_rule_has_the_veto_off_and_the_margin_on():
    cfg = load_confirmation_config()
    assert cfg == replace(TRACKED, min_footprint_share=0.0) and cfg.min_footprint_views == 0
    assert cfg.fov_margin > 0 and cfg.min_moving_windows == 2
    # the veto's bands stay as they were, for --confirm min_footprint_share=0.34
    assert TRACKED.min_footprint_share == 0.34 and cfg.min_footprint_rms < cfg.max_footprint_rms
    assert 0 < cfg.min_leg_radius < cfg.max_leg_radius < 0.074  # below the fitted radius of a cone


def test_people_first_does_not_go_round_a_person_who_fills_the_corridor():
    from social_active_perception.navigation.grid import OccupancyGrid

    # a 2 m wide corridor along x; the person stands in its middle, 3 m ahead of the robot
    data = np.zeros((40, 200), dtype=np.int8)
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = 100
    grid = OccupancyGrid(data, 0.05, (-1.0, -1.0))
    likely, undefined = _scene()
    robot = np.array([0.0, 0.0, 0.0])
    goals = {}
    for clearance in (1.2, 0.0):
        p = DeterministicPolicy("DANGER", replace(PRESETS["social_confirm"], people_pass_clearance=clearance))
        p.set_map(grid)
        d = p.decide(robot, likely, undefined, PERSON, [0.8], 0.0)
        assert d.target_kind == "PERSON"
        goals[clearance] = d.goal
    # without the clearance, the 45 deg view change sends it past the person to the far side, where the
    # path follower would stop in front of them; with it, the next viewpoint is on the robot's side
    assert goals[0.0][0] > PERSON[0, 0]
    assert goals[1.2][0] < PERSON[0, 0] - PRESETS["social_confirm"].people_approach_distance + 1e-6
    assert float(np.hypot(*(goals[1.2][:2] - robot[:2]))) >= TRACKED.min_baseline
    with pytest.raises(ValueError):
        replace(PRESETS["social_confirm"], people_pass_clearance=-1.0)


# ---------------------------------------------------------------- walkers (the tracker's moving flag)
WALK = replace(TRACKED, min_moving_windows=2)
STILL = replace(TRACKED, min_moving_windows=0)  # the rule before walkers


def _walker_windows(cfg, flags, robot=(0.0, 0.0, 0.0), speed=1.2, gap=5.0):
    """A walker crossing in front of a robot that stands still: one window every ``gap`` s, the walker
    ``speed * gap`` m further along y at x = 3 m; ``flags`` its moving flag per window."""
    t = PersonTracker(cfg)
    out = []
    for k, flag in enumerate(flags):
        xy = np.array([[3.0, -2.0 + 0.25 * speed * gap * k]])
        out.append(bool(t.update(list(robot), xy, [0.9], gap * k, moving=[flag])[0]))
    return t, out


def test_a_walker_seen_moving_in_k_windows_is_confirmed_without_the_robot_moving():
    # the robot stands still, the walker is never at the same place twice: the still-window rule cannot confirm it
    assert TRACKED == WALK  # the shipped rule has the walker path on
    _, still_rule = _walker_windows(STILL, [True, True, True])
    assert still_rule == [False, False, False]
    t, walker_rule = _walker_windows(WALK, [True, True, True])
    assert walker_rule == [False, True, True]  # confirmed in the 2nd moving window
    assert len(t.tracks) == 1 and t.tracks[0].moving_windows == 3  # one track: the gate followed the walker
    # k = 1: the first moving window is enough; k = 3: the third
    assert _walker_windows(replace(STILL, min_moving_windows=1), [True, True])[1] == [True, True]
    assert _walker_windows(replace(STILL, min_moving_windows=3), [True, True, True])[1] == [False, False, True]


def test_walker_rule_needs_moving_flags_and_confidence():
    # the same walker without the tracker's flags (unknown or False): the moving gate does not apply
    assert _walker_windows(WALK, [False, False, False])[1] == [False, False, False]
    t = PersonTracker(WALK)
    for k in range(3):
        assert not t.update([0, 0, 0], np.array([[3.0, -2.0 + 1.5 * k]]), [0.9], 5.0 * k).any()  # moving=None
    # a moving but unconfident detection (median confidence < min_median_confidence) is not confirmed
    t = PersonTracker(WALK)
    out = [bool(t.update([0, 0, 0], np.array([[3.0, -2.0 + 1.5 * k]]), [0.5], 5.0 * k, moving=[True])[0])
           for k in range(3)]
    assert out == [False, False, False] and t.tracks[0].moving_windows == 3


def test_moving_gate_pairs_walkers_only_and_flags_are_checked():
    # a moving detection does not join a still track far away; a still detection does not join a walker
    t = PersonTracker(WALK)
    t.update([0, 0, 0], np.array([[3.0, 0.0], [3.0, -2.0]]), [0.9, 0.9], 0.0, moving=[False, True])
    t.update([0, 0, 0], np.array([[3.0, 2.5], [3.0, 4.0]]), [0.9, 0.9], 5.0, moving=[False, True])
    assert [tr.hits for tr in t.tracks] == [1, 2, 1]  # the walker's track went on, the far still one is new
    assert t.tracks[1].moving_windows == 2 and t.tracks[1].xy.tolist() == [3.0, 4.0]  # a walker is where it was last
    with pytest.raises(ValueError):
        PersonTracker(WALK).update([0, 0, 0], PERSON, [0.9], 0.0, moving=[True, False])
    # an empty list is "unknown" (a DetectedPeople message without the field)
    assert PersonTracker(WALK).update([0, 0, 0], PERSON, [0.9], 0.0, moving=[]).tolist() == [False]
    with pytest.raises(ValueError):
        ConfirmationConfig(rule="tracked", min_moving_windows=-1)
    with pytest.raises(ValueError):
        ConfirmationConfig(rule="tracked", moving_speed=-0.5)
    assert confirmation_from_mapping({"min_moving_windows": "2"}).min_moving_windows == 2


def test_walker_rule_reads_the_perception_window_and_the_policy_observation():
    from social_active_perception.perception.window import PerceptionWindow
    from social_active_perception.policy.strategy import Observation

    window = PerceptionWindow()
    t = PersonTracker(WALK)
    confirmed = []
    for k in range(2):
        window.clear()
        for j in range(3):  # three scans of one window: the tracker flags the walker in every one
            window.add_detections([0.0, 0.0, 0.0], np.array([[3.0, -2.0 + 6.0 * k + 0.1 * j]]), np.array([0.9]),
                                  np.array([True]))
        snap = window.snapshot()
        assert snap.moving().tolist() == [True]
        confirmed.append(bool(t.update([0, 0, 0], snap.people, snap.people_confidence, 5.0 * k,
                                       moving=snap.moving())[0]))
    assert confirmed == [False, True]
    obs = Observation.from_inputs([0, 0, 0], np.zeros((0, 2)), np.zeros((0, 2)), PERSON, [0.9], 0.0, moving=[True])
    assert obs.moving.tolist() == [True]
    assert Observation.from_inputs([0, 0, 0], np.zeros((0, 2)), np.zeros((0, 2)), PERSON, [0.9]).moving.tolist() == [
        False]
