#!/usr/bin/env python3
"""Choose a pipeline's confidence threshold on the tune sets (perception/dr_spaam/threshold_choice.py)
and write docs/RESULTS.md `## Threshold choice (tune sets)`.

    .venv/bin/python tools/choose_threshold.py [--pipeline NAME] [--worlds 6] [--results docs/RESULTS.md]

~10 min on one core. The chosen value is what config/perception.yaml should carry (it is not written there).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "src"))

import numpy as np

from social_active_perception.io_utils import atomic_write_text, package_path, write_markdown_section

TITLE = "## Threshold choice (tune sets)"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pipeline", default=None, help="config/perception.yaml pipeline (default: the config's default)")
    ap.add_argument("--worlds", type=int, default=6, help="generated tune-range worlds for the sim and clutter sets")
    ap.add_argument("--results", default=package_path("docs", "RESULTS.md"))
    ap.add_argument("--json", default=package_path("docs", "results", "threshold_choice.json"))
    args = ap.parse_args(argv)
    import torch

    torch.set_num_threads(1)
    from social_active_perception.perception.dr_spaam import evaluation as ev
    from social_active_perception.perception.dr_spaam import real_sets, sim_scans
    from social_active_perception.perception.dr_spaam import threshold_choice as tc
    from social_active_perception.perception.pipeline import PerceptionPipeline
    from social_active_perception.perception.scan_odometry import odometry_poses
    from social_active_perception.sim.worldgen import split_worlds

    t0 = time.time()
    p = PerceptionPipeline.from_config(args.pipeline)
    print("pipeline %s (threshold in the config %.2f)" % (p.name, p.config.conf_thresh), flush=True)
    sets = real_sets.tune_sequences(far=True)
    pooled = real_sets.pooled_composites(sets)  # near and far
    comp = real_sets.score_sequences(p, pooled, [odometry_poses(s.scans)[0] for s in pooled])
    neg = real_sets.score_sequences(p, sets["negative"], [odometry_poses(s.scans)[0] for s in sets["negative"]])
    real = tc.f1_rows(comp)
    neg_fp = {t: float(np.mean([np.sum(np.asarray(c) >= t) for c in neg.confs])) for t in tc.THRESHOLDS}
    print("real tune sets done (%.0f s)" % (time.time() - t0), flush=True)
    worlds = split_worlds("tune", count=args.worlds)
    rng = np.random.default_rng(3)
    eps = []
    for i, w in enumerate(worlds):
        eps += ev.sim_episodes(w, [100 + i], duration=4.0, eval_every=4, warmup=8, pose="random", rng=rng, layout="tiago")
    sim = tc.f1_rows(list(ev.evaluate_episodes([p], eps).values())[0])
    print("sim tune worlds done (%.0f s)" % (time.time() - t0), flush=True)
    cl_eps = ev.clutter_episodes(worlds, np.random.default_rng(0), poses_per_world=2)
    laser = sim_scans.sim_config("tiago").laser
    clutter = tc.clutter_shares(tc.clutter_best_confidences(p, cl_eps, laser.angles(), laser.range_min, laser.range_max))
    chosen = tc.choose(real, sim, clutter)
    print("chosen %s (%.0f s)" % (chosen, time.time() - t0), flush=True)
    cmd = "tools/choose_threshold.py" + ("" if args.pipeline is None else " --pipeline %s" % args.pipeline)
    if args.worlds != 6:
        cmd += " --worlds %d" % args.worlds
    body = [TITLE, "",
            "Written by `.venv/bin/python %s` (%.0f s). Pipeline `%s`; every set here is a **tune** set: the real "
            "tune composites, as recorded and seen 2-3 times farther (within 8 m), pooled, and negatives "
            "(positive_6 / positive_7 people pasted into the held-out last 30 %% of "
            "negative_2; perception/dr_spaam/real_sets.py), %d generated **tune**-range worlds (%s) for the "
            "simulated scans (TIAGo layout, one episode each) and the clutter protocol. Rule "
            "(perception/dr_spaam/threshold_choice.py): the highest mean F1 (real composites, sim) among the "
            "thresholds at which no cone / table leg / bin is confidently detected in more than 5 %% of the scans. "
            "Chosen: **%s** (config/perception.yaml carries %.2f)." % (
                cmd, time.time() - t0, p.name, len(worlds), ", ".join(w.name for w in worlds),
                "none meets the clutter bound" if chosen is None else "%.2f" % chosen, p.config.conf_thresh), ""]
    body += tc.table(real, sim, clutter, neg_fp, chosen) + [""]
    write_markdown_section(args.results, TITLE, "\n".join(body) + "\n")
    os.makedirs(os.path.dirname(args.json), exist_ok=True)
    atomic_write_text(args.json, json.dumps({"pipeline": p.name, "chosen": chosen, "config": p.config.conf_thresh,
                                             "real": real, "sim": sim, "clutter": clutter, "negative_fp": neg_fp},
                                            indent=1, sort_keys=True) + "\n")
    print("wrote %s %s" % (args.results, TITLE), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
