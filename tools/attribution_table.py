#!/usr/bin/env python3
"""Attribution of a campaign's misses and false people, with the confirmation / window fixes applied one
after the other (evaluation/attribution.py), as a docs/RESULTS.md section.

    python tools/attribution_table.py runs/experiments/tune_raw4 --section 'Experiments: tune range, attribution'

The campaign must have run with ``--record-snapshots`` (its summary.json gives the rule, the window merge and
the detection threshold it ran with). The fixes are re-scored offline from the recorded windows, so the
robot's actions stay those of the campaign: the closed-loop effect is the tune campaign run with them.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

ROOT = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
sys.path.insert(0, os.path.join(ROOT, "src"))

from social_active_perception.evaluation import attribution, gen_report  # noqa: E402
from social_active_perception.io_utils import publish_results_section, read_jsonl  # noqa: E402
from social_active_perception.sim.world import load_world  # noqa: E402

STEPS = (
    ("footprint veto off", {"min_footprint_share": 0.0}, None),
    ("+ merge by track id", {}, {"merge": "track", "moving_position": "mean", "moving_spread": float("inf"),
                                 "flag_spread": float("inf"), "chain_radius": 0.0}),
    ("+ moved tracks at their last detection", {}, {"moving_position": "last", "moving_spread": 0.2}),
    ("+ lost fragments joined", {}, {"chain_radius": 0.7}),
)
"""The fixes of issue 17's confirmation work in the order they were found (config/policy.yaml holds their values)."""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("campaign", help="run_experiments --out folder (results.jsonl + summary.json)")
    ap.add_argument("--section", default="Experiments: tune range, attribution")
    ap.add_argument("--results-md", default=os.path.join(ROOT, "docs", "RESULTS.md"), help="'' = print only")
    args = ap.parse_args(argv)
    with open(os.path.join(args.campaign, "summary.json"), encoding="utf-8") as f:
        opts = json.load(f)["options"]
    records = [r for r in read_jsonl(os.path.join(args.campaign, "results.jsonl"))
               if r.get("suite") == "gen" and r.get("policy") == "deterministic"]  # the default, no baselines
    if not records or not all(r.get("snapshots") for r in records):
        print("attribution_table: %s has no generated runs with snapshots (--record-snapshots)" % args.campaign,
              file=sys.stderr)
        return 2
    window = opts.get("window") or {"merge": "radius", "merge_radius": 0.5}
    rows = attribution.cumulative(records, opts["confirmation"], window, STEPS, float(opts["conf_thresh"]),
                                  load_world)
    label = gen_report.split_label(gen_report.summarize_gen(records))
    cmd = "python tools/attribution_table.py %s --section '%s'" % (os.path.relpath(args.campaign, ROOT), args.section)
    body = ["## " + args.section, "",
            "Written by `%s` (%s) from %d runs of %s: pipeline `%s`, preset %s, footprint veto share %.2f, window merge "
            "`%s`. Each column re-scores the recorded windows (evaluation/attribution.py) with one more fix than the "
            "column before; the robot's actions are the campaign's. *not confirmed*: people found by the thesis rule "
            "(a detection >= the threshold within 0.5 m) that the tracked rule never confirmed, by the first "
            "condition that failed (*one window*: matched in a single window; *split over tracks*: in several "
            "windows but never twice by one track). *false*: the tracked rule's false people by what lies within "
            "1 m (a real person: *duplicate* when that person was also matched, *offset* when not) or 0.5 m "
            "(furniture), a wall within 0.3 m, else free space." % (
                cmd, time.strftime("%Y-%m-%d"), len(records), label, opts.get("pipeline"), opts["policy_preset"],
                float(opts["confirmation"]["min_footprint_share"]), window.get("merge")), ""]
    body += attribution.cumulative_markdown(rows)
    publish_results_section(args.results_md, "## " + args.section, body)
    return 0


if __name__ == "__main__":
    sys.exit(main())
