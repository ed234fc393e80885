"""Goal geometry of the actions (thesis 5.6.2-5.6.3, Table 5.23) and map-aware goals (7.2)."""
from __future__ import annotations

from collections import deque

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from social_active_perception.navigation.grid import NavigableMap, OccupancyGrid, inflate
from social_active_perception.policy.goals import (
    APPROACH_DISTANCE_EXAMPLES,
    APPROACH_DISTANCE_TABLE_5_23,
    PERSONAL_SPACE_RADIUS,
    ROBOT_RADIUS,
    SCAN_DISTANCE_EXAMPLES,
    SCAN_DISTANCE_TABLE_5_23,
    approach_goal,
    feasible_approach_goal,
    feasible_mask,
    feasible_scanning_goal,
    ring_candidates,
    scanning_goal,
)


def test_thesis_distances():
    assert (APPROACH_DISTANCE_EXAMPLES, APPROACH_DISTANCE_TABLE_5_23) == (1.2, 3.6)
    assert (SCAN_DISTANCE_EXAMPLES, SCAN_DISTANCE_TABLE_5_23) == (0.5, 1.0)
    assert (PERSONAL_SPACE_RADIUS, ROBOT_RADIUS) == (1.2, 0.275)


def test_approach_goal_analytic():
    g = approach_goal([0.0, 0.0, 1.0], [3.0, 4.0], 1.2)
    np.testing.assert_allclose(g, [3 - 1.2 * 0.6, 4 - 1.2 * 0.8, np.arctan2(4, 3)], atol=1e-12)
    # Closer than the approach distance: the robot backs off to it, still facing the group.
    g = approach_goal([1.0, 0.0, 0.0], [1.5, 0.0], 1.2)
    np.testing.assert_allclose(g, [1.5 - 1.2, 0.0, 0.0], atol=1e-12)
    # On the group: behind the robot along its heading, keeping the heading.
    g = approach_goal([2.0, 2.0, np.pi / 2], [2.0, 2.0], 1.2)
    np.testing.assert_allclose(g, [2.0, 0.8, np.pi / 2], atol=1e-12)


@pytest.mark.parametrize("mean,d", [((4.07333, 5.39833), 2.37010), ((7.87286, 2.88714), 5.21914)])
@pytest.mark.parametrize("approach", [1.2, 3.6])
def test_approach_goal_of_the_thesis_examples(mean, d, approach):
    """GO LIKELY (Fig 5.23) and GO UNDEFINED (Fig 5.25): the robot ends `approach` m from the mean."""
    robot = np.array(mean) - d * np.array([np.cos(0.7), np.sin(0.7)])
    g = approach_goal([robot[0], robot[1], 0.0], mean, approach)
    assert np.hypot(*(g[:2] - mean)) == pytest.approx(approach, abs=1e-9)
    assert np.hypot(*(g[:2] - robot)) == pytest.approx(abs(d - approach), abs=1e-9)
    assert g[2] == pytest.approx(np.arctan2(mean[1] - g[1], mean[0] - g[0]), abs=1e-12)


def test_scanning_goal_circle_and_box():
    robot = [3.92544, 3.39594, 0.3]  # Fig 5.27 start
    gs = np.array([scanning_goal(robot, 0.5, np.random.default_rng(s)) for s in range(50)])
    np.testing.assert_allclose(np.hypot(gs[:, 0] - robot[0], gs[:, 1] - robot[1]), 0.5, atol=1e-12)
    assert ((gs[:, 2] >= -np.pi) & (gs[:, 2] < np.pi)).all()
    gb = np.array([scanning_goal(robot, 1.0, np.random.default_rng(s), mode="box") for s in range(50)])
    assert (np.abs(gb[:, :2] - robot[:2]) <= 1.0).all()
    # The thesis example moved to (3.82113, 3.86131): 0.477 m, inside the 0.5 m box reading.
    step = np.array([3.82113 - 3.92544, 3.86131 - 3.39594])
    assert np.hypot(*step) == pytest.approx(0.47692, abs=1e-4) and (np.abs(step) <= 0.5).all()


def test_scanning_goal_is_reproducible_from_the_generator_only():
    a = scanning_goal([0, 0, 0], 0.5, np.random.default_rng(3))
    b = scanning_goal([0, 0, 0], 0.5, np.random.default_rng(3))
    np.testing.assert_array_equal(a, b)
    with pytest.raises(TypeError):
        scanning_goal([0, 0, 0], 0.5, 3)
    with pytest.raises(ValueError):
        scanning_goal([0, 0, 0], 0.5, np.random.default_rng(0), mode="spiral")


def test_ring_candidates_start_with_the_thesis_goal():
    cand = ring_candidates([0.0, 0.0, 0.0], [5.0, 0.0], [1.2, 1.7], n_angles=12)
    assert cand.shape == (24, 3)
    np.testing.assert_allclose(cand[0], approach_goal([0, 0, 0], [5, 0], 1.2), atol=1e-12)
    r = np.hypot(cand[:, 0] - 5.0, cand[:, 1])
    assert set(np.round(r, 9)) == {1.2, 1.7}
    # Every candidate faces the group.
    np.testing.assert_allclose(np.cos(cand[:, 2]), (5.0 - cand[:, 0]) / r, atol=1e-9)


# ------------------------------------------------------------------ occupancy grid
def _room(width=80, height=60, res=0.1):
    """A walled room 8 x 6 m with a 0.4 x 2 m pillar at x = 4 m."""
    data = np.zeros((height, width), dtype=np.int8)
    data[0, :] = data[-1, :] = 100
    data[:, 0] = data[:, -1] = 100
    data[20:40, 38:42] = 100
    return OccupancyGrid(data, res, (0.0, 0.0))


def test_grid_conventions_and_from_flat():
    g = _room()
    rows, cols = g.world_to_cell([[0.05, 0.05], [4.0, 2.5], [-0.1, 0.0]])
    assert rows.tolist() == [0, 25, 0] and cols.tolist() == [0, 40, -1]
    assert g.in_bounds(rows, cols).tolist() == [True, True, False]
    np.testing.assert_allclose(g.cell_to_world([25], [40]), [[4.05, 2.55]])
    flat = OccupancyGrid.from_flat(g.data.ravel().tolist(), 80, 60, 0.1, 0.0, 0.0)
    np.testing.assert_array_equal(flat.data, g.data)
    with pytest.raises(ValueError):
        OccupancyGrid.from_flat([0, 0, 0], 2, 2, 0.1)
    with pytest.raises(ValueError):
        OccupancyGrid(np.zeros((3, 3)), 0.0)
    unk = OccupancyGrid(np.array([[-1, 0, 100]], dtype=np.int8), 1.0)
    assert unk.occupied_mask().tolist() == [[True, False, True]]
    assert unk.occupied_mask(unknown_is_occupied=False).tolist() == [[False, False, True]]


def test_inflation_is_a_disc_of_the_robot_radius():
    occ = np.zeros((41, 41), dtype=bool)
    occ[20, 20] = True
    inf = inflate(occ, 0.275, 0.05)  # 5.5 cells
    rr, cc = np.mgrid[0:41, 0:41]
    np.testing.assert_array_equal(inf, np.hypot(rr - 20, cc - 20) * 0.05 <= 0.275)


def test_reachability_is_a_flood_fill():
    g = _room()
    data = g.data.copy()
    data[:, 60] = 100  # a wall closing x > 6 m
    nav = NavigableMap(OccupancyGrid(data, 0.1, (0.0, 0.0)))
    ok = nav.reachable([1.0, 1.0], [[2.0, 5.0], [7.0, 3.0], [4.0, 3.0], [-1.0, 0.0]])
    assert ok.tolist() == [True, False, False, False]
    # Robot standing inside the inflation (0.2 m from a wall): the nearest free cell is used.
    assert nav.reachable([0.2, 3.0], [[2.0, 5.0]]).tolist() == [True]


def test_goal_is_never_behind_the_pillar_and_outside_personal_space():
    g = _room()
    nav = NavigableMap(g)
    # Group right of the pillar; thesis goal (1.2 m towards the robot) would be inside the pillar.
    robot = np.array([1.0, 3.0, 0.0])
    target = np.array([5.0, 3.0])
    plain = approach_goal(robot, target, 1.2)
    assert not nav.is_free(plain[:2])[0]
    people = np.array([[5.0, 3.0], [5.5, 3.3]])
    goal = feasible_approach_goal(robot, target, 1.2, nav, people)
    assert goal is not None
    assert nav.reachable(robot[:2], goal[:2])[0]
    assert (np.hypot(*(people - goal[:2]).T) >= 1.2).all()
    assert goal[2] == pytest.approx(np.arctan2(target[1] - goal[1], target[0] - goal[0]))


def test_clearance_is_the_distance_to_the_nearest_obstacle_cell():
    nav = NavigableMap(_room())
    # cell centres: (2.05, 3.05) is 2.0 m from the left wall's cells (x = 0.05) but 1.8 m from the
    # pillar's left column (x = 3.85); (3.45, 3.05) 0.4 m from the pillar; (0.55, 0.55) 0.5 m from both walls
    np.testing.assert_allclose(nav.clearance([[2.05, 3.05], [3.45, 3.05], [0.55, 0.55]]), [1.8, 0.4, 0.5])
    assert nav.clearance([[-1.0, 0.0]]).tolist() == [0.0]  # off the map
    empty = NavigableMap(OccupancyGrid(np.zeros((5, 5), dtype=np.int8), 0.1))
    assert np.isinf(empty.clearance([[0.2, 0.2]])).all()


def test_goal_clearance_keeps_goals_away_from_walls():
    nav = NavigableMap(_room())
    robot = [2.0, 3.0]
    near_wall = np.array([[2.0, 0.45, 0.0], [2.0, 0.65, 0.0]])  # 0.4 m / 0.6 m from the bottom wall cells
    assert feasible_mask(near_wall, robot, nav).tolist() == [True, True]  # outside the 0.275 m inflation
    assert feasible_mask(near_wall, robot, nav, clearance=0.45).tolist() == [False, True]
    # a scanning goal with clearance is never within it of an obstacle
    rng = np.random.default_rng(0)
    for _ in range(20):
        g = feasible_scanning_goal([1.0, 0.8, 0.0], 0.5, rng, nav, clearance=0.45)
        assert g is not None and nav.clearance(g[None, :2])[0] >= 0.45


def test_no_feasible_goal_gives_none():
    g = _room()
    data = g.data.copy()
    data[:, 60] = 100
    nav = NavigableMap(OccupancyGrid(data, 0.1, (0.0, 0.0)))
    # Group in the closed part of the room, robot outside: all rings unreachable.
    assert feasible_approach_goal([1.0, 1.0, 0.0], [7.0, 3.0], 0.5, nav, None, n_rings=2) is None
    assert feasible_mask(np.empty((0, 3)), [0, 0]).shape == (0,)


def _bfs_reachable(blocked, start):
    """Independent oracle: 8-connected BFS over free cells."""
    h, w = blocked.shape
    seen = np.zeros_like(blocked)
    if blocked[start]:
        return seen
    q = deque([start])
    seen[start] = True
    while q:
        r, c = q.popleft()
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                rr, cc = r + dr, c + dc
                if 0 <= rr < h and 0 <= cc < w and not blocked[rr, cc] and not seen[rr, cc]:
                    seen[rr, cc] = True
                    q.append((rr, cc))
    return seen


@given(seed=st.integers(0, 2 ** 31 - 1), n_boxes=st.integers(0, 8), n_people=st.integers(0, 6))
@settings(max_examples=40, deadline=None)
def test_feasible_goals_property(seed, n_boxes, n_people):
    """Any returned goal: in the map, not within robot radius of an obstacle, reachable, >= 1.2 m from people."""
    rng = np.random.default_rng(seed)
    data = np.zeros((50, 50), dtype=np.int8)  # 10 x 10 m at 0.2 m
    for _ in range(n_boxes):
        r, c = rng.integers(0, 45, size=2)
        h, w = rng.integers(1, 12, size=2)
        data[r:r + h, c:c + w] = 100
    grid = OccupancyGrid(data, 0.2, (-5.0, -5.0))
    nav = NavigableMap(grid)
    robot = np.array([*rng.uniform(-4.5, 4.5, size=2), 0.0])
    target = rng.uniform(-4.5, 4.5, size=2)
    people = rng.uniform(-5, 5, size=(n_people, 2))
    for goal in (feasible_approach_goal(robot, target, 1.2, nav, people),
                 feasible_scanning_goal(robot, 1.0, rng, nav, people)):
        if goal is None:
            continue
        rows, cols = grid.world_to_cell(goal[:2])
        assert grid.in_bounds(rows, cols)[0]
        occ_centres = grid.cell_to_world(*np.nonzero(grid.occupied_mask()))
        gc = grid.cell_to_world(rows, cols)[0]
        if len(occ_centres):
            assert np.hypot(*(occ_centres - gc).T).min() > ROBOT_RADIUS
        if len(people):
            assert np.hypot(*(people - goal[:2]).T).min() >= PERSONAL_SPACE_RADIUS
        rr, rc = grid.world_to_cell(robot[:2])
        start = (int(rr[0]), int(rc[0]))
        if not nav.blocked[start]:
            assert _bfs_reachable(nav.blocked, start)[rows[0], cols[0]]


def _corridor(length=8.0, width=2.0, res=0.05):
    """A free corridor [0, length] x [0, width] m with walls along its border (map frame)."""
    rows, cols = int(round(width / res)), int(round(length / res))
    data = np.zeros((rows, cols), dtype=np.int8)
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = 100
    return NavigableMap(OccupancyGrid(data, res, (0.0, 0.0)))


def test_reachable_avoiding_blocks_the_way_past_a_person_in_a_corridor():
    nav = _corridor()
    robot, person = np.array([1.0, 1.0]), np.array([[4.0, 1.0]])
    far_side = np.array([[7.0, 1.0], [2.5, 1.0]])
    assert nav.reachable(robot, far_side).tolist() == [True, True]
    # a 1.2 m personal space fills the 2 m corridor (free width 0.3-1.7 m after the 0.275 m inflation)
    assert nav.reachable_avoiding(robot, far_side, person, 1.2).tolist() == [False, True]
    # a 0.5 m disc leaves a way past along the walls
    assert nav.reachable_avoiding(robot, far_side, person, 0.5).tolist() == [True, True]
    # the disc around the robot's own position is ignored: it can always leave it
    assert nav.reachable_avoiding(robot, far_side[1:], np.array([[1.3, 1.0]]), 1.2).tolist() == [True]
    assert nav.reachable_avoiding(robot, np.zeros((0, 2)), person, 1.2).shape == (0,)
    # a disc partly off the map is clipped, not an error
    assert nav.reachable_avoiding(robot, far_side, np.array([[-0.5, 1.0], [9.0, 1.0]]), 1.2).tolist() == [True, True]


def test_sight_is_blocked_by_map_walls_up_to_the_end_margin():
    nav = NavigableMap(_room())  # pillar: x 3.8-4.2 m, y 2-4 m
    got = nav.sight([[1.0, 3.0], [1.0, 1.0], [7.0, 3.0], [-1.0, 3.0]], [4.5, 3.0])
    # through the pillar | diagonally into it (y 2.6 m at x 3.8 m) | from the other side | off the map
    assert got.tolist() == [False, False, True, False]
    assert nav.sight([[1.0, 1.0]], [7.0, 1.0]).tolist() == [True]
    # the pillar ends 0.3 m before (4.5, 3): inside a 0.8 m end margin it does not count
    assert nav.sight([[1.0, 3.0]], [4.5, 3.0], end_margin=0.8).tolist() == [True]
    unknown = _room().data.copy()
    unknown[20:40, 38:42] = -1  # the pillar never seen: unknown cells do not block a line of sight
    assert NavigableMap(OccupancyGrid(unknown, 0.1, (0.0, 0.0))).sight([[1.0, 3.0]], [4.5, 3.0]).tolist() == [True]
    assert nav.sight(np.zeros((0, 2)), [4.5, 3.0]).shape == (0,)
