"""Global planner: A* optimality on hand-made grids, Dijkstra agreement, inflation, feasibility."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from social_active_perception.navigation.grid import OccupancyGrid
from social_active_perception.navigation.planner import (
    GOAL_IN_OBSTACLE,
    GOAL_OFF_MAP,
    GOAL_UNREACHABLE,
    OK,
    START_OFF_MAP,
    GlobalPlanner,
    PlannerConfig,
    cell_costs,
    grid_search,
    line_of_sight,
    path_length,
    prune_path,
)

S2 = math.sqrt(2.0)
PLAIN = PlannerConfig(cost_weight=0.0, prune=False)


def room(h=40, w=60, res=0.1):
    """Empty room with a one-cell border wall, origin (0, 0)."""
    d = np.zeros((h, w), dtype=np.int8)
    d[0, :] = d[-1, :] = d[:, 0] = d[:, -1] = 100
    return d, res


def reference_cost(free: np.ndarray, start, goal) -> float:
    """Plain Dijkstra over the same 8-connected, no-corner-cutting graph (unit cells), for checks."""
    import heapq

    h, w = free.shape
    dist = {tuple(start): 0.0}
    heap = [(0.0, tuple(start))]
    done = set()
    while heap:
        d, (r, c) = heapq.heappop(heap)
        if (r, c) in done:
            continue
        done.add((r, c))
        if (r, c) == tuple(goal):
            return d
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                if dr == dc == 0:
                    continue
                rr, cc = r + dr, c + dc
                if not (0 <= rr < h and 0 <= cc < w) or not free[rr, cc]:
                    continue
                if dr and dc and not (free[r + dr, c] and free[r, c + dc]):
                    continue
                nd = d + (S2 if dr and dc else 1.0)
                if nd < dist.get((rr, cc), math.inf):
                    dist[(rr, cc)] = nd
                    heapq.heappush(heap, (nd, (rr, cc)))
    return math.inf


@pytest.mark.parametrize("algorithm", ["astar", "dijkstra"])
def test_open_grid_octile_length_exact(algorithm):
    cost = np.ones((10, 10))
    res = grid_search(cost, (0, 0), (3, 7), resolution=0.5, algorithm=algorithm)
    assert res.cost == pytest.approx(0.5 * (3 * S2 + 4), abs=1e-12)
    assert tuple(res.cells[0]) == (0, 0) and tuple(res.cells[-1]) == (3, 7)
    steps = np.abs(np.diff(res.cells, axis=0))
    assert (steps.max(axis=1) == 1).all()  # 8-connected moves only
    assert np.hypot(*steps.T).sum() * 0.5 == pytest.approx(res.cost, abs=1e-12)


@pytest.mark.parametrize("algorithm", ["astar", "dijkstra"])
def test_wall_with_a_gap_exact_length_no_corner_cutting(algorithm):
    # 5 x 7 cells, wall in column 3 on rows 0-3: the only way is the gap at (4, 3), and the
    # diagonal (3, 2) -> (4, 3) would cut the wall's corner, so the optimum is 4*sqrt2 + 6.
    cost = np.ones((5, 7))
    cost[0:4, 3] = np.inf
    res = grid_search(cost, (0, 0), (0, 6), algorithm=algorithm)
    assert res.cost == pytest.approx(4 * S2 + 6, abs=1e-12)
    cells = {tuple(c) for c in res.cells}
    assert {(4, 2), (4, 3), (4, 4)} <= cells
    assert not any(np.isinf(cost[r, c]) for r, c in cells)


def test_unreachable_and_blocked_endpoints_give_no_path():
    cost = np.ones((6, 6))
    cost[:, 3] = np.inf
    for alg in ("astar", "dijkstra"):
        res = grid_search(cost, (0, 0), (5, 5), algorithm=alg)
        assert not res.found and res.cost == math.inf and res.expanded == 18  # the left component
        assert not grid_search(cost, (0, 3), (0, 0), algorithm=alg).found  # start on the wall
        assert not grid_search(cost, (0, 0), (9, 9), algorithm=alg).found  # goal off the grid
    with pytest.raises(ValueError):
        grid_search(cost, (0, 0), (1, 1), algorithm="bfs")
    with pytest.raises(ValueError):
        grid_search(np.full((3, 3), 0.5), (0, 0), (1, 1))


def test_start_equals_goal():
    res = grid_search(np.ones((3, 3)), (1, 1), (1, 1))
    assert res.cost == 0.0 and res.cells.tolist() == [[1, 1]]


grids = st.integers(min_value=0, max_value=2**32 - 1).map(
    lambda seed: np.random.default_rng(seed).random((12, 14)) > 0.3)


@settings(max_examples=60, deadline=None)
@given(free=grids, data=st.data())
def test_astar_is_optimal_and_agrees_with_dijkstra_on_random_grids(free, data):
    cells = np.argwhere(free)
    if len(cells) < 2:
        return
    i = data.draw(st.integers(0, len(cells) - 1))
    j = data.draw(st.integers(0, len(cells) - 1))
    start, goal = tuple(cells[i]), tuple(cells[j])
    cost = np.where(free, 1.0, np.inf)
    a = grid_search(cost, start, goal, algorithm="astar")
    d = grid_search(cost, start, goal, algorithm="dijkstra")
    ref = reference_cost(free, start, goal)
    assert a.cost == pytest.approx(ref, abs=1e-9) or (a.cost == ref == math.inf)
    assert d.cost == pytest.approx(a.cost, abs=1e-9) or (d.cost == a.cost == math.inf)
    assert a.expanded <= d.expanded
    if a.found:
        assert free[a.cells[:, 0], a.cells[:, 1]].all()


@settings(max_examples=30, deadline=None)
@given(free=grids, seed=st.integers(0, 1000))
def test_dijkstra_and_astar_same_cost_with_the_cost_gradient(free, seed):
    rng = np.random.default_rng(seed)
    cost = np.where(free, 1.0 + 3.0 * rng.random(free.shape), np.inf)
    cells = np.argwhere(free)
    if len(cells) < 2:
        return
    s, g = (tuple(cells[k]) for k in rng.integers(0, len(cells), size=2))
    a = grid_search(cost, s, g, 0.05, "astar")
    d = grid_search(cost, s, g, 0.05, "dijkstra")
    assert a.cost == pytest.approx(d.cost, rel=1e-12) or a.cost == d.cost == math.inf


def test_cell_costs_gradient_values():
    occ = np.zeros((1, 12), dtype=bool)
    occ[0, 0] = True
    blocked = np.zeros_like(occ)
    blocked[0, :3] = True  # inflation r = 0.2 at res 0.1
    c = cell_costs(blocked, occ, 0.1, 0.2, cost_weight=2.0, cost_distance=0.5)
    assert np.isinf(c[0, :3]).all()
    # clearance of column k is 0.1 k: c = 1 + 2 (1 - (0.1 k - 0.2) / 0.5)^2 up to k = 7.
    for k in range(3, 12):
        t = min(max(1 - (0.1 * k - 0.2) / 0.5, 0.0), 1.0)
        assert c[0, k] == pytest.approx(1 + 2 * t * t, abs=1e-12)
    assert (cell_costs(blocked, occ, 0.1, 0.2, 0.0)[0, 3:] == 1.0).all()


def test_no_path_through_inflated_obstacles_and_clearance_of_the_path():
    d, res = room(60, 80, 0.05)  # 4 x 3 m
    d[:40, 40] = 100  # wall from the bottom, leaving 0.95 m at the top
    grid = OccupancyGrid(d, res)
    for weight in (0.0, 1.0):
        planner = GlobalPlanner(grid, PlannerConfig(cost_weight=weight, robot_radius=0.275))
        out = planner.plan((0.5, 0.5), (3.5, 0.5))
        assert out.ok, out.message
        assert not planner.nav.blocked[out.cells[:, 0], out.cells[:, 1]].any()
        # every point of the (pruned) polyline keeps the robot radius from every obstacle cell centre
        t = np.linspace(0, 1, 50)[:, None]
        pts = np.concatenate([a + t * (b - a) for a, b in zip(out.path[:-1], out.path[1:])])
        occ = grid.cell_to_world(*np.nonzero(d >= 50))
        clearance = np.min(np.hypot(pts[:, None, 0] - occ[None, :, 0], pts[:, None, 1] - occ[None, :, 1]), axis=1)
        assert clearance.min() >= 0.275 - 1e-9
        assert out.path[:, 1].max() > 2.0  # it went over the wall's end (y = 2.0 m)
        np.testing.assert_allclose(out.path[0], [0.5, 0.5])
        np.testing.assert_allclose(out.path[-1], [3.5, 0.5])
    # A gap narrower than the robot: the goal is free but unreachable.
    d[40:, 40] = 100
    d[45:49, 40] = 0  # 0.2 m gap
    planner = GlobalPlanner(OccupancyGrid(d, res))
    assert planner.check_goal((0.5, 0.5), (3.5, 0.5)) == GOAL_UNREACHABLE
    assert planner.plan((0.5, 0.5), (3.5, 0.5)).status == GOAL_UNREACHABLE


def test_goal_feasibility_codes():
    d, res = room()
    d[10:20, 20:30] = 100
    planner = GlobalPlanner(OccupancyGrid(d, res, (-1.0, -1.0)))
    assert planner.check_goal((0.0, 0.0), (3.0, 2.0)) == OK
    assert planner.check_goal((0.0, 0.0), (1.5, 0.5)) == GOAL_IN_OBSTACLE  # inside the box
    assert planner.check_goal((0.0, 0.0), (1.5, -0.15)) == GOAL_IN_OBSTACLE  # in its inflation
    assert planner.check_goal((0.0, 0.0), (9.0, 0.0)) == GOAL_OFF_MAP
    assert planner.check_goal((-5.0, 0.0), (3.0, 2.0)) == START_OFF_MAP
    out = planner.plan((0.0, 0.0), (1.5, 0.5))
    assert not out.ok and out.path.shape == (0, 2) and "obstacle" in out.message


def test_unknown_space_is_an_obstacle_by_default():
    d, res = room()
    d[:, 30:] = -1
    assert GlobalPlanner(OccupancyGrid(d, res)).check_goal((1, 1), (4, 2)) == GOAL_IN_OBSTACLE
    cfg = PlannerConfig(unknown_is_occupied=False)
    assert GlobalPlanner(OccupancyGrid(d, res), cfg).plan((1, 1), (4, 2)).ok


def test_pruning_on_an_open_map_is_one_segment_and_shorter():
    d, res = room()
    grid = OccupancyGrid(d, res)
    raw = GlobalPlanner(grid, PLAIN).plan((0.5, 0.5), (5.0, 3.0))
    pruned = GlobalPlanner(grid, PlannerConfig(cost_weight=0.0, robot_radius=0.275)).plan((0.5, 0.5), (5.0, 3.0))
    assert len(pruned.path) == 2
    assert pruned.length == pytest.approx(math.hypot(4.5, 2.5), abs=1e-9)
    assert pruned.length < raw.length
    assert pruned.cost == pytest.approx(raw.cost)  # the search is the same; pruning is after it


def test_prune_path_keeps_corners_and_line_of_sight():
    free = np.ones((20, 20), dtype=bool)
    free[5:20, 10] = False
    cost = np.where(free, 1.0, np.inf)
    cells = grid_search(cost, (19, 0), (19, 19)).cells
    kept = prune_path(cells, free)
    assert tuple(kept[0]) == (19, 0) and tuple(kept[-1]) == (19, 19)
    assert len(kept) < len(cells) and len(kept) >= 3  # must turn round the wall's end
    for a, b in zip(kept[:-1], kept[1:]):
        assert line_of_sight(free, a, b)
    assert not line_of_sight(free, (19, 0), (19, 19))
    # diagonal slip between two touching obstacle corners is not line of sight
    f2 = np.ones((4, 4), dtype=bool)
    f2[1, 2] = f2[2, 1] = False
    assert not line_of_sight(f2, (1, 1), (2, 2))


def test_cost_gradient_keeps_the_path_in_the_middle_of_a_corridor():
    d = np.zeros((30, 100), dtype=np.int8)  # corridor 1.5 m wide (res 0.05), walls top / bottom
    d[0, :] = d[-1, :] = 100
    grid = OccupancyGrid(d, 0.05)
    start, goal = (0.3, 0.45), (4.7, 0.45)  # both near the bottom inflation edge
    flat = GlobalPlanner(grid, PlannerConfig(cost_weight=0.0, prune=False)).plan(start, goal)
    grad = GlobalPlanner(grid, PlannerConfig(cost_weight=5.0, cost_distance=0.5, prune=False)).plan(start, goal)
    mid = lambda p: np.abs(p.path[:, 1] - 0.75).mean()  # noqa: E731
    assert mid(grad) < mid(flat)
    assert grad.cost > grad.length  # weighted cost exceeds the metric length


def test_robot_inside_the_inflation_starts_from_the_nearest_free_cell():
    d, res = room()
    planner = GlobalPlanner(OccupancyGrid(d, res))
    out = planner.plan((0.2, 2.0), (3.0, 2.0))  # 0.1 m from the wall's cells: inside the inflation
    assert out.ok
    np.testing.assert_allclose(out.path[0], [0.2, 2.0])
    assert planner.nav.is_free(out.path[1:]).all()


def test_config_validation():
    with pytest.raises(ValueError):
        PlannerConfig(algorithm="rrt")
    with pytest.raises(ValueError):
        PlannerConfig(robot_radius=-1.0)
    with pytest.raises(KeyError):
        PlannerConfig.from_dict({"algoritm": "astar"})
    assert PlannerConfig.from_dict({"algorithm": "dijkstra"}).algorithm == "dijkstra"
    assert path_length([[0, 0], [3, 4], [3, 5]]) == pytest.approx(6.0)
