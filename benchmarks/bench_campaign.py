#!/usr/bin/env python3
"""Benchmark of a ``run_experiments`` campaign on 1 and 2 workers: process pool and Ray (local).

The same campaign (lab suite, tracked stop rule, the README's main detection: DR-SPAAM x0.125 s4 on
the raw scan, leg classifier ``denoised``, preset ``social_confirm_auto``; ``--seeds`` seeds x 3 worlds
x 2 scenarios) runs once per row in a fresh output folder, end to end through
``experiments.main`` (start-up, runs, results.jsonl, summary, plots). Throughput = runs per minute of
the whole campaign; the ratio column divides by the 1-worker row of the same backend, measured in
the same invocation. Every row must produce the same results.jsonl (``wall_time`` aside). One BLAS
thread per worker (as Ray's workers get), so a worker is one core. Writes the ``## Campaigns``
section of docs/BENCHMARKS.md (only that section), with the load average it ran under.

    nice -n 0 .venv/bin/python benchmarks/bench_campaign.py [--seeds 8] [--rows ray:1 ray:2 pool:1 pool:2] [--no-write]
"""
from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import multiprocessing  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from typing import Any, Dict, List, Tuple  # noqa: E402

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "src"))

import numpy as np  # noqa: E402

from social_active_perception import goals_table  # noqa: E402
from social_active_perception.evaluation import backends, experiments  # noqa: E402
from social_active_perception.io_utils import (  # noqa: E402
    BENCHMARKS_HEADER,
    package_path,
    read_jsonl,
    write_markdown_section,
)

SECTION = "## Campaigns"
GOAL_RATIO = 1.7
WORLDS = ("lab_group_vs_single", "lab_queue", "lab_occlusion_target")
ROWS: Tuple[Tuple[str, int], ...] = (("ray", 1), ("ray", 2), ("pool", 1), ("pool", 2))  # the goal's pair first


def campaign_args(seeds: int) -> List[str]:
    return ["--suite", "lab", "--lab-stop-rules", "tracked", "--worlds", *WORLDS, "--seeds", str(seeds),
            "--detection", "drspaam", "--checkpoint", "models/dr_spaam_w0125_s4.safetensors", "--raw",
            "--classifier", "denoised", "--policy-preset", "social_confirm_auto", "--results-md", ""]


def run_row(backend: str, workers: int, seeds: int, out: str) -> Dict[str, Any]:
    """One campaign; times: start-up (backend built), runs (to the last result), the rest (report)."""
    marks: Dict[str, float] = {}
    make, save = backends.make_backend, backends.run_and_save

    def timed_make(*a, **k):
        t = time.perf_counter()
        b = make(*a, **k)
        marks["startup"] = time.perf_counter() - t
        return b

    def timed_save(*a, **k):
        t = time.perf_counter()
        try:
            return save(*a, **k)
        finally:
            marks["runs_end"] = time.perf_counter() - t

    backends.make_backend, backends.run_and_save = timed_make, timed_save
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    try:
        rc = experiments.main(campaign_args(seeds) + ["--backend", backend, "--jobs", str(workers), "--out", out])
    finally:
        backends.make_backend, backends.run_and_save = make, save
    total = time.perf_counter() - t0
    if rc != 0:
        raise RuntimeError("run_experiments exited %d" % rc)
    records = read_jsonl(os.path.join(out, "results.jsonl"))
    return {"backend": backend, "workers": workers, "runs": len(records), "total_s": total,
            "startup_s": marks.get("startup", 0.0), "runs_s": marks["runs_end"] - marks.get("startup", 0.0),
            "report_s": total - marks["runs_end"], "job_s": [r["wall_time"] for r in records],
            "load_before": load, "load_after": os.getloadavg()[0],
            "results": [json.dumps({k: v for k, v in r.items() if k != "wall_time"}, sort_keys=True)
                        for r in records]}


def _busy(seconds: float, out) -> None:
    t0, c0 = time.time(), time.process_time()
    while time.time() - t0 < seconds:
        pass
    out.put((time.process_time() - c0) / (time.time() - t0))


def cpu_probe(seconds: float = 5.0) -> Tuple[float, float]:
    """Cores this session gets now for 1 and for 2 busy processes (sum of CPU s per wall s): the ceiling of
    any 1 -> 2 worker speed-up at the moment. Linux autogroup shares the CPU between sessions, so on a busy
    machine two processes of one session get about what one gets."""
    got = []
    for n in (1, 2):
        q: Any = multiprocessing.Queue()
        procs = [multiprocessing.Process(target=_busy, args=(seconds, q)) for _ in range(n)]
        for p in procs:
            p.start()
        got.append(sum(q.get() for _ in procs))
        for p in procs:
            p.join()
    return got[0], got[1]


def autogroup() -> str:
    try:
        with open("/proc/sys/kernel/sched_autogroup_enabled", encoding="utf-8") as f:
            return "on" if f.read().strip() == "1" else "off"
    except OSError:
        return "unknown"


def amdahl(base: Dict[str, Any], workers: int) -> float:
    """Predicted speed-up of ``workers`` over the 1-worker row ``base`` from its measured parts: start-up and
    report stay serial; the runs phase (each run's episode wall time, scaled so that they add up to the phase,
    which also builds the detector and the policy per run) is dealt to the worker that frees up first, in plan
    order."""
    jobs = np.asarray(base["job_s"], dtype=float)
    jobs = jobs * (base["runs_s"] / jobs.sum()) if jobs.sum() > 0 else jobs
    lanes = np.zeros(workers)
    for t in jobs:
        lanes[int(np.argmin(lanes))] += t
    return base["total_s"] / (base["startup_s"] + base["report_s"] + float(lanes.max()))


def render(rows: List[Dict[str, Any]], seeds: int, nice: int, probe: Tuple[float, float]) -> str:
    by = {(r["backend"], r["workers"]): r for r in rows}
    same = len({tuple(r["results"]) for r in rows}) == 1
    n = rows[0]["runs"]
    lines = [SECTION, "",
             "`benchmarks/bench_campaign.py --seeds %d` (nice %d): one `run_experiments` campaign per row, end to end "
             "(start-up, runs, results.jsonl, summary, plots), %d runs: lab suite, tracked stop rule, worlds %s x "
             "DANGER/DISCOVER x seeds 0-%d, DR-SPAAM x0.125 s4 on the raw scan, leg classifier denoised, preset "
             "social_confirm_auto. One BLAS thread per worker; Ray %s started locally per campaign "
             "(`--backend ray --jobs N`). %s, %d cores, Python %s, %s. Load average (1 min) before the rows: %s; "
             "the machine is shared, so a worker competes with the other users' processes for the 2 cores."
             % (seeds, nice, n, ", ".join(WORLDS), seeds - 1, backends.RAY_PIN.split("==")[1], platform.machine(),
                os.cpu_count() or 0, platform.python_version(), time.strftime("%Y-%m-%d"),
                ", ".join("%.2f" % r["load_before"] for r in rows)), "",
             "| backend | workers | total s | start-up s | runs s | report s | runs / min | throughput / 1 worker | "
             "predicted (Amdahl) |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        one = by.get((r["backend"], 1))
        lines.append("| %s | %d | %.1f | %.1f | %.1f | %.1f | %.2f | %s | %s |" % (
            r["backend"], r["workers"], r["total_s"], r["startup_s"], r["runs_s"], r["report_s"],
            60.0 * r["runs"] / r["total_s"], "%.2fx" % (one["total_s"] / r["total_s"]) if one else "-",
            "%.2fx" % amdahl(one, r["workers"]) if one else "-"))
    ray2 = by[("ray", 1)]["total_s"] / by[("ray", 2)]["total_s"]
    jobs = np.asarray(by[("ray", 1)]["job_s"])
    lines += ["", "- Goal: a 2-worker Ray run >= %.1fx the throughput of 1 worker: measured %.2fx -> %s. Same "
              "results.jsonl (`wall_time` aside) on every row: %s." % (
                  GOAL_RATIO, ray2, "met" if ray2 >= GOAL_RATIO else "NOT met", "yes" if same else "**NO**"),
              "- Per run (Ray, 1 worker): mean %.1f s, min %.1f, max %.1f over %d runs. Expected scaling on paper "
              "(Amdahl): T(n) = start-up + report + max over the n workers of the runs it got; the runs are "
              "independent, a few kB travel each way per run (the job tuple with the options dict in, one "
              "results.jsonl record out), so on n workers the runs part shrinks to ~1/n plus the imbalance of the "
              "last wave (runs differ in length), while Ray's start-up (seconds: GCS, raylet, worker processes "
              "that import the package and torch) and the report stay serial. *predicted* applies that to the "
              "1-worker row's measured parts (each run to the worker that frees first, in plan order). On a "
              "cluster of m machines with c cores the same formula holds with n = m c, plus the transfer of the "
              "job's code to each node once (`--ray-ship-code`) and the network latency per task (milliseconds, "
              "negligible against runs of seconds)."
              % (float(jobs.mean()), float(jobs.min()), float(jobs.max()), len(jobs))]
    loads = [r["load_before"] for r in rows] + [r["load_after"] for r in rows]
    cores = os.cpu_count() or 1
    lines.append("- CPU probe before the rows (busy loops, 5 s): this session got %.2f cores with 1 process and %.2f "
                 "with 2 (%.2fx), the ceiling of a 1 -> 2 worker speed-up at that moment (Linux autogroup: %s; it "
                 "shares the CPU between sessions, so on a busy machine a second worker of the same session gets "
                 "no more CPU)." % (probe[0], probe[1], probe[1] / max(probe[0], 1e-9), autogroup()))
    if max(loads) > cores:
        lines.append("- The load average (%.1f-%.1f) was above the %d cores during these rows: other users' processes "
                     "held the cores a second worker needs, so the measured ratios show that contention, not the "
                     "backend; *predicted* is what an otherwise idle machine gives." % (min(loads), max(loads), cores))
    lines.append("")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=8, help="seeds per world and scenario (3 worlds x 2 scenarios)")
    ap.add_argument("--rows", nargs="*", default=["%s:%d" % r for r in ROWS], help="backend:workers, e.g. ray:2")
    ap.add_argument("--no-write", action="store_true", help="print only, do not touch docs/BENCHMARKS.md")
    ap.add_argument("--out", default=package_path("docs", "BENCHMARKS.md"))
    args = ap.parse_args(argv)
    backends.import_ray()  # fail early (and say how to install it) before the first row
    # the in-process row must not pay the torch import and model load that the others pay in their workers once
    experiments.make_pipeline({"classifier": "denoised", "detection": "drspaam", "hybrid": False,
                               "checkpoint": "models/dr_spaam_w0125_s4.safetensors"})
    probe = cpu_probe()
    print("[bench_campaign] CPU probe: %.2f cores for 1 busy process, %.2f for 2" % probe, flush=True)
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench_campaign_") as tmp:
        for spec in args.rows:
            backend, workers = spec.split(":")
            print("[bench_campaign] %s x %s (load %.2f)" % (backend, workers, os.getloadavg()[0]), flush=True)
            rows.append(run_row(backend, int(workers), args.seeds, os.path.join(tmp, spec.replace(":", "_"))))
    section = render(rows, args.seeds, os.nice(0), probe)
    print(section)
    if not args.no_write:
        write_markdown_section(args.out, SECTION, section, BENCHMARKS_HEADER)
        print("wrote the %r section of %s" % (SECTION, args.out))
        row = goal_row(rows)
        if row is not None:  # docs/results/campaign_speedup.json -> the ## Goals table of docs/RESULTS.md
            goals_table.write_goal_file(os.path.join(goals_table.GOALS_DIR, "campaign_speedup.json"), [row],
                                        "benchmarks/bench_campaign.py " + " ".join(argv if argv is not None
                                                                                  else sys.argv[1:]))
            goals_table.update_results_md()
    return 0


def goal_row(rows: List[Dict[str, Any]]) -> Any:
    """Issue 17's speed-up goal row (``ray`` 1 and 2 workers of this invocation), None without both rows."""
    by = {(r["backend"], r["workers"]): r for r in rows}
    if ("ray", 1) not in by or ("ray", 2) not in by:
        return None
    ratio = by[("ray", 1)]["total_s"] / by[("ray", 2)]["total_s"]
    loads = [r["load_before"] for r in rows]
    return {"issue": 17, "goal": "a 2-worker Ray run >= %.1fx the throughput of 1 worker" % GOAL_RATIO,
            "value": "%.2fx (%d runs per row; load average %.1f-%.1f on 2 shared cores)" % (
                ratio, by[("ray", 1)]["runs"], min(loads), max(loads)),
            "ci": "- (one paired measurement)", "split": "open lab worlds (docs/BENCHMARKS.md ## Campaigns)",
            "met": bool(ratio >= GOAL_RATIO)}


if __name__ == "__main__":
    sys.exit(main())
