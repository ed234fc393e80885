"""The thesis core of DeterministicPolicy and its strategies (policy/strategy.py, policy/people_first.py)."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from social_active_perception.perception.window import LaserView
from social_active_perception.policy import PRESETS, Action, DeterministicPolicy
from social_active_perception.policy.confirmation import ConfirmationConfig
from social_active_perception.policy.deterministic import default_strategy
from social_active_perception.policy.people_first import PeopleFirstStrategy
from social_active_perception.policy.strategy import PERSON, Observation, Proposal, Strategy

ROBOT = np.array([0.0, 0.0, 0.0])
PEOPLE = np.array([[3.0, 0.1]])


def _scene():
    rng = np.random.default_rng(0)
    likely = np.array([3.0, 0.1]) + rng.normal(0, 0.05, (6, 2))
    undefined = np.array([-3.0, 0.0]) + rng.normal(0, 0.05, (40, 2))
    return likely, undefined


def test_observation_validates_and_fills_defaults():
    likely, undefined = _scene()
    obs = Observation.from_inputs([1.0, 2.0], likely, undefined, PEOPLE, None, 4.5)
    assert obs.robot_pose.tolist() == [1.0, 2.0, 0.0] and obs.time == 4.5
    assert obs.confidences.tolist() == [1.0]  # None: 1.0 per person
    assert np.isnan(obs.footprint).all() and np.isnan(obs.outline_radius).all() and obs.view is None
    fp = Observation.from_inputs(ROBOT, likely, undefined, PEOPLE, [0.8], 0.0, footprint=["inf"], outline_radius=[None])
    assert fp.footprint.tolist() == [np.inf] and np.isnan(fp.outline_radius[0])
    none = Observation.from_inputs(ROBOT, likely, undefined, None, [0.3, 0.4], 0.0)
    assert none.people is None and none.confidences.size == 0  # confidences without people are ignored
    view = LaserView(np.zeros(3), np.array([-0.1, 0.0, 0.1]), np.array([1.0, np.inf, 2.0]))
    assert Observation.from_inputs(ROBOT, likely, undefined, PEOPLE, view=view.to_json()).view.ranges[1] == np.inf
    with pytest.raises(ValueError, match="1 people but 2 confidences"):
        Observation.from_inputs(ROBOT, likely, undefined, PEOPLE, [0.5, 0.6])
    with pytest.raises(ValueError, match="1 people but 2 footprints"):
        Observation.from_inputs(ROBOT, likely, undefined, PEOPLE, footprint=[0.03, 0.04])
    with pytest.raises(ValueError, match="robot_pose"):
        Observation.from_inputs([0.0, np.nan, 0.0], likely, undefined)
    with pytest.raises(ValueError, match="finite"):
        Observation.from_inputs(ROBOT, likely, undefined, [[np.inf, 0.0]])


@settings(max_examples=60, deadline=None)
@given(n=st.integers(0, 5), k=st.integers(1, 3), bad=st.sampled_from([None, np.nan, np.inf, -np.inf]),
       which=st.sampled_from(["likely", "undefined", "detections"]))
def test_observation_accepts_only_finite_n_by_2_points(n, k, bad, which):
    pts = np.ones((n, k))
    if bad is not None and n:
        pts[n - 1, k - 1] = bad
    args = {"likely": np.empty((0, 2)), "undefined": np.empty((0, 2)), "detections": None}
    args[which] = pts
    if n == 0 or (k == 2 and bad is None):
        obs = Observation.from_inputs(ROBOT, args["likely"], args["undefined"], args["detections"])
        got = {"likely": obs.likely, "undefined": obs.undefined, "detections": obs.people}[which]
        assert got.shape == (n if k == 2 else 0, 2)
    else:
        with pytest.raises(ValueError):
            Observation.from_inputs(ROBOT, args["likely"], args["undefined"], args["detections"])


def test_the_config_selects_the_strategy():
    tracked = ConfirmationConfig(rule="tracked")
    for preset in ("thesis_examples", "table_5_23", "social", "social_saturating"):
        assert default_strategy(replace(PRESETS[preset], scenario="DANGER"), tracked) is None
        assert DeterministicPolicy("DANGER", PRESETS[preset]).strategy is None
    assert isinstance(DeterministicPolicy("DANGER", PRESETS["social_confirm"]).strategy, PeopleFirstStrategy)
    assert DeterministicPolicy("DISCOVER", PRESETS["social_confirm"]).strategy is None  # DANGER only
    for preset in ("social_confirm_view", "social_confirm_auto"):
        for scenario in ("DANGER", "DISCOVER"):
            s = DeterministicPolicy(scenario, PRESETS[preset]).strategy
            assert isinstance(s, PeopleFirstStrategy) and s.confirmation.rule == "tracked"


def test_decide_is_choose_of_the_observation():
    likely, undefined = _scene()
    cfg = replace(PRESETS["social_confirm"], feasible_goals=False)
    a, b = DeterministicPolicy("DANGER", cfg), DeterministicPolicy("DANGER", cfg)
    for k in range(3):
        da = a.decide(ROBOT, likely, undefined, PEOPLE, [0.8])  # time None: the decision count
        db = b.choose(Observation.from_inputs(ROBOT, likely, undefined, PEOPLE, [0.8], float(k)))
        assert da.to_dict() == db.to_dict()
        a.observe(PEOPLE)
        b.observe(PEOPLE)
    assert [t.hits for t in a.strategy.tracker.tracks] == [t.hits for t in b.strategy.tracker.tracks] == [3]


class FixedGoal(Strategy):
    """Proposes one target until told to stop; counts the calls."""

    name = "fixed"

    def __init__(self, target, goal) -> None:
        self.target, self.goal = np.asarray(target, dtype=float), np.asarray(goal, dtype=float)
        self.calls, self.resets, self.maps, self.on = 0, 0, [], True

    def reset(self) -> None:
        self.resets += 1

    def set_map(self, nav) -> None:
        self.maps.append(nav)

    def propose(self, obs: Observation):
        self.calls += 1
        return Proposal(target=self.target, goal=self.goal) if self.on else None


def test_a_strategy_replaces_the_thesis_choice_and_its_targets_enter_the_memory():
    likely, undefined = _scene()
    strategy = FixedGoal([3.0, 0.1], [1.5, 0.1, 0.0])
    cfg = replace(PRESETS["social"], feasible_goals=False)
    p = DeterministicPolicy("DISCOVER", cfg, strategy=strategy)
    plain = DeterministicPolicy("DISCOVER", cfg)
    d, thesis = p.decide(ROBOT, likely, undefined, PEOPLE), plain.decide(ROBOT, likely, undefined, PEOPLE)
    assert d.action == Action.GO_LIKELY and d.thesis_action == thesis.action == Action.GO_UNDEFINED
    assert d.target_kind == PERSON and d.fallback == "fixed" and d.target_cluster is None
    assert d.goal.tolist() == [1.5, 0.1, 0.0] and d.target_distance == pytest.approx(np.hypot(3.0, 0.1))
    assert sorted(d.target_ids.tolist()) == list(range(6))  # the six LIKELY points within match_radius
    np.testing.assert_array_equal(d.weighted, thesis.weighted)  # the thesis' tables are untouched
    p.observe(PEOPLE)
    assert p.memory.is_visited(d.target_ids).all()
    strategy.on = False  # the strategy passes: the thesis decision of the same memory state
    again = p.decide(ROBOT, likely, undefined, PEOPLE)
    assert again.fallback == "" and again.action == Action.GO_UNDEFINED and strategy.calls == 2
    p.reset()
    p.set_map(None)
    assert strategy.resets == 1 and strategy.maps == [None]


def test_a_proposal_draws_no_scanning_randomness():
    """The strategy is asked before the thesis goal is drawn: its decisions leave the SCANNING rng alone."""
    empty = np.empty((0, 2))
    p = DeterministicPolicy("DANGER", PRESETS["thesis_examples"], rng=np.random.default_rng(3),
                            strategy=FixedGoal([1.0, 0.0], [0.5, 0.0, 0.0]))
    d = p.decide(ROBOT, empty, empty, PEOPLE)
    assert d.thesis_action == Action.SCANNING and d.fallback == "fixed"
    assert p.rng.random() == np.random.default_rng(3).random()


def test_people_first_strategy_alone_tracks_and_proposes():
    cfg = replace(PRESETS["social_confirm"], feasible_goals=False, scenario="DANGER")
    s = PeopleFirstStrategy(cfg, ConfirmationConfig(rule="tracked"))
    likely, undefined = _scene()
    prop = s.propose(Observation.from_inputs(ROBOT, likely, undefined, PEOPLE, [0.8], 0.0))
    assert prop.kind == PERSON and prop.target.tolist() == PEOPLE[0].tolist()
    assert float(np.hypot(*(prop.goal[:2] - PEOPLE[0]))) == pytest.approx(cfg.people_approach_distance)
    assert s.propose(Observation.from_inputs(ROBOT, likely, undefined, None)) is None
    assert s.tracker.last_assignment.size == 0 and len(s.tracker.tracks) == 1
    s.reset()
    assert not s.tracker.tracks


def _partitioned_room():
    """10 x 6 m room (0.1 m cells) split by a wall at x = 5 m with a door at y 4.5-6 m."""
    from social_active_perception.navigation.grid import NavigableMap, OccupancyGrid

    data = np.zeros((60, 100), dtype=np.int8)
    data[0, :] = data[-1, :] = 100
    data[:, 0] = data[:, -1] = 100
    data[:45, 49:51] = 100
    return NavigableMap(OccupancyGrid(data, 0.1, (0.0, 0.0)))


@pytest.mark.parametrize("need_sight", [True, False])
def test_people_first_re_views_from_where_the_map_lets_it_see(need_sight):
    # the person stands 1.5 m behind the partition: the nearest ring pose (no preferred change of the viewing
    # direction here) is on the robot's side of the wall, 2.5 m from the person
    nav = _partitioned_room()
    robot, person = np.array([2.0, 2.0, 0.0]), np.array([6.5, 2.0])
    cfg = replace(PRESETS["social_confirm"], scenario="DANGER", people_need_sight=need_sight, people_view_change=0.0)
    s = PeopleFirstStrategy(cfg, ConfirmationConfig(rule="tracked"))
    s.set_map(nav)
    goal = s._new_viewpoint_goal(robot, person, np.zeros((0, 2)))
    assert nav.is_free(goal[None, :2])[0] and nav.reachable(robot[:2], goal[None, :2])[0]
    sees = bool(nav.sight(goal[None, :2], person)[0])
    assert sees == need_sight
    assert (goal[0] > 5.0) == need_sight  # with sight: in the person's room, reached through the door
