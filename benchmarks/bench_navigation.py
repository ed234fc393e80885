#!/usr/bin/env python3
"""Benchmark of the global planner: A* vs Dijkstra on a 60 m x 60 m map at 0.05 m (1200 x 1200).

Two maps, both with border walls, the planner's default inflation, a plan from one corner to
the opposite one (about 80 m): ``hall`` (open floor with 150 seeded 1 m boxes, the airport kind of
map) and ``rooms`` (six long walls with alternating openings, a worst case where both searches
visit almost every cell). Each row times ``GlobalPlanner.plan`` (feasibility check + search +
pruning); the map preparation (inflation, components, costs: once per map) is its own row.
A replan round two people 1.5 m ahead of the robot (``plan_around``, what the executor does when
blocked) is timed against the plan on the map alone, and against recomputing the inflation and
costs of the whole map for it (the window it works in is the speed-up). Prints a table and writes the ``## Navigation`` section of docs/BENCHMARKS.md (only that section).

    .venv/bin/python benchmarks/bench_navigation.py [--repeats 5] [--no-write]
"""
from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from typing import Dict, List, Tuple

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "src"))

from social_active_perception.io_utils import BENCHMARKS_HEADER, package_path, write_markdown_section
from social_active_perception.navigation.grid import OccupancyGrid, inflate
from social_active_perception.navigation.planner import GlobalPlanner, PlannerConfig, cell_costs

SECTION = "## Navigation"
N = 1200
RES = 0.05
START, GOAL = (-29.0, -29.0), (29.0, 29.0)


def make_map(kind: str, seed: int = 0) -> OccupancyGrid:
    d = np.zeros((N, N), dtype=np.int8)
    d[0, :] = d[-1, :] = d[:, 0] = d[:, -1] = 100
    rng = np.random.default_rng(seed)
    if kind == "rooms":
        for k in range(6):
            c = 150 + k * 170
            if k % 2 == 0:
                d[0:1000, c:c + 4] = 100
            else:
                d[200:, c:c + 4] = 100
    elif kind != "hall":
        raise ValueError(kind)
    for _ in range(150):
        r, c = rng.integers(60, N - 80, size=2)
        d[r:r + 20, c:c + 20] = 100
    return OccupancyGrid(d, RES, (-30.0, -30.0))


def time_ms(fn, repeats: int) -> Tuple[np.ndarray, object]:
    out = np.empty(repeats)
    res = None
    for i in range(repeats):
        t0 = time.perf_counter()
        res = fn()
        out[i] = (time.perf_counter() - t0) * 1e3
    return out, res


def run(repeats: int) -> List[Dict[str, object]]:
    rows: List[Dict[str, object]] = []
    for kind in ("hall", "rooms"):
        grid = make_map(kind)
        for weight in (0.0, 1.0):
            cfgs = {alg: PlannerConfig(algorithm=alg, cost_weight=weight) for alg in ("astar", "dijkstra")}
            _, planners = time_ms(lambda c=cfgs, g=grid: {a: GlobalPlanner(g, cfg) for a, cfg in c.items()}, 1)
            prep, _ = time_ms(lambda c=cfgs["astar"], g=grid: GlobalPlanner(g, c), max(1, repeats // 2))
            rows.append({"case": "%s, prepare map (inflate, label, costs)%s" % (kind, ", gradient" if weight else ""),
                         "ms": prep, "expanded": "", "length": "", "ratio": ""})
            res = {}
            for alg in ("astar", "dijkstra"):
                t, out = time_ms(lambda p=planners[alg]: p.plan(START, GOAL), repeats)
                assert out.ok, out.status
                res[alg] = (t, out)
            a, d = res["astar"], res["dijkstra"]
            assert abs(a[1].cost - d[1].cost) < 1e-6 * d[1].cost, (a[1].cost, d[1].cost)
            for alg in ("astar", "dijkstra"):
                t, out = res[alg]
                rows.append({"case": "%s, %s%s" % (kind, "A*" if alg == "astar" else "Dijkstra",
                                                   " + gradient" if weight else ""),
                             "ms": t, "expanded": out.expanded, "length": out.length,
                             "ratio": "%.2fx of Dijkstra" % (np.median(a[0]) / np.median(d[0])) if alg == "astar" else ""})
    rows += replan_rows(repeats)
    return rows


def _whole_map_costs(planner: GlobalPlanner, pts: np.ndarray) -> np.ndarray:
    """What plan_around would cost without its window: inflation and costs of the whole map."""
    cfg, grid = planner.config, planner.grid
    rows, cols = grid.world_to_cell(pts)
    marks = np.zeros(grid.shape, dtype=bool)
    marks[rows, cols] = True
    blocked = planner.nav.blocked | inflate(marks, cfg.scan_obstacle_radius, grid.resolution)
    return cell_costs(blocked, grid.occupied_mask() | marks, grid.resolution, cfg.robot_radius,
                      cfg.cost_weight, cfg.cost_distance)


def replan_rows(repeats: int) -> List[Dict[str, object]]:
    grid = make_map("hall")
    planner = GlobalPlanner(grid, PlannerConfig())
    start, goal = np.array(START), np.array([-19.0, -29.0])  # a 10 m leg along the bottom wall
    a = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    ring = 0.065 * np.column_stack([np.cos(a), np.sin(a)])
    people = [start + [1.5, 0.15], start + [1.5, -0.15], start + [2.5, 0.8], start + [2.5, 0.5]]
    pts = np.vstack([p + ring for p in people])
    base, plain = time_ms(lambda: planner.plan(start, goal), repeats)
    around, res = time_ms(lambda: planner.plan_around(start, goal, pts), repeats)
    whole, _ = time_ms(lambda: _whole_map_costs(planner, pts), repeats)
    assert plain.ok and res.ok, (plain.status, res.status)
    return [
        {"case": "hall, 10 m leg, A* + gradient on the map", "ms": base, "expanded": plain.expanded,
         "length": plain.length, "ratio": ""},
        {"case": "hall, same leg, plan_around two people (window)", "ms": around, "expanded": res.expanded,
         "length": res.length, "ratio": "%.2fx of the map plan" % (np.median(around) / np.median(base))},
        {"case": "hall, whole-map inflation + costs for the same points (no window)", "ms": whole, "expanded": "",
         "length": "", "ratio": "window %.2fx" % (np.median(around) / np.median(whole + base))},
    ]


def render(rows: List[Dict[str, object]], repeats: int) -> str:
    lines = [SECTION, "",
             "`benchmarks/bench_navigation.py`: `GlobalPlanner.plan` (goal check + search + line-of-sight "
             "pruning) on a 60 x 60 m map at 0.05 m (1200 x 1200 cells), inflation %.3f m, corner to "
             "corner (-29, -29) -> (29, 29). `hall`: open floor with 150 boxes of 1 m; `rooms`: six long "
             "walls with alternating openings (worst case). A* and Dijkstra return the same cost (checked). "
             "The last three rows: a replan round two people 1.5 and 2.5 m ahead (`plan_around`), against the "
             "map plan of the same leg and against recomputing the whole map's inflation and costs for them. "
             "%d runs per row, %s, Python %s, %s." % (PlannerConfig().robot_radius, repeats, platform.machine(),
                                                    platform.python_version(), time.strftime("%Y-%m-%d")), "",
             "| case | median ms | p90 ms | expanded cells | path m | time ratio |",
             "|---|---:|---:|---:|---:|---:|"]
    for r in rows:
        t = np.asarray(r["ms"])
        length = "%.1f" % r["length"] if r["length"] != "" else ""
        lines.append("| %s | %.0f | %.0f | %s | %s | %s |" % (r["case"], np.median(t), np.percentile(t, 90),
                                                           r["expanded"], length, r["ratio"]))
    lines += ["", "The search is a pure-Python binary-heap loop (about 1.5-2 us per expanded cell); A* "
              "pays off when the octile heuristic prunes (open floors), not in a maze where it "
              "visits as much as Dijkstra and its heuristic costs extra. The simulator's maps (lab "
              "configurations, 52 x 32 m airport terminal) are smaller and open.", ""]
    return "\n".join(lines)



def write_section(path: str, section: str) -> None:
    """Replace (or append) only the ``## Navigation`` section; other sections are kept verbatim."""
    write_markdown_section(path, "## Navigation", section, BENCHMARKS_HEADER)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--no-write", action="store_true", help="print only, do not touch docs/BENCHMARKS.md")
    ap.add_argument("--out", default=package_path("docs", "BENCHMARKS.md"))
    args = ap.parse_args(argv)
    rows = run(max(1, args.repeats))
    section = render(rows, max(1, args.repeats))
    print(section)
    if not args.no_write:
        write_section(args.out, section)
        print("wrote the %r section of %s" % (SECTION, args.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
