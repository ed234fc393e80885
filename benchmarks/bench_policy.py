#!/usr/bin/env python3
"""Benchmark of one policy decision (ID assignment + cluster + score + choose + goal), thesis 5.6.

212 points (106 LIKELY + 106 UNDEFINED, the state size of Table 5.4) spread over 20 x 20 m in
person-sized clumps, the memory primed with the previous frame of the same scene (jittered 5 cm,
so the Hungarian association runs on every point). Compares the thesis backend (scikit-learn
AgglomerativeClustering) with scipy's ward linkage + fcluster (same partition), as a ratio.
Prints a table and writes the ``## Policy`` section of docs/BENCHMARKS.md (only that section).

    .venv/bin/python benchmarks/bench_policy.py [--repeats 100] [--no-write]
"""
from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from dataclasses import replace
from typing import Callable, Dict, List

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "src"))

from social_active_perception.io_utils import BENCHMARKS_HEADER, package_path, write_markdown_section
from social_active_perception.navigation.grid import OccupancyGrid
from social_active_perception.policy import PRESETS, DeterministicPolicy, cluster_points

N_PER_CLASS = 106
GOAL_MS = 20.0
SECTION = "## Policy"


def make_scene(seed: int):
    """106 + 106 points in clumps of 1-7 (people / legs / objects) over a 20 x 20 m area."""
    rng = np.random.default_rng(seed)

    def points(n):
        out: List[np.ndarray] = []
        while sum(len(p) for p in out) < n:
            k = int(rng.integers(1, 8))
            centre = rng.uniform(-10, 10, size=2)
            out.append(centre + rng.normal(scale=0.3, size=(k, 2)))
        return np.concatenate(out)[:n]

    return points(N_PER_CLASS), points(N_PER_CLASS), rng.uniform(-10, 10, size=(15, 2))


def time_ms(fn: Callable[[], object], repeats: int) -> np.ndarray:
    fn()  # warm-up (imports, caches)
    out = np.empty(repeats)
    for i in range(repeats):
        t0 = time.perf_counter()
        fn()
        out[i] = (time.perf_counter() - t0) * 1e3
    return out


def decision_case(backend: str, repeats: int, feasible: bool = False, old_ids: int = 0) -> np.ndarray:
    scenes = [make_scene(s) for s in range(repeats + 1)]
    grid = None
    if feasible:
        data = np.zeros((240, 240), dtype=np.int8)  # 24 x 24 m at 0.1 m
        data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = 100
        data[100:140, 60:64] = 100
        grid = OccupancyGrid(data, 0.1, (-12.0, -12.0))
    cfg = replace(PRESETS["social" if feasible else "table_5_23"], clustering_backend=backend)
    jitter = np.random.default_rng(99)
    times = np.empty(repeats + 1)
    for i, (pl, pu, det) in enumerate(scenes):
        policy = DeterministicPolicy("DISCOVER", cfg, rng=np.random.default_rng(i))
        if grid is not None:
            policy.set_map(grid)  # once per map, not per decision
        if old_ids:  # a long run: many IDs far from the current scene
            policy.memory.assign_ids(jitter.uniform(20, 200, size=(old_ids, 2)))
        policy.memory.assign_ids(np.concatenate([pl, pu]) + jitter.normal(scale=0.05, size=(2 * N_PER_CLASS, 2)))
        t0 = time.perf_counter()
        policy.decide([0.0, 0.0, 0.0], pl, pu, det)
        times[i] = (time.perf_counter() - t0) * 1e3
    return times[1:]  # the first one warms up imports


def run(repeats: int) -> Dict[str, np.ndarray]:
    pl, pu, _ = make_scene(0)
    res: Dict[str, np.ndarray] = {}
    for backend in ("sklearn", "scipy"):
        res["cluster 2 x 106 [%s]" % backend] = time_ms(
            lambda b=backend: (cluster_points(pl, backend=b), cluster_points(pu, backend=b)), repeats)
    for backend in ("sklearn", "scipy"):
        res["decide 212 pts [%s]" % backend] = decision_case(backend, repeats)
    res["decide 212 pts + map goals [sklearn]"] = decision_case("sklearn", repeats, feasible=True)
    res["decide 212 pts, 5000 IDs in memory [sklearn]"] = decision_case("sklearn", repeats, old_ids=5000)
    return res


def render(res: Dict[str, np.ndarray], repeats: int) -> str:
    med = {k: float(np.median(v)) for k, v in res.items()}
    lines = [SECTION, "",
             "`benchmarks/bench_policy.py`: one `DeterministicPolicy.decide` = ID assignment (Hungarian, "
             "memory primed with the previous frame) + Ward clustering of LIKELY and UNDEFINED + Eq 5.12/5.14 "
             "+ argmax (Eq 5.18) + goal; 106 + 106 points (Table 5.4 state size) in clumps over 20 x 20 m. "
             "%d runs per row, %s, Python %s, %s." % (repeats, platform.machine(), platform.python_version(),
                                                    time.strftime("%Y-%m-%d")), "",
             "| case | median ms | p90 ms | time / scipy |", "|---|---:|---:|---:|"]
    for k, v in res.items():
        alt = k.replace("[sklearn]", "[scipy]")
        ratio = "%.2fx" % (med[k] / med[alt]) if alt in med and alt != k else ""
        lines.append("| %s | %.2f | %.2f | %s |" % (k, med[k], float(np.percentile(v, 90)), ratio))
    thesis = med["decide 212 pts [sklearn]"]
    lines += ["", "Goal < %.0f ms per decision (issue 5): thesis backend (sklearn) median %.2f ms -> %s; "
              "sklearn takes %.2fx the time of the scipy backend, which gives the same partition (tested)."
              % (GOAL_MS, thesis, "met" if thesis < GOAL_MS else "NOT met",
                 med["decide 212 pts [sklearn]"] / med["decide 212 pts [scipy]"]), ""]
    return "\n".join(lines)



def write_section(path: str, section: str) -> None:
    """Replace (or append) only the ``## Policy`` section; other sections are kept verbatim."""
    write_markdown_section(path, "## Policy", section, BENCHMARKS_HEADER)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=100)
    ap.add_argument("--no-write", action="store_true", help="print only, do not touch docs/BENCHMARKS.md")
    ap.add_argument("--out", default=package_path("docs", "BENCHMARKS.md"))
    args = ap.parse_args(argv)
    res = run(args.repeats)
    section = render(res, args.repeats)
    print(section)
    if not args.no_write:
        write_section(args.out, section)
        print("wrote the %r section of %s" % (SECTION, args.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
