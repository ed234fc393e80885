"""Replanning round what the scan shows (executor), plan_around, the scan median and 4-connectivity."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

from social_active_perception.navigation.executor import GoalExecution, base_to_map
from social_active_perception.navigation.follower import (
    ABORTED_BLOCKED,
    ROTATE,
    SUCCEEDED,
    FollowerConfig,
    PathFollower,
    VelocityLimiter,
    median_ranges,
)
from social_active_perception.navigation.grid import NavigableMap, OccupancyGrid, inflate
from social_active_perception.navigation.planner import (
    GOAL_IN_OBSTACLE,
    GOAL_UNREACHABLE,
    NO_PATH,
    OK,
    GlobalPlanner,
    PlannerConfig,
    cell_costs,
    grid_search,
)

DT = 0.05
RES = 0.05


def corridor(length=8.0, width=3.0):
    """Walls round a ``length`` x ``width`` m corridor, origin at its lower left corner."""
    w, h = int(round(length / RES)), int(round(width / RES))
    d = np.zeros((h, w), dtype=np.int8)
    d[0, :] = d[-1, :] = 100
    d[:, 0] = d[:, -1] = 100
    return OccupancyGrid(d, RES, (0.0, 0.0))


def person_points(centre, legs=0.3, radius=0.065, n=24):
    """Outline points of two legs side by side (map frame)."""
    a = np.linspace(0, 2 * math.pi, n, endpoint=False)
    ring = radius * np.column_stack([np.cos(a), np.sin(a)])
    c = np.asarray(centre, dtype=float)
    return np.vstack([c + [0, legs / 2] + ring, c - [0, legs / 2] + ring])


def to_base(points_map, pose):
    c, s = math.cos(pose[2]), math.sin(pose[2])
    d = points_map - pose[:2]
    return np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]])


def unicycle(pose, v, w, dt):
    x, y, th = pose
    if abs(w) < 1e-9:
        return np.array([x + v * dt * math.cos(th), y + v * dt * math.sin(th), th])
    th2 = th + w * dt
    return np.array([x + v / w * (math.sin(th2) - math.sin(th)), y - v / w * (math.cos(th2) - math.cos(th)), th2])


def run(execution, pose, obstacles_map, t_max=90.0):
    """Closed loop through the executor; the 'scan' is the obstacle points in base_footprint."""
    lim = VelocityLimiter(execution.limits)
    pose = np.asarray(pose, dtype=float)
    assert execution.start(pose).ok
    t, closest, cmd = 0.0, math.inf, None
    while t <= t_max:
        cmd = execution.step(pose, t, lim.last, to_base(obstacles_map, pose))
        if cmd.done:
            break
        v, w = lim.limit(cmd.v, cmd.w, DT)
        pose = unicycle(pose, v, w, DT)
        closest = min(closest, float(np.min(np.hypot(*(obstacles_map - pose[:2]).T))))
        t += DT
    return cmd, pose, closest


# ------------------------------------------------------------------ median filter
def test_median_ranges_drops_single_outliers_and_keeps_obstacles():
    r = np.full(40, 3.0)
    r[10] = 0.5  # one noisy return
    r[20:26] = 1.0  # an obstacle six beams wide
    r[33] = np.nan  # no return
    out = median_ranges(r, 5)
    assert out[10] == 3.0
    np.testing.assert_array_equal(out[21:25], 1.0)
    assert out[33] == 3.0  # a missing beam among valid ones takes their median
    np.testing.assert_array_equal(median_ranges(r, 1)[:33], r[:33])
    assert median_ranges([], 5).shape == (0,)
    assert median_ranges(np.full(6, np.inf), 5).tolist() == [math.inf] * 6
    # the ends repeat the edge beams
    assert median_ranges([1.0, 1.0, 9.0, 9.0], 5).tolist() == [1.0, 1.0, 9.0, 9.0]


def test_scan_median_window_must_be_odd():
    for bad in (0.0, 2.0, 4.5):
        with pytest.raises(ValueError):
            FollowerConfig(scan_median_window=bad)
    assert FollowerConfig(scan_median_window=1.0).scan_median_window == 1.0


# ------------------------------------------------------------------ plan_around
def test_plan_around_keeps_the_scan_obstacle_radius_from_a_person():
    planner = GlobalPlanner(corridor())
    person = person_points([4.0, 1.5])
    plan = planner.plan_around([1.0, 1.5], [7.0, 1.5], person)
    assert plan.ok
    # every path vertex and every point sampled along the polyline clears the disc round each point
    seg = np.diff(plan.path, axis=0)
    t = np.linspace(0, 1, 50)
    samples = np.vstack([plan.path[i] + t[:, None] * seg[i] for i in range(len(seg))])
    d = np.hypot(samples[:, None, 0] - person[None, :, 0], samples[:, None, 1] - person[None, :, 1]).min()
    assert d >= planner.config.scan_obstacle_radius - RES
    straight = planner.plan([1.0, 1.5], [7.0, 1.5])
    assert straight.ok and plan.length > straight.length  # the detour round them


def test_plan_around_outcomes():
    planner = GlobalPlanner(corridor(width=2.0))
    cfg = planner.config
    # a goal inside a temporary disc
    assert planner.plan_around([1.0, 1.0], [5.0, 1.0], [[5.2, 1.0]]).status == GOAL_IN_OBSTACLE
    # a wall of people across the corridor: no way through
    wall = np.column_stack([np.full(21, 4.0), np.linspace(0.0, 2.0, 21)])
    assert planner.plan_around([1.0, 1.0], [7.0, 1.0], wall).status == NO_PATH
    # no points: the map plan
    a, b = planner.plan_around([1.0, 1.0], [7.0, 1.0], np.empty((0, 2))), planner.plan([1.0, 1.0], [7.0, 1.0])
    np.testing.assert_allclose(a.path, b.path)
    # the robot inside a disc (the person right in front of it) drives out of it first
    near = planner.plan_around([3.8, 1.0], [1.0, 1.0], [[4.0, 1.0]])
    assert near.ok and np.allclose(near.path[0], [3.8, 1.0])
    assert np.hypot(*(near.path[1] - [4.0, 1.0])) > cfg.scan_obstacle_radius - RES  # (cell centres)


def _plan_around_on_the_whole_map(planner, start_xy, goal_xy, pts):
    """Reference: plan_around recomputing inflation and costs over the whole map."""
    cfg, grid = planner.config, planner.grid
    rows, cols = grid.world_to_cell(np.asarray(pts, dtype=float).reshape(-1, 2))
    marks = np.zeros(grid.shape, dtype=bool)
    marks[rows, cols] = True
    temp = inflate(marks, cfg.scan_obstacle_radius, grid.resolution)
    blocked = planner.nav.blocked | temp
    goal = planner._cell(goal_xy)
    if blocked[goal]:
        return None, GOAL_IN_OBSTACLE
    start = planner.nav.nearest_free_cell(start_xy)
    if temp[start]:
        _, idx = ndimage.distance_transform_edt(blocked, return_indices=True)
        start = (int(idx[0][start]), int(idx[1][start]))
    occupied = grid.occupied_mask() | marks
    cost = cell_costs(blocked, occupied, grid.resolution, cfg.robot_radius, cfg.cost_weight, cfg.cost_distance)
    found = grid_search(cost, start, goal, grid.resolution, cfg.algorithm)
    return found, OK if found.found else NO_PATH


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000))
def test_plan_around_in_a_window_equals_recomputing_the_whole_map(seed):
    rng = np.random.default_rng(seed)
    d = corridor(8.0, 4.0).data.copy()
    for _ in range(4):  # a few mapped boxes
        r, c = rng.integers(5, 70), rng.integers(5, 150)
        d[r:r + 6, c:c + 6] = 100
    planner = GlobalPlanner(OccupancyGrid(d, RES))
    start, goal = np.array([0.8, 2.0]), np.array([7.2, rng.uniform(0.8, 3.2)])
    if planner.check_goal(start, goal) != OK:
        return
    people = rng.uniform([1.0, 0.5], [7.0, 3.5], size=(int(rng.integers(1, 4)), 2))
    pts = np.vstack([person_points(p, n=12) for p in people])
    if rng.random() < 0.3:
        pts = np.vstack([pts, start + [0.3, 0.0]])  # the robot starts inside a disc
    found, status = _plan_around_on_the_whole_map(planner, start, goal, pts)
    plan = planner.plan_around(start, goal, pts)
    assert plan.status == status
    if status == OK:
        assert plan.cost == pytest.approx(found.cost, rel=1e-9)
        np.testing.assert_array_equal(plan.cells, found.cells)


def test_off_map_keeps_only_what_the_map_does_not_explain():
    planner = GlobalPlanner(corridor())
    pts = np.array([[3.0, 0.1], [3.0, 0.15], [3.0, 1.5], [np.nan, 1.0], [7.97, 1.5]])
    np.testing.assert_allclose(planner.off_map(pts), [[3.0, 1.5]])
    assert planner.off_map(np.empty((0, 2))).shape == (0, 2)


def test_base_to_map_inverts_the_robot_pose():
    pose = np.array([1.0, 2.0, 0.7])
    pts = np.array([[0.5, 0.0], [0.0, 1.0]])
    m = base_to_map(pts, pose)
    np.testing.assert_allclose(m[0], [1.0 + 0.5 * math.cos(0.7), 2.0 + 0.5 * math.sin(0.7)])
    np.testing.assert_allclose(to_base(m, pose), pts, atol=1e-12)


# ------------------------------------------------------------------ closed loop
def test_blocked_by_a_person_the_robot_replans_round_them_and_arrives():
    planner = GlobalPlanner(corridor())
    person = person_points([4.0, 1.5])  # on the straight line, not on the map
    execution = GoalExecution(planner, [7.0, 1.5, 0.0], FollowerConfig(timeout=90.0))
    cmd, pose, closest = run(execution, [1.0, 1.5, 0.0], person)
    assert cmd.status == SUCCEEDED
    assert np.hypot(*(pose[:2] - [7.0, 1.5])) <= execution.follower_config.xy_tolerance
    assert execution.replanned >= 1
    assert closest > FollowerConfig().footprint_radius  # never touched them


def test_without_replanning_the_person_blocks_the_goal():
    planner = GlobalPlanner(corridor(), PlannerConfig(replan_after=0.0))
    person = person_points([4.0, 1.5])
    execution = GoalExecution(planner, [7.0, 1.5, 0.0], FollowerConfig(timeout=90.0))
    cmd, pose, closest = run(execution, [1.0, 1.5, 0.0], person)
    assert cmd.status == ABORTED_BLOCKED and execution.replans == 0
    assert pose[0] < 4.0 - FollowerConfig().footprint_radius  # stopped in front of them


def test_blocked_by_the_map_alone_is_not_replanned():
    pose = np.array([1.0, 1.5, 0.0])
    wall_ahead = np.column_stack([np.full(9, 0.35), np.linspace(-0.2, 0.2, 9)])  # scan points 0.35 m ahead
    # on a map that has this wall (x = 1.35 m) the points are explained: waiting, no replan
    d = corridor().data.copy()
    d[26:34, 26] = 100
    mapped = GoalExecution(GlobalPlanner(OccupancyGrid(d, RES), PlannerConfig(robot_radius=0.1)), [7.0, 1.5, 0.0])
    # on the corridor's map they are not (a person, an unmapped object): replanned round
    unmapped = GoalExecution(GlobalPlanner(corridor()), [7.0, 1.5, 0.0])
    for execution in (mapped, unmapped):
        assert execution.start(pose).ok
        for k in range(60):
            execution.step(pose, k * DT, (0.0, 0.0), wall_ahead)
    assert mapped.replans == 0
    assert unmapped.replans >= 1 and unmapped.replanned >= 1


def test_blocked_within_the_goal_tolerance_rotates_in_place_and_succeeds():
    cfg = FollowerConfig(obstacle_min_points=1)
    f = PathFollower([[0.0, 0.0], [0.08, 0.0]], [0.08, 0.0, 1.0], cfg)
    wall = np.array([[0.43, -0.1], [0.43, 0.0], [0.43, 0.1]])  # 0.135 m of free travel for the disc: < stop
    pose = np.array([0.0, 0.0, 0.0])
    cmd = f.step(pose, 0.0, (0.0, 0.0), wall)
    assert cmd.phase == ROTATE and cmd.v == 0.0 and cmd.w > 0.0
    lim = VelocityLimiter(f.limits)
    t = 0.0
    while not cmd.done and t < 10.0:
        v, w = lim.limit(cmd.v, cmd.w, DT)
        pose = unicycle(pose, v, w, DT)
        t += DT
        cmd = f.step(pose, t, lim.last, to_base(base_to_map(wall, [0.0, 0.0, 0.0]), pose))
    assert cmd.status == SUCCEEDED and abs(pose[2] - 1.0) <= cfg.yaw_tolerance


# ------------------------------------------------------------------ connectivity
def test_a_diagonal_pinch_is_unreachable_not_a_failed_search():
    # two free regions touching only at a corner: A* does not cut corners, so neither may the flood fill
    d = np.full((7, 7), 100, dtype=np.int8)
    d[1:3, 1:3] = 0
    d[3:6, 3:6] = 0
    grid = OccupancyGrid(d, 1.0)
    planner = GlobalPlanner(grid, PlannerConfig(robot_radius=0.0, cost_weight=0.0))
    assert planner.check_goal([1.5, 1.5], [4.5, 4.5]) == GOAL_UNREACHABLE
    assert not NavigableMap(grid, 0.0).reachable([1.5, 1.5], [[4.5, 4.5]])[0]
    assert NavigableMap(grid, 0.0, connectivity=8).reachable([1.5, 1.5], [[4.5, 4.5]])[0]


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10_000), st.floats(0.15, 0.45))
def test_check_goal_ok_exactly_when_a_path_is_found(seed, fill):
    rng = np.random.default_rng(seed)
    d = np.where(rng.random((16, 16)) < fill, 100, 0).astype(np.int8)
    planner = GlobalPlanner(OccupancyGrid(d, 1.0), PlannerConfig(robot_radius=0.0, cost_weight=0.0))
    free = np.argwhere(d == 0)
    if len(free) < 2:
        return
    a, b = free[rng.choice(len(free), 2, replace=False)]
    start, goal = a[::-1] + 0.5, b[::-1] + 0.5  # (col, row) cell centres in metres
    status = planner.check_goal(start, goal)
    plan = planner.plan(start, goal)
    assert (status == OK) == plan.ok
    if status == OK:
        assert plan.status == OK


# ------------------------------------------------------------------ slowing near people
def step_in(people_speed, lateral, trigger, walk=1.0, t_max=40.0):
    """A person stands ``lateral`` m beside the robot's straight path (a corridor's centre line) and
    steps into it at ``walk`` m/s when the robot is ``trigger`` m short of them (closed loop, ideal
    scan: the outlines of the legs). Returns the robot's speed towards the first contact of its
    footprint with a leg (None: no contact) and the follower's last status."""
    planner = GlobalPlanner(corridor(10.0, 4.0), PlannerConfig(replan_after=0.0))
    execution = GoalExecution(planner, [8.0, 2.0, 0.0], FollowerConfig(people_speed=people_speed, timeout=t_max))
    lim = VelocityLimiter(execution.limits)
    pose = np.array([1.0, 2.0, 0.0])
    assert execution.start(pose).ok
    person = np.array([3.5, 2.0 + lateral])
    t, cmd = 0.0, None
    while t <= t_max:
        if pose[0] >= person[0] - trigger:
            person[1] = max(2.0, person[1] - walk * DT)
        legs = np.array([person + [0.15, 0.0], person - [0.15, 0.0]])  # side by side, facing the path
        outline = np.vstack([person_points(leg, legs=0.0, radius=0.065)[:24] for leg in legs])
        cmd = execution.step(pose, t, lim.last, to_base(outline, pose))
        if cmd.done:
            break
        v, w = lim.limit(cmd.v, cmd.w, DT)
        pose = unicycle(pose, v, w, DT)
        d = np.hypot(legs[:, 0] - pose[0], legs[:, 1] - pose[1])
        if d.min() < 0.275 + 0.065:
            n = (legs[int(np.argmin(d))] - pose[:2]) / d.min()
            return float(v * (math.cos(pose[2]) * n[0] + math.sin(pose[2]) * n[1])), cmd.status
        t += DT
    return None, cmd.status


@pytest.mark.parametrize("lateral", [0.6, 0.8, 1.0])
def test_a_person_stepping_into_the_path_is_hit_without_slowing_near_people_and_not_with_it(lateral):
    """The person steps in when the robot is 0.6 m short of them. Obstacle stop alone (people_speed
    0): the robot passes them at cruise speed, brakes only once they are in its corridor and touches
    a leg driving > 0.1 m/s towards it (robot-driven in the simulator's attribution). Slowing near
    people: it is slow enough beside them to stop, so the footprint never moves into the leg faster
    than the creep speed (no contact, or the person steps into the stopped robot)."""
    hit, _ = step_in(0.0, lateral, 0.6)
    assert hit is not None and hit > 0.1
    hit, _ = step_in(1.0, lateral, 0.6)
    assert hit is None or hit <= FollowerConfig().people_creep_speed


def test_slowing_near_people_still_passes_a_person_who_stays_put():
    """A person standing 0.8 m beside the path: the robot slows as it passes and reaches the goal."""
    hit, status = step_in(1.0, 0.8, -np.inf)
    assert hit is None and status == SUCCEEDED
