#!/usr/bin/env python3
"""Speed of the template leg classifier per scan (goal: < 0.5 ms per 626-beam scan, one core).

Compares the vectorised ``classify_scan`` with a literal per-point Python transcription of the
thesis' Algorithms 7 and 12 (the loop the pseudo-code describes) on the same scans, as a ratio, and
writes the ``## Leg classifier`` section of docs/BENCHMARKS.md.

    python benchmarks/bench_classifier.py [--repeats 200] [--samples 7] [--no-write]
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import os
import platform
import sys
import time
from typing import Dict, List, Tuple

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "src"))

from social_active_perception.io_utils import BENCHMARKS_HEADER, package_path, write_markdown_section
from social_active_perception.perception import leg_classifier as lc
from social_active_perception.sim.simulator import Simulator


def literal_thesis(ranges, angle_min, inc, rmin, rmax, template: lc.TemplateParams) -> List[int]:
    """Alg 9, 7, 12 as written: Python loops over points and groups (the reference for speed)."""
    pts = []
    for i, r in enumerate(ranges):
        if math.isfinite(r) and r != 0 and rmin <= r <= rmax:
            a = angle_min + i * inc
            pts.append((r * math.cos(a), r * math.sin(a), i))
    groups, cur = [], []
    for k in range(len(pts)):
        cur.append(pts[k])
        if k + 1 < len(pts) and math.hypot(pts[k + 1][0] - pts[k][0], pts[k + 1][1] - pts[k][1]) > 0.01:
            groups.append(cur)
            cur = []
    if cur:
        groups.append(cur)
    labels = []
    for g in groups:
        if len(g) < 2:
            continue
        if len(g) == 2:
            r = 0.5 * math.hypot(g[1][0] - g[0][0], g[1][1] - g[0][1])
        else:
            (x1, y1, _), (xc, yc, _), (x2, y2, _) = g[0], g[len(g) // 2], g[-1]
            try:
                m = -(x2 - x1) / (y2 - y1)
                xm = ((yc - y1) ** 2 + x1 ** 2 - xc ** 2 - 2 * m * xc * (yc - y1)) / (2 * (x1 - xc - m * (yc - y1)))
                ym = m * (xm - xc) + yc
                r = math.hypot(xm - x1, ym - y1)
            except ZeroDivisionError:
                r = math.inf
        dev = abs(r - template.mu_r) if math.isfinite(r) else math.inf
        labels.append(2 if dev <= 0.5 * template.sigma_r else 1 if dev <= template.sigma_r else 0)
    return labels


def scans(world: str, n: int) -> List[np.ndarray]:
    sim = Simulator.from_world(world, seed=0)
    out = []
    for _ in range(n):
        for _ in range(2):
            sim.step()
        out.append(sim.scan())
    return out


def timeit(jobs: Dict[str, tuple], samples: int) -> Dict[str, Tuple[float, float]]:
    """(wall, CPU) ms per call of each job ``name -> (fn, items, repeats)``, best of ``samples`` runs.

    The runs are interleaved (sample 1 of every job, then sample 2, ...), so that a burst of load
    from other jobs on the machine spoils one sample of many configurations rather than all samples
    of one. The CPU time (``time.process_time``) leaves out the time the process waits for a core,
    so it is the one-core cost even on a loaded machine (the wall time then grows with the load).
    """
    best = {name: (math.inf, math.inf) for name in jobs}
    for _ in range(samples):
        for name, (fn, items, repeats) in jobs.items():
            t, c = time.perf_counter(), time.process_time()
            for k in range(repeats):
                fn(items[k % len(items)])
            cpu = (time.process_time() - c) / repeats
            wall = (time.perf_counter() - t) / repeats
            best[name] = (min(best[name][0], 1e3 * wall), min(best[name][1], 1e3 * cpu))
    return best


# (preset, circle fits timed with it); the first fit of each preset is the preset's own for the
# smoothed ones (denoised / approach: median smoothing + geometric fit).
PRESET_FITS = (
    ("thesis", ("thesis", "circumcircle", "least_squares")),
    ("adaptive", ("thesis", "circumcircle", "least_squares")),
    ("denoised", ("geometric", "least_squares")),
    ("approach", ("geometric",)),
)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=200)
    ap.add_argument("--samples", type=int, default=7, help="best of this many runs of --repeats calls")
    ap.add_argument("--no-write", action="store_true")
    ap.add_argument("--out", default=package_path("docs", "BENCHMARKS.md"))
    args = ap.parse_args(argv)
    load0 = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    jobs: Dict[str, tuple] = {}
    configs = []
    for world in ("lab_group_vs_single", "airport_terminal"):
        sim = Simulator.from_world(world, seed=0)
        cfg = sim.laser.config
        items = scans(world, 20)
        jobs[world] = (lambda r, c=cfg: literal_thesis(r, c.angle_min, c.angle_increment, c.range_min, c.range_max,
                                                       lc.TemplateParams()), items, max(20, args.repeats // 5))
        for preset, fits in PRESET_FITS:
            for fit in fits:
                params = dataclasses.replace(lc.PRESETS[preset], circle_fit=fit)
                jobs[(world, preset, fit)] = (lambda r, p=params, c=cfg: lc.classify_scan(
                    r, c.angle_min, c.angle_increment, c.range_min, c.range_max, p), items, args.repeats)
                configs.append((world, preset, fit))
    times = timeit(jobs, args.samples)
    rows: List[Dict[str, object]] = []
    for world, preset, fit in configs:
        wall, t = times[(world, preset, fit)]
        t_lit = times[world][1]
        rows.append({"world": world, "preset": preset, "fit": fit, "ms": t, "wall_ms": wall,
                     "ratio": (t_lit / t) if preset == "thesis" and fit == "thesis" else None,
                     "literal_ms": t_lit})
    lines = ["## Leg classifier", "",
             "`python benchmarks/bench_classifier.py`: `classify_scan` per 626-beam TIAGo scan (thesis Listing 5.1, "
             "simulated, 0.06 m noise), best of %d interleaved runs of %d calls, one core; %s, Python %s, %s. "
             "Goal (issue 4): < 0.5 ms per scan. `CPU ms` = process CPU time per scan (the one-core cost, "
             "`time.process_time`), `wall ms` = elapsed time, which grows with the load of other jobs "
             "(1-min load average at the start: %.1f on %d cores). The literal column is a per-point Python "
             "transcription of Alg 7/12 on the same scans (thesis preset, CPU ms); `x thesis preset` = CPU time / "
             "the thesis preset's on the same world."
             % (args.samples, args.repeats, platform.machine(), platform.python_version(), time.strftime("%Y-%m-%d"), load0,
                os.cpu_count() or 0), "",
             "| world | preset | circle fit | CPU ms / scan | wall ms / scan | x thesis preset | literal loop CPU ms "
             "| speed-up vs literal |",
             "|---|---|---|---:|---:|---:|---:|---:|"]
    base_ms = {r["world"]: r["ms"] for r in rows if r["preset"] == "thesis" and r["fit"] == "thesis"}
    for r in rows:
        lines.append("| %s | %s | %s | %.3f | %.3f | %.2f | %.3f | %s |" % (
            r["world"], r["preset"], r["fit"], r["ms"], r["wall_ms"], r["ms"] / base_ms[r["world"]], r["literal_ms"],
            "%.1fx" % r["ratio"] if r["ratio"] else ""))
    worst = {}
    for r in rows:
        worst[r["preset"]] = max(worst.get(r["preset"], 0.0), r["ms"])
    lines += ["", "Slowest configuration per preset, CPU time (goal < 0.5 ms): " + "; ".join(
        "%s %.3f ms (%s)" % (k, v, "met" if v < 0.5 else "NOT met") for k, v in worst.items()) + ".", ""]
    text = "\n".join(lines)
    print(text)
    if not args.no_write:
        write_markdown_section(args.out, "## Leg classifier", text, BENCHMARKS_HEADER)
    return 0


if __name__ == "__main__":
    sys.exit(main())
