"""Baseline ``coverage`` (evaluation/coverage.py): exploration of unseen reachable space, blind to detections."""
from __future__ import annotations

import math

import numpy as np
import pytest

from social_active_perception.evaluation.coverage import CoverageAdapter, CoverageConfig, lattice, visible
from social_active_perception.evaluation.factory import BASELINES, make_policy
from social_active_perception.navigation.grid import NavigableMap, OccupancyGrid
from social_active_perception.perception.window import LaserView, Snapshot


def two_rooms() -> OccupancyGrid:
    """10 x 5 m, walls round it and a wall at x = 5 m with a 1.5 m door at y in [1.5, 3.0]; 5 cm cells."""
    data = np.zeros((100, 200), dtype=np.int8)
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = 100
    data[:, 99:101] = 100
    data[30:60, 99:101] = 0
    return OccupancyGrid(data, 0.05, (0.0, 0.0))


def snap(people=None, view=None) -> Snapshot:
    people = np.zeros((0, 2)) if people is None else np.asarray(people, dtype=float)
    z = np.zeros((0, 2))
    return Snapshot(likely=z, undefined=z, people=people, people_confidence=np.ones(len(people)),
                    people_support=np.ones(len(people), dtype=np.int64), all_detections=people,
                    all_confidence=np.ones(len(people)), laser_poses=np.zeros((0, 3)), n_scans=0, view=view)


def wall_view(pose, grid_x_wall: float = 5.0) -> LaserView:
    """A median scan from ``pose`` (laser in map) facing +x whose beams stop at the wall x = 5 m."""
    angles = np.linspace(-1.8, 1.8, 361)
    x, y, yaw = pose
    with np.errstate(divide="ignore"):
        r = (grid_x_wall - x) / np.cos(angles + yaw)
    r = np.where(np.cos(angles + yaw) > 1e-6, r, np.inf)
    return LaserView(np.asarray(pose, dtype=float), angles, r)


def test_the_first_goal_goes_where_the_unseen_space_is_and_is_reachable():
    grid = two_rooms()
    a = CoverageAdapter()
    a.set_map(grid)
    robot = np.array([2.5, 2.5, 0.0])  # left room, facing the dividing wall
    goal, info = a.decide(robot, snap(view=wall_view(a.laser_pose(robot))))
    assert info["action"] == "COVERAGE" and info["gain"] > 0
    nav = NavigableMap(grid, 0.35)
    assert nav.reachable(robot[:2], goal[None, :2])[0] and nav.clearance(goal[None, :2])[0] >= 0.45
    # the wall hides the right room: none of it is seen, most of the left room in front is
    right = a.targets[:, 0] > 5.2
    assert not a.seen[right].any()
    assert a.seen[(a.targets[:, 0] > 2.8) & (a.targets[:, 0] < 4.8)].mean() > 0.9
    # behind the robot (x < 2.5) is outside its field of view (+-103 deg) only in a narrow wedge: the goal faces
    # the unseen targets it gains
    near = a.targets[a._pending]
    aim = math.atan2(*(near.mean(axis=0) - goal[:2])[::-1])
    assert abs((goal[2] - aim + math.pi) % (2 * math.pi) - math.pi) < 1e-9


def test_detections_do_not_change_the_goal():
    grid = two_rooms()
    robot = np.array([2.5, 2.5, 0.0])
    goals = []
    for people in (None, [[4.0, 4.0], [8.0, 1.0]]):
        a = CoverageAdapter()
        a.set_map(grid)
        goals.append(a.decide(robot, snap(people, wall_view(a.laser_pose(robot))))[0])
    assert np.array_equal(goals[0], goals[1])


def test_coverage_visits_both_rooms_then_starts_a_new_sweep():
    grid = two_rooms()
    a = CoverageAdapter(CoverageConfig(view_range=20.0))
    a.set_map(grid)
    robot = np.array([2.5, 2.5, 0.0])
    visited = []
    for _ in range(12):  # teleport to each goal and look from there (no occlusion: the view is unknown)
        goal, info = a.decide(robot, snap())
        assert goal is not None
        visited.append(goal[:2].copy())
        robot = goal
    assert any(v[0] > 5.2 for v in visited) and any(v[0] < 4.8 for v in visited)
    # with the whole map seen, the next decision starts a new sweep instead of stopping
    a.seen[:] = True
    a.chosen[:] = True
    goal, info = a.decide(robot, snap())
    assert goal is not None and info["seen_fraction"] < 1.0


def test_targets_are_the_robots_own_region_and_config_is_checked():
    data = np.zeros((100, 200), dtype=np.int8)
    data[20:80, 20] = data[20:80, 80] = data[20, 20:81] = data[80, 20:81] = 100  # a closed box inside the map
    grid = OccupancyGrid(data, 0.05, (0.0, 0.0))
    a = CoverageAdapter()
    a.set_map(grid)
    a.decide(np.array([2.5, 2.5, 0.0]), snap())  # inside the box
    assert np.all((a.targets > 1.0) & (a.targets < 4.0))  # outside the walls is no target
    assert len(lattice(grid, 0.5)) == 20 * 10
    assert visible([0, 0, 0], np.array([[2.0, 0.0], [-2.0, 0.0], [7.0, 0.0]]), CoverageConfig()).tolist() == [
        True, False, False]
    for bad in ({"cell": 0.0}, {"distance_weight": -1.0}, {"max_tries": 0}):
        with pytest.raises(ValueError):
            CoverageConfig(**bad)


def test_factory_builds_the_coverage_baseline():
    assert "coverage" in BASELINES
    p = make_policy("coverage", "-", 0, {})
    assert isinstance(p, CoverageAdapter) and p.name == "coverage"
