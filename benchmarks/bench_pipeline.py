#!/usr/bin/env python3
"""Scans/s of the shipped perception pipeline on one thread, as ratios to the 30 scans/s goal (issue 15, item 7).

Measures :meth:`PerceptionPipeline.process` (what ``dr_spaam_node`` runs per scan, ``points=False``:
classifier only where a stage needs it, detector, fusion, static scene, map prior, tracker, threshold)
for the pipelines read from config/perception.yaml at run time: its ``default:``, ``geometric`` (the
floor) and the default with ``+track`` (the default itself when it already tracks), so the command is
rerun unchanged after ``default:`` changes. Scans, each a sequence played in order with its laser
pose and stamps (the temporal stages see what they see on the robot):

- ``tiago626``: the simulator's TIAGo base laser (config/sim.yaml, thesis Listing 5.1: 626 beams over
  +-1.8044 rad) in ``airport_terminal`` (walking people), the robot driving; the map prior gets the
  world's occupancy grid and the laser pose in ``map``;
- ``sim768``: the same run with the leg_tracker layout (768 beams over 270 deg, ``sim_scans.LASER_LAYOUTS``);
- ``real768``: a continuous stretch of the TRAINING bag ``positive_4_extracted.bag`` (768 beams, a person
  walking; never the evaluation bag), laser pose fixed at the origin, no map (the map prior then does
  nothing); left out when ../shared/data is absent.

Timing: process CPU time per scan with ``torch.set_num_threads(1)`` (the cost on one dedicated core: other
users of a shared machine do not inflate it), best of ``--samples`` interleaved runs; wall time beside it.
``x goal`` = scans/s / 30 (the issue's minimum; the issue's aim is 100 scans/s = 3.33x). Writes the
``## Perception pipeline`` section of docs/BENCHMARKS.md.

    .venv/bin/python benchmarks/bench_pipeline.py [--scans 100] [--samples 3] [--no-write]
"""
from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time
from dataclasses import dataclass
from typing import Any, Callable, Dict, List, Optional, Sequence

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "src"))

from social_active_perception.io_utils import (
    BENCHMARKS_HEADER,
    load_yaml,
    package_path,
    write_markdown_section,
)
from social_active_perception.perception.pipeline import DEFAULT_CONFIG_PATH, PerceptionPipeline

SECTION = "## Perception pipeline"
GOAL_SCANS_PER_S = 30.0  # issue 15: the shipped configuration >= 30 scans/s on one thread
AIM_SCANS_PER_S = 100.0  # issue 15: goal 100/s
REAL_BAG = "positive_4_extracted.bag"  # training data (../shared/data/README.md)


@dataclass
class ScanSet:
    """A sequence of scans with what the pipeline's temporal stages need (laser frame; poses in the fixed frame)."""

    name: str
    source: str
    ranges: List[np.ndarray]
    angles: np.ndarray
    range_min: float
    range_max: float
    stamps: np.ndarray
    poses: np.ndarray  # (N, 3) laser pose in the fixed frame (= map in the simulator)
    grid: Any = None  # the map of the map prior (None: the stage does nothing)

    @property
    def beams(self) -> int:
        return int(self.angles.size)


def pipeline_names(config_path: str) -> List[str]:
    """``[default, geometric, default+track]`` of the perception config (duplicates dropped)."""
    default = str(load_yaml(config_path).get("default") or "dr_spaam")
    tracked = default if "track" in default.split("+")[1:] else default + "+track"
    out: List[str] = []
    for name in (default, "geometric", tracked):
        if name not in out:
            out.append(name)
    return out


def simulated(layout: str, n: int) -> ScanSet:
    """``n`` scans of the simulator (``layout`` of ``sim_scans.LASER_LAYOUTS``), robot driving in airport_terminal."""
    from social_active_perception.perception.dr_spaam import sim_scans
    from social_active_perception.sim.simulator import Simulator

    sim = Simulator.from_world("airport_terminal", config=sim_scans.sim_config(layout), seed=0)
    cfg = sim.laser.config
    steps = max(1, int(round(cfg.scan_time / sim.config.dt)))
    ranges, poses, stamps = [], [], []
    for k in range(n):  # loop over scans
        if k:
            for _ in range(steps):
                sim.step(cmd_v=0.3, cmd_w=0.2 * math.sin(0.05 * k))
        ranges.append(np.asarray(sim.scan(), dtype=np.float64))
        poses.append(sim.laser_pose())
        stamps.append(sim.time)
    a = np.asarray(cfg.angles(), dtype=np.float64)
    name = "tiago626" if layout == "tiago" else "sim%d" % a.size
    source = "simulated %s layout (%d beams, %.0f deg), airport_terminal, robot driving, map prior on the world's grid" % (
        layout, a.size, math.degrees(a[-1] - a[0]))
    return ScanSet(name, source, ranges, a, float(cfg.range_min), float(cfg.range_max), np.asarray(stamps),
                   np.asarray(poses, dtype=np.float64), sim.occupancy_grid())


def real(n: int) -> Optional[ScanSet]:
    """The first ``n`` scans of the longest stretch without a gap > 0.5 s of the training bag, or None without it."""
    from social_active_perception.perception.dr_spaam import data

    bags = [b for b in data.training_bags()["positive"] if os.path.basename(b) == REAL_BAG]
    if not bags:
        return None
    scans = data.read_scans(bags[0], data.POSITIVE_SCAN_TOPIC)
    stamps = np.array([s.stamp for s in scans])
    cuts = np.r_[0, np.flatnonzero(np.diff(stamps) > 0.5) + 1, len(scans)]
    k = int(np.argmax(np.diff(cuts)))
    part = scans[cuts[k]:cuts[k + 1]][:n]
    a = np.asarray(part[0].angles, dtype=np.float64)
    source = "real training bag %s /training_scan, %d consecutive scans (%d beams, %.0f deg), laser pose fixed, no map" % (
        REAL_BAG, len(part), a.size, math.degrees(a[-1] - a[0]))
    return ScanSet("real%d" % a.size, source, [np.asarray(s.ranges, dtype=np.float64) for s in part], a,
                   float(part[0].range_min), float(part[0].range_max), np.array([s.stamp for s in part]),
                   np.zeros((len(part), 3)), None)


def runner(pipe: PerceptionPipeline, scans: ScanSet) -> Callable[[], None]:
    """One pass over ``scans`` from a fresh pipeline state, as dr_spaam_node feeds it."""
    def run() -> None:
        pipe.reset()
        pipe.set_map(scans.grid)
        for k, r in enumerate(scans.ranges):  # loop over scans
            pose = scans.poses[k]
            pipe.process(r, scans.angles, scans.range_min, scans.range_max, float(scans.stamps[k]), pose,
                         pose if scans.grid is not None else None, points=False)
    return run


def measure(names: Sequence[str], sets: Sequence[ScanSet], samples: int, config_path: str) -> List[Dict[str, Any]]:
    pipes = {n: PerceptionPipeline.from_config(n, config_path) for n in names}
    jobs = [(n, s, runner(pipes[n], s)) for s in sets for n in names]
    for _, _, fn in jobs:  # warm-up: torch's first calls, lazy imports
        fn()
    cpu = {i: math.inf for i in range(len(jobs))}
    wall = {i: math.inf for i in range(len(jobs))}
    for _ in range(samples):  # interleaved: a burst of load spoils one sample of each job, not all of one
        for i, (_, s, fn) in enumerate(jobs):
            t, w = time.process_time(), time.perf_counter()
            fn()
            cpu[i] = min(cpu[i], (time.process_time() - t) / len(s.ranges))
            wall[i] = min(wall[i], (time.perf_counter() - w) / len(s.ranges))
    rows = []
    for i, (n, s, _) in enumerate(jobs):
        rows.append({"pipeline": n, "scans": s.name, "beams": s.beams, "n": len(s.ranges), "cpu_ms": 1e3 * cpu[i],
                     "wall_ms": 1e3 * wall[i], "per_s": 1.0 / cpu[i], "wall_per_s": 1.0 / wall[i],
                     "detector": pipes[n].config.detector_kind})
        print("  %-28s %-9s %8.2f ms CPU (%6.1f scans/s, x%.2f goal), wall %8.2f ms" % (
            n, s.name, rows[-1]["cpu_ms"], rows[-1]["per_s"], rows[-1]["per_s"] / GOAL_SCANS_PER_S, rows[-1]["wall_ms"]),
            flush=True)
    return rows


def table(rows: Sequence[Dict[str, Any]]) -> str:
    lines = ["| pipeline | scans | beams | CPU ms / scan | scans/s (CPU) | x goal (30/s) | >= 30/s | wall ms / scan |"
             " scans/s (wall) |", "|---|---|---:|---:|---:|---:|---|---:|---:|"]
    for r in rows:
        lines.append("| `%s` | %s | %d | %.2f | %.1f | %.2f | %s | %.2f | %.1f |" % (
            r["pipeline"], r["scans"], r["beams"], r["cpu_ms"], r["per_s"], r["per_s"] / GOAL_SCANS_PER_S,
            "yes" if r["per_s"] >= GOAL_SCANS_PER_S else "**no**", r["wall_ms"], r["wall_per_s"]))
    return "\n".join(lines)


def verdict(rows: Sequence[Dict[str, Any]], default: str) -> str:
    mine = [r for r in rows if r["pipeline"] == default]
    worst = min(mine, key=lambda r: r["per_s"])
    ok = all(r["per_s"] >= GOAL_SCANS_PER_S for r in mine)
    return ("The shipped default `%s` %s the 30 scans/s goal on one thread on every scan set measured: slowest %s "
            "(%.1f scans/s = %.2fx the goal; the issue's aim of %.0f scans/s is %.2fx)."
            % (default, "meets" if ok else "does NOT meet", worst["scans"], worst["per_s"],
               worst["per_s"] / GOAL_SCANS_PER_S, AIM_SCANS_PER_S, AIM_SCANS_PER_S / GOAL_SCANS_PER_S))


def section(rows: Sequence[Dict[str, Any]], sets: Sequence[ScanSet], samples: int, default: str,
            config_path: str) -> str:
    import torch

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return "\n".join([
        SECTION, "",
        "`.venv/bin/python benchmarks/bench_pipeline.py`: `PerceptionPipeline.process` per scan as `dr_spaam_node` "
        "runs it (`points=False`), pipelines read from `%s` at run time (its `default:` = `%s`, the floor "
        "`geometric`, the default with the tracker); process CPU time per scan with `torch.set_num_threads(1)`, "
        "best of %d interleaved passes, each pass from a fresh pipeline state; torch %s, %s, Python %s, %s "
        "(1-min load average %.1f on %d cores; wall time is inflated by other processes, CPU time much less). "
        "`x goal` = scans/s / 30 (issue 15: >= 30 scans/s; its aim 100 scans/s = 3.33x). The node's message "
        "conversion and tf lookup are not included." % (
            os.path.relpath(config_path, package_path()), default, samples, torch.__version__, platform.machine(),
            platform.python_version(), time.strftime("%Y-%m-%d"), load, os.cpu_count() or 0), "",
        "Scan sets:", ""] + ["- `%s`: %s." % (s.name, s.source) for s in sets] + [
        "", table(rows), "", verdict(rows, default), ""])


def main(argv: Optional[Sequence[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scans", type=int, default=100, help="scans per scan set")
    ap.add_argument("--samples", type=int, default=3, help="interleaved passes (best taken)")
    ap.add_argument("--config", default=DEFAULT_CONFIG_PATH, help="perception config (default config/perception.yaml)")
    ap.add_argument("--pipelines", nargs="+", default=None,
                    help="pipelines to measure (default: the config's default, geometric, default+track)")
    ap.add_argument("--out", default=package_path("docs", "BENCHMARKS.md"))
    ap.add_argument("--goal-file", default=package_path("docs", "results", "pipeline_speed.json"),
                    help="goal row for RESULTS.md ## Goals (tools/results_summary.py)")
    ap.add_argument("--no-write", action="store_true", help="print only")
    args = ap.parse_args(argv)
    import torch

    torch.set_num_threads(1)
    names = args.pipelines or pipeline_names(args.config)
    default = names[0]
    sets = [simulated("tiago", args.scans), simulated("leg_tracker", args.scans)]
    r = real(args.scans)
    if r is not None:
        sets.append(r)
    print("perception pipeline benchmark, one thread (torch %s): %s on %s" % (
        torch.__version__, ", ".join(names), ", ".join(s.name for s in sets)), flush=True)
    rows = measure(names, sets, args.samples, args.config)
    text = section(rows, sets, args.samples, default, args.config)
    print()
    print(text)
    if not args.no_write:
        write_markdown_section(args.out, SECTION, text, BENCHMARKS_HEADER)
        print("wrote %s (section %r)" % (args.out, SECTION))
        print("wrote %s" % write_goal(rows, default, args.goal_file))
    return 0


def goal_row(rows: Sequence[Dict[str, Any]], default: str) -> Dict[str, Any]:
    """The issue-15 speed goal of ``default`` as a row of the RESULTS goals table (goals_table schema)."""
    mine = [r for r in rows if r["pipeline"] == default]
    worst = min(mine, key=lambda r: r["per_s"])
    return {"issue": 15, "goal": "shipped detector (pipeline %s) >= 30 scans/s on one thread (aim 100/s)" % default,
            "value": "slowest %s: %.1f scans/s = %.2fx the goal (%s)" % (
                worst["scans"], worst["per_s"], worst["per_s"] / GOAL_SCANS_PER_S,
                ", ".join("%s %.0f/s" % (r["scans"], r["per_s"]) for r in mine)),
            "ci": "- (best of interleaved passes, CPU time)", "split": "sim TIAGo / 768-beam, real training bag",
            "met": all(r["per_s"] >= GOAL_SCANS_PER_S for r in mine)}


def write_goal(rows: Sequence[Dict[str, Any]], default: str, path: str) -> str:
    from social_active_perception.goals_table import write_goal_file

    return write_goal_file(path, [goal_row(rows, default)], "benchmarks/bench_pipeline.py",
                           section="docs/BENCHMARKS.md ## Perception pipeline")


if __name__ == "__main__":
    sys.exit(main())
