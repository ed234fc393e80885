"""DeterministicPolicy end to end on scenes rebuilt from the thesis examples (5.6.3, Tables 5.5-5.13)."""
from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from social_active_perception.navigation.grid import OccupancyGrid
from social_active_perception.policy import PRESETS, Action, DeterministicPolicy, cluster_points

TOL = 1e-4
SPREAD = 0.02  # metres, radius of the points of a group around its mean

# Per example: LIKELY and UNDEFINED groups as (d, group size, visited points), then the expected
# table rows (x, d, e^x/d^2, ln(x+eps), U), the action table and the thesis target.
EXAMPLES = {
    "go_likely": dict(
        likely=[(1.26025, 2, 0), (1.21748, 2, 0), (2.37010, 6, 0)],
        undefined=[(6.02892, 7, 0), (5.35222, 2, 0), (6.11658, 1, 0)],
        rows_l=[(2, 1.26025, 4.65240, 0.69315, 5.34555), (2, 1.21748, 4.98503, 0.69315, 5.67818),
                (6, 2.37010, 71.81796, 1.79176, 73.60972)],
        rows_u=[(7, 6.02892, 30.17053, 1.94591, 32.11644), (2, 5.35222, 0.25794, 0.69315, 0.95109),
                (1, 6.11658, 0.07266, 1.11022e-15, 0.07266)],
        maxima=[73.60972, 32.11644, 4.0], final=[36.80486, 32.11644, 0.4], action=Action.GO_LIKELY,
        target=("LIKELY", 2, (4.07333, 5.39833))),
    "go_undefined": dict(
        likely=[(1.11831, 3, 3), (0.86812, 2, 0)],
        undefined=[(1.71627, 2, 0), (1.28990, 3, 0), (5.21914, 7, 0), (4.24306, 2, 0), (5.07776, 1, 0)],
        rows_l=[(0, 1.11831, 0.79956, -34.53878, -33.73922), (2, 0.86812, 9.80462, 0.69315, 10.49777)],
        rows_u=[(2, 1.71627, 2.50852, 0.69315, 3.20167), (3, 1.28990, 12.07175, 1.09861, 13.17036),
                (7, 5.21914, 40.25900, 1.94591, 42.20491), (2, 4.24306, 0.41042, 0.69315, 1.10357),
                (1, 5.07776, 0.10543, 1.11022e-15, 0.10543)],
        maxima=[10.49777, 42.20491, 5.33333], final=[5.24888, 42.20491, 0.53333], action=Action.GO_UNDEFINED,
        target=("UNDEFINED", 2, (7.87286, 2.88714))),
    "scanning": dict(
        likely=[(1.19928, 1, 1)],
        undefined=[(2.00785, 4, 4), (2.53165, 4, 4), (1.47941, 4, 4), (3.98007, 2, 1), (3.86569, 2, 1),
                   (4.37350, 3, 2)],
        rows_l=[(0, 1.19928, 0.69528, -34.53878, -33.84350)],
        rows_u=[(0, 2.00785, 0.24805, -34.53878, -34.29073), (0, 2.53165, 0.15602, -34.53878, -34.38276),
                (0, 1.47941, 0.45690, -34.53878, -34.08188), (1, 3.98007, 0.17160, 1.11022e-15, 0.17160),
                (1, 3.86569, 0.18190, 1.11022e-15, 0.18190), (1, 4.37350, 0.14211, 1.11022e-15, 0.14211)],
        maxima=[-33.84350, 0.18190, 21.05263], final=[-16.92175, 0.18190, 2.10526], action=Action.SCANNING,
        target=None, robot=(3.92544, 3.39594)),
}


def _angles(radii):
    """Greedy directions keeping the group centroids as far apart as possible."""
    cand = np.linspace(0, 2 * np.pi, 360, endpoint=False)
    chosen = [0.0]
    for i in range(1, len(radii)):
        placed = np.array([[radii[j] * np.cos(a), radii[j] * np.sin(a)] for j, a in enumerate(chosen)])
        xy = radii[i] * np.stack([np.cos(cand), np.sin(cand)], axis=1)
        sep = np.min(np.hypot(xy[:, None, 0] - placed[None, :, 0], xy[:, None, 1] - placed[None, :, 1]), axis=1)
        chosen.append(float(cand[np.argmax(sep)]))
    return np.array(chosen)


def _group(centre, n):
    """n points on a regular polygon of radius SPREAD: their mean is the centre."""
    if n == 1:
        return np.array([centre])
    t = 2 * np.pi * np.arange(n) / n
    return centre + SPREAD * np.stack([np.cos(t), np.sin(t)], axis=1)


def _scene(ex):
    """Robot pose and (points, visited-mask) per class so that the thesis distances hold exactly."""
    sets = {}
    for kind in ("likely", "undefined"):
        radii = np.array([g[0] for g in ex[kind]])
        ang = _angles(radii)
        sets[kind] = (radii, ang)
    if ex["target"] is not None:
        kind, k, mean = ex["target"]
        radii, ang = sets[kind.lower()]
        robot = np.array(mean) - radii[k] * np.array([np.cos(ang[k]), np.sin(ang[k])])
    else:
        robot = np.array(ex["robot"])
    out = {}
    for kind in ("likely", "undefined"):
        radii, ang = sets[kind]
        pts, visited = [], []
        for (d, n, v), a in zip(ex[kind], ang):
            pts.append(_group(robot + d * np.array([np.cos(a), np.sin(a)]), n))
            visited += [True] * v + [False] * (n - v)
        # The groups as built must be what Ward finds. Note: Table 5.8's two LIKELY groups (1.118
        # and 0.868 m from the robot) are < 2 m apart; Ward keeps a 3- and a 2-point group apart
        # because their linkage distance is sqrt(2*3*2/5) = 1.55 times the centroid distance.
        truth = np.repeat(np.arange(len(radii)), [g[1] for g in ex[kind]])
        assert cluster_points(np.concatenate(pts)).labels.tolist() == truth.tolist()
        out[kind] = (np.concatenate(pts), np.array(visited))
    return np.array([robot[0], robot[1], 0.0]), out


def _policy_with_memory(ex, **cfg):
    pose, sc = _scene(ex)
    policy = DeterministicPolicy("DISCOVER", replace(PRESETS["thesis_examples"], **cfg) if cfg else None,
                                 rng=np.random.default_rng(0))
    (pl, vl), (pu, vu) = sc["likely"], sc["undefined"]
    ids = policy.memory.assign_ids(np.concatenate([pl, pu]))
    policy.memory.mark_visited(ids[np.concatenate([vl, vu])])
    return policy, pose, pl, pu


@pytest.mark.parametrize("name", list(EXAMPLES))
def test_thesis_example_tables(name):
    ex = EXAMPLES[name]
    policy, pose, pl, pu = _policy_with_memory(ex)
    dec = policy.decide(pose, pl, pu, detections=np.empty((0, 2)))
    for table, rows in ((dec.likely, ex["rows_l"]), (dec.undefined, ex["rows_u"])):
        got = np.array([[r["x"], r["d"], r["exp_term"], r["log_term"], r["utility"]] for r in table.rows()])
        np.testing.assert_allclose(got, np.array(rows), atol=TOL)
    np.testing.assert_allclose(dec.max_utilities, ex["maxima"], atol=TOL)
    np.testing.assert_allclose(dec.weighted, ex["final"], atol=TOL)
    np.testing.assert_allclose(dec.priorities, [0.5, 1.0, 0.1])
    assert dec.action == dec.thesis_action == ex["action"]
    assert [r["final_utility"] for r in dec.action_table()] == pytest.approx(ex["final"], abs=TOL)
    assert (dec.n_likely, dec.n_undefined) == (len(pl), len(pu))
    if ex["target"] is None:
        assert dec.target_cluster is None and dec.target_ids.size == 0
        assert np.hypot(*(dec.goal[:2] - pose[:2])) == pytest.approx(0.5, abs=1e-9)
    else:
        kind, k, mean = ex["target"]
        assert (dec.target_kind, dec.target_cluster) == (kind, k)
        np.testing.assert_allclose(dec.target_centroid, mean, atol=1e-9)
        assert dec.target_distance == pytest.approx(ex[kind.lower()][k][0], abs=1e-9)
        assert np.hypot(*(dec.goal[:2] - np.array(mean))) == pytest.approx(1.2, abs=1e-9)
        assert dec.goal[2] == pytest.approx(np.arctan2(mean[1] - dec.goal[1], mean[0] - dec.goal[0]), abs=1e-9)
    json.dumps(dec.to_dict())  # loggable


def test_visited_group_is_not_chosen_again():
    """After GO LIKELY to group 3 (Table 5.7) its 6 points are in memory: x = 0 next time."""
    ex = EXAMPLES["go_likely"]
    policy, pose, pl, pu = _policy_with_memory(ex)
    dec = policy.decide(pose, pl, pu)
    assert policy.memory.is_visited(dec.target_ids).sum() == 0
    policy.observe(np.empty((0, 2)))
    assert policy.memory.is_visited(dec.target_ids).all() and len(policy.memory) == 6
    dec2 = policy.decide(dec.goal, pl, pu)
    assert dec2.likely.x.tolist() == [2, 2, 0]
    assert dec2.action == Action.GO_UNDEFINED and dec2.target_cluster == 0  # 32.12 > 0.5 * 5.x


def test_scanning_visits_nothing_and_danger_weights():
    ex = EXAMPLES["go_likely"]
    pose, sc = _scene(ex)
    danger = DeterministicPolicy("DANGER").decide(pose, sc["likely"][0], sc["undefined"][0])
    np.testing.assert_allclose(danger.weighted, [73.60972, 0.5 * 32.11644, 0.4], atol=TOL)
    assert danger.action == Action.GO_LIKELY and danger.scenario == "DANGER"
    p = DeterministicPolicy("DISCOVER")
    p.decide([0, 0, 0], np.empty((0, 2)), np.empty((0, 2)))
    p.observe(np.empty((0, 2)))
    assert len(p.memory) == 0


def test_observe_returns_the_reward_of_table_5_15():
    policy = DeterministicPolicy("DISCOVER")
    before = np.array([[1.0, 1.0], [3.0, 1.0], [5.0, 2.0]])
    after = np.concatenate([before + 0.1, [[8.0, 8.0], [9.0, 3.0]]])
    policy.decide([0, 0, 0], before, np.empty((0, 2)), detections=before)
    t = policy.observe(after)
    assert (t.previous, t.current, t.delta_p, t.common, t.new, t.lost) == (3, 5, 2, 3, 2, 0)
    assert t.delta_reward == pytest.approx(7.5) and t.cumulative_reward == pytest.approx(7.5)
    # Next step without new detections passed to decide: the previous are the last observed.
    policy.decide([0, 0, 0], after, np.empty((0, 2)))
    t2 = policy.observe(after[:4])  # dp -1, common 4, lost 1 -> -1 + 2 - 0.5
    assert t2.delta_reward == pytest.approx(0.5) and t2.cumulative_reward == pytest.approx(8.0)


def test_empty_and_one_sided_inputs_choose_scanning():
    p = DeterministicPolicy("DANGER", rng=np.random.default_rng(1))
    d = p.decide([0, 0, 0], np.empty((0, 2)), np.empty((0, 2)))
    assert d.action == Action.SCANNING and d.max_utilities[0] == -np.inf and d.max_utilities[2] == 0.0
    d = p.decide([0, 0, 0], [[1.0, 0.0]], np.empty((0, 2)))
    assert d.action == Action.SCANNING  # |U| = 0: Eq 5.14 ~ |L| / eps
    d = p.decide([0, 0, 0], [[0.0, 0.0]], [[0.0, 0.0]])  # d = 0 clamped to min_group_distance
    assert np.isfinite(d.likely.utility).all()


def test_bad_input_raises():
    p = DeterministicPolicy()
    with pytest.raises(ValueError):
        p.decide([0, 0, 0], np.zeros((3, 3)), np.empty((0, 2)))
    with pytest.raises(ValueError):
        p.decide([0, np.nan, 0], np.zeros((1, 2)), np.empty((0, 2)))
    with pytest.raises(ValueError):
        DeterministicPolicy("RESCUE")


def test_mark_visited_on_failure_option():
    ex = EXAMPLES["go_likely"]
    policy, pose, pl, pu = _policy_with_memory(ex, mark_visited_on_failure=False)
    policy.decide(pose, pl, pu)
    policy.observe(np.empty((0, 2)), succeeded=False)
    assert len(policy.memory) == 0


def test_feasible_goals_with_a_map():
    """Table 5.5 scene in a room whose only free side of group 3 is away from the robot's line."""
    ex = EXAMPLES["go_likely"]
    pose, sc = _scene(ex)
    res = 0.1
    data = np.zeros((200, 200), dtype=np.int8)  # 20 x 20 m, origin (-5, -5)
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = 100
    grid = OccupancyGrid(data, res, (-5.0, -5.0))
    # An obstacle exactly on the thesis goal (1.2 m from the mean towards the robot).
    plain = DeterministicPolicy("DISCOVER").decide(pose, sc["likely"][0], sc["undefined"][0]).goal
    r, c = grid.world_to_cell(plain[:2])
    data[r[0] - 3:r[0] + 4, c[0] - 3:c[0] + 4] = 100
    cfg = replace(PRESETS["thesis_examples"], feasible_goals=True)
    policy = DeterministicPolicy("DISCOVER", cfg, rng=np.random.default_rng(0))
    policy.set_map(OccupancyGrid(data, res, (-5.0, -5.0)))
    dec = policy.decide(pose, sc["likely"][0], sc["undefined"][0])
    assert dec.action == Action.GO_LIKELY and dec.target_cluster == 2 and dec.fallback == ""
    assert policy.nav.reachable(pose[:2], dec.goal[:2])[0]
    group = sc["likely"][0][dec.likely.labels == 2]
    assert np.hypot(*(group - dec.goal[:2]).T).min() >= 1.2
    assert np.hypot(*(dec.goal[:2] - plain[:2])) > 0.3


@given(pl=arrays(np.float64, st.tuples(st.integers(0, 30), st.just(2)), elements=st.floats(-20, 20)),
       pu=arrays(np.float64, st.tuples(st.integers(0, 30), st.just(2)), elements=st.floats(-20, 20)),
       scenario=st.sampled_from(["DANGER", "DISCOVER"]))
@settings(max_examples=40, deadline=None)
def test_decision_is_always_well_formed(pl, pu, scenario):
    p = DeterministicPolicy(scenario, rng=np.random.default_rng(0))
    d = p.decide([0.0, 0.0, 0.0], pl, pu)
    assert d.action == Action(int(np.argmax(d.weighted)))
    assert d.goal is not None and np.isfinite(d.goal).all()
    assert d.likely.sizes.sum() == len(pl) and d.undefined.sizes.sum() == len(pu)
    assert (d.likely.x <= d.likely.sizes).all()
    if d.action != Action.SCANNING:
        assert d.target_ids.size >= 1
