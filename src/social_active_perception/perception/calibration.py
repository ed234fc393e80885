"""Template calibration (thesis 4.2, Algorithms 6 and 8): leg radii -> (mu_r, sigma_r).

Alg 6 groups the valid points of each scan (Alg 7), fits a circle to every group with at least
``min_points`` points (Alg 5 / Eq 4.1-4.4, half the distance for two points) and Alg 8 returns
the mean and the population standard deviation of the radii
(:func:`.leg_classifier.template_parameters`).

The thesis ran it on a people-only simulated scene, where every group is a leg. Here the groups
can additionally be restricted to *labelled* legs, which keeps walls and furniture out:

- simulator (:func:`radii_from_sim`, default world ``crowded_people_only``): a group is a leg
  group when all of its points lie within ``leg radius + tolerance`` of the same leg of the
  ground truth (groups that merge two legs, or a leg and something else, are left out);
- bag (:func:`radii_from_bag`): a LaserScan topic and optionally a PoseArray topic of leg
  positions in the scan frame (the positive leg_tracker bags): a group is kept when its mean
  point lies within ``near`` metres of a label (without labels every group is kept, as Alg 6).

The grouping defaults to the ``adaptive`` preset: the thesis sets the grouping threshold "enough
bigger than the maximum distance between two consecutive laser points" (4.2), which the
range-adaptive threshold implements; the thesis' fixed 0.01 m splits every leg beyond ~1.7 m.

:func:`clipped_normal_moments` gives the mean / standard deviation of the simulator's leg radius
draw (N(mu, sigma) clipped to [lo, hi]) for comparison.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from social_active_perception.perception import leg_classifier as lc


def clipped_normal_moments(mu: float, sigma: float, lo: float, hi: float) -> Tuple[float, float]:
    """Mean and standard deviation of ``clip(N(mu, sigma), lo, hi)`` (exact, closed form)."""
    from scipy.stats import norm

    a, b = (lo - mu) / sigma, (hi - mu) / sigma
    pa, pb = norm.cdf(a), norm.cdf(b)
    fa, fb = norm.pdf(a), norm.pdf(b)
    mass = pb - pa
    # inner part: E[X 1{lo<X<hi}] and E[X^2 1{lo<X<hi}] of the normal
    m1 = mu * mass + sigma * (fa - fb)
    m2 = (mu * mu + sigma * sigma) * mass + sigma * (mu + lo) * fa - sigma * (mu + hi) * fb
    mean = lo * pa + hi * (1.0 - pb) + m1
    second = lo * lo * pa + hi * hi * (1.0 - pb) + m2
    return float(mean), float(math.sqrt(max(0.0, second - mean * mean)))


def _params(grouping: str, circle_fit: Optional[str]) -> lc.ClassifierParams:
    base = lc.PRESETS[grouping]
    return dataclasses.replace(base, circle_fit=circle_fit or base.circle_fit)


def scan_groups(ranges: Any, angles: np.ndarray, range_min: float, range_max: float,
                params: lc.ClassifierParams) -> Tuple[lc.ClassifiedScan, np.ndarray]:
    """Classify one scan; return it and the beam -> group index map."""
    inc = float((angles[-1] - angles[0]) / (len(angles) - 1))
    out = lc.classify_scan(np.asarray(ranges, dtype=np.float64), float(angles[0]), inc, range_min, range_max, params)
    return out, out.group_of_beam


def leg_groups_from_truth(cs: lc.ClassifiedScan, legs: np.ndarray, leg_radii: np.ndarray,
                          tolerance: float) -> Tuple[np.ndarray, np.ndarray]:
    """Groups whose points all lie within ``radius + tolerance`` of one and the same leg.

    ``legs`` (L, 2) and ``leg_radii`` (L,) in the scan frame. Returns (group indices, leg index of each).
    """
    n_groups = len(cs.radii)
    if n_groups == 0 or len(legs) == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    beams = np.flatnonzero(cs.group_of_beam >= 0)
    g = cs.group_of_beam[beams]
    p = cs.points[beams]
    d = np.hypot(p[:, None, 0] - legs[None, :, 0], p[:, None, 1] - legs[None, :, 1]) - leg_radii[None, :]
    nearest = np.argmin(d, axis=1)
    close = d[np.arange(len(beams)), nearest] <= tolerance
    # a group is clean when every point is close to the same leg
    first = np.full(n_groups, -1, dtype=np.int64)
    first[g[::-1]] = nearest[::-1]  # leg of the group's first point
    same = (nearest == first[g]) & close
    n_pts = np.bincount(g, minlength=n_groups)
    n_ok = np.bincount(g, weights=same.astype(np.float64), minlength=n_groups)
    ok = (n_pts > 0) & (n_ok == n_pts)
    idx = np.flatnonzero(ok)
    return idx, first[idx]


def radii_from_sim(
    world: str = "crowded_people_only",
    seeds: Sequence[int] = tuple(range(20)),
    scans_per_seed: int = 10,
    rng: Optional[np.random.Generator] = None,
    grouping: str = "adaptive",
    circle_fit: Optional[str] = None,
    laser_noise: Optional[float] = None,
    tolerance: Optional[float] = None,
    min_points: int = 3,
) -> Dict[str, Any]:
    """Leg-group radii measured in simulated scans of a people-only world.

    Every seed redraws the people (and their leg radii); the robot is placed at random free poses
    near people (:func:`.dr_spaam.sim_scans.sample_robot_pose`). ``laser_noise`` overrides the
    laser's Gaussian range noise (m; None = ``config/sim.yaml``, 0.06). ``tolerance`` of the
    leg-membership test defaults to ``0.01 + 3 * noise``. Only groups with at least ``min_points``
    points are used (Alg 8 also fits two-point groups; ``min_points=2`` keeps them).
    Returns ``{"radii", "true_radii" (of the matched legs), "person_radii" (one per person drawn),
    "leg_ids" (a unique id per simulated leg, for :func:`per_leg_radii`)}``.
    """
    from social_active_perception.perception.dr_spaam import sim_scans
    from social_active_perception.sim.simulator import Simulator

    rng = rng or np.random.default_rng(0)
    cfg = sim_scans.sim_config("tiago")
    if laser_noise is not None:
        cfg = dataclasses.replace(cfg, laser=dataclasses.replace(cfg.laser, noise_sigma=float(laser_noise)))
    tol = 0.01 + 3.0 * cfg.laser.noise_sigma if tolerance is None else float(tolerance)
    params = _params(grouping, circle_fit)
    params = dataclasses.replace(params, grouping=dataclasses.replace(params.grouping, min_points=max(2, min_points)))
    radii: List[np.ndarray] = []
    true_r: List[np.ndarray] = []
    person_r: List[np.ndarray] = []
    leg_ids: List[np.ndarray] = []
    for k, seed in enumerate(seeds):
        sim = Simulator.from_world(world, config=cfg, seed=int(seed))
        person_r.append(sim.people().leg_radii[:, 0].copy())
        angles = sim.laser.config.angles()
        for _ in range(int(scans_per_seed)):
            for _s in range(int(rng.integers(2, 20))):
                sim.step()
            pose = sim_scans.sample_robot_pose(sim, rng, near_person_prob=0.9)
            if pose is None:
                continue
            sim.teleport(*pose)
            r = sim.scan()
            _, legs, lr = sim_scans.people_in_laser_frame(sim)
            cs, _ = scan_groups(r, angles, cfg.laser.range_min, cfg.laser.range_max, params)
            gi, li = leg_groups_from_truth(cs, legs.reshape(-1, 2), lr.reshape(-1), tol)
            keep = np.isfinite(cs.radii[gi])
            radii.append(cs.radii[gi][keep])
            true_r.append(lr.reshape(-1)[li][keep])
            leg_ids.append(k * 100000 + li[keep])
    def cat(xs: List[np.ndarray]) -> np.ndarray:
        return np.concatenate(xs) if xs else np.zeros(0)

    return {"radii": cat(radii), "true_radii": cat(true_r), "person_radii": cat(person_r),
            "leg_ids": cat(leg_ids).astype(np.int64)}


def per_leg_radii(radii: Any, leg_ids: Any) -> np.ndarray:
    """One radius per labelled leg: the median of its groups' radii (sorted by leg id).

    Large legs show more beams, so they pass the ``min_points`` rule in more scans; weighting every
    leg once removes that visibility bias from Alg 8's mean.
    """
    r = np.asarray(radii, dtype=np.float64)
    ids = np.asarray(leg_ids, dtype=np.int64)
    if r.size == 0:
        return r
    order = np.argsort(ids, kind="stable")
    r, ids = r[order], ids[order]
    starts = np.flatnonzero(np.r_[True, ids[1:] != ids[:-1]])
    return np.array([np.median(seg) for seg in np.split(r, starts[1:])])  # loop over legs, not beams


def radii_from_bag(
    path: str,
    scan_topic: str,
    label_topic: Optional[str] = None,
    near: float = 0.1,
    grouping: str = "adaptive",
    circle_fit: Optional[str] = None,
    min_points: int = 3,
    assign: str = "order",
) -> Dict[str, Any]:
    """Group radii of the scans of a bag; with ``label_topic`` only the groups near a label.

    ``assign``: how labels map to scans (:func:`.dr_spaam.data.read_labelled`; ``order`` for the
    positive leg_tracker bags). Returns ``{"radii", "scans", "groups_total"}``.
    """
    from social_active_perception.perception.dr_spaam import data

    if label_topic:
        items = data.read_labelled(path, scan_topic, label_topic, assign=assign)
    else:
        items = [data.LabelledScan(s) for s in data.read_scans(path, scan_topic)]
    params = _params(grouping, circle_fit)
    params = dataclasses.replace(params, grouping=dataclasses.replace(params.grouping, min_points=max(2, min_points)))
    radii: List[np.ndarray] = []
    total = 0
    for it in items:  # loop over scans
        s = it.scan
        cs, _ = scan_groups(s.ranges, s.angles, s.range_min, s.range_max, params)
        total += len(cs.radii)
        if len(cs.radii) == 0:
            continue
        fin = np.isfinite(cs.radii)
        if label_topic:
            if len(it.xy) == 0:
                continue
            beams = np.flatnonzero(cs.group_of_beam >= 0)
            g = cs.group_of_beam[beams]
            n = np.bincount(g, minlength=len(cs.radii)).astype(np.float64)
            mx = np.bincount(g, weights=cs.points[beams, 0], minlength=len(cs.radii)) / np.maximum(n, 1)
            my = np.bincount(g, weights=cs.points[beams, 1], minlength=len(cs.radii)) / np.maximum(n, 1)
            d = np.hypot(mx[:, None] - it.xy[None, :, 0], my[:, None] - it.xy[None, :, 1]).min(axis=1)
            fin &= d <= near
        radii.append(cs.radii[fin])
    return {"radii": np.concatenate(radii) if radii else np.zeros(0), "scans": len(items), "groups_total": total}


def robust_radii(radii: Any, max_radius: float = 0.5) -> np.ndarray:
    """Finite radii below ``max_radius`` (a leg group fitted as a near-straight line gives a huge
    radius that would dominate Alg 8's mean)."""
    r = np.asarray(radii, dtype=np.float64)
    return r[np.isfinite(r) & (r <= max_radius)]


def calibrated_yaml(mu: float, sigma: float, info: Dict[str, Any]) -> Dict[str, Any]:
    """The mapping written by ``calibrate_template`` (loadable into a node's ``~classifier``)."""
    return {"classifier": {"template": {"mu_r": round(float(mu), 6), "sigma_r": round(float(sigma), 6)}},
            "calibration": info}


DEFAULT_OUT = "config/leg_template_calibrated.yaml"


def main(argv: Optional[List[str]] = None) -> None:
    """``calibrate_template``: (mu_r, sigma_r) from a simulated people-only world or a bag -> YAML.
    A bad input (a missing / unreadable bag or topic, a world, an unwritable ``--out``) ends in one
    line naming it, exit 2."""
    from social_active_perception.cli_io import run_cli

    run_cli("calibrate_template", _main, argv)


def _main(argv: Optional[List[str]] = None) -> None:
    import argparse
    import os
    import shlex
    import sys

    from social_active_perception.io_utils import atomic_write_yaml, package_path

    ap = argparse.ArgumentParser(prog="calibrate_template", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bag", default=None, help="ROS 1 bag (.bag or .bag.zip); default: the simulator")
    ap.add_argument("--scan-topic", default="/training_scan", help="LaserScan topic of --bag")
    ap.add_argument("--label-topic", default=None,
                    help="PoseArray of leg positions in the scan frame (e.g. /leg_cluster_positions)")
    ap.add_argument("--near", type=float, default=0.1, help="m, group mean point to a label (bag mode)")
    ap.add_argument("--world", default="crowded_people_only", help="people-only world (simulator mode)")
    ap.add_argument("--seeds", type=int, default=40, help="simulator seeds 0..N-1 (each redraws the people)")
    ap.add_argument("--scans-per-seed", type=int, default=10)
    ap.add_argument("--laser-noise", type=float, default=0.0,
                    help="m, simulated range noise (0: exact geometry; config/sim.yaml has 0.06)")
    ap.add_argument("--grouping", choices=sorted(lc.PRESETS), default="adaptive")
    ap.add_argument("--circle-fit", choices=lc.CIRCLE_FITS, default="circumcircle")
    ap.add_argument("--min-points", type=int, default=3)
    ap.add_argument("--all-groups", action="store_true",
                    help="simulator: Alg 8 over every leg group (default: one median radius per leg)")
    ap.add_argument("--seed", type=int, default=0, help="robot-pose draws (simulator mode)")
    ap.add_argument("--out", default=DEFAULT_OUT, help="YAML (relative to the package root); written atomically")
    args = ap.parse_args(argv)
    from social_active_perception.cli_io import check_output_path

    out = args.out if os.path.isabs(args.out) else package_path(args.out)
    if os.path.abspath(out) == package_path("config", "leg_classifier.yaml"):
        raise SystemExit("refusing to overwrite config/leg_classifier.yaml; pick another --out")
    check_output_path(out)  # before the run
    argv_used = list(sys.argv[1:] if argv is None else argv)
    info: Dict[str, Any] = {"command": "scripts/calibrate_template " + " ".join(shlex.quote(a) for a in argv_used),
                            "grouping": args.grouping, "circle_fit": args.circle_fit, "min_points": args.min_points}
    if args.bag:
        res = radii_from_bag(args.bag, args.scan_topic, args.label_topic, near=args.near, grouping=args.grouping,
                             circle_fit=args.circle_fit, min_points=args.min_points)
        radii = robust_radii(res["radii"])
        info.update({"source": os.path.basename(args.bag), "scan_topic": args.scan_topic,
                     "label_topic": args.label_topic, "scans": res["scans"], "groups_total": res["groups_total"]})
    else:
        res = radii_from_sim(args.world, seeds=range(args.seeds), scans_per_seed=args.scans_per_seed,
                             rng=np.random.default_rng(args.seed), grouping=args.grouping,
                             circle_fit=args.circle_fit, laser_noise=args.laser_noise, min_points=args.min_points)
        radii = robust_radii(res["radii"] if args.all_groups else per_leg_radii(res["radii"], res["leg_ids"]))
        from social_active_perception.sim.simulator import load_sim_config

        pc = load_sim_config().people
        ref = clipped_normal_moments(pc.leg_radius_mean, pc.leg_radius_sigma, pc.leg_radius_min, pc.leg_radius_max)
        info.update({"source": "simulator:%s" % args.world, "seeds": args.seeds, "laser_noise": args.laser_noise,
                     "per_leg": not args.all_groups,
                     "sim_leg_radius_draw": "N(%g, %g) clipped to [%g, %g]: mean %.4f, std %.4f" % (
                         pc.leg_radius_mean, pc.leg_radius_sigma, pc.leg_radius_min, pc.leg_radius_max, *ref),
                     "people_drawn_mean_std": [round(float(np.mean(res["person_radii"])), 5),
                                               round(float(np.std(res["person_radii"])), 5)]})
    if radii.size == 0:
        raise SystemExit("no leg group found: nothing to calibrate")
    mu, sigma = lc.template_parameters(radii)
    info["radii_used"] = int(radii.size)
    atomic_write_yaml(out, calibrated_yaml(mu, sigma, info),
                      header="Leg template calibrated by calibrate_template (thesis Alg 6, 8).\n"
                             "Load into a node's ~classifier namespace (like config/leg_classifier.yaml).")
    print("mu_r %.5f m, sigma_r %.5f m from %d radii -> %s" % (mu, sigma, radii.size, out))
