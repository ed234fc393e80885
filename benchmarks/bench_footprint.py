#!/usr/bin/env python3
"""Benchmark of the leg footprint (perception/footprint.py): what it adds to a perception window.

A still 1 s window of the simulated TIAGo laser (10 scans x 626 beams, noise 0.06 m) over a scene of
5 people (two legs each) and 3 cones in front of a wall; 8 detections. Compares
``PerceptionWindow.snapshot`` with the raw scans added (median scan + one outline fit per person)
against the same window without them, as a ratio, and times the two parts alone. Prints a table and
writes the ``## Leg footprint`` section of docs/BENCHMARKS.md (only that section).

    .venv/bin/python benchmarks/bench_footprint.py [--repeats 200] [--no-write]
"""
from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from typing import Callable, Dict

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "src"))

from bench_policy import time_ms
from social_active_perception.io_utils import BENCHMARKS_HEADER, package_path, write_markdown_section
from social_active_perception.perception.footprint import footprint_rms, median_ranges
from social_active_perception.perception.window import PerceptionWindow
from social_active_perception.sim.geometry.raycast import wall_and_circles_ranges

SECTION = "## Leg footprint"
ANGLES = np.linspace(-1.80437970161, 1.80437970161, 626)
N_SCANS = 10


def make_window_inputs(seed: int = 0):
    """(scans (10, 626), detections (8, 2)) in the laser frame."""
    rng = np.random.default_rng(seed)
    people = np.array([[1.5, -1.0], [2.0, 0.5], [2.8, -0.3], [3.2, 1.2], [2.2, 2.0]])
    cones = np.array([[1.8, -2.0], [2.5, 1.5], [3.0, -1.6]])
    circles = [[x, y + s, 0.0666] for x, y in people for s in (-0.1, 0.1)] + [[x, y, 0.11] for x, y in cones]
    clean = wall_and_circles_ranges(ANGLES, wall_x=5.0, circles=circles).astype(float)
    scans = clean[None, :] + rng.normal(0.0, 0.06, size=(N_SCANS, len(ANGLES)))
    return scans, np.vstack([people, cones])


def window_case(scans: np.ndarray, det: np.ndarray, with_ranges: bool) -> Callable[[], object]:
    pose = np.array([1.0, 2.0, 0.3])
    conf = np.full(len(det), 0.9)

    def run():
        w = PerceptionWindow(0.15, 0.5, 0.35)
        for s in scans:
            if with_ranges:
                w.add_ranges(pose, s, ANGLES)
            w.add_detections(pose, det, conf)
        return w.snapshot()

    return run


def run(repeats: int) -> Dict[str, np.ndarray]:
    scans, det = make_window_inputs()
    med, agreement = median_ranges(scans)
    return {
        "window snapshot, no raw scans": time_ms(window_case(scans, det, False), repeats),
        "window snapshot + leg footprint": time_ms(window_case(scans, det, True), repeats),
        "median_ranges (10 x 626)": time_ms(lambda: median_ranges(scans), repeats),
        "footprint_rms (8 detections)": time_ms(lambda: footprint_rms(med, ANGLES, det, agreement=agreement), repeats),
    }


def render(res: Dict[str, np.ndarray], repeats: int) -> str:
    med = {k: float(np.median(v)) for k, v in res.items()}
    base = med["window snapshot, no raw scans"]
    lines = [SECTION, "",
             "`benchmarks/bench_footprint.py`: one still 1 s perception window (10 simulated scans x 626 beams, "
             "noise 0.06 m; 5 people and 3 cones, 8 detections) merged by `PerceptionWindow.snapshot`, with and "
             "without the raw scans that give each person's leg footprint. %d runs per row, %s, Python %s, %s."
             % (repeats, platform.machine(), platform.python_version(), time.strftime("%Y-%m-%d")), "",
             "| case | median ms | p90 ms | time / snapshot without |", "|---|---:|---:|---:|"]
    for k, v in res.items():
        lines.append("| %s | %.3f | %.3f | %.2fx |" % (k, med[k], float(np.percentile(v, 90)), med[k] / base))
    lines += ["", "The footprint costs %.2f ms per 1 s window (%.2fx the snapshot without it); the policy "
              "decides once per window." % (med["window snapshot + leg footprint"] - base,
                                           med["window snapshot + leg footprint"] / base), ""]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=200)
    ap.add_argument("--no-write", action="store_true", help="print only, do not touch docs/BENCHMARKS.md")
    ap.add_argument("--out", default=package_path("docs", "BENCHMARKS.md"))
    args = ap.parse_args(argv)
    if args.repeats < 1:
        ap.error("--repeats must be >= 1")
    section = render(run(args.repeats), args.repeats)
    print(section)
    if not args.no_write:
        write_markdown_section(args.out, SECTION, section, BENCHMARKS_HEADER)
        print("wrote the %r section of %s" % (SECTION, args.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
