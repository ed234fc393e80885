"""`approach_study`: does getting closer make the leg classifier more certain? (thesis 4.5, 6.3)

The thesis' premise for active perception is that a person seen from far shows few laser points
(UNDEFINED) and becomes LIKELY as the robot approaches. This command measures it in the
simulator: the robot is placed at distances d in front of each person of a world (facing them,
nobody in between), and the LIKELY / UNDEFINED points within 0.2 m of that person's legs are
counted over several noisy scans, for each classifier preset and laser noise level. Beside it:

- why (:func:`leg_points` ``groups``): per distance, how many groups the classifier makes of the
  legs, their size and the distribution of their fitted radii (the true radius is the world's);
- the price (:func:`obstacle_likely`): LIKELY points per scan in a world without people
  (``lab_only_obstacles``: bin, cones, pole, small desk, walls), from a grid of free robot poses
  looking in four directions, split by the object they lie on.

It writes the ``## Approach (thesis 6.3)`` section of docs/RESULTS.md.
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import os
import sys
import time
from typing import Any, Dict, List, Optional, Sequence

import numpy as np

from social_active_perception.io_utils import PACKAGE_ROOT, load_yaml, package_path, write_markdown_section
from social_active_perception.perception import leg_classifier as lc
from social_active_perception.perception.window import laser_to_map
from social_active_perception.sim.geometry.raycast import point_segment_distance
from social_active_perception.sim.simulator import Simulator

SECTION = "## Approach (thesis 6.3)"
DEFAULT_PRESETS = ("thesis", "adaptive", "adaptive+least_squares", "adaptive+calibrated", "denoised", "approach",
                   "approach+calibrated")
NEAR_LEG = 0.2  # m: a point within this distance of a leg centre is "on the person's legs"
CALIBRATED = "config/leg_template_calibrated.yaml"


def variants() -> Dict[str, lc.ClassifierParams]:
    """The presets of :data:`.leg_classifier.PRESETS` plus ablations measured beside them:
    ``<preset>+least_squares`` (only the circle fit changed) and ``<preset>+calibrated`` (only the
    template changed, to ``config/leg_template_calibrated.yaml`` of ``calibrate_template``)."""
    out = dict(lc.PRESETS)
    cal = load_yaml(package_path(CALIBRATED))["classifier"]["template"]
    for name, base in lc.PRESETS.items():
        out[name + "+least_squares"] = dataclasses.replace(base, circle_fit="least_squares")
        out[name + "+calibrated"] = dataclasses.replace(
            base, template=dataclasses.replace(base.template, mu_r=float(cal["mu_r"]), sigma_r=float(cal["sigma_r"])))
    return out


def _params(preset: str) -> lc.ClassifierParams:
    v = variants()
    if preset not in v:
        raise ValueError("unknown preset %r (known: %s)" % (preset, sorted(v)))
    return v[preset]


def _classify(sim: Simulator, params: lc.ClassifierParams) -> lc.ClassifiedScan:
    cfg = sim.laser.config
    return lc.classify_scan(sim.scan(), cfg.angle_min, cfg.angle_increment, cfg.range_min, cfg.range_max, params)


def leg_points(world: str, preset: str, noise: float, distances: List[float], scans: int, seed: int = 0,
               max_people: int = 8) -> Dict[float, Dict[str, Any]]:
    """Per robot-person distance: mean LIKELY / UNDEFINED points on a person's legs per scan and the
    leg groups (``groups_per_scan``, ``group_size`` mean, ``radius_p10/p50/p90`` of the finite radii,
    ``true_radius``). A group is a leg group when its mean point lies within 0.2 m of a leg centre.
    A person is skipped at a distance where the robot would stand outside the walls, closer than
    0.3 m to static geometry or without a line of sight to the person (``people``: persons used)."""
    sim = Simulator.from_world(world, seed=seed)
    sim.laser.config.noise_sigma = float(noise)
    params = _params(preset)
    cfg = sim.laser.config
    people = sim.people()
    out: Dict[float, Dict[str, Any]] = {}
    for d in distances:
        n_l = n_u = n = 0
        radii: List[np.ndarray] = []
        sizes: List[np.ndarray] = []
        true_r: List[float] = []
        used = 0
        for i in range(min(len(people), max_people)):  # loop over people and scans, not points
            legs = people.legs[i]
            target = people.positions[i]
            robot = np.array([[target[0] - d - cfg.mount_x, target[1]]])
            b = sim.world.bounds
            if not (b[0] <= robot[0, 0] <= b[2] and b[1] <= robot[0, 1] <= b[3]) \
                    or sim.world.clearance(robot)[0] < 0.3 \
                    or not sim.world.line_of_sight(robot + [[cfg.mount_x, 0.0]], np.asarray(target)[None, :])[0]:
                continue
            used += 1
            sim.teleport(robot[0, 0], robot[0, 1], 0.0)
            for _ in range(scans):
                sim.step(sim.config.dt, 0.0, 0.0)
                res = _classify(sim, params)
                pose = sim.laser_pose()
                beams = np.flatnonzero(np.isfinite(res.points[:, 0]))
                pm = laser_to_map(res.points[beams], pose)
                on_leg = np.hypot(pm[:, None, 0] - legs[None, :, 0], pm[:, None, 1] - legs[None, :, 1]).min(axis=1)
                on_leg = on_leg < NEAR_LEG
                lab = res.labels[beams]
                n_l += int((on_leg & (lab == lc.LABEL_LIKELY)).sum())
                n_u += int((on_leg & (lab == lc.LABEL_UNDEFINED)).sum())
                n += 1
                g_all = res.group_of_beam[beams]
                G = len(res.radii)
                if G:
                    m = g_all >= 0
                    cnt = np.bincount(g_all[m], minlength=G).astype(np.float64)
                    mx = np.bincount(g_all[m], weights=pm[m, 0], minlength=G) / np.maximum(cnt, 1)
                    my = np.bincount(g_all[m], weights=pm[m, 1], minlength=G) / np.maximum(cnt, 1)
                    dg = np.hypot(mx[:, None] - legs[None, :, 0], my[:, None] - legs[None, :, 1]).min(axis=1)
                    sel = (cnt > 0) & (dg < NEAR_LEG)
                    radii.append(res.radii[sel])
                    sizes.append(res.group_size[sel])
            true_r.append(float(np.mean(people.leg_radii[i])))
        r = np.concatenate(radii) if radii else np.zeros(0)
        s = np.concatenate(sizes) if sizes else np.zeros(0)
        fin = r[np.isfinite(r)]
        q = np.percentile(fin, [10, 50, 90]) if fin.size else [math.nan] * 3
        out[d] = {"likely": n_l / max(1, n), "undefined": n_u / max(1, n),
                  "likely_fraction": n_l / max(1, n_l + n_u) if (n_l + n_u) else float("nan"),
                  "groups_per_scan": len(s) / max(1, n), "group_size": float(np.mean(s)) if s.size else math.nan,
                  "radius_p10": float(q[0]), "radius_p50": float(q[1]), "radius_p90": float(q[2]),
                  "true_radius": float(np.mean(true_r)) if true_r else math.nan, "people": used}
    return out


def _robot_poses(sim: Simulator, step: float, clearance: float) -> List[Sequence[float]]:
    """Robot poses on a ``step`` grid over the world's bounds, at least ``clearance`` m from any
    static geometry and in line of sight of the world's start pose (inside its walls), four
    headings each."""
    b = sim.world.bounds
    gx, gy = np.meshgrid(np.arange(b[0] + step, b[2], step), np.arange(b[1] + step, b[3], step), indexing="ij")
    grid = np.stack([gx.ravel(), gy.ravel()], axis=1)
    start = np.asarray(sim.world.robot_start[:2], dtype=float)
    ok = (sim.world.clearance(grid) >= clearance) & sim.world.line_of_sight(np.repeat(start[None], len(grid), 0), grid)
    yaws = (0.0, 0.5 * math.pi, math.pi, -0.5 * math.pi)
    return [(float(x), float(y), yaw) for x, y in grid[ok] for yaw in yaws]


def obstacle_likely(preset: str, noise: float, world: str = "lab_only_obstacles", scans: int = 2, seed: int = 0,
                    step: float = 0.5, clearance: float = 0.5, near: float = 0.25) -> Dict[str, Any]:
    """LIKELY / UNDEFINED points per scan in a world without people, split by object.

    A point is on an obstacle when it lies within ``near`` m of its outline (circle or box edges),
    else it is on a wall. Returns ``likely``, ``undefined``, ``points`` (valid points) per scan,
    ``likely_share`` (LIKELY / valid points) and ``likely_by_kind`` (points per scan)."""
    sim = Simulator.from_world(world, seed=seed)
    sim.laser.config.noise_sigma = float(noise)
    params = _params(preset)
    poses = _robot_poses(sim, step, clearance)
    kinds = [o.kind for o in sim.world.obstacles]
    n_l = n_u = n_v = n = 0
    by_kind: Dict[str, int] = {k: 0 for k in kinds}
    by_kind["wall"] = 0
    for pose in poses:  # loop over robot poses and scans, not points
        sim.teleport(*pose)
        for _ in range(scans):
            sim.step(sim.config.dt, 0.0, 0.0)
            res = _classify(sim, params)
            n += 1
            n_v += int(np.isfinite(res.points[:, 0]).sum())
            n_u += int((res.labels == lc.LABEL_UNDEFINED).sum())
            pts = laser_to_map(res.points_of(lc.LABEL_LIKELY), sim.laser_pose())
            n_l += len(pts)
            if not len(pts):
                continue
            dist = np.full((len(pts), len(kinds)), np.inf)
            for j, o in enumerate(sim.world.obstacles):  # a handful of obstacles
                if o.shape == "circle":
                    dist[:, j] = np.abs(np.hypot(pts[:, 0] - o.center[0], pts[:, 1] - o.center[1]) - o.radius)
                else:
                    dist[:, j] = point_segment_distance(pts, o.segments()).min(axis=1)
            best = np.argmin(dist, axis=1) if kinds else np.zeros(len(pts), dtype=int)
            ok = dist[np.arange(len(pts)), best] <= near if kinds else np.zeros(len(pts), dtype=bool)
            for j, k in enumerate(kinds):
                by_kind[k] += int((ok & (best == j)).sum())
            by_kind["wall"] += int((~ok).sum())
    n = max(1, n)
    merged: Dict[str, float] = {}
    for k, v in by_kind.items():
        merged[k] = merged.get(k, 0.0) + v / n
    return {"likely": n_l / n, "undefined": n_u / n, "points": n_v / n,
            "likely_share": n_l / max(1, n_v), "likely_by_kind": merged, "scans": n}


def _share(r: Dict[str, Any]) -> str:
    return "-" if math.isnan(r["likely_fraction"]) else "%.0f%%" % (100 * r["likely_fraction"])


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--world", default="lab_group_vs_single",
                    help="world whose people are approached (default: thesis 6.2 (2), three standing people)")
    ap.add_argument("--obstacle-world", default="lab_only_obstacles",
                    help="world without people for the LIKELY rate on obstacles ('' to skip)")
    ap.add_argument("--distances", default="5,4,3,2,1.5,1", help="robot-person distances, m")
    ap.add_argument("--noise", default="0.06,0.02",
                    help="laser noise sigmas, m (0.06 = PAL's Gazebo model, 0.02 = SICK TiM571 statistical error)")
    ap.add_argument("--presets", default=",".join(DEFAULT_PRESETS),
                    help="leg classifier presets (leg_classifier.PRESETS, or <preset>+least_squares / +calibrated)")
    ap.add_argument("--scans", type=int, default=20, help="scans per person and distance")
    ap.add_argument("--max-people", type=int, default=8, help="people of the world to approach")
    ap.add_argument("--results-md", default=os.path.join(PACKAGE_ROOT, "docs", "RESULTS.md"),
                    help="file whose section is rewritten ('' to only print)")
    args = ap.parse_args(argv)
    distances = [float(v) for v in args.distances.split(",")]
    noises = [float(v) for v in args.noise.split(",")]
    presets = [p for p in args.presets.split(",") if p]
    known = variants()
    bad = [p for p in presets if p not in known]
    if bad:
        ap.error("unknown preset(s) %s (known: %s)" % (bad, sorted(known)))
    sim = Simulator.from_world(args.world, seed=0)
    n_people = min(len(sim.people()), args.max_people)
    if n_people == 0:
        ap.error("world %s has no people" % args.world)
    world = args.world
    rows = []
    obst: Dict[Any, Dict[str, Any]] = {}
    t0 = time.time()
    for noise in noises:
        for preset in presets:
            res = leg_points(world, preset, noise, distances, args.scans, max_people=n_people)
            rows.append((noise, preset, res))
            line = "noise %.2f %-9s " % (noise, preset) + "  ".join(
                "%gm L%.1f U%.1f" % (d, r["likely"], r["undefined"]) for d, r in res.items())
            if args.obstacle_world:
                obst[(noise, preset)] = obstacle_likely(preset, noise, args.obstacle_world)
                line += "  | obstacles L%.1f/scan" % obst[(noise, preset)]["likely"]
            print(line, flush=True)
    cmd = "approach_study " + " ".join(argv if argv is not None else sys.argv[1:])
    lines = [SECTION, "",
             "Produced by `%s` (%.0f s, %s). The robot faces each person of `%s` from distance d (m, laser to "
             "body centre); cells: mean LIKELY / UNDEFINED points per scan within %.1f m of that person's legs, "
             "and the LIKELY share. The thesis' premise (4.5, 6.3) is that points turn from UNDEFINED to LIKELY "
             "as the robot gets closer. Presets: `leg_classifier.PRESETS` (`thesis` as written; `adaptive` "
             "range-adaptive grouping + circumcircle; `denoised` range-adaptive median smoothing + grouping base "
             "0.1 m + geometric least-squares circle; `approach` = `denoised` + LIKELY only from 8 points on); "
             "ablations: `+least_squares` = only the circle fit changed, `+calibrated` = only the template "
             "changed to `%s` (mu_r %.4f, sigma_r %.4f)."
             % (cmd.strip(), time.time() - t0, time.strftime("%Y-%m-%d"), world, NEAR_LEG, CALIBRATED,
                known["adaptive+calibrated"].template.mu_r, known["adaptive+calibrated"].template.sigma_r), ""]
    head = "| noise m | preset | " + " | ".join("d = %g" % d for d in distances) + " |"
    if args.obstacle_world:
        head += " %s: LIKELY pts/scan (share) |" % args.obstacle_world
    lines += [head, "|---|---|" + "---|" * (len(distances) + (1 if args.obstacle_world else 0))]
    for noise, preset, res in rows:
        cells = ["%.1f / %.1f (%s)" % (res[d]["likely"], res[d]["undefined"], _share(res[d])) for d in distances]
        if args.obstacle_world:
            o = obst[(noise, preset)]
            cells.append("%.1f of %.0f (%.2f%%)" % (o["likely"], o["points"], 100 * o["likely_share"]))
        lines.append("| %.2f | %s | %s |" % (noise, preset, " | ".join(cells)))
    lines += ["", "People faced per distance (a person is skipped where the robot would stand outside the walls, "
              "within 0.3 m of them or without line of sight): " + ", ".join(
                  "d = %g: %d" % (d, rows[0][2][d]["people"]) for d in distances) + "."]
    lines += ["", "Why: the leg groups at each distance (groups per scan on the approached person's legs x mean "
              "points per group, fitted radius p10 / p50 / p90 in m; true leg radius %s m). Only variants that "
              "group or fit differently are listed (the template does not change the groups)." % ", ".join(
                  sorted({"%.4f" % r[distances[0]]["true_radius"] for _, _, r in rows})), "",
              "| noise m | preset | " + " | ".join("d = %g" % d for d in distances) + " |",
              "|---|---|" + "---|" * len(distances)]
    seen = set()
    known_p = variants()
    for noise, preset, res in rows:
        p = known_p[preset]
        key = (noise, p.grouping, p.smoothing, p.circle_fit)
        if key in seen:
            continue
        seen.add(key)
        cells = []
        for d in distances:
            r = res[d]
            cells.append("-" if not r["groups_per_scan"] else "%.1f x %.1f pts, r %.3f / %.3f / %.3f" % (
                r["groups_per_scan"], r["group_size"], r["radius_p10"], r["radius_p50"], r["radius_p90"]))
        lines.append("| %.2f | %s | %s |" % (noise, preset, " | ".join(cells)))
    by = {(n, p): r for n, p, r in rows}
    n0, d_far, d_near = noises[0], distances[0], distances[-1]
    if ("adaptive" in presets and "approach" in presets) and args.obstacle_world:
        a, b = by[(n0, "adaptive")], by[(n0, "approach")]
        lines += ["", "In short (noise %.2f m): with `adaptive` the two legs at %g m fall into %.1f groups of %.1f "
                  "points per scan, median radius %.3f m instead of %.4f, so the LIKELY share goes from %s at %g m to "
                  "%s at %g m; `approach` keeps one group per leg (%.1f x %.1f points, median radius %.3f m) and goes "
                  "from %s to %s, with %.1f instead of %.1f LIKELY points per scan on `%s`." % (
                      n0, d_near, a[d_near]["groups_per_scan"], a[d_near]["group_size"], a[d_near]["radius_p50"],
                      a[d_near]["true_radius"], _share(a[d_far]), d_far, _share(a[d_near]), d_near,
                      b[d_near]["groups_per_scan"], b[d_near]["group_size"], b[d_near]["radius_p50"],
                      _share(b[d_far]), _share(b[d_near]), obst[(n0, "approach")]["likely"],
                      obst[(n0, "adaptive")]["likely"], args.obstacle_world)]
    if args.obstacle_world:
        kinds = sorted({k for o in obst.values() for k in o["likely_by_kind"]})
        lines += ["", "LIKELY points per scan on each object of `%s` (%d scans from free poses on a 0.5 m grid, "
                  "four headings, in sight of the start pose; a point belongs to an object within 0.25 m of its outline, else to a wall):"
                  % (args.obstacle_world, next(iter(obst.values()))["scans"]), "",
                  "| noise m | preset | " + " | ".join(kinds) + " |", "|---|---|" + "---|" * len(kinds)]
        for (noise, preset), o in obst.items():
            lines.append("| %.2f | %s | %s |" % (noise, preset, " | ".join(
                "%.2f" % o["likely_by_kind"].get(k, 0.0) for k in kinds)))
    lines.append("")
    text = "\n".join(lines)
    print(text)
    if args.results_md:
        write_markdown_section(args.results_md, SECTION, text, "# Results\n")
    return 0
