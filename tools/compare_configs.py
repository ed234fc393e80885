#!/usr/bin/env python3
"""Whole configurations compared on the same generated worlds, one table (issue 17: one default, the
others documented experiments grouped in one table), as a docs/RESULTS.md section.

    python tools/compare_configs.py 'drow3_fused=runs/experiments/tune_fix' 'recommended=runs/experiments/tune_rec2' \
        --section 'Experiments: tune range, configurations compared'

Each argument is ``LABEL=FOLDER[@PIPELINE]`` of a ``run_experiments --out`` folder (results.jsonl + summary.json);
the first is the reference of the paired column. ``@PIPELINE``: the name the campaign's pipeline has in
config/perception.yaml now, when it was renamed after the campaign ran (default: the name in summary.json). The detection tune column comes from docs/results/detection.json
(``evaluate_detector``'s tune sets) when the campaign's pipeline is among its rows.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

ROOT = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
sys.path.insert(0, os.path.join(ROOT, "src"))

from social_active_perception.evaluation import gen_report  # noqa: E402
from social_active_perception.io_utils import publish_results_section, read_jsonl  # noqa: E402


def tune_aps(path: str) -> dict:
    """{pipeline: VOC AP0.5 on the detection tune sets} from evaluate_detector's JSON ({} without it)."""
    try:
        with open(path, encoding="utf-8") as f:
            pipes = json.load(f)["tune"]["pipelines"]
    except (OSError, KeyError, ValueError):
        return {}
    return {k: float(v["voc_ap_0.5"]) for k, v in pipes.items() if "voc_ap_0.5" in v}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("campaigns", nargs="+", metavar="LABEL=FOLDER[@PIPELINE]")
    ap.add_argument("--section", default="Experiments: tune range, configurations compared")
    ap.add_argument("--results-md", default=os.path.join(ROOT, "docs", "RESULTS.md"), help="'' = print only")
    ap.add_argument("--detection-json", default=os.path.join(ROOT, "docs", "results", "detection.json"))
    ap.add_argument("--note", default="", help="a paragraph after the table (e.g. the rule the choice followed)")
    args = ap.parse_args(argv)
    campaigns, pipelines, notes = [], {}, []
    for spec in args.campaigns:
        label, sep, folder = spec.partition("=")
        folder, _, renamed = folder.partition("@")
        if not sep or not os.path.isfile(os.path.join(folder, "results.jsonl")):
            print("compare_configs: %r is not LABEL=FOLDER[@PIPELINE] with FOLDER/results.jsonl" % spec, file=sys.stderr)
            return 2
        try:
            with open(os.path.join(folder, "summary.json"), encoding="utf-8") as f:
                opts = json.load(f).get("options", {})
        except (OSError, ValueError):
            opts = {}
        pipelines[label] = renamed or str(opts.get("pipeline") or "")
        notes.append("%s: `%s`%s, preset %s, threshold %s" % (
            label, os.path.relpath(folder, ROOT), " (ran as `%s`)" % opts.get("pipeline") if renamed else "",
            opts.get("policy_preset"), opts.get("conf_thresh")))
        campaigns.append((label, read_jsonl(os.path.join(folder, "results.jsonl"))))
    table = gen_report.configs_table(campaigns, tune_ap=tune_aps(args.detection_json), pipelines=pipelines)
    if not table:
        print("compare_configs: the first campaign has no generated-world runs of the default policy", file=sys.stderr)
        return 2
    gen = gen_report.summarize_gen([r for r in campaigns[0][1] if r.get("policy") == "deterministic"])
    cmd = "python tools/compare_configs.py %s --section '%s'%s" % (
        " ".join("'%s'" % s for s in args.campaigns), args.section, " --note ..." if args.note else "")
    body = ["## " + args.section, "",
            "Written by `%s` (%s): whole configurations (perception pipeline + policy preset + tracked rule) in the "
            "closed loop on the same generated worlds, %s, DANGER and DISCOVER pooled, the deterministic policy "
            "(the baselines are in each campaign's own section). 95%% intervals: Wilson for shares of runs, "
            "Student t for means; *vs first*: paired difference of the fraction confirmed against the first row "
            "(same world, scenario and seed). *detection tune*: the pipeline's VOC AP0.5 on the detection tune "
            "sets (docs/RESULTS.md `## Detection`, real tune composites), - when it was not among its rows. "
            "Campaigns: %s." % (cmd, time.strftime("%Y-%m-%d"), gen_report.split_label(gen) if gen else "-",
                                 "; ".join(notes)), ""]
    body += table
    if args.note:
        body += [args.note, ""]
    publish_results_section(args.results_md, "## " + args.section, body)
    return 0


if __name__ == "__main__":
    sys.exit(main())
