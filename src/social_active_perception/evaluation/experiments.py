"""`run_experiments`: the chapter 6 test configurations and the airport terminal, in the simulator.

Lab suite (thesis 6.2): the six lab worlds x {DANGER, DISCOVER} x seeds with the deterministic
policy, stopped like the thesis' trials when every person was found (or after ``max_actions``).
Airport suite: a fixed budget of sim time in ``airport_terminal``; the deterministic policy in
both scenarios against the baselines (static robot, random goals, nearest point), scored by the
fraction of ground-truth people confirmed within the budget.

Every run is appended to ``results.jsonl`` as soon as it ends (one flushed line), so an
interrupted campaign resumes where it stopped; ``summary.json``, plots and the ``## Experiments``
section of docs/RESULTS.md are written at the end.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

from social_active_perception.evaluation import metrics
from social_active_perception.evaluation.episode import (
    DeterministicAdapter,
    EpisodeConfig,
    NearestPointAdapter,
    PerceptionPipeline,
    RandomGoalAdapter,
    StaticAdapter,
    run_episode,
)
from social_active_perception.io_utils import (
    PACKAGE_ROOT,
    atomic_write_json,
    read_jsonl,
    write_markdown_section,
)
from social_active_perception.perception import leg_classifier as lc

LAB_WORLDS = ("lab_only_obstacles", "lab_group_vs_single", "lab_queue", "lab_occlusion_target",
              "lab_occlusion_object", "lab_double_occlusion")
SCENARIOS = ("DANGER", "DISCOVER")
AIRPORT_POLICIES = ("deterministic", "static", "random", "nearest")
LEARNED_POLICIES = ("learned", "dqn")  # learning/adapters.py; in the airport suite when --learned-model / --dqn-model


def run_key(suite: str, world: str, scenario: str, policy: str, seed: int) -> str:
    return "%s/%s/%s/%s/%d" % (suite, world, scenario, policy, seed)


def make_pipeline(opts: Dict[str, Any]) -> PerceptionPipeline:
    classifier = lc.PRESETS[opts["classifier"]]
    if opts["detection"] == "template":
        return PerceptionPipeline(classifier, "template")
    import torch

    from social_active_perception.perception.dr_spaam.detector import Detector

    torch.set_num_threads(1)
    detector = Detector(checkpoint=opts["checkpoint"], device="cpu")
    return PerceptionPipeline(classifier, "drspaam", detector, hybrid=opts["hybrid"])


def make_policy(name: str, scenario: str, seed: int, opts: Dict[str, Any]):
    if name == "deterministic":
        from social_active_perception.policy import DeterministicPolicy, load_policy_config

        cfg = load_policy_config(overrides={"preset": opts["policy_preset"], "scenario": scenario, "seed": seed})
        return DeterministicAdapter(DeterministicPolicy(scenario, cfg))
    if name == "static":
        return StaticAdapter()
    if name == "random":
        return RandomGoalAdapter(seed=seed)
    if name == "nearest":
        return NearestPointAdapter()
    if name in LEARNED_POLICIES:
        from social_active_perception.learning.adapters import make_learned_adapter

        return make_learned_adapter(name, (opts.get("models") or {}).get(name))
    raise ValueError("unknown policy %r" % name)


def _run_one(job: Tuple[str, str, str, str, int, Dict[str, Any]]) -> Dict[str, Any]:
    suite, world, scenario, policy, seed, opts = job
    if suite == "lab":
        cfg = EpisodeConfig(world=world, scenario=scenario, seed=seed, max_actions=opts["max_actions"],
                            max_time=opts["max_time"], stop_when_all_found=True)
    else:
        cfg = EpisodeConfig(world=world, scenario=scenario, seed=seed, max_actions=10_000,
                            max_time=opts["airport_budget"], stop_when_all_found=False)
    cfg.min_support = int(opts.get("min_support", 1))
    cfg.conf_thresh = float(opts.get("conf_thresh", 0.35))
    result = run_episode(cfg, make_pipeline(opts), make_policy(policy, scenario, seed, opts), record_steps=False)
    d = result.to_dict()
    d.update(suite=suite, key=run_key(suite, world, scenario, policy, seed))
    return d


def plan_jobs(args) -> List[Tuple[str, str, str, str, int]]:
    jobs = []
    if args.suite in ("lab", "all"):
        for world in args.worlds or LAB_WORLDS:
            for scenario in args.scenarios:
                for seed in range(args.seeds):
                    jobs.append(("lab", world, scenario, "deterministic", seed))
    if args.suite in ("airport", "all"):
        for seed in range(args.airport_seeds):
            learned = [p for p in LEARNED_POLICIES if getattr(args, p + "_model", None)]
            for policy in AIRPORT_POLICIES + tuple(learned):
                for scenario in (args.scenarios if policy in ("deterministic",) + LEARNED_POLICIES else ("-",)):
                    jobs.append(("airport", "airport_terminal", scenario, policy, seed))
    return jobs


def load_done(path: str) -> Dict[str, Dict[str, Any]]:
    """Finished runs of an earlier (maybe interrupted) campaign, by run key."""
    return {rec["key"]: rec for rec in read_jsonl(path)}


def summarize(records: List[Dict[str, Any]]) -> Dict[str, Any]:
    groups: Dict[str, List[Dict[str, Any]]] = {}
    for r in records:
        groups.setdefault("%s/%s/%s/%s" % (r["suite"], r["world"], r["scenario"], r["policy"]), []).append(r)
    out: Dict[str, Any] = {"configs": {}}
    for key, rs in sorted(groups.items()):
        s = metrics.summarize_config(rs)
        if rs[0]["suite"] == "airport":
            s["fraction_found"] = metrics.mean_std([r["people_found"] / max(1, r["n_true_people"]) for r in rs])
        out["configs"][key] = s
    for scenario in SCENARIOS:
        pairs = [p for r in records if r["suite"] == "lab" and r["scenario"] == scenario for p in r["distance_confidence"]]
        out["correlation_" + scenario] = metrics.distance_confidence_correlation(pairs)
    return out


def plot(summary: Dict[str, Any], records: List[Dict[str, Any]], out_dir: str) -> List[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    lab = {k: v for k, v in summary["configs"].items() if k.startswith("lab/")}
    if lab:
        worlds = [w for w in LAB_WORLDS if any("/%s/" % w in k for k in lab)]
        fig, axes = plt.subplots(1, 2, figsize=(12, 4))
        x = np.arange(len(worlds))
        for i, scenario in enumerate(SCENARIOS):
            acc = [lab.get("lab/%s/%s/deterministic" % (w, scenario), {}).get("accuracy", np.nan) for w in worlds]
            fp = [lab.get("lab/%s/%s/deterministic" % (w, scenario), {}).get("false_people", {}).get("mean", np.nan)
                  for w in worlds]
            axes[0].bar(x + (i - 0.5) * 0.38, acc, 0.38, label=scenario)
            axes[1].bar(x + (i - 0.5) * 0.38, fp, 0.38, label=scenario)
        for ax, title in zip(axes, ("accuracy (Eq 6.1)", "false people per run")):
            ax.set_xticks(x)
            ax.set_xticklabels([w.replace("lab_", "") for w in worlds], rotation=30, ha="right")
            ax.set_title(title)
            ax.legend()
        fig.tight_layout()
        p = os.path.join(out_dir, "lab_accuracy.png")
        fig.savefig(p, dpi=90)
        plt.close(fig)
        paths.append(p)
    air = {k: v for k, v in summary["configs"].items() if k.startswith("airport/")}
    if air:
        fig, ax = plt.subplots(figsize=(7, 4))
        names = sorted(air)
        means = [air[k]["fraction_found"]["mean"] for k in names]
        stds = [air[k]["fraction_found"]["std"] for k in names]
        ax.bar(range(len(names)), means, yerr=stds, capsize=4, color="tab:blue")
        ax.set_xticks(range(len(names)))
        ax.set_xticklabels([k.split("/", 2)[2].replace("/", "\n") for k in names])
        ax.set_ylabel("fraction of people confirmed")
        ax.set_title("airport_terminal, fixed sim-time budget (mean +- std over seeds)")
        fig.tight_layout()
        p = os.path.join(out_dir, "airport_fraction_found.png")
        fig.savefig(p, dpi=90)
        plt.close(fig)
        paths.append(p)
    pairs = np.asarray([q for r in records if r["suite"] == "lab" for q in r["distance_confidence"]], dtype=float)
    if len(pairs) >= 3:
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.scatter(pairs[:, 0], pairs[:, 1], s=6, alpha=0.5)
        ax.set_xlabel("robot-person distance (m)")
        ax.set_ylabel("detection confidence")
        ax.set_title("distance vs confidence (thesis 6.4.8)")
        fig.tight_layout()
        p = os.path.join(out_dir, "distance_confidence.png")
        fig.savefig(p, dpi=90)
        plt.close(fig)
        paths.append(p)
    return paths


def _fmt(ms: Dict[str, float], digits: int = 2) -> str:
    if ms is None or np.isnan(ms.get("mean", np.nan)):
        return "-"
    return "%.*f +- %.*f" % (digits, ms["mean"], digits, ms["std"])


def results_markdown(summary: Dict[str, Any], command: str, opts: Dict[str, Any], images: List[str]) -> str:
    lines = ["## Experiments (thesis chapter 6)", "",
             "Produced by `%s` (%s). Detection: %s, leg classifier preset %s, policy preset %s."
             % (command, time.strftime("%Y-%m-%d"), opts["detection"] + ("" if opts["detection"] == "template"
                                                                          else " (%s)" % opts["checkpoint"]),
                opts["classifier"], opts["policy_preset"]), ""]
    lab = {k: v for k, v in summary["configs"].items() if k.startswith("lab/")}
    if lab:
        lines += ["### Lab configurations (6.2), deterministic policy", "",
                  "| world | scenario | runs | people | found | all found | accuracy Eq 6.1 | false people | "
                  "actions to 1st | actions total | sim time s |",
                  "|---|---|---:|---:|---|---:|---:|---|---|---|---|"]
        for k, s in lab.items():
            _, world, scenario, _ = k.split("/")
            af = "-" if np.isnan(s["all_found_fraction"]) else "%.0f%%" % (100 * s["all_found_fraction"])
            lines.append("| %s | %s | %d | %d | %s | %s | %.2f | %s | %s | %s | %s |" % (
                world, scenario, s["runs"], s["n_true_people"], _fmt(s["people_found"]), af, s["accuracy"],
                _fmt(s["false_people"]), _fmt(s["actions_to_first_detection"]), _fmt(s["actions_total"]),
                _fmt(s["sim_time_s"], 1)))
        lines.append("")
        for scenario in SCENARIOS:
            c = summary.get("correlation_" + scenario, {})
            lines.append("- distance-confidence correlation (6.4.8), %s: r = %.3f over %d detections, fit "
                         "confidence = %.4f * d + %.4f" % (scenario, c.get("correlation", np.nan), c.get("n", 0),
                                                           c.get("slope", np.nan), c.get("intercept", np.nan)))
        lines.append("")
    air = {k: v for k, v in summary["configs"].items() if k.startswith("airport/")}
    if air:
        lines += ["### Airport terminal, %.0f s of sim time per run" % opts["airport_budget"], "",
                  "| policy | scenario | runs | people in world | fraction confirmed | false people | actions | "
                  "distance m |", "|---|---|---:|---:|---|---|---|---|"]
        for k, s in air.items():
            _, _, scenario, policy = k.split("/")
            lines.append("| %s | %s | %d | %d | %s | %s | %s | %s |" % (
                policy, scenario, s["runs"], s["n_true_people"], _fmt(s["fraction_found"], 3),
                _fmt(s["false_people"]), _fmt(s["actions_total"], 1), _fmt(s["distance_m"], 1)))
        lines.append("")
    lines += ["How to read these numbers:",
              "- *found* counts a ground-truth person once any policy snapshot had a detection within 0.5 m; "
              "*false people* are distinct places (0.5 m) of unmatched detections. In the airport, with many "
              "false detections among 95 moving people, chance matches inflate *fraction confirmed* for every "
              "policy alike, so compare policies, not the absolute value.",
              "- False people in the people-free lab worlds (cones, poles, bin, desk) are the detector's; see "
              "the Detection section for its precision on obstacles.",
              "- *actions to 1st* = 0 means the person was already detected from the start pose.", ""]
    for p in images:
        rel = os.path.relpath(p, os.path.join(PACKAGE_ROOT, "docs"))
        lines.append("![%s](%s)" % (os.path.basename(p), rel))
    lines.append("")
    return "\n".join(lines)


def replace_section(path: str, title: str, body: str) -> None:
    """Replace (or append) the ``## title`` section of a Markdown file, atomically."""
    write_markdown_section(path, title, body, "# Results\n")


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--suite", choices=["lab", "airport", "all"], default="all")
    ap.add_argument("--seeds", type=int, default=10, help="seeds per lab configuration and scenario (thesis: 10)")
    ap.add_argument("--airport-seeds", type=int, default=5)
    ap.add_argument("--airport-budget", type=float, default=120.0, help="sim seconds per airport run")
    ap.add_argument("--worlds", nargs="*", default=None, help="subset of the lab worlds")
    ap.add_argument("--scenarios", nargs="*", default=list(SCENARIOS))
    ap.add_argument("--max-actions", type=int, default=15)
    ap.add_argument("--max-time", type=float, default=240.0, help="sim seconds per lab run")
    ap.add_argument("--detection", choices=["template", "drspaam"], default="template")
    ap.add_argument("--checkpoint", default=None, help="DR-SPAAM checkpoint (detection drspaam)")
    ap.add_argument("--raw", action="store_true", help="DR-SPAAM on the raw scan instead of scan_likely (hybrid)")
    ap.add_argument("--classifier", choices=sorted(lc.PRESETS), default="adaptive")
    ap.add_argument("--policy-preset", default="social")
    ap.add_argument("--learned-model", default=None, help="learn_policy checkpoint: adds policy 'learned' to the airport suite")
    ap.add_argument("--dqn-model", default=None, help="train_dqn checkpoint: adds policy 'dqn' to the airport suite")
    ap.add_argument("--min-support", type=int, default=1,
                    help="scans of a window a person must be detected in (1 = any detection, as the thesis)")
    ap.add_argument("--conf-thresh", type=float, default=0.35, help="detection confidence threshold (thesis 0.35)")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--out", default=None, help="output folder (default runs/experiments/<timestamp>)")
    ap.add_argument("--results-md", default=os.path.join(PACKAGE_ROOT, "docs", "RESULTS.md"),
                    help="Markdown file whose '## Experiments' section is rewritten ('' = none)")
    args = ap.parse_args(argv)
    if args.detection == "drspaam" and not args.checkpoint:
        ap.error("--detection drspaam needs --checkpoint")
    opts = {"detection": args.detection, "checkpoint": args.checkpoint, "hybrid": not args.raw,
            "classifier": args.classifier, "policy_preset": args.policy_preset, "max_actions": args.max_actions,
            "max_time": args.max_time, "airport_budget": args.airport_budget,
            "min_support": args.min_support, "conf_thresh": args.conf_thresh,
            "models": {"learned": args.learned_model, "dqn": args.dqn_model}}
    out = os.path.abspath(args.out or os.path.join(PACKAGE_ROOT, "runs", "experiments", time.strftime("%Y%m%d-%H%M%S")))
    os.makedirs(out, exist_ok=True)
    results_path = os.path.join(out, "results.jsonl")
    done = load_done(results_path)
    jobs = [j for j in plan_jobs(args) if run_key(*j) not in done]
    print("[run_experiments] %d runs to do (%d already in %s)" % (len(jobs), len(done), results_path))
    from tqdm import tqdm

    with open(results_path, "a", encoding="utf-8") as f:
        def save(rec: Dict[str, Any]) -> None:
            f.write(json.dumps(rec, sort_keys=True) + "\n")
            f.flush()
            os.fsync(f.fileno())
            done[rec["key"]] = rec

        payload = [j + (opts,) for j in jobs]
        if args.jobs > 1:
            with ProcessPoolExecutor(args.jobs) as pool:
                for rec in tqdm(pool.map(_run_one, payload), total=len(payload), desc="runs"):
                    save(rec)
        else:
            for job in tqdm(payload, desc="runs"):
                save(_run_one(job))
    records = list(done.values())
    summary = summarize(records)
    summary["options"] = opts
    atomic_write_json(os.path.join(out, "summary.json"), summary)
    images = plot(summary, records, out)
    if args.results_md:
        img_dir = os.path.join(PACKAGE_ROOT, "docs", "img", "experiments")
        os.makedirs(img_dir, exist_ok=True)
        kept = []
        for p in images:
            dst = os.path.join(img_dir, os.path.basename(p))
            with open(p, "rb") as src:
                data = src.read()
            from social_active_perception.io_utils import atomic_write_bytes

            atomic_write_bytes(dst, data)
            kept.append(dst)
        command = "run_experiments " + " ".join(argv if argv is not None else sys.argv[1:])
        replace_section(args.results_md, "## Experiments (thesis chapter 6)",
                        results_markdown(summary, command.strip(), opts, kept))
    print("[run_experiments] summary: %s" % os.path.join(out, "summary.json"))
    for key, s in summary["configs"].items():
        print("  %-55s found %s  acc %.2f  false %s" % (key, _fmt(s["people_found"]), s["accuracy"], _fmt(s["false_people"])))
    return 0
