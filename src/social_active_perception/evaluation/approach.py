"""`approach_study`: does getting closer make the leg classifier more certain? (thesis 4.5, 6.3)

The thesis' premise for active perception is that a person seen from far shows few laser points
(UNDEFINED) and becomes LIKELY as the robot approaches. This command measures it in the
simulator: the robot is placed at distances d in front of each person of a world (facing them,
nobody in between), and the LIKELY / UNDEFINED points within 0.2 m of that person's legs are
counted over several noisy scans, for each classifier preset and laser noise level. It writes the
``## Approach (thesis 6.3)`` section of docs/RESULTS.md.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
from typing import Dict, List, Optional

import numpy as np

from social_active_perception.io_utils import PACKAGE_ROOT, write_markdown_section
from social_active_perception.perception import leg_classifier as lc
from social_active_perception.perception.window import laser_to_map
from social_active_perception.sim.simulator import Simulator

SECTION = "## Approach (thesis 6.3)"


def leg_points(world: str, preset: str, noise: float, distances: List[float], scans: int, seed: int = 0,
               max_people: int = 8) -> Dict[float, Dict[str, float]]:
    """Mean LIKELY / UNDEFINED points on a person's legs per scan, per robot-person distance."""
    sim = Simulator.from_world(world, seed=seed)
    sim.laser.config.noise_sigma = float(noise)
    params = lc.PRESETS[preset]
    cfg = sim.laser.config
    people = sim.people()
    out: Dict[float, Dict[str, float]] = {}
    for d in distances:
        n_l = n_u = n = 0
        for i in range(min(len(people), max_people)):
            legs = people.legs[i]
            target = people.positions[i]
            sim.teleport(target[0] - d - cfg.mount_x, target[1], 0.0)
            for _ in range(scans):
                sim.step(sim.config.dt, 0.0, 0.0)
                res = lc.classify_scan(sim.scan(), cfg.angle_min, cfg.angle_increment, cfg.range_min,
                                       cfg.range_max, params)
                pose = sim.laser_pose()
                for label in (lc.LABEL_LIKELY, lc.LABEL_UNDEFINED):
                    pts = laser_to_map(res.points_of(label), pose)
                    k = 0
                    if len(pts):
                        dist = np.hypot(pts[:, None, 0] - legs[None, :, 0], pts[:, None, 1] - legs[None, :, 1])
                        k = int((dist.min(axis=1) < 0.2).sum())
                    if label == lc.LABEL_LIKELY:
                        n_l += k
                    else:
                        n_u += k
                n += 1
        out[d] = {"likely": n_l / max(1, n), "undefined": n_u / max(1, n),
                  "likely_fraction": n_l / max(1, n_l + n_u) if (n_l + n_u) else float("nan")}
    return out


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--world", default="lab_group_vs_single",
                    help="world whose people are approached (default: thesis 6.2 (2), three standing people)")
    ap.add_argument("--distances", default="5,4,3,2,1.5,1", help="robot-person distances, m")
    ap.add_argument("--noise", default="0.06,0.02",
                    help="laser noise sigmas, m (0.06 = PAL's Gazebo model, 0.02 = SICK TiM571 statistical error)")
    ap.add_argument("--scans", type=int, default=20, help="scans per person and distance")
    ap.add_argument("--max-people", type=int, default=8, help="people of the world to approach")
    ap.add_argument("--results-md", default=os.path.join(PACKAGE_ROOT, "docs", "RESULTS.md"))
    args = ap.parse_args(argv)
    distances = [float(v) for v in args.distances.split(",")]
    noises = [float(v) for v in args.noise.split(",")]
    sim = Simulator.from_world(args.world, seed=0)
    n_people = min(len(sim.people()), args.max_people)
    if n_people == 0:
        ap.error("world %s has no people" % args.world)
    world = args.world
    rows = []
    t0 = time.time()
    for noise in noises:
        for preset in ("thesis", "adaptive"):
            res = leg_points(world, preset, noise, distances, args.scans, max_people=n_people)
            rows.append((noise, preset, res))
            print("noise %.2f %-8s " % (noise, preset) + "  ".join(
                "%.1fm L%.1f U%.1f" % (d, r["likely"], r["undefined"]) for d, r in res.items()), flush=True)
    cmd = "approach_study " + " ".join(argv if argv is not None else sys.argv[1:])
    lines = [SECTION, "",
             "Produced by `%s` (%.0f s, %s). The robot faces each person of `%s` from distance d (m, laser to "
             "body centre); cells: mean LIKELY / UNDEFINED points per scan within 0.2 m of that person's legs, "
             "and the LIKELY share. The thesis' premise (4.5, 6.3) is that points turn from UNDEFINED to LIKELY "
             "as the robot gets closer." % (cmd.strip(), time.time() - t0, time.strftime("%Y-%m-%d"), world), "",
             "| noise m | preset | " + " | ".join("d = %g" % d for d in distances) + " |",
             "|---|---|" + "---|" * len(distances)]
    for noise, preset, res in rows:
        cells = []
        for d in distances:
            r = res[d]
            share = "-" if math.isnan(r["likely_fraction"]) else "%.0f%%" % (100 * r["likely_fraction"])
            cells.append("%.1f / %.1f (%s)" % (r["likely"], r["undefined"], share))
        lines.append("| %.2f | %s | %s |" % (noise, preset, " | ".join(cells)))
    lines.append("")
    text = "\n".join(lines)
    print(text)
    if args.results_md:
        write_markdown_section(args.results_md, SECTION, text, "# Results\n")
    return 0
