#!/usr/bin/env python3
"""Run the integration tier (tools/run_integration.sh: launch-file pytest + every rostest) N times in a
row and record per run: pass / fail, test cases passed / failed, the failed files, wall time, load.

    source tools/env.sh && nice -n 10 python tools/repeat_integration.py --runs 5
    python tools/repeat_integration.py --runs 5 --no-write   # only print / JSON, keep docs untouched

Each run's full output goes to ``<out>/run_<k>.log`` (default out: .ws/test_logs/repeat), the table as
JSON to ``<out>/runs.json``, and (unless --no-write) the section "## Integration tier, repeated" of
docs/BENCHMARKS.md (atomic write). A run counts as passed when run_integration.sh exits 0. This is a
record of whether the tier holds on this machine, not a test: times are wall-clock on a shared machine.
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import re
import subprocess
import sys
import time
from typing import Any, Dict, List

ROOT = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
sys.path.insert(0, os.path.join(ROOT, "src"))

from social_active_perception.io_utils import (  # noqa: E402
    BENCHMARKS_HEADER,
    atomic_write_text,
    write_markdown_section,
)

TITLE = "## Integration tier, repeated"
SUMMARY = re.compile(r"^integration: (\d+) passed, (\d+) failed$", re.M)
FAILED = re.compile(r"^\[integration\] FAIL (\S+)", re.M)
PYTEST_FAILED = re.compile(r"^FAILED (?:\S*/)?([^/\s:]+)::(\S+)", re.M)


def parse_log(text: str) -> Dict[str, Any]:
    """Counts and failed file names from one run_integration.sh output."""
    m = SUMMARY.findall(text)
    passed, failed = (int(m[-1][0]), int(m[-1][1])) if m else (0, 0)
    pytest_failed = ["%s::%s" % f for f in PYTEST_FAILED.findall(text)]
    return {"cases_passed": passed, "cases_failed": failed, "failed_files": pytest_failed + FAILED.findall(text),
            "summary_found": bool(m)}


def run_once(k: int, out_dir: str, timeout: float) -> Dict[str, Any]:
    log_path = os.path.join(out_dir, "run_%d.log" % k)
    load = os.getloadavg()[0]
    start = time.monotonic()
    with open(log_path, "w", encoding="utf-8") as log:
        try:
            rc = subprocess.run(["bash", os.path.join(ROOT, "tools", "run_integration.sh")], stdout=log,
                                stderr=subprocess.STDOUT, timeout=timeout, cwd=ROOT).returncode
        except subprocess.TimeoutExpired:
            rc = -1
    wall = time.monotonic() - start
    with open(log_path, encoding="utf-8") as f:
        rec = parse_log(f.read())
    rec.update({"run": k, "rc": rc, "passed": rc == 0 and rec["summary_found"], "wall_s": round(wall, 1),
                "load_1min_before": round(load, 2), "log": os.path.relpath(log_path, ROOT)})
    return rec


def markdown(runs: List[Dict[str, Any]], argv: List[str]) -> str:
    ok = sum(r["passed"] for r in runs)
    lines = [TITLE, "",
             "`%s` (after `source tools/env.sh`): the integration tier (`tools/run_integration.sh`, the "
             "rostest part of `make test`) %d times in a row; x86_64, %d cores, Python %s, %s. Wall time "
             "of each whole run; the machine is shared, so the load average says how busy it was."
             % (" ".join(["python tools/repeat_integration.py"] + argv), len(runs), os.cpu_count() or 0,
                platform.python_version(), datetime.date.today().isoformat()),
             "",
             "| run | result | test cases passed | failed | failed files | wall s | load (1 min) before |",
             "|---:|---|---:|---:|---|---:|---:|"]
    for r in runs:
        lines.append("| %d | %s | %d | %d | %s | %.0f | %.2f |" % (
            r["run"], "pass" if r["passed"] else "FAIL (rc %d)" % r["rc"], r["cases_passed"], r["cases_failed"],
            ", ".join(r["failed_files"]) or "-", r["wall_s"], r["load_1min_before"]))
    lines += ["", "%d of %d runs passed." % (ok, len(runs))]
    return "\n".join(lines) + "\n"


def main(argv: Any = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--out", default=os.path.join(ROOT, ".ws", "test_logs", "repeat"))
    ap.add_argument("--timeout", type=float, default=3600.0, help="s per run")
    ap.add_argument("--no-write", action="store_true", help="do not write docs/BENCHMARKS.md")
    ap.add_argument("--rewrite", action="store_true",
                    help="run nothing: re-read <out>/runs.json and its run logs, write the table again")
    args = ap.parse_args(argv)
    if args.runs < 1:
        print("--runs must be >= 1, got %d" % args.runs, file=sys.stderr)
        return 2
    # run_integration.sh clears .ws/test_logs' results dir, not this folder
    os.makedirs(args.out, exist_ok=True)
    runs = []
    if args.rewrite:
        with open(os.path.join(args.out, "runs.json"), encoding="utf-8") as f:
            runs = json.load(f)
        for rec in runs:
            with open(os.path.join(ROOT, rec["log"]), encoding="utf-8") as f:
                rec.update(parse_log(f.read()))
    for k in range(1, 0 if args.rewrite else args.runs + 1):
        rec = run_once(k, args.out, args.timeout)
        runs.append(rec)
        print("run %d: %s, %d passed, %d failed %s, %.0f s" % (k, "pass" if rec["passed"] else "FAIL",
              rec["cases_passed"], rec["cases_failed"], rec["failed_files"], rec["wall_s"]), flush=True)
        atomic_write_text(os.path.join(args.out, "runs.json"), json.dumps(runs, indent=1) + "\n")
    shown = [a for a in (sys.argv[1:] if argv is None else argv) if a not in ("--no-write", "--rewrite")]
    if args.rewrite:
        shown = ["--runs", str(len(runs))]
    text = markdown(runs, shown)
    print(text)
    if not args.no_write:
        write_markdown_section(os.path.join(ROOT, "docs", "BENCHMARKS.md"), TITLE, text, BENCHMARKS_HEADER)
    return 0 if all(r["passed"] for r in runs) else 1


if __name__ == "__main__":
    sys.exit(main())
