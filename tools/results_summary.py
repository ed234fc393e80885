#!/usr/bin/env python3
"""Rebuild the ``## Goals`` table at the top of docs/RESULTS.md from docs/results/*.json.

    python tools/results_summary.py           # rewrite the table (atomic write; the other sections stay)
    python tools/results_summary.py --check   # exit 1 when the table is stale (run by a unit test)

Each JSON file holds the goal rows one command measured (schema: social_active_perception/goals_table.py;
``run_experiments --split ...`` writes ``experiments_<split>.json``). Every row: the issue, the goal, the
measured value, its 95% interval, the split / data it comes from and whether it is met.
"""
from __future__ import annotations

import argparse
import os
import sys

ROOT = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
sys.path.insert(0, os.path.join(ROOT, "src"))

from social_active_perception import goals_table  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results-md", default=goals_table.RESULTS_MD)
    ap.add_argument("--dir", default=goals_table.GOALS_DIR, help="folder of the goal files (*.json)")
    ap.add_argument("--check", action="store_true", help="exit 1 when the ## Goals table is stale")
    args = ap.parse_args(argv)
    try:
        if args.check:
            if goals_table.is_current(args.results_md, args.dir):
                return 0
            print("%s: the ## Goals table is stale; run python tools/results_summary.py" % args.results_md,
                  file=sys.stderr)
            return 1
        changed = goals_table.update_results_md(args.results_md, args.dir)
    except goals_table.GoalFileError as e:
        print("results_summary: %s" % e, file=sys.stderr)
        return 2
    print("%s: ## Goals %s" % (args.results_md, "rewritten" if changed else "already current"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
