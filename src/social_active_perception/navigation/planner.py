"""Global planner: A* (8-connected, octile heuristic) or Dijkstra on the inflated occupancy grid.

Frame ``map``; grid conventions of :mod:`social_active_perception.navigation.grid`. The map is
inflated by the robot radius (default 0.35 m: the TIAGo base's 0.275 m plus a path-tracking margin,
so that the follower's obstacle stop lets it pass) with :class:`~.grid.NavigableMap`, so a cell is
traversable exactly when a robot centred on it clears every obstacle cell centre by that radius.

Cost model (both algorithms, so A* and Dijkstra return the same cost):

* a move between 8-neighbour cells costs ``step * (c[u] + c[v]) / 2`` metres, ``step`` =
  ``resolution`` (orthogonal) or ``sqrt(2) * resolution`` (diagonal);
* ``c = 1`` everywhere (pure shortest path) unless the optional cost gradient is on:
  ``c = 1 + cost_weight * (1 - (d - r) / cost_distance)^2`` for free cells whose clearance ``d``
  (distance to the nearest obstacle cell centre) is within ``cost_distance`` of the inflation
  radius ``r``, which keeps paths off walls (what ``costmap_2d``'s inflation layer does);
* diagonal moves do not cut corners: both orthogonal neighbours must be traversable.

The octile heuristic ``resolution * (max(dr, dc) + (sqrt2 - 1) * min(dr, dc))`` times the
minimum cell cost (1) is admissible and consistent for this cost, so A* is optimal. Ties in ``f``
are broken towards the smaller heuristic, which keeps A* close to the straight line in open space.

The search is a binary-heap loop in plain Python over flat cell indices (a priority-queue search
has no useful numpy form); everything around it is vectorised: inflation and clearance with
``scipy.ndimage`` distance transforms (done once per map), line-of-sight checks by sampling the
segment with numpy (:func:`prune_path`).
"""
from __future__ import annotations

import heapq
import math
from dataclasses import dataclass, field
from typing import Optional, Sequence, Tuple

import numpy as np
from scipy import ndimage

from social_active_perception.config_checks import check_fields, choice, integer
from social_active_perception.navigation.grid import NavigableMap, OccupancyGrid

ALGORITHMS = ("astar", "dijkstra")
SQRT2 = math.sqrt(2.0)

# Outcomes of a goal check / plan (strings, so they go into logs and action results as they are).
OK = "OK"
START_OFF_MAP = "START_OFF_MAP"
START_BLOCKED = "START_BLOCKED"
GOAL_OFF_MAP = "GOAL_OFF_MAP"
GOAL_IN_OBSTACLE = "GOAL_IN_OBSTACLE"
GOAL_UNREACHABLE = "GOAL_UNREACHABLE"
NO_PATH = "NO_PATH"

_MESSAGES = {
    OK: "goal is free and reachable",
    START_OFF_MAP: "the robot is outside the map",
    START_BLOCKED: "no free cell near the robot on the inflated map",
    GOAL_OFF_MAP: "the goal is outside the map",
    GOAL_IN_OBSTACLE: "the goal is inside an obstacle inflated by the robot radius (or unknown space)",
    GOAL_UNREACHABLE: "the goal is free but not connected to the robot through free space",
    NO_PATH: "the search found no path",
}


PLANNER_RULES = {"algorithm": choice(*ALGORITHMS), "max_replans": integer(ge=0, le=1000)}
"""Types of the ``~planner/*`` keys beyond :class:`PlannerConfig`'s own range checks."""


@dataclass(frozen=True)
class PlannerConfig:
    """Global planner parameters (``~planner/*`` of ``nav_server_node``, ``config/navigation.yaml``).

    ``algorithm`` "astar" | "dijkstra"; ``robot_radius`` m (inflation); ``cost_weight`` >= 0 (0 =
    no gradient) and ``cost_distance`` m of the gradient beyond the inflation; ``unknown_is_occupied``
    treats -1 cells as obstacles; ``prune`` line-of-sight pruning of the cell path;
    ``prune_margin`` m of extra clearance a shortcut must keep (beyond the robot radius).
    Replanning round what the scan shows (:class:`~social_active_perception.navigation.executor.GoalExecution`):
    after ``replan_after`` s blocked (0 = never), at most ``max_replans`` times per goal, the scan
    points within ``scan_obstacle_range`` m of the robot and more than ``scan_obstacle_off_map`` m
    from every map obstacle (people, objects not on the map) become obstacles inflated by
    ``scan_obstacle_radius`` m (:meth:`GlobalPlanner.plan_around`).
    """

    algorithm: str = "astar"
    robot_radius: float = 0.35
    cost_weight: float = 1.0
    cost_distance: float = 0.5
    unknown_is_occupied: bool = True
    prune: bool = True
    prune_margin: float = 0.1
    replan_after: float = 1.0
    max_replans: int = 2
    scan_obstacle_range: float = 3.0
    scan_obstacle_radius: float = 0.45
    scan_obstacle_off_map: float = 0.2

    def __post_init__(self) -> None:
        check_fields(self, "planner", PLANNER_RULES)
        if self.algorithm not in ALGORITHMS:
            raise ValueError("planner algorithm must be one of %s, got %r" % (ALGORITHMS, self.algorithm))
        for name in ("robot_radius", "cost_weight", "cost_distance", "prune_margin", "replan_after",
                     "scan_obstacle_range", "scan_obstacle_radius", "scan_obstacle_off_map"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError("planner %s must be finite and >= 0, got %r" % (name, v))
        if int(self.max_replans) != self.max_replans or self.max_replans < 0:
            raise ValueError("planner max_replans must be an integer >= 0, got %r" % (self.max_replans,))

    @classmethod
    def from_dict(cls, d) -> PlannerConfig:
        d = dict(d or {})
        unknown = set(d) - set(cls.__dataclass_fields__)
        if unknown:
            raise KeyError("unknown planner parameters: %s" % sorted(unknown))
        return cls(**d)


@dataclass(frozen=True)
class SearchResult:
    """A grid search: ``cells`` (K, 2) int ``(row, col)`` from start to goal (empty when no path),
    ``cost`` in metres (weighted by the cell costs; ``inf`` when no path), ``expanded`` nodes."""

    cells: np.ndarray
    cost: float
    expanded: int

    @property
    def found(self) -> bool:
        return len(self.cells) > 0


@dataclass(frozen=True)
class PlanResult:
    """A plan in the ``map`` frame: ``status`` (:data:`OK` or a failure code), ``path`` (K, 2) metres
    from the robot position to the goal (pruned when configured), the raw ``cells`` and search stats."""

    status: str
    path: np.ndarray = field(default_factory=lambda: np.empty((0, 2)))
    cells: np.ndarray = field(default_factory=lambda: np.empty((0, 2), dtype=np.int64))
    cost: float = math.inf
    expanded: int = 0

    @property
    def ok(self) -> bool:
        return self.status == OK

    @property
    def message(self) -> str:
        return _MESSAGES.get(self.status, self.status)

    @property
    def length(self) -> float:
        return path_length(self.path)


def status_message(status: str) -> str:
    """Human-readable text of a goal-check / plan status code."""
    return _MESSAGES.get(status, status)


def path_length(path) -> float:
    """Length in metres of a polyline (K, 2)."""
    p = np.asarray(path, dtype=float).reshape(-1, 2)
    if len(p) < 2:
        return 0.0
    return float(np.hypot(*np.diff(p, axis=0).T).sum())


def cell_costs(blocked: np.ndarray, occupied: np.ndarray, resolution: float, robot_radius: float,
               cost_weight: float = 0.0, cost_distance: float = 0.5) -> np.ndarray:
    """Per-cell cost multiplier (float64, ``inf`` on ``blocked``), see the module docstring.

    ``occupied`` is the obstacle mask before inflation (clearance is measured to its cells).
    """
    cost = np.ones(blocked.shape, dtype=np.float64)
    if cost_weight > 0 and cost_distance > 0 and occupied.any():
        clearance = ndimage.distance_transform_edt(~occupied) * resolution
        t = np.clip(1.0 - (clearance - robot_radius) / cost_distance, 0.0, 1.0)
        cost += cost_weight * t * t
    cost[blocked] = np.inf
    return cost


def grid_search(cost: np.ndarray, start: Tuple[int, int], goal: Tuple[int, int], resolution: float = 1.0,
                algorithm: str = "astar") -> SearchResult:
    """A* (octile heuristic) or Dijkstra from ``start`` to ``goal`` cells on a cost grid.

    ``cost`` (H, W): cell cost multiplier >= 1, ``inf`` = not traversable. 8-connected without
    corner cutting. Returns an empty path when start or goal is blocked / off the grid or no path
    exists (the search then visits the start's whole component: check reachability first).
    """
    if algorithm not in ALGORITHMS:
        raise ValueError("algorithm must be one of %s, got %r" % (ALGORITHMS, algorithm))
    cost = np.asarray(cost, dtype=np.float64)
    h, w = cost.shape
    empty = SearchResult(np.empty((0, 2), dtype=np.int64), math.inf, 0)
    (sr, sc), (gr, gc) = (int(start[0]), int(start[1])), (int(goal[0]), int(goal[1]))
    for r, c in ((sr, sc), (gr, gc)):
        if not (0 <= r < h and 0 <= c < w) or not math.isfinite(cost[r, c]):
            return empty
    if np.isfinite(cost).any() and np.nanmin(cost) < 1.0:
        raise ValueError("cell costs must be >= 1 (the heuristic assumes it)")
    wp = w + 2  # one blocked cell of padding on every side: no bounds checks in the loop
    pad = np.full((h + 2, wp), np.inf)
    pad[1:-1, 1:-1] = cost
    c = pad.ravel().tolist()
    n = len(c)
    s = (sr + 1) * wp + sc + 1
    g_idx = (gr + 1) * wp + gc + 1
    res = float(resolution)
    dres = SQRT2 * res
    half = 0.5
    if algorithm == "astar":  # octile distance to the goal of every (padded) cell, vectorised
        dr = np.abs(np.arange(h + 2) - (gr + 1))[:, None].astype(np.float64)
        dc = np.abs(np.arange(wp) - (gc + 1))[None, :].astype(np.float64)
        hl = (res * np.maximum(dr, dc) + (SQRT2 - 1.0) * res * np.minimum(dr, dc)).ravel().tolist()
    else:
        hl = [0.0] * n
    orth = ((1, res), (-1, res), (wp, res), (-wp, res))
    diag = ((wp + 1, wp, 1), (wp - 1, wp, -1), (-wp + 1, -wp, 1), (-wp - 1, -wp, -1))
    inf = math.inf
    dist = [inf] * n
    parent = [-1] * n
    closed = bytearray(n)
    dist[s] = 0.0
    heap = [(0.0, 0.0, s)]
    push, pop = heapq.heappush, heapq.heappop
    expanded = 0
    while heap:
        _, _, u = pop(heap)
        if closed[u]:
            continue
        closed[u] = 1
        expanded += 1
        if u == g_idx:
            break
        du = dist[u]
        cu = c[u]
        for off, step in orth:
            v = u + off
            cv = c[v]
            if cv == inf or closed[v]:
                continue
            nd = du + step * (cu + cv) * half
            if nd < dist[v]:
                dist[v] = nd
                parent[v] = u
                hv = hl[v]
                push(heap, (nd + hv, hv, v))
        for off, a, b in diag:
            v = u + off
            cv = c[v]
            if cv == inf or closed[v] or c[u + a] == inf or c[u + b] == inf:
                continue
            nd = du + dres * (cu + cv) * half
            if nd < dist[v]:
                dist[v] = nd
                parent[v] = u
                hv = hl[v]
                push(heap, (nd + hv, hv, v))
    if not closed[g_idx]:
        return SearchResult(empty.cells, math.inf, expanded)
    idx = []
    v = g_idx
    while v != -1:
        idx.append(v)
        v = parent[v]
    flat = np.asarray(idx[::-1], dtype=np.int64)
    cells = np.stack([flat // wp - 1, flat % wp - 1], axis=1)
    return SearchResult(cells, float(dist[g_idx]), expanded)


def line_of_sight(free: np.ndarray, a: Sequence[int], b: Sequence[int]) -> bool:
    """True when the straight segment between cell centres ``a`` and ``b`` stays on ``free`` cells.

    Samples the segment every quarter cell (numpy, no loop) and also tests the two cells beside a
    sample that lies on a cell border, so a segment never slips diagonally between two obstacles.
    """
    (r0, c0), (r1, c1) = a, b
    n = int(math.ceil(4.0 * max(abs(r1 - r0), abs(c1 - c0)))) + 1
    t = np.linspace(0.0, 1.0, n)
    rr = r0 + 0.5 + t * (r1 - r0)
    cc = c0 + 0.5 + t * (c1 - c0)
    eps = 1e-6
    rows = np.concatenate([np.floor(rr - eps), np.floor(rr + eps)]).astype(np.int64)
    cols = np.concatenate([np.floor(cc - eps), np.floor(cc + eps)]).astype(np.int64)
    rows = np.concatenate([rows, rows[::-1]])  # pair each row sample with both column samples
    cols = np.concatenate([cols, cols])
    h, w = free.shape
    if rows.min() < 0 or cols.min() < 0 or rows.max() >= h or cols.max() >= w:
        return False
    return bool(free[rows, cols].all())


def prune_path(cells: np.ndarray, free: np.ndarray) -> np.ndarray:
    """Line-of-sight pruning ("string pulling") of a cell path; returns the kept vertices (K, 2).

    From each kept vertex the next one is the farthest later vertex still visible through ``free``
    cells; the neighbour vertex is always kept, so the result never leaves the searched path's
    cells when no shortcut is clear. First and last cells are always kept.
    """
    cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    if len(cells) <= 2:
        return cells.copy()
    keep = [0]
    i = 0
    n = len(cells)
    while i < n - 1:
        j = i + 1
        # Grow while visible; gallop then back off, so long straight runs cost O(log n) checks.
        step = 1
        best = j
        while True:
            k = min(best + step, n - 1)
            if line_of_sight(free, cells[i], cells[k]):
                best = k
                if k == n - 1:
                    break
                step *= 2
            else:
                if step == 1:
                    break
                step = 1
        keep.append(best)
        i = best
    return cells[keep]


class GlobalPlanner:
    """Plans on one map: inflation, clearance and costs are computed once (the map is latched).

    ``plan(start_xy, goal_xy)`` and ``check_goal(start_xy, goal_xy)`` take ``map``-frame metres.
    """

    def __init__(self, grid: OccupancyGrid, config: Optional[PlannerConfig] = None) -> None:
        self.config = config if config is not None else PlannerConfig()
        cfg = self.config
        self.grid = grid
        self.nav = NavigableMap(grid, cfg.robot_radius, cfg.unknown_is_occupied)
        occupied = grid.occupied_mask(unknown_is_occupied=cfg.unknown_is_occupied)
        self._occupied = occupied
        self.cost = cell_costs(self.nav.blocked, occupied, grid.resolution, cfg.robot_radius,
                               cfg.cost_weight, cfg.cost_distance)
        if cfg.prune_margin > 0 and occupied.any():
            clearance = ndimage.distance_transform_edt(~occupied) * grid.resolution
            self.shortcut_free = clearance > cfg.robot_radius + cfg.prune_margin
        else:
            self.shortcut_free = ~self.nav.blocked

    def _cell(self, xy) -> Optional[Tuple[int, int]]:
        rows, cols = self.grid.world_to_cell(np.asarray(xy, dtype=float).reshape(1, 2))
        if not self.grid.in_bounds(rows, cols)[0]:
            return None
        return int(rows[0]), int(cols[0])

    def check_goal(self, start_xy, goal_xy) -> str:
        """Feasibility of a goal: :data:`OK` or the first failing check (off map, in an obstacle,
        unreachable, robot off the map / boxed in). O(1) after construction."""
        goal = self._cell(goal_xy)
        if goal is None:
            return GOAL_OFF_MAP
        if self.nav.blocked[goal]:
            return GOAL_IN_OBSTACLE
        if self._cell(start_xy) is None:
            return START_OFF_MAP
        start = self.nav.nearest_free_cell(start_xy)
        if start is None:
            return START_BLOCKED
        if self.nav.components[start] != self.nav.components[goal]:
            return GOAL_UNREACHABLE
        return OK

    def off_map(self, points_xy) -> np.ndarray:
        """The ``map``-frame points (N, 2) that the map does not explain: finite and more than
        ``scan_obstacle_off_map`` m from every obstacle cell (people, objects not on the map)."""
        pts = np.asarray(points_xy, dtype=float).reshape(-1, 2)
        pts = pts[np.isfinite(pts).all(axis=1)]
        return pts[self.off_map_mask(pts)]

    def off_map_mask(self, points_xy) -> np.ndarray:
        """(N,) bool: which finite ``map``-frame points :meth:`off_map` keeps."""
        pts = np.asarray(points_xy, dtype=float).reshape(-1, 2)
        ok = np.isfinite(pts).all(axis=1)
        out = np.zeros(len(pts), dtype=bool)
        out[ok] = self.nav.clearance(pts[ok]) > self.config.scan_obstacle_off_map
        return out

    def plan_around(self, start_xy, goal_xy, obstacles_xy) -> PlanResult:
        """Plan on the map plus temporary obstacles: ``obstacles_xy`` (N, 2) ``map``-frame points
        (e.g. :meth:`off_map` scan points: people, objects not on the map), each blocking a disc
        of ``scan_obstacle_radius`` m and pushing the path away with the same cost gradient as the
        map's obstacles. The robot may start inside such a disc (it drives out of it first).
        Outcomes as :meth:`plan`; a goal inside a temporary disc is ``GOAL_IN_OBSTACLE``, one cut
        off by them ``NO_PATH``; no points is :meth:`plan`."""
        cfg, grid = self.config, self.grid
        pts = np.asarray(obstacles_xy, dtype=float).reshape(-1, 2)
        pts = pts[np.isfinite(pts).all(axis=1)]
        if not len(pts):
            return self.plan(start_xy, goal_xy)
        status = self.check_goal(start_xy, goal_xy)
        if status != OK:
            return PlanResult(status)
        rows, cols = grid.world_to_cell(pts)
        inside = grid.in_bounds(rows, cols)
        if not inside.any():
            return self.plan(start_xy, goal_xy)
        rows, cols = rows[inside], cols[inside]
        # The points change the map only near them: the disc, the cost gradient (robot_radius +
        # cost_distance) and the pruning margin. Work in that window, the rest keeps the map's costs.
        reach = max(cfg.scan_obstacle_radius + cfg.prune_margin, cfg.robot_radius + cfg.cost_distance)
        m = int(math.ceil(reach / grid.resolution)) + 2
        h, w = grid.shape
        win = (slice(max(int(rows.min()) - m, 0), min(int(rows.max()) + m + 1, h)),
               slice(max(int(cols.min()) - m, 0), min(int(cols.max()) + m + 1, w)))
        marks = np.zeros((win[0].stop - win[0].start, win[1].stop - win[1].start), dtype=bool)
        marks[rows - win[0].start, cols - win[1].start] = True
        to_marks = ndimage.distance_transform_edt(~marks) * grid.resolution  # m, exact: every mark is inside
        temp_blocked = to_marks <= cfg.scan_obstacle_radius
        blocked = self.nav.blocked.copy()
        blocked[win] |= temp_blocked
        goal = self._cell(goal_xy)
        if blocked[goal]:
            return PlanResult(GOAL_IN_OBSTACLE)
        start = self.nav.nearest_free_cell(start_xy)
        local = (start[0] - win[0].start, start[1] - win[1].start)
        if 0 <= local[0] < marks.shape[0] and 0 <= local[1] < marks.shape[1] and temp_blocked[local]:
            # out of the temporary discs the shortest way: the nearest cell free of both
            _, idx = ndimage.distance_transform_edt(blocked[win], return_indices=True)
            start = (int(idx[0][local]) + win[0].start, int(idx[1][local]) + win[1].start)
            if blocked[start]:
                return PlanResult(START_BLOCKED)
        cost = self.cost.copy()
        local_cost = np.ones(marks.shape, dtype=np.float64)
        if cfg.cost_weight > 0 and cfg.cost_distance > 0:
            clearance = np.minimum(self.nav.clearance_grid[win], to_marks)  # to the map's obstacles or the points
            t = np.clip(1.0 - (clearance - cfg.robot_radius) / cfg.cost_distance, 0.0, 1.0)
            local_cost += cfg.cost_weight * t * t
        local_cost[blocked[win]] = np.inf
        cost[win] = local_cost
        found = grid_search(cost, start, goal, grid.resolution, cfg.algorithm)
        if not found.found:
            return PlanResult(NO_PATH, expanded=found.expanded)
        free = self.shortcut_free.copy()
        free[win] &= to_marks > cfg.scan_obstacle_radius + cfg.prune_margin
        return self._result(found, free, start_xy, start, goal_xy)

    def plan(self, start_xy, goal_xy) -> PlanResult:
        """Path from the robot position to the goal. The robot may stand inside the inflation (close
        to a wall): the search then starts from the nearest free cell."""
        status = self.check_goal(start_xy, goal_xy)
        if status != OK:
            return PlanResult(status)
        start = self.nav.nearest_free_cell(start_xy)
        goal = self._cell(goal_xy)
        found = grid_search(self.cost, start, goal, self.grid.resolution, self.config.algorithm)
        if not found.found:
            return PlanResult(NO_PATH, expanded=found.expanded)
        return self._result(found, self.shortcut_free, start_xy, start, goal_xy)

    def _result(self, found: SearchResult, shortcut_free: np.ndarray, start_xy, start: Tuple[int, int],
                goal_xy) -> PlanResult:
        """The search's cell path as a pruned ``map`` polyline from the exact robot position to the exact goal."""
        cells = prune_path(found.cells, shortcut_free) if self.config.prune else found.cells
        path = self.grid.cell_to_world(cells[:, 0], cells[:, 1])
        start_xy = np.asarray(start_xy, dtype=float).reshape(1, 2)
        if self._cell(start_xy) == start:
            path[0] = start_xy[0]  # from the exact robot position ...
        else:
            path = np.vstack([start_xy, path])  # ... or first out of the inflation to the free cell
        path[-1] = np.asarray(goal_xy, dtype=float).reshape(2)  # ... to the exact goal position
        if len(path) == 1:  # start and goal in one cell
            path = np.vstack([start_xy, path])
        return PlanResult(OK, path, found.cells, found.cost, found.expanded)
