"""`run_experiments`: the chapter 6 test configurations and the airport terminal, in the simulator.

Two definitions of a detected person (policy/confirmation.py), every run is scored with both:

* ``any`` (the thesis: Algorithm 13 keeps detections with confidence >= 35 %, Eq 6.2 counts a
  person found when "detected at least one time during the test");
* ``tracked`` (beyond the thesis, config/policy.yaml ``confirmation``): a map-frame track of the
  person detected in several perception windows from viewpoints the robot moved between, with
  a high median confidence and hit ratio - a person the robot made certain by moving.

Lab suites (thesis 6.2): the six lab worlds x {DANGER, DISCOVER} x seeds with the deterministic
policy. Suite ``lab`` stops a run like the thesis' trials when every person was detected (rule
``any``) or after ``max_actions``; suite ``lab_tracked`` stops when every person was confirmed
(rule ``tracked``), so that "actions to the first detection" compares DANGER and DISCOVER on
the detections the robot had to work for.
Airport suite: a fixed budget of sim time in ``airport_terminal``; the deterministic policy in
both scenarios against the baselines (static robot, random goals, nearest point), scored by the
fraction of ground-truth people found (rule ``any``) and confirmed (rule ``tracked``) within the
budget, one to one per window (Hungarian), so that one detection cannot count two people.

Generated worlds (suite ``gen``, ``--split tune|test``; sim/worldgen.py): the first
``--worlds-per-family`` world seeds of the split for each of ``--families`` (``gen_<family>_<seed>``),
x {DANGER, DISCOVER} x ``--gen-seeds`` run seeds with the deterministic policy (every preset of
``--compare-presets`` too), and the baselines (static, random, nearest, coverage) in the
``--baseline-families``; a run stops when everyone is confirmed (tracked rule) or after the budget
(``--gen-max-actions`` actions, ``--gen-max-time`` s). Rules of evidence: every preset, threshold and
rule is chosen on the tune range and the open worlds (lab, airport); the test range is run once for
the report. Every results.jsonl line says its ``split`` (``open`` for the lab worlds and the airport,
else the generated split), the split's world-seed range and, for a generated world, its family and
seed. The report's goal rows (issue 17) go to ``docs/results/experiments_<split>.json``, from which
tools/results_summary.py rebuilds the ``## Goals`` table at the top of docs/RESULTS.md.

Leg classifier comparison (``--compare-classifiers PRESET...``): the lab suites are run again
with each further leg classifier preset (perception/leg_classifier.py ``PRESETS``; the policy's
LIKELY / UNDEFINED points come from it) on the same worlds, scenarios and seeds, with the
deterministic policy of ``--policy-preset``, as suites ``lab~<preset>`` / ``lab_tracked~<preset>``;
a compact table beside the main ``--classifier`` compares what issue 5 asks of the lab runs.

Every run is appended to ``results.jsonl`` as soon as it ends (one flushed line), so an
interrupted campaign resumes where it stopped; at the end the file is rewritten in plan order and
``summary.json``, plots and the ``## Experiments`` section of docs/RESULTS.md are written. The runs
execute on a backend (evaluation/backends.py): in this process, a process pool (``--jobs N``) or
Ray (``--backend ray [--address ADDR]``); the results do not depend on which.
"""
from __future__ import annotations

import argparse
import os
import shlex
import sys
import time
from dataclasses import asdict
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

from social_active_perception import goals_table
from social_active_perception.evaluation import attribution, backends, gen_report, metrics
from social_active_perception.evaluation.episode import EpisodeConfig, run_episode
from social_active_perception.evaluation.factory import BASELINES, LEARNED_POLICIES, make_pipeline, preset_of
from social_active_perception.io_utils import (
    PACKAGE_ROOT,
    atomic_write_json,
    read_jsonl,
    write_markdown_section,
)
from social_active_perception.learning.adapters import make_goal_policy as make_policy
from social_active_perception.perception import leg_classifier as lc
from social_active_perception.perception.window import WindowConfig
from social_active_perception.policy.confirmation import (
    ConfirmationConfig,
    load_confirmation_config,
    load_window_config,
)
from social_active_perception.sim import worldgen
from social_active_perception.sim.world import load_world

LAB_WORLDS = ("lab_only_obstacles", "lab_group_vs_single", "lab_queue", "lab_occlusion_target",
              "lab_occlusion_object", "lab_double_occlusion")
SCENARIOS = ("DANGER", "DISCOVER")
AIRPORT_POLICIES = ("deterministic",) + BASELINES
LAB_SUITES = {"any": "lab", "tracked": "lab_tracked"}  # stop rule -> suite name
GEN_SUITE = "gen"  # generated worlds of a split (tracked stop rule)
OPEN_SPLIT = "open"  # the split of the open worlds (lab configurations, airport): tuned on, like "tune"
SPLIT_CHOICES = ("tune", "test")
SUITE_CHOICES = ("lab", "airport", GEN_SUITE, GEN_SUITE + "+airport", "all")
RULES = ("any", "tracked")
CLASSIFIER_SEP = "~"  # suite "lab~approach": suite "lab" with leg classifier preset "approach"
GOAL_FP_WORLDS = ("lab_only_obstacles", "lab_occlusion_object")  # issue 5: zero false people there
RULE_NAMES = {"any": "thesis rule (any detection >= threshold, Eq 6.2)",
              "tracked": "tracked rule (confirmed from several viewpoints)"}


def run_key(suite: str, world: str, scenario: str, policy: str, seed: int) -> str:
    return "%s/%s/%s/%s/%d" % (suite, world, scenario, policy, seed)


def suite_name(base: str, classifier: Optional[str] = None) -> str:
    """``lab`` + classifier ``approach`` -> ``lab~approach`` (no classifier: the base suite, main ``--classifier``)."""
    return base if not classifier else base + CLASSIFIER_SEP + classifier


def split_suite(suite: str) -> Tuple[str, Optional[str]]:
    """Inverse of :func:`suite_name`: ``lab~approach`` -> (``lab``, ``approach``); ``lab`` -> (``lab``, None)."""
    base, _, classifier = suite.partition(CLASSIFIER_SEP)
    return base, (classifier or None)


def compared_classifiers(main: str, compare: Optional[List[str]]) -> List[str]:
    """``--compare-classifiers`` without the main ``--classifier`` and without repeats, in the given order."""
    out: List[str] = []
    for c in compare or []:
        if c != main and c not in out:
            out.append(c)
    return out


def deterministic_names(opts: Dict[str, Any]) -> List[str]:
    """``deterministic`` (preset ``--policy-preset``) and ``deterministic@<preset>`` per ``--compare-presets``."""
    return ["deterministic"] + ["deterministic@" + p for p in opts.get("compare_presets") or []]


def _run_one(job: Tuple[str, str, str, str, int, Dict[str, Any]]) -> Dict[str, Any]:
    suite, world, scenario, policy, seed, opts = job
    confirmation = ConfirmationConfig(**dict(opts["confirmation"], rule="tracked"))
    base, classifier = split_suite(suite)
    if classifier:
        opts = dict(opts, classifier=classifier)
    if _is_lab(suite):
        stop_rule = "tracked" if base == LAB_SUITES["tracked"] else "any"
        cfg = EpisodeConfig(world=world, scenario=scenario, seed=seed, max_actions=opts["max_actions"],
                            max_time=opts["max_time"], stop_when_all_found=True, confirmation=confirmation,
                            stop_rule=stop_rule)
    elif base == GEN_SUITE:
        cfg = EpisodeConfig(world=world, scenario=scenario, seed=seed, max_actions=opts["gen_max_actions"],
                            max_time=opts["gen_max_time"], stop_when_all_found=True, confirmation=confirmation,
                            stop_rule="tracked")
    else:
        cfg = EpisodeConfig(world=world, scenario=scenario, seed=seed, max_actions=10_000,
                            max_time=opts["airport_budget"], stop_when_all_found=False, confirmation=confirmation)
    cfg.min_support = int(opts.get("min_support", 1))
    cfg.conf_thresh = float(opts.get("conf_thresh", 0.35))
    cfg.sim = opts.get("sim") or None
    cfg.window = WindowConfig.from_mapping(opts.get("window")) if opts.get("window") else None
    result = run_episode(cfg, make_pipeline(opts), make_policy(policy, scenario, seed, opts), record_steps=False,
                         record_snapshots=bool(opts.get("record_snapshots")))
    d = result.to_dict()
    d.update(suite=suite, key=run_key(suite, world, scenario, policy, seed), **world_split(world, opts.get("split")))
    return d


def world_split(world: str, split: Optional[str] = None) -> Dict[str, Any]:
    """Where a world comes from, for every results.jsonl line: ``split`` (``open`` for a shipped world,
    else the generated split its seed lies in), ``split_seeds`` [first, last] of that split (None for an
    open world), ``family`` and ``world_seed`` (None for an open world)."""
    parsed = worldgen.parse_world_name(world)
    if parsed is None:
        return {"split": OPEN_SPLIT, "split_seeds": None, "family": None, "world_seed": None}
    family, seed = parsed
    cfg = worldgen.load_worldgen_config()
    name = next((k for k, (a, b) in cfg.splits.items() if a <= seed <= b), split or "none")
    rng = cfg.splits.get(name)
    return {"split": name, "split_seeds": list(rng) if rng else None, "family": family, "world_seed": seed}


def suite_set(suite: str) -> set:
    """The suites a ``--suite`` value runs (``all``: lab, airport, gen; ``gen+airport``: those two)."""
    return {"lab", "airport", GEN_SUITE} if suite == "all" else set(suite.split("+"))


def plan_jobs(args) -> List[Tuple[str, str, str, str, int]]:
    jobs = []
    first = int(getattr(args, "first_seed", 0))
    dets = deterministic_names({"compare_presets": getattr(args, "compare_presets", None)})
    suites = suite_set(args.suite)
    if "lab" in suites:
        for rule in args.lab_stop_rules:
            for policy in dets:
                for world in args.worlds or LAB_WORLDS:
                    for scenario in args.scenarios:
                        for seed in range(first, first + args.seeds):
                            jobs.append((LAB_SUITES[rule], world, scenario, policy, seed))
        for classifier in compared_classifiers(getattr(args, "classifier", None),
                                               getattr(args, "compare_classifiers", None)):
            for rule in args.lab_stop_rules:
                for world in args.worlds or LAB_WORLDS:
                    for scenario in args.scenarios:
                        for seed in range(first, first + args.seeds):
                            jobs.append((suite_name(LAB_SUITES[rule], classifier), world, scenario, "deterministic",
                                         seed))
    if "airport" in suites:
        for seed in range(first, first + args.airport_seeds):
            learned = [p for p in LEARNED_POLICIES if getattr(args, p + "_model", None)]
            for policy in tuple(dets) + AIRPORT_POLICIES[1:] + tuple(learned):
                for scenario in (args.scenarios if policy in tuple(dets) + LEARNED_POLICIES else ("-",)):
                    jobs.append(("airport", "airport_terminal", scenario, policy, seed))
    split = getattr(args, "split", None)
    if GEN_SUITE in suites and split:
        families = list(getattr(args, "families", None) or worldgen.load_worldgen_config().families)
        baseline_families = set(getattr(args, "baseline_families", None) or ())
        names = worldgen.split_world_names(split, families, int(getattr(args, "worlds_per_family", 10)))
        # world seed by world seed, every family each time: a campaign stopped early has all families
        names.sort(key=lambda w: (worldgen.parse_world_name(w)[1], families.index(worldgen.parse_world_name(w)[0])))
        gen_jobs = []
        for world in names:
            family = worldgen.parse_world_name(world)[0]  # type: ignore[index]
            for seed in range(first, first + int(getattr(args, "gen_seeds", 1))):
                for policy in dets:
                    for scenario in args.scenarios:
                        gen_jobs.append((GEN_SUITE, world, scenario, policy, seed))
                if family in baseline_families:
                    for policy in BASELINES:
                        gen_jobs.append((GEN_SUITE, world, "-", policy, seed))
        jobs += gen_jobs  # after the lab / airport suites, world seed by world seed
    return jobs


def load_done(path: str) -> Dict[str, Dict[str, Any]]:
    """Finished runs of an earlier (maybe interrupted) campaign, by run key."""
    return {rec["key"]: rec for rec in read_jsonl(path)}


def _is_lab(suite: str) -> bool:
    return split_suite(suite)[0] in LAB_SUITES.values()


def classifier_comparison(records: List[Dict[str, Any]], main_classifier: str,
                          compare: Optional[List[str]] = None, policy: str = "deterministic") -> Dict[str, Any]:
    """Issue 5's lab goals per leg classifier preset: ``out[suite][classifier]`` for the base lab suites.

    The main ``--classifier``'s runs are the base suites (``lab``, ``lab_tracked``), a compared preset's
    the suites ``lab~<preset>``; only ``policy`` (the main policy preset) is compared. Per row, with the
    suite's own rule (``any`` for ``lab``, ``tracked`` for ``lab_tracked``): actions to the first
    detection / confirmation per scenario (lab worlds with people; ``never`` = runs without one),
    whether DANGER needs fewer on average, (world, seed) pairs where DANGER and DISCOVER chose the same
    first action, the fraction of runs with people where every person was found (overall and the
    lowest (world, scenario)); and under both rules the false people per run (both scenarios) in the
    worlds of :data:`GOAL_FP_WORLDS` and over all lab worlds.
    """
    out: Dict[str, Any] = {}
    for rule, base in LAB_SUITES.items():
        for classifier in [main_classifier] + compared_classifiers(main_classifier, compare):
            suite = suite_name(base, None if classifier == main_classifier else classifier)
            rs = [r for r in records if r["suite"] == suite and r["policy"] == policy]
            if not rs:
                continue
            row: Dict[str, Any] = {"runs": len(rs), "rule": rule}
            with_people = [r for r in rs if r["n_true_people"] > 0]
            for scenario in SCENARIOS:
                firsts = [metrics.actions_to_first(r, rule) for r in with_people if r["scenario"] == scenario]
                row[scenario] = dict(metrics.mean_std([f for f in firsts if not np.isnan(f)]), runs=len(firsts),
                                     never=sum(1 for f in firsts if np.isnan(f)))
            a, b = row["DANGER"]["mean"], row["DISCOVER"]["mean"]
            row["danger_fewer"] = None if np.isnan(a) or np.isnan(b) else bool(a < b)
            by = {(r["world"], r["seed"], r["scenario"]): r.get("action_names") or [] for r in rs}
            pairs = [(by[(w, sd, "DANGER")], by[(w, sd, "DISCOVER")]) for (w, sd, sc) in sorted(by)
                     if sc == "DANGER" and (w, sd, "DISCOVER") in by]
            row["same_first"] = {"pairs": len(pairs), "first_identical": sum(1 for x, y in pairs if x[:1] == y[:1])}
            found_key = metrics.RULE_KEYS[rule]["found"]
            all_found: Dict[Tuple[str, str], List[bool]] = {}
            for r in with_people:
                all_found.setdefault((r["world"], r["scenario"]), []).append(
                    len(set(r[found_key])) >= r["n_true_people"])
            flat = [v for vs in all_found.values() for v in vs]
            row["all_found"] = float(np.mean(flat)) if flat else float("nan")
            if all_found:
                (w, sc), vs = min(sorted(all_found.items()), key=lambda kv: float(np.mean(kv[1])))
                row["all_found_lowest"] = {"world": w, "scenario": sc, "fraction": float(np.mean(vs))}
            fp: Dict[str, Dict[str, Dict[str, float]]] = {}
            for fp_rule in RULES:
                key = metrics.RULE_KEYS[fp_rule]["false_people"]
                per = {w: metrics.mean_std([r[key] for r in rs if r["world"] == w]) for w in GOAL_FP_WORLDS}
                per["all"] = metrics.mean_std([r[key] for r in rs])
                fp[fp_rule] = per
            row["false_people"] = fp
            out.setdefault(base, {})[classifier] = row
    return out


def classifier_table(comparison: Dict[str, Any], main_classifier: str) -> List[str]:
    """Markdown lines of :func:`classifier_comparison` (one table per lab suite, a row per preset)."""
    lines: List[str] = []
    for rule, base in LAB_SUITES.items():
        rows = comparison.get(base)
        if not rows:
            continue
        what = "detection" if rule == "any" else "confirmed person"
        lines += ["Suite `%s` (%s rule for actions and all found; false people per run, both scenarios, under the "
                  "thesis / tracked rule):" % (base, rule), "",
                  "| leg classifier | runs | actions to 1st %s: DANGER | DISCOVER | DANGER fewer | same 1st "
                  "action | all found (lowest) | false people %s | false people %s | false people, all worlds |"
                  % (what, GOAL_FP_WORLDS[0].replace("lab_", ""), GOAL_FP_WORLDS[1].replace("lab_", "")),
                  "|---|---:|---|---|---|---|---|---|---|---|"]
        for classifier, row in rows.items():
            low = row.get("all_found_lowest")
            fp = row["false_people"]
            lines.append("| %s%s | %d | %s (%d never) | %s (%d never) | %s | %d / %d | %s (%s) | %s | %s | %s |" % (
                classifier, " (main)" if classifier == main_classifier else "", row["runs"],
                _fmt(row["DANGER"]), row["DANGER"]["never"], _fmt(row["DISCOVER"]), row["DISCOVER"]["never"],
                "-" if row["danger_fewer"] is None else ("yes" if row["danger_fewer"] else "**no**"),
                row["same_first"]["first_identical"], row["same_first"]["pairs"],
                "-" if np.isnan(row["all_found"]) else "%.0f%%" % (100 * row["all_found"]),
                "-" if not low else "%.0f%% %s/%s" % (100 * low["fraction"], low["world"].replace("lab_", ""),
                                                      low["scenario"]),
                " / ".join(_fmt(fp[r][GOAL_FP_WORLDS[0]]) for r in RULES),
                " / ".join(_fmt(fp[r][GOAL_FP_WORLDS[1]]) for r in RULES),
                " / ".join(_fmt(fp[r]["all"]) for r in RULES)))
        lines.append("")
    return lines


def summarize(records: List[Dict[str, Any]]) -> Dict[str, Any]:
    """Per (suite, world, scenario, policy): the metrics under both rules (``configs[key][rule]``);
    the 6.4.8 correlation (suite ``lab``, thesis rule) and the DANGER / DISCOVER first-detection
    comparison (``first_detection[suite][scenario]``, lab worlds with people, the suite's own rule)."""
    groups: Dict[str, List[Dict[str, Any]]] = {}
    for r in records:
        groups.setdefault("%s/%s/%s/%s" % (r["suite"], r["world"], r["scenario"], r["policy"]), []).append(r)
    out: Dict[str, Any] = {"configs": {}, "first_detection": {}}
    for key, rs in sorted(groups.items()):
        out["configs"][key] = {rule: metrics.summarize_config(rs, rule) for rule in RULES}
        if rs[0]["suite"] == "airport":
            for rule in RULES:
                found_key = metrics.RULE_KEYS[rule]["found"]
                split = {}
                for name, pick in (("walking", True), ("not_walking", False)):
                    fr = []
                    for r in rs:
                        walk = set(r.get("walking_ids") or [])
                        ids = [i for i in range(r["n_true_people"]) if (i in walk) == pick]
                        if ids:
                            fr.append(len(set(r[found_key]) & set(ids)) / float(len(ids)))
                    split[name] = metrics.mean_std(fr)
                out["configs"][key][rule]["fraction_by_motion"] = split
    for scenario in SCENARIOS:
        pairs = [p for r in records if r["suite"] == "lab" and r["policy"] == "deterministic"
                 and r["scenario"] == scenario for p in r["distance_confidence"]]
        out["correlation_" + scenario] = metrics.distance_confidence_correlation(pairs)
    for rule, suite in LAB_SUITES.items():
        for policy in sorted({r["policy"] for r in records if r["suite"] == suite}):
            per: Dict[str, Any] = {}
            for scenario in SCENARIOS:
                rs = [r for r in records if r["suite"] == suite and r["policy"] == policy and r["scenario"] == scenario
                      and r["n_true_people"] > 0]
                firsts = [metrics.actions_to_first(r, rule) for r in rs]
                per[scenario] = dict(metrics.mean_std([f for f in firsts if not np.isnan(f)]), runs=len(rs),
                                     never=sum(1 for f in firsts if np.isnan(f)),
                                     by_run={"%s/%s" % (r["world"], r["seed"]): f for r, f in zip(rs, firsts)
                                             if not np.isnan(f)})
            if any(per[sc]["runs"] for sc in SCENARIOS):
                out["first_detection"].setdefault(suite, {})[policy] = dict(per, rule=rule)
            # do the scenarios behave differently at all? same world and seed, same action sequence?
            by = {(r["world"], r["seed"], r["scenario"]): r.get("action_names") or [] for r in records
                  if r["suite"] == suite and r["policy"] == policy}
            pairs = [(by[(w, sd, "DANGER")], by[(w, sd, "DISCOVER")]) for (w, sd, sc) in by
                     if sc == "DANGER" and (w, sd, "DISCOVER") in by]
            if pairs:
                out.setdefault("same_actions", {}).setdefault(suite, {})[policy] = {
                    "pairs": len(pairs), "identical": sum(1 for a, b in pairs if a == b),
                    "first_identical": sum(1 for a, b in pairs if a[:1] == b[:1])}
    gen = gen_report.summarize_gen(records)
    if gen:
        out["gen"] = gen
    out["airport_seeds"] = sorted({int(r["seed"]) for r in records if r["suite"] == "airport"})
    return out


def plot(summary: Dict[str, Any], records: List[Dict[str, Any]], out_dir: str) -> List[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    confs = summary["configs"]
    lab_rows = [(rule, suite, policy) for rule, suite in LAB_SUITES.items()
                for policy in sorted({k.split("/")[3] for k in confs if k.startswith(suite + "/")})]
    if lab_rows:
        worlds = [w for w in LAB_WORLDS if any("/%s/" % w in k for k in confs)]
        fig, axes = plt.subplots(len(lab_rows), 3, figsize=(16, 4 * len(lab_rows)), squeeze=False)
        x = np.arange(len(worlds))
        for row, (rule, suite, policy) in enumerate(lab_rows):
            for i, scenario in enumerate(SCENARIOS):
                ss = [confs.get("%s/%s/%s/%s" % (suite, w, scenario, policy), {}).get(rule, {}) for w in worlds]
                acc = [s.get("accuracy", np.nan) for s in ss]
                fp = [s.get("false_people", {}).get("mean", np.nan) for s in ss]
                first = [s.get("actions_to_first_detection", {}).get("mean", np.nan) for s in ss]
                for ax, v in zip(axes[row], (acc, fp, first)):
                    ax.bar(x + (i - 0.5) * 0.38, v, 0.38, label=scenario)
            for ax, title in zip(axes[row], ("accuracy (Eq 6.1)", "false people per run", "actions to 1st detection")):
                ax.set_xticks(x)
                ax.set_xticklabels([w.replace("lab_", "") for w in worlds], rotation=30, ha="right")
                ax.set_title("%s - %s, %s rule, %s" % (title, suite, rule, policy), fontsize=9)
                ax.legend()
        fig.tight_layout()
        p = os.path.join(out_dir, "lab_accuracy.png")
        fig.savefig(p, dpi=80)
        plt.close(fig)
        paths.append(p)
    air = {k: v for k, v in confs.items() if k.startswith("airport/")}
    if air:
        fig, ax = plt.subplots(figsize=(8, 4))
        names = sorted(air)
        x = np.arange(len(names))
        for i, rule in enumerate(RULES):
            means = [air[k][rule]["fraction_found"]["mean"] for k in names]
            stds = [air[k][rule]["fraction_found"]["std"] for k in names]
            ax.bar(x + (i - 0.5) * 0.38, means, 0.38, yerr=stds, capsize=4,
                   label="found, any detection (thesis)" if rule == "any" else "confirmed, tracked rule")
        ax.set_xticks(x)
        ax.set_xticklabels([k.split("/", 2)[2].replace("/", "\n") for k in names])
        ax.set_ylabel("fraction of the people")
        ax.set_title("airport_terminal, fixed sim-time budget (mean +- std over seeds)")
        ax.legend(fontsize=8)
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


def _range(ms: Dict[str, float], digits: int = 3) -> str:
    if ms is None or np.isnan(ms.get("mean", np.nan)):
        return "-"
    return "%.*f +- %.*f [%.*f, %.*f]" % (digits, ms["mean"], digits, ms["std"], digits, ms["min"], digits, ms["max"])


def _paired_text(diff: Dict[str, float], label: str, unit: str, digits: int) -> str:
    """"; <label> +d [95% CI lo, hi] over n <unit>[, not distinguishable]" ("" with fewer than 2 pairs)."""
    if diff["n"] < 2:
        return ""
    spans_zero = diff["low"] <= 0 <= diff["high"]
    return "; %s %+.*f [95%% CI %+.*f, %+.*f] over %d %s%s" % (
        label, digits, diff["mean"], digits, diff["low"], digits, diff["high"], diff["n"], unit,
        ", not distinguishable" if spans_zero else "")


def _beyond_zero(diff: Dict[str, float], below: bool) -> bool:
    """The paired interval lies below (``below``) / above zero; True without an interval (< 2 pairs)."""
    if diff["n"] < 2:
        return True
    return diff["high"] < 0 if below else diff["low"] > 0


def goal_checks(summary: Dict[str, Any]) -> List[Tuple[str, str, Optional[bool]]]:
    """Issue 5's goals, measured: (goal, measured value, met?) per suite / rule / deterministic variant."""
    confs = summary["configs"]
    out: List[Tuple[str, str, Optional[bool]]] = []
    for rule, suite in LAB_SUITES.items():
        policies = sorted({k.split("/")[3] for k in confs if k.startswith(suite + "/")})
        for policy in policies:
            lab = {k: v[rule] for k, v in confs.items() if k.startswith(suite + "/") and k.split("/")[3] == policy}
            tag = "suite `%s`, %s rule, %s" % (suite, rule, policy)
            af = [(k, v["all_found_fraction"], v["runs"]) for k, v in lab.items() if v["n_true_people"] > 0]
            if af:
                # the issue's wording: the share of the runs (of the configurations with people), per scenario;
                # the lowest single configuration is reported beside it
                pooled = {}
                for sc in SCENARIOS:
                    rows = [(f, n) for k, f, n in af if k.split("/")[2] == sc]
                    if rows:
                        pooled[sc] = sum(f * n for f, n in rows) / float(sum(n for _, n in rows))
                worst = min(af, key=lambda kv: kv[1])
                out.append(("lab: all people found in >= 95%% of runs, both scenarios (%s)" % tag,
                            "%s of the runs with people; lowest configuration %.0f%% (%s)" % (
                                ", ".join("%s %.0f%%" % (sc, 100 * f) for sc, f in pooled.items()),
                                100 * worst[1], "/".join(worst[0].split("/")[1:3])),
                            all(f >= 0.95 for f in pooled.values())))
            for w in ("lab_only_obstacles", "lab_occlusion_object"):
                keys = ["%s/%s/%s/%s" % (suite, w, sc, policy) for sc in SCENARIOS]
                keys = [k for k in keys if k in lab]
                if keys:
                    out.append(("lab: zero false people in %s (%s)" % (w, tag), "mean per run: " + ", ".join(
                        "%s %.2f" % (k.split("/")[2], lab[k]["false_people"]["mean"]) for k in keys),
                        all(lab[k]["false_people"]["mean"] == 0 for k in keys)))
            fd = summary.get("first_detection", {}).get(suite, {}).get(policy)
            if fd and all(fd[sc]["runs"] for sc in SCENARIOS):
                a, b = fd["DANGER"]["mean"], fd["DISCOVER"]["mean"]
                # paired by (world, seed): both scenarios start from the same world draw
                diff = metrics.paired_difference(fd["DANGER"].get("by_run") or {}, fd["DISCOVER"].get("by_run") or {})
                paired = _paired_text(diff, "paired DANGER - DISCOVER", "runs", 2)
                out.append(("lab: DANGER reaches its first detection in fewer actions than DISCOVER (%s)" % tag,
                            "DANGER %.2f +- %.2f vs DISCOVER %.2f +- %.2f actions (%d / %d runs)%s"
                            % (a, fd["DANGER"]["std"], b, fd["DISCOVER"]["std"], fd["DANGER"]["runs"],
                               fd["DISCOVER"]["runs"], paired),
                            # met = fewer on average, and the paired interval below zero when there is one
                            bool(a < b and _beyond_zero(diff, below=True))))
    air = {k: v for k, v in confs.items() if k.startswith("airport/")}
    for rule in RULES:
        det = {k: v[rule]["fraction_found"] for k, v in air.items() if k.split("/")[3].startswith("deterministic")}
        base = {k: v[rule]["fraction_found"] for k, v in air.items()
                if k.split("/")[3] in ("static", "random", "nearest")}
        if not det or not base:
            continue
        best = max(base.items(), key=lambda kv: kv[1]["mean"])
        by_seed = {k: v[rule].get("fraction_found_by_seed") or {} for k, v in air.items()}
        for k, v in sorted(det.items()):
            diff = metrics.paired_difference(by_seed[k], by_seed[best[0]])
            paired = _paired_text(diff, "paired difference", "seeds", 3)
            out.append(("airport: fraction of people %s higher than every baseline (%s rule, %s %s)"
                        % ("found" if rule == "any" else "confirmed", rule, k.split("/")[3], k.split("/")[2]),
                        "%.3f +- %.3f; best baseline %s %.3f +- %.3f%s" % (
                            v["mean"], v["std"], best[0].split("/")[3], best[1]["mean"], best[1]["std"], paired),
                        # met = higher, and by more than the paired 95 % interval when there is one
                        bool(v["mean"] > best[1]["mean"] and _beyond_zero(diff, below=False))))
    return out


DEFAULT_SECTION = "Experiments (thesis chapter 6)"
"""Title of the docs/RESULTS.md section ``run_experiments`` rewrites (``--section`` picks another)."""


def detection_description(opts: Dict[str, Any]) -> str:
    """How the runs detected people, for the report: model and which scan it saw."""
    if opts.get("pipeline"):
        return "pipeline `%s` (config/perception.yaml, perception/pipeline.py: what the robot runs)" % opts["pipeline"]
    if opts["detection"] == "template":
        return "template (leg classifier pairs, no network)"
    where = ("on the leg classifier's scan_likely (the thesis' hybrid \"pre-processing + DR-SPAAM\")"
             if opts.get("hybrid", True) else "on the raw scan (\"DR-SPAAM only\", `--raw`)")
    return "drspaam (%s) %s" % (opts["checkpoint"], where)


PRESET_NOTES: Dict[str, str] = {
    "social": "= Table 5.23 (approach 3.6 m, random step 1.0 m) + map-aware goals (future work 7.2)",
    "table_5_23": "= Table 5.23 exactly, goals not checked against the map",
    "thesis_examples": "= the worked examples of 5.6.3 (approach 1.2 m, random step 0.5 m)",
    "social_saturating": "= social with the saturating group utility (not thesis), so that the scenario "
                         "priorities of Eq 5.8 can change the choice",
    "social_confirm": "= social, and in DANGER a detected person not yet confirmed by the tracked rule is "
                      "approached first (not thesis: DANGER works on the people it has seen)",
    "social_confirm_view": "= social, and in both scenarios, while detected people are unconfirmed, a hop of 1 m to "
                           "the feasible pose that sees most of them again (not thesis: for crowds)",
    "social_confirm_auto": "= social_confirm while fewer than 6 detected people are unconfirmed, social_confirm_view "
                           "(both scenarios) from 6 on (not thesis: one person at a time, or the re-viewing hop in a "
                           "crowd)",
}
"""One line per policy preset for the report (what it changes)."""


def footprint_description(c: Dict[str, Any]) -> str:
    """Occlusion, the footprint veto and the field-of-view margin of the tracked rule, as sentences ('' when off)."""
    text = ""
    if c.get("occlusion_margin", 0) > 0:
        text += (" A window counts as in view only if its median scan's beam towards the track did not return "
                 ">= %.2f m before it (hidden behind something is not missed; `--confirm occlusion_margin=0`: "
                 "occlusion ignored)." % c["occlusion_margin"])
    if c.get("fov_margin", 0) > 0:
        text += (" The detection that completes these is >= %.2f rad inside the edge of the field of view."
                 % c["fov_margin"])
    if c.get("min_footprint_share", 0) > 0 or c.get("min_footprint_views", 0) > 0:
        leg = ""
        if c.get("max_leg_radius", 0) > 0:
            leg = (" or one leg with the other hidden (a round outline whose fitted circle has a radius of %.3f-%.3f m)"
                   % (c["min_leg_radius"], c["max_leg_radius"]))
        pair = (" over a circle of radius >= %.3f m" % c["min_pair_radius"]) if c.get("min_pair_radius", 0) > 0 else ""
        text += (" Footprint veto (perception/footprint.py): of the track's views with a measured outline (circle-fit "
                 "RMS in the window's median scan), >= %.0f%% look like two legs (RMS %.3f-%.3f m%s)%s, unless the track "
                 "moved > %.2f m." % (100 * c["min_footprint_share"], c["min_footprint_rms"], c["max_footprint_rms"],
                                      pair, leg, c["moving_spread"]))
        if c.get("min_footprint_views", 0) > 0:
            text += " A still track needs >= %d measured views." % c["min_footprint_views"]
        text += (" (The veto's thresholds, the leg radius band, the pair radius, the occlusion margin and the margin "
                 "were chosen on scratch lab runs of seeds 0-5 and 10-15; `--first-seed 20` checks them on fresh seeds, `--confirm min_footprint_share=0 "
                 "fov_margin=0` switches the veto and the margin off, `--confirm max_leg_radius=0` the leg band.)")
    else:
        text += (" No footprint veto (config/policy.yaml min_footprint_share 0, chosen on the tune range: with this "
                 "detector it rejected real people and no false one; `--confirm min_footprint_share=0.34` switches the "
                 "earlier veto on).")
    return text


def budget_steps(budget: int) -> List[int]:
    """The action budgets of the budget table: 5, 10, 15, 20, then every 10 up to ``budget`` (and ``budget``)."""
    steps = [k for k in (5, 10, 15) if k < budget] + list(range(20, budget, 10)) + [int(budget)]
    return sorted(set(k for k in steps if k >= 1))


def window_description(w: Optional[Dict[str, Any]]) -> str:
    """How the campaign's windows merged their detections (config/policy.yaml ``window``), as a sentence."""
    if not w:
        return ""
    if w.get("merge") != "track":
        return (" Window people: detections merged greedily within %.2f m (the thesis' radius merge)."
                % w["merge_radius"])
    pos = ("at its latest detection when it moved in the window (tracker's moving flag, or its detections spread "
           "over > %.2f m)" % w["moving_spread"]) if w.get("moving_position") == "last" else "at its mean"
    flag = ("" if not np.isfinite(float(w.get("flag_spread", np.inf))) else
            "; a track spread over > %.2f m is flagged moving" % float(w["flag_spread"]))
    return (" Window people (config/policy.yaml `window`): one entry per pipeline track id, %s%s, then merged "
            "greedily within %.2f m (`--window merge=radius`: the thesis' radius merge)." % (pos, flag,
                                                                                               w["merge_radius"]))


def navigation_description() -> str:
    """The simulated navigation every run used (code defaults = config/navigation.yaml), as a sentence."""
    from social_active_perception.navigation.follower import TIAGO_LIMITS, FollowerConfig
    from social_active_perception.navigation.planner import PlannerConfig

    p, f = PlannerConfig(), FollowerConfig()
    return (" Navigation (navigation/executor.py, as `nav_server_node`): A* on the map inflated by %.2f m; the obstacle "
            "stop sweeps a %.3f m disc over the %d-beam median of the scan; after %.1f s blocked, up to %d replans "
            "with the scan points off the map (people) as %.2f m obstacles; near scan points off the map the forward "
            "speed is capped at %.2f m/s + %.2f m/s^2 x clearance / %.1f m/s (it can brake before a person beside it "
            "steps in); goals >= %.2f m from map obstacles (config/policy.yaml `goal_clearance`)."
            % (p.robot_radius, f.footprint_radius + f.side_margin, int(f.scan_median_window), p.replan_after,
               p.max_replans, p.scan_obstacle_radius, f.people_creep_speed, TIAGO_LIMITS.a_max * f.decel_fraction,
               f.people_speed, _policy_goal_clearance()))


def _policy_goal_clearance() -> float:
    from social_active_perception.policy import load_policy_config

    return float(load_policy_config().goal_clearance)


def results_markdown(summary: Dict[str, Any], command: str, opts: Dict[str, Any], images: List[str],
                     section: str = DEFAULT_SECTION, md_dir: Optional[str] = None) -> str:
    """The Markdown section of a campaign; ``images`` are linked relative to ``md_dir`` (default docs/)."""
    confs = summary["configs"]
    c = opts["confirmation"]
    lines = ["## " + section, "",
             "Produced by `%s` (%s). Detection: %s, leg classifier preset %s, policy preset %s, detection threshold "
             "%.2f. Tracked rule (config/policy.yaml `confirmation`): a person is confirmed once a map-frame track "
             "(one-to-one, gate %.2f m) was detected in >= %d perception windows, from robot positions >= %.2f m "
             "apart, with median confidence >= %.2f and in >= %.0f%% of the windows it was in the field of view."
             % (command, time.strftime("%Y-%m-%d"), detection_description(opts),
                opts["classifier"], opts["policy_preset"], opts["conf_thresh"], c["gate"], c["min_snapshots"],
                c["min_baseline"], c["min_median_confidence"], 100 * c["min_hit_ratio"]) + footprint_description(c)
             + window_description(opts.get("window")) + navigation_description(),
             ""]
    checks = goal_checks(summary)
    if checks:
        lines += ["### Goals of issue 5, as measured by this run", "", "| goal | measured | met |", "|---|---|---|"]
        for goal, value, ok in checks:
            lines.append("| %s | %s | %s |" % (goal, value, "-" if ok is None else ("yes" if ok else "**no**")))
        lines.append("")
    rows17 = issue17_rows(summary, opts)
    if rows17:
        lines += ["### Goals of issue 17, as measured by this run", "",
                  "| goal | measured | 95% CI | split | met |", "|---|---|---|---|---|"]
        for r in rows17:
            lines.append("| %s | %s | %s | %s | %s |" % (r["goal"], r["value"], r["ci"], r["split"],
                                                         "-" if r["met"] is None else ("yes" if r["met"] else "**no**")))
        lines.append("")
    if summary.get("gen"):
        lines += gen_report.gen_markdown(summary["gen"], lambda p: preset_of(p, opts))
        lines += gen_report.presets_table(summary["gen"], lambda p: preset_of(p, opts), PRESET_NOTES)
        lines += gen_report.budget_markdown(summary.get("gen_budget") or {}, gen_report.split_label(summary["gen"]),
                                            opts["policy_preset"])
        lines += gen_report.rescore_markdown(summary.get("gen_rescore") or {}, gen_report.split_label(summary["gen"]))
        lines += attribution.attribution_markdown(summary.get("gen_attribution") or {},
                                                  gen_report.split_label(summary["gen"]))
    for rule, suite in LAB_SUITES.items():
        lab = {k: v for k, v in confs.items() if k.startswith(suite + "/")}
        if not lab:
            continue
        other = "tracked" if rule == "any" else "any"
        if rule == "any":
            lines += ["### Lab configurations (6.2), deterministic policy - thesis definition", "",
                      "Suite `lab`: a run stops when every person was detected once (thesis 6: \"stopped after the "
                      "robot has detected all people\") or after %d actions. *found*, *accuracy*, *false people*, "
                      "*actions* use the thesis rule; the last two columns score the same runs with the tracked rule."
                      % opts["max_actions"], ""]
        else:
            lines += ["### Lab configurations (6.2), deterministic policy - tracked (confirmed) definition", "",
                      "Suite `lab_tracked`: a run stops when every person was confirmed or after %d actions. *found*, "
                      "*accuracy*, *false people*, *actions* use the tracked rule; the last two columns score the same "
                      "runs with the thesis rule." % opts["max_actions"], ""]
        lines += ["| world | scenario | policy preset | runs | people | found | all found | accuracy Eq 6.1 | "
                  "false people | actions to 1st | actions to max | actions total | sim time s | found (%s) | "
                  "false people (%s) |" % (other, other),
                  "|---|---|---|---:|---:|---|---:|---:|---|---|---|---|---|---|---|"]
        for k, both in lab.items():
            _, world, scenario, policy = k.split("/")
            s, o = both[rule], both[other]
            af = "-" if np.isnan(s["all_found_fraction"]) else "%.0f%%" % (100 * s["all_found_fraction"])
            lines.append("| %s | %s | %s | %d | %d | %s | %s | %.2f | %s | %s | %s | %s | %s | %s | %s |" % (
                world, scenario, preset_of(policy, opts), s["runs"], s["n_true_people"], _fmt(s["people_found"]), af,
                s["accuracy"],
                _fmt(s["false_people"]), _fmt(s["actions_to_first_detection"]), _fmt(s["actions_to_max_people"]),
                _fmt(s["actions_total"]), _fmt(s["sim_time_s"], 1), _fmt(o["people_found"]), _fmt(o["false_people"])))
        lines.append("")
        objs: Dict[str, int] = {}
        for both in lab.values():
            for kind, n in both[rule]["false_people_objects"].items():
                objs[kind] = objs.get(kind, 0) + n
        if objs:
            lines.append("- false people (%s rule) of all runs of this suite, by the obstacle within 0.5 m: %s" % (
                rule, ", ".join("%s %d" % kv for kv in sorted(objs.items(), key=lambda kv: -kv[1]))))
        for policy, sa in sorted(summary.get("same_actions", {}).get(suite, {}).items()):
            lines.append("- preset %s: DANGER and DISCOVER chose the same first action in %d of %d (world, seed) "
                         "pairs and the same whole action sequence in %d" % (
                             preset_of(policy, opts), sa["first_identical"], sa["pairs"], sa["identical"]))
        for policy, fd in sorted(summary.get("first_detection", {}).get(suite, {}).items()):
            lines.append("- actions to the first %s, lab worlds with people, suite `%s`, preset %s: DANGER %s "
                         "(%d runs, %d never), DISCOVER %s (%d runs, %d never)" % (
                             "detection" if rule == "any" else "confirmed person", suite, preset_of(policy, opts),
                             _fmt(fd["DANGER"]), fd["DANGER"]["runs"], fd["DANGER"]["never"], _fmt(fd["DISCOVER"]),
                             fd["DISCOVER"]["runs"], fd["DISCOVER"]["never"]))
        if rule == "any":
            for scenario in SCENARIOS:
                cc = summary.get("correlation_" + scenario, {})
                lines.append("- distance-confidence correlation (6.4.8), %s: r = %.3f over %d detections, fit "
                             "confidence = %.4f * d + %.4f (thesis Table 6.1: r = %s)" % (
                                 scenario, cc.get("correlation", np.nan), cc.get("n", 0), cc.get("slope", np.nan),
                                 cc.get("intercept", np.nan), "-0.341" if scenario == "DANGER" else "-0.350"))
        lines.append("")
    comparison = summary.get("classifier_comparison")
    if comparison:
        lines += ["### Leg classifier presets compared (lab suites, same worlds, scenarios and seeds)", "",
                  "The policy's LIKELY / UNDEFINED points come from the leg classifier (perception/leg_classifier.py "
                  "`PRESETS`), so its preset decides which groups DANGER and DISCOVER weigh (Eq 5.8, 5.12). Each "
                  "preset below ran the lab suites with policy preset %s; *(main)* is `--classifier`, whose runs are "
                  "the tables above. *same 1st action*: (world, seed) pairs where DANGER and DISCOVER chose the "
                  "same first action.%s" % (
                      opts["policy_preset"],
                      "" if opts.get("hybrid", True) or opts["detection"] == "template" else
                      " Detection runs on the raw scan (`--raw`), so the preset changes only the policy's points "
                      "and hence where the robot drives; the false people differ through the viewpoints."), ""]
        lines += classifier_table(comparison, opts["classifier"])
    air = {k: v for k, v in confs.items() if k.startswith("airport/")}
    if air:
        lines += ["### Airport terminal, %.0f s of sim time per run" % opts["airport_budget"], "",
                  "Same seeds for every policy; mean +- std [min, max] over seeds. Per perception window, detections "
                  "are matched to ground-truth people one to one (Hungarian, 0.5 m); with the tracked rule only "
                  "confirmed detections take part.", "",
                  "| policy | scenario | runs | people in world | fraction found (thesis rule) | false people (thesis) | "
                  "fraction confirmed (tracked rule) | false people (tracked) | confirmed: walking / not walking | "
                  "actions | distance m |",
                  "|---|---|---:|---:|---|---|---|---|---|---|---|"]
        for k, both in air.items():
            _, _, scenario, policy = k.split("/")
            a, t = both["any"], both["tracked"]
            motion = t.get("fraction_by_motion", {})
            lines.append("| %s | %s | %d | %d | %s | %s | %s | %s | %s / %s | %s | %s |" % (
                policy if not policy.startswith("deterministic") else "deterministic (%s)" % preset_of(policy, opts),
                scenario, a["runs"], a["n_true_people"], _range(a["fraction_found"]), _fmt(a["false_people"], 1),
                _range(t["fraction_found"]), _fmt(t["false_people"], 1),
                "%.3f" % motion["walking"]["mean"] if "walking" in motion else "-",
                "%.3f" % motion["not_walking"]["mean"] if "not_walking" in motion else "-",
                _fmt(a["actions_total"], 1), _fmt(a["distance_m"], 1)))
        lines.append("")
        lines.append("- budget use per run (mean): " + "; ".join(
            "%s%s %.1f perception windows, %.1f m driven, %.2f people confirmed per window" % (
                ("deterministic " + preset_of(k.split("/")[3], opts)) if k.split("/")[3].startswith("deterministic")
                else k.split("/")[3],
                "" if k.split("/")[2] == "-" else " " + k.split("/")[2], v["any"]["actions_total"]["mean"] + 1,
                v["any"]["distance_m"]["mean"],
                v["tracked"]["people_found"]["mean"] / (v["any"]["actions_total"]["mean"] + 1))
            for k, v in air.items()))
        lines.append("")
    lines += ["How to read these numbers:",
              "- Two definitions of a detected person, on the same runs. *Thesis rule*: one window with a detection "
              "(confidence >= %.2f) within 0.5 m of the person, Eq 6.2; false people = distinct places (0.5 m) of "
              "detections that matched nobody. *Tracked rule*: the same, counting only detections of confirmed "
              "tracks (see above), so a single misfire on a cone, bin or pole is no person; false people are "
              "counted among confirmed detections only." % opts["conf_thresh"],
              "- Suite `lab` reproduces the thesis' trials (stop when all people were detected once); people are "
              "visible from the start pose in these configurations as in the thesis (6.4.2: \"people are detected "
              "from the beginning\"; 6.4.6: \"the starting detection of the human\"), so *actions to 1st* is mostly 0 "
              "(detected before the first action) in both scenarios there. Suite `lab_tracked` runs until every "
              "person is confirmed, which needs the robot "
              "to move (>= %.2f m between viewpoints): its *actions to 1st* is the DANGER / DISCOVER comparison of "
              "6.4.3 and 6.4.6." % c["min_baseline"],
              "- False people that the tracked rule keeps are detections that stay confident from several "
              "viewpoints; the *by the obstacle* lines say where they are (the thesis, 6.4.1, also names the cones "
              "as its frequent false positive). The footprint veto (when on, see above) removes the round ones: "
              "one scan of a cone and of a person seen from the side look alike, but the median of a still "
              "window's scans shows whether the outline is two legs, one leg's circle (the other hidden) or "
              "a circle of a cone's, bin's or pole's size. Its price is recall: a person whose two legs merge "
              "into one bulge in every view, or who is never seen without occlusion, is not confirmed.",
              "- Airport: with the thesis rule, hundreds of false detections among 95 people make chance matches "
              "likely, so its fraction flatters every policy; the tracked rule needs a person to be re-detected "
              "near the same place from two robot positions, so a walking person counts only when two windows "
              "catch it within the 0.35 m gate (`max_speed` 0; column *walking / not walking*), and the static "
              "robot confirms nobody by construction. Every window costs the same 1 s of standing still; a "
              "policy that makes more, shorter moves gets more windows per run and more second viewpoints "
              "(see the per-policy line above).",
              "- *met* for the comparative goals (DANGER vs DISCOVER, policy vs the best baseline) needs the "
              "paired 95% interval (Student t over the runs that share world and seed) to exclude zero; a better "
              "mean inside the spread is reported as *not distinguishable*."]
    presets = [opts["policy_preset"]] + list(opts.get("compare_presets") or [])
    lines += ["- Policy presets (config/policy.yaml `presets`): " + "; ".join(
        "`%s` %s" % (name, PRESET_NOTES.get(name, "")) for name in presets) + ".", ""]
    for p in images:
        rel = os.path.relpath(p, md_dir or os.path.join(PACKAGE_ROOT, "docs"))
        lines.append("![%s](%s)" % (os.path.basename(p), rel))
    lines.append("")
    return "\n".join(lines)


def issue17_rows(summary: Dict[str, Any], opts: Dict[str, Any]) -> List[Dict[str, Any]]:
    """Issue 17's goal rows of a campaign: the generated split (evaluation/gen_report.py) and the airport."""
    preset = opts.get("policy_preset", "")
    rows = gen_report.goal_rows(summary.get("gen") or {}, "deterministic", preset)
    air = summary.get("airport_seeds") or None
    rows += gen_report.airport_rows(summary["configs"], "deterministic", preset,
                                    (min(air), max(air)) if air else None)
    return rows


RECOMMENDED_KEYS = ("pipeline", "policy_preset", "confirmation")


def load_recommended(path: Optional[str] = None) -> Dict[str, Any]:
    """``recommended`` of config/experiments.yaml: ``pipeline`` (str), ``policy_preset`` (str), ``confirmation``
    (mapping of config/policy.yaml confirmation overrides). ValueError naming the key when malformed."""
    from social_active_perception.io_utils import load_yaml, package_path

    data = load_yaml(path or package_path("config", "experiments.yaml")) or {}
    rec = data.get("recommended")
    if not isinstance(rec, dict):
        raise ValueError("config/experiments.yaml: needs a `recommended` mapping")
    unknown = sorted(set(rec) - set(RECOMMENDED_KEYS))
    if unknown:
        raise ValueError("config/experiments.yaml: recommended: unknown key(s) %s (have %s)" % (
            ", ".join(unknown), ", ".join(RECOMMENDED_KEYS)))
    for key in ("pipeline", "policy_preset"):
        if not isinstance(rec.get(key), str) or not rec[key]:
            raise ValueError("config/experiments.yaml: recommended/%s must be a non-empty string" % key)
    conf = rec.get("confirmation") or {}
    if not isinstance(conf, dict):
        raise ValueError("config/experiments.yaml: recommended/confirmation must be a mapping")
    return {"pipeline": rec["pipeline"], "policy_preset": rec["policy_preset"], "confirmation": dict(conf)}


def resolve_pipeline(name: str) -> str:
    """``default`` (and ``default+<modifier>``) -> the pipeline config/perception.yaml names as its ``default``."""
    base, sep, mods = name.partition("+")
    if base != "default":
        return name
    from social_active_perception.io_utils import load_yaml, package_path

    default = (load_yaml(package_path("config", "perception.yaml")) or {}).get("default")
    if not default:
        raise ValueError("config/perception.yaml has no `default` pipeline")
    return str(default) + sep + mods


def section_slug(title: str) -> str:
    """File-name-safe lower-case form of a section title ("Experiments: hybrid" -> "experiments_hybrid")."""
    return "_".join("".join(ch if ch.isalnum() else " " for ch in title.lower()).split()) or "section"


def replace_section(path: str, title: str, body: str) -> None:
    """Replace (or append) the ``## title`` section of a Markdown file, atomically."""
    write_markdown_section(path, title, body, "# Results\n")


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--suite", choices=SUITE_CHOICES, default="all",
                    help="all = lab + airport + gen (gen only with --split); gen+airport = issue 17's report "
                         "campaign (generated worlds of --split and the airport)")
    ap.add_argument("--split", choices=SPLIT_CHOICES, default=None,
                    help="generated worlds of this split (config/worldgen.yaml splits): tune = choose presets, "
                         "thresholds and rules here; test = run once for the report")
    ap.add_argument("--families", nargs="*", default=None, choices=worldgen.FAMILIES,
                    help="generated world families (default: config/worldgen.yaml families)")
    ap.add_argument("--worlds-per-family", type=int, default=10,
                    help="generated worlds per family: the first N world seeds of the split")
    ap.add_argument("--gen-seeds", type=int, default=1, help="run seeds per generated world and scenario")
    ap.add_argument("--baseline-families", nargs="*", default=[gen_report.GOAL_FAMILY], choices=worldgen.FAMILIES,
                    help="families whose generated worlds also run the baselines (%s)" % ", ".join(BASELINES))
    ap.add_argument("--gen-max-actions", type=int, default=20, help="action budget of a generated-world run")
    ap.add_argument("--gen-max-time", type=float, default=400.0, help="sim seconds budget of a generated-world run")
    ap.add_argument("--robot-social-force", choices=["pedsim", "power_law"], default="power_law",
                    help="how pedestrians avoid the robot (config/sim.yaml simulation/robot_social_force), every "
                         "suite; power_law: Karamouzas 2014 time-to-collision force with the robot's radius")
    ap.add_argument("--seeds", type=int, default=10, help="seeds per lab configuration and scenario (thesis: 10)")
    ap.add_argument("--airport-seeds", type=int, default=5)
    ap.add_argument("--first-seed", type=int, default=0,
                    help="seeds are first_seed .. first_seed + N - 1 (a fresh range checks choices made on others)")
    ap.add_argument("--airport-budget", type=float, default=120.0, help="sim seconds per airport run")
    ap.add_argument("--worlds", nargs="*", default=None, help="subset of the lab worlds")
    ap.add_argument("--scenarios", nargs="*", default=list(SCENARIOS))
    ap.add_argument("--max-actions", type=int, default=15)
    ap.add_argument("--max-time", type=float, default=240.0, help="sim seconds per lab run")
    ap.add_argument("--pipeline", default=None,
                    help="perception pipeline of config/perception.yaml (`default` = its default, e.g. dr_spaam, "
                         "dr_spaam+track); replaces --detection / --raw; its own leg classifier unless --classifier")
    ap.add_argument("--detection", choices=["template", "drspaam"], default="template")
    ap.add_argument("--checkpoint", default=None, help="DR-SPAAM checkpoint (detection drspaam)")
    ap.add_argument("--raw", action="store_true", help="DR-SPAAM on the raw scan instead of scan_likely (hybrid)")
    ap.add_argument("--classifier", choices=sorted(lc.PRESETS), default=None,
                    help="leg classifier preset (default: the --pipeline's own, else adaptive)")
    ap.add_argument("--policy-preset", default=None,
                    help="policy preset of config/policy.yaml (default social; with --recommended its preset)")
    ap.add_argument("--recommended", action="store_true",
                    help="the recommended configuration of config/experiments.yaml (pipeline, policy preset, "
                         "confirmation overrides); explicit --pipeline / --policy-preset / --confirm win")
    ap.add_argument("--compare-presets", nargs="*", default=[],
                    help="further policy presets run beside --policy-preset (as policy deterministic@<preset>)")
    ap.add_argument("--compare-classifiers", nargs="*", default=[], choices=sorted(lc.PRESETS), metavar="PRESET",
                    help="further leg classifier presets (%s) whose lab suites run beside --classifier on the same "
                         "seeds (suites lab~<preset>), compared in one table" % ", ".join(sorted(lc.PRESETS)))
    ap.add_argument("--learned-model", default=None, help="learn_policy checkpoint: adds policy 'learned' to the airport suite")
    ap.add_argument("--dqn-model", default=None, help="train_dqn checkpoint: adds policy 'dqn' to the airport suite")
    ap.add_argument("--min-support", type=int, default=1,
                    help="scans of a window a person must be detected in (1 = any detection, as the thesis)")
    ap.add_argument("--conf-thresh", type=float, default=None,
                    help="detection confidence threshold (default: the --pipeline's own, else the thesis' 0.35)")
    ap.add_argument("--lab-stop-rules", nargs="*", choices=sorted(LAB_SUITES), default=["any", "tracked"],
                    help="lab suites to run: any = suite lab (thesis: stop when all detected once), tracked = suite "
                         "lab_tracked (stop when all confirmed)")
    ap.add_argument("--confirm", nargs="*", default=[], metavar="KEY=VALUE",
                    help="override config/policy.yaml confirmation keys of the tracked rule, e.g. min_snapshots=3")
    ap.add_argument("--window", nargs="*", default=[], metavar="KEY=VALUE",
                    help="override config/policy.yaml window keys (how a window's detections become people), "
                         "e.g. merge=radius")
    ap.add_argument("--jobs", type=int, default=None,
                    help="runs at once: processes of --backend pool (default 1 = in this process), CPUs of the local "
                         "Ray of --backend ray (default all cores; ignored with --address)")
    ap.add_argument("--backend", choices=backends.BACKENDS, default="pool",
                    help="pool = a local process pool; ray = Ray tasks (%s; evaluation/backends.py)" % backends.RAY_PIN)
    ap.add_argument("--address", default=None,
                    help="--backend ray: join the Ray cluster at ADDR (auto, HOST:6379, ray://HOST:10001) instead of "
                         "starting one on this machine")
    ap.add_argument("--ray-ship-code", action="store_true",
                    help="--backend ray: upload this checkout as the job's working_dir (nodes without the checkout)")
    ap.add_argument("--record-snapshots", action="store_true",
                    help="keep every perception window's record in results.jsonl (re-scoring under other "
                         "confirmation rules offline, evaluation/episode.score_snapshots; large files)")
    ap.add_argument("--out", default=None, help="output folder (default runs/experiments/<timestamp>)")
    ap.add_argument("--results-md", default=os.path.join(PACKAGE_ROOT, "docs", "RESULTS.md"),
                    help="Markdown file whose '## <section>' is rewritten ('' = none)")
    ap.add_argument("--section", default=None,
                    help="title of that section (default %r, with --split 'Experiments: <split> range'); another "
                         "title puts its plots in docs/img/experiments/<slug>/" % DEFAULT_SECTION)
    ap.add_argument("--goals-json", default=None,
                    help="where this campaign's goal rows go (default with --split and the default --results-md: "
                         "docs/results/experiments_<split>.json; '' = none); tools/results_summary.py makes the "
                         "## Goals table of docs/RESULTS.md from docs/results/*.json")
    args = ap.parse_args(argv)
    if args.detection == "drspaam" and not args.checkpoint:
        ap.error("--detection drspaam needs --checkpoint")
    if args.first_seed < 0:
        ap.error("--first-seed must be >= 0")
    if args.jobs is not None and args.jobs < 1:
        ap.error("--jobs must be >= 1")
    if args.backend != "ray" and (args.address or args.ray_ship_code):
        ap.error("--address and --ray-ship-code need --backend ray")
    if args.suite in (GEN_SUITE, GEN_SUITE + "+airport") and not args.split:
        ap.error("--suite gen needs --split tune|test")
    if args.worlds_per_family < 1 or args.gen_seeds < 1:
        ap.error("--worlds-per-family and --gen-seeds must be >= 1")
    if args.split:
        n_split = len(worldgen.split_seeds(args.split))
        if args.worlds_per_family > n_split:
            ap.error("--worlds-per-family: split %s has %d world seeds" % (args.split, n_split))
    if args.recommended:
        try:
            rec = load_recommended()
        except ValueError as e:
            ap.error("--recommended: %s" % e)
        args.pipeline = args.pipeline or rec["pipeline"]
        args.policy_preset = args.policy_preset or rec["policy_preset"]
        args.confirm = ["%s=%s" % kv for kv in rec["confirmation"].items()] + list(args.confirm)
    args.policy_preset = args.policy_preset or "social"
    if args.pipeline:
        from social_active_perception.perception.pipeline import PipelineConfig

        try:
            args.pipeline = resolve_pipeline(args.pipeline)
            pipe = PipelineConfig.from_config(args.pipeline)
        except (ValueError, KeyError) as e:
            ap.error("--pipeline: %s" % e)
        args.classifier = args.classifier or pipe.classifier
        args.conf_thresh = pipe.conf_thresh if args.conf_thresh is None else args.conf_thresh
    args.classifier = args.classifier or "adaptive"
    args.conf_thresh = 0.35 if args.conf_thresh is None else args.conf_thresh
    if args.section is None:
        args.section = ("Experiments: %s range" % args.split) if args.split else DEFAULT_SECTION
    try:
        overrides = dict(kv.split("=", 1) for kv in args.confirm)
        confirmation = load_confirmation_config(overrides=dict(overrides, rule="tracked"))
    except ValueError as e:
        ap.error("--confirm: %s" % e)
    try:
        window = load_window_config(overrides=dict(kv.split("=", 1) for kv in args.window))
    except (ValueError, TypeError) as e:
        ap.error("--window: %s" % e)
    opts = {"confirmation": confirmation.to_dict(), "window": asdict(window), "detection": args.detection, "checkpoint": args.checkpoint,
            "hybrid": not args.raw,
            "classifier": args.classifier, "policy_preset": args.policy_preset,
            "compare_presets": list(args.compare_presets),
            "compare_classifiers": compared_classifiers(args.classifier, args.compare_classifiers),
            "max_actions": args.max_actions,
            "max_time": args.max_time, "airport_budget": args.airport_budget,
            "min_support": args.min_support, "conf_thresh": args.conf_thresh,
            "models": {"learned": args.learned_model, "dqn": args.dqn_model},
            "pipeline": args.pipeline, "split": args.split, "record_snapshots": args.record_snapshots,
            "gen_max_actions": args.gen_max_actions, "gen_max_time": args.gen_max_time,
            "sim": {"simulation": {"robot_social_force": args.robot_social_force}}}
    out = os.path.abspath(args.out or os.path.join(PACKAGE_ROOT, "runs", "experiments", time.strftime("%Y%m%d-%H%M%S")))
    os.makedirs(out, exist_ok=True)
    results_path = os.path.join(out, "results.jsonl")
    done = load_done(results_path)
    plan = plan_jobs(args)
    keys = [run_key(*j) for j in plan]
    payload = [j + (opts,) for j, k in zip(plan, keys) if k not in done]
    print("[run_experiments] %d runs to do (%d already in %s)" % (len(payload), len(done), results_path))
    try:
        records = backends.run_and_save(_run_one, payload, results_path, done, keys, lambda: backends.make_backend(
            args.backend, args.jobs, args.address, args.ray_ship_code))
    except backends.BackendError as e:
        print("[run_experiments] --backend %s: %s" % (args.backend, e), file=sys.stderr)
        return 2
    summary = summarize(records)
    if opts["compare_classifiers"]:
        summary["classifier_comparison"] = classifier_comparison(records, opts["classifier"],
                                                                 opts["compare_classifiers"])
    summary["options"] = opts
    if summary.get("gen"):  # issue 17 item 3: is it the rule or the budget?
        summary["gen_budget"] = gen_report.budget_curve(records, budget_steps(args.gen_max_actions))
    if args.record_snapshots and summary.get("gen"):  # the walker path re-scored offline (issue 17 item 5)
        summary["gen_rescore"] = gen_report.rescore(records, opts["confirmation"], window=opts["window"],
                                                    conf_thresh=opts["conf_thresh"])
        summary["gen_attribution"] = attribution.attribute_records(records, opts["confirmation"],
                                                                   load_world=load_world)
    atomic_write_json(os.path.join(out, "summary.json"), summary)
    images = plot(summary, records, out)
    command = "run_experiments " + " ".join(shlex.quote(a) for a in (argv if argv is not None else sys.argv[1:]))
    goals_path = args.goals_json
    default_md = os.path.abspath(args.results_md or "") == os.path.abspath(os.path.join(PACKAGE_ROOT, "docs",
                                                                                          "RESULTS.md"))
    if goals_path is None:
        goals_path = (os.path.join(goals_table.GOALS_DIR, "experiments_%s.json" % args.split)
                      if args.split and default_md else "")
    rows = issue17_rows(summary, opts)
    if goals_path and rows:
        goals_table.write_goal_file(goals_path, rows, command.strip(), section=args.section)
        print("[run_experiments] goal rows: %s" % goals_path)
    if args.results_md:
        # plots beside the Markdown file (docs/img/experiments for docs/RESULTS.md)
        img_dir = os.path.join(os.path.dirname(os.path.abspath(args.results_md)), "img", "experiments")
        if args.section != DEFAULT_SECTION:
            img_dir = os.path.join(img_dir, section_slug(args.section))
        os.makedirs(img_dir, exist_ok=True)
        kept = []
        for p in images:
            dst = os.path.join(img_dir, os.path.basename(p))
            with open(p, "rb") as src:
                data = src.read()
            from social_active_perception.io_utils import atomic_write_bytes

            atomic_write_bytes(dst, data)
            kept.append(dst)
        replace_section(args.results_md, "## " + args.section,
                        results_markdown(summary, command.strip(), opts, kept, args.section,
                                         os.path.dirname(os.path.abspath(args.results_md))))
        if goals_path and default_md:
            goals_table.update_results_md(args.results_md)
    print("[run_experiments] summary: %s" % os.path.join(out, "summary.json"))
    for key, both in summary["configs"].items():
        print("  %-58s any: found %s false %s | tracked: found %s false %s" % (
            key, _fmt(both["any"]["people_found"]), _fmt(both["any"]["false_people"]),
            _fmt(both["tracked"]["people_found"]), _fmt(both["tracked"]["false_people"])))
    for goal, value, ok in goal_checks(summary):
        print("  [%s] %s: %s" % ("met" if ok else "NOT met", goal, value))
    for r in rows:
        print("  [%s] %s: %s [%s] (%s)" % ("met" if r["met"] else "NOT met", r["goal"], r["value"], r["ci"], r["split"]))
    return 0
