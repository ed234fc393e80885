"""Summary, tables and goal rows of the generated-world suite of ``run_experiments`` (ROS-free, no simulator).

Records are results.jsonl lines of suite ``gen`` (evaluation/experiments.py): one run of a policy in a
generated world ``gen_<family>_<seed>`` of one split, stopped when everyone was confirmed (tracked rule)
or at the budget. Every number here is under the tracked rule unless a name says *thesis*. Paired
comparisons pair runs of the same world and run seed (``<world>/<seed>``): both policies met the same
layout, people and sensor noise draws.

Issue 17's goals (:func:`goal_rows`), on the split's worlds with the default configuration
(``deterministic`` = ``--policy-preset``):

* everyone confirmed in >= 95 % of the runs (both scenarios; Wilson 95 % interval);
* <= 0.1 false people per run (mean, Student-t 95 % interval);
* 0 robot-driven collisions (robot -> object, robot -> person; person -> robot counted apart);
* DANGER reaches its first confirmed person in fewer actions than DISCOVER (paired interval < 0);
* the default beats every baseline on the fraction of people confirmed within the budget (paired
  interval > 0 against each of static, random, nearest, coverage), in the hall family and in the
  airport (``airport_rows``, paired by seed).
"""
from __future__ import annotations

from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from social_active_perception.evaluation import metrics
from social_active_perception.evaluation.factory import BASELINES

SCENARIOS = ("DANGER", "DISCOVER")
ALL = "all"  # the family key of the rows over every family
GOAL_CONFIRMED = 0.95
GOAL_FALSE_PEOPLE = 0.1
GOAL_FAMILY = "hall"  # the family of the baseline goal (besides the airport)
ROBOT_DRIVEN = ("collisions_robot_object", "collisions_robot_person")


def pair_key(r: Dict[str, Any]) -> str:
    return "%s/%s" % (r["world"], r["seed"])


def fraction_confirmed(r: Dict[str, Any]) -> float:
    n = int(r["n_true_people"])
    return len(set(r["confirmed_found_ids"])) / float(n) if n else float("nan")


def first_confirmed(r: Dict[str, Any]) -> float:
    return metrics.actions_to_first(r, "tracked")


def robot_driven(r: Dict[str, Any]) -> int:
    return int(sum(int(r.get(k, 0) or 0) for k in ROBOT_DRIVEN))


def group_stats(rs: List[Dict[str, Any]]) -> Dict[str, Any]:
    """The numbers of one (family, scenario, policy) group of runs (module docstring)."""
    with_people = [r for r in rs if r["n_true_people"] > 0]
    everyone = sum(1 for r in with_people if len(set(r["confirmed_found_ids"])) >= r["n_true_people"])
    firsts = [first_confirmed(r) for r in with_people]
    walkers = [(len(set(r["confirmed_found_ids"]) & set(r.get("walking_ids") or [])), len(r.get("walking_ids") or []))
               for r in rs]
    n_walk = sum(b for _, b in walkers)
    return {
        "runs": len(rs),
        "worlds": len({r["world"] for r in rs}),
        "people": metrics.mean_std([r["n_true_people"] for r in rs]),
        "everyone_confirmed": metrics.wilson_interval(everyone, len(with_people)),
        "fraction_confirmed": metrics.mean_interval([fraction_confirmed(r) for r in with_people]),
        "fraction_found_thesis": metrics.mean_interval([len(set(r["found_ids"])) / float(r["n_true_people"])
                                                        for r in with_people]),
        "false_people": metrics.mean_interval([r["confirmed_false_people"] for r in rs]),
        "false_people_thesis": metrics.mean_interval([r["false_people"] for r in rs]),
        "robot_driven": {"total": sum(robot_driven(r) for r in rs),
                         "object": sum(int(r.get("collisions_robot_object", 0) or 0) for r in rs),
                         "person": sum(int(r.get("collisions_robot_person", 0) or 0) for r in rs),
                         **metrics.mean_interval([robot_driven(r) for r in rs])},
        "person_robot": {"total": sum(int(r.get("collisions_person_robot", 0) or 0) for r in rs),
                         **metrics.mean_interval([int(r.get("collisions_person_robot", 0) or 0) for r in rs])},
        "first_confirmed": dict(metrics.mean_interval([f for f in firsts if not np.isnan(f)]),
                                never=sum(1 for f in firsts if np.isnan(f))),
        "walkers_confirmed": (sum(a for a, _ in walkers) / float(n_walk)) if n_walk else float("nan"),
        "walkers": n_walk,
        "actions": metrics.mean_std([r["actions"] for r in rs]),
        "sim_time_s": metrics.mean_std([r["sim_time"] for r in rs]),
        "distance_m": metrics.mean_std([r["distance"] for r in rs]),
        "false_people_objects": _sum_dicts([r.get("confirmed_false_people_objects") or {} for r in rs]),
    }


def _sum_dicts(ds: Sequence[Dict[str, int]]) -> Dict[str, int]:
    out: Dict[str, int] = {}
    for d in ds:
        for k, v in d.items():
            out[k] = out.get(k, 0) + int(v)
    return dict(sorted(out.items(), key=lambda kv: -kv[1]))


def by_pair(rs: List[Dict[str, Any]], value: Callable[[Dict[str, Any]], float]) -> Dict[str, float]:
    """``{world/seed: value}`` over the runs whose value is a number (runs without people drop out)."""
    out = {}
    for r in rs:
        v = value(r)
        if not np.isnan(v):
            out[pair_key(r)] = v
    return out


def summarize_gen(records: List[Dict[str, Any]]) -> Dict[str, Any]:
    """``groups["<family>/<scenario>/<policy>"]`` (family ``all``: every family; baselines have scenario
    ``-``), ``danger_vs_discover[policy]`` (paired first-confirmation actions, all families) and
    ``vs_baseline[family][scenario][policy][baseline]`` (paired fraction confirmed), plus the split, its
    world-seed range, the seeds used and the families."""
    rs = [r for r in records if r.get("suite") == "gen"]
    if not rs:
        return {}
    families = sorted({r["family"] for r in rs}, key=lambda f: ("lab", "office", "corridor", "hall", f).index(f))
    groups: Dict[str, List[Dict[str, Any]]] = {}
    for r in rs:
        for fam in (r["family"], ALL) if r["scenario"] in SCENARIOS else (r["family"],):  # baselines: per family
            groups.setdefault("%s/%s/%s" % (fam, r["scenario"], r["policy"]), []).append(r)
    out: Dict[str, Any] = {
        "split": sorted({r["split"] for r in rs}),
        "split_seeds": next((r.get("split_seeds") for r in rs if r.get("split_seeds")), None),
        "world_seeds": [min(r["world_seed"] for r in rs), max(r["world_seed"] for r in rs)],
        "run_seeds": sorted({int(r["seed"]) for r in rs}),
        "families": families,
        "worlds_per_family": {f: len({r["world"] for r in rs if r["family"] == f}) for f in families},
        "groups": {k: group_stats(v) for k, v in sorted(groups.items())},
        # per-run values of the groups over all families, for the intervals pooled over both scenarios
        "per_run": {k: {"false_people": [float(r["confirmed_false_people"]) for r in v],
                        "robot_driven": [float(robot_driven(r)) for r in v]}
                    for k, v in sorted(groups.items()) if k.startswith(ALL + "/")},
        "danger_vs_discover": {}, "vs_baseline": {},
    }
    policies = sorted({r["policy"] for r in rs if r["scenario"] in SCENARIOS})
    for policy in policies:
        a = by_pair([r for r in rs if r["policy"] == policy and r["scenario"] == "DANGER"], first_confirmed)
        b = by_pair([r for r in rs if r["policy"] == policy and r["scenario"] == "DISCOVER"], first_confirmed)
        out["danger_vs_discover"][policy] = metrics.paired_difference(a, b)
    for fam in families:  # baselines run in some families only (--baseline-families): compared per family
        in_fam = [r for r in rs if r["family"] == fam]
        bases = {b: by_pair([r for r in in_fam if r["policy"] == b], fraction_confirmed) for b in BASELINES}
        bases = {b: v for b, v in bases.items() if v}
        if not bases:
            continue
        for sc in SCENARIOS:
            for policy in policies:
                mine = by_pair([r for r in in_fam if r["policy"] == policy and r["scenario"] == sc], fraction_confirmed)
                if mine:
                    out["vs_baseline"].setdefault(fam, {}).setdefault(sc, {})[policy] = {
                        b: metrics.paired_difference(mine, v) for b, v in bases.items()}
    return out


def budget_curve(records: List[Dict[str, Any]], budgets: Sequence[int], policy: str = "deterministic"
                 ) -> Dict[str, Any]:
    """How the default policy's fraction confirmed grows with the action budget, from its generated runs:
    ``{family: {budget: {"runs", "fraction_confirmed" (mean interval), "everyone" (Wilson)}}}`` (family ``all``
    too, both scenarios pooled). A run is causal, so its first ``k`` actions are the run a budget of ``k`` would
    have made: a person counts at budget ``k`` when first confirmed within ``k`` actions (``first_confirmed_action``,
    0 = before the first action). Budgets above the runs' own (``actions`` of a run that did not stop early) are
    left out."""
    rs = [r for r in records if r.get("suite") == "gen" and r["policy"] == policy and r["scenario"] in SCENARIOS
          and int(r["n_true_people"])]
    out: Dict[str, Any] = {}
    if not rs:
        return out
    ran = max(int(r["actions"]) for r in rs)
    for fam in sorted({r["family"] for r in rs}) + [ALL]:
        mine = [r for r in rs if fam in (ALL, r["family"])]
        per: Dict[int, Any] = {}
        for k in budgets:
            if k > ran:
                continue
            frac, every = [], 0
            for r in mine:
                n = int(r["n_true_people"])
                got = sum(1 for v in (r.get("first_confirmed_action") or {}).values() if int(v) <= k)
                frac.append(got / float(n))
                every += int(got == n)
            per[int(k)] = {"runs": len(mine), "fraction_confirmed": metrics.mean_interval(frac),
                           "everyone": metrics.wilson_interval(every, len(mine))}
        out[fam] = per
    return out


def budget_markdown(curve: Dict[str, Any], label: str, preset: str) -> List[str]:
    """Markdown table of :func:`budget_curve`: a row per family, a column per budget."""
    if not curve or not curve.get(ALL):
        return []
    budgets = sorted(curve[ALL])
    lines = ["### Fraction confirmed by action budget (%s)" % label, "",
             "The default (%s), both scenarios pooled: of each run's people, the share first confirmed within the first "
             "*k* actions, and the share of runs with everyone confirmed by then (runs are causal: their first *k* "
             "actions are the run a budget of *k* would have made). A curve that still rises at the campaign's budget "
             "says the budget limits it; a flat one, the rule or the perception." % preset, "",
             "| family | runs | " + " | ".join("k = %d" % k for k in budgets) + " |",
             "|---|---:|" + "---|" * len(budgets)]
    for fam in sorted(curve, key=lambda f: (f == ALL, ("lab", "office", "corridor", "hall", f).index(f)
                                             if f in ("lab", "office", "corridor", "hall") else 4)):
        per = curve[fam]
        if not per:
            continue
        runs = next(iter(per.values()))["runs"]
        cells = ["%.3f (%.0f%%)" % (per[k]["fraction_confirmed"]["mean"], 100 * per[k]["everyone"]["mean"])
                 if k in per else "-" for k in budgets]
        lines.append("| %s | %d | %s |" % ("**%s**" % fam if fam == ALL else fam, runs, " | ".join(cells)))
    lines += ["", "Cells: mean fraction confirmed (share of runs with everyone confirmed).", ""]
    return lines


def split_label(gen: Dict[str, Any]) -> str:
    """``test (world seeds 20000-20019 of 20000-20099, run seed 0)``."""
    rng = gen.get("split_seeds")
    seeds = gen["run_seeds"]
    return "%s (world seeds %d-%d%s, run seed%s %s)" % (
        "/".join(gen["split"]), gen["world_seeds"][0], gen["world_seeds"][1],
        " of %d-%d" % tuple(rng) if rng else "", "s" if len(seeds) > 1 else "",
        ("%d-%d" % (seeds[0], seeds[-1])) if len(seeds) > 1 else str(seeds[0]))


def fmt_ci(ci: Dict[str, float], digits: int = 2, pct: bool = False) -> str:
    """``0.12 [0.05, 0.19]`` (``pct``: ``62% [55, 69]``); ``-`` without a value."""
    if ci is None or ci.get("n", 0) == 0 or np.isnan(ci.get("mean", np.nan)):
        return "-"
    if pct:
        if np.isnan(ci.get("low", np.nan)):
            return "%.0f%%" % (100 * ci["mean"])
        return "%.0f%% [%.0f, %.0f]" % (100 * ci["mean"], 100 * ci["low"], 100 * ci["high"])
    if np.isnan(ci.get("low", np.nan)):
        return "%.*f" % (digits, ci["mean"])
    return "%.*f [%.*f, %.*f]" % (digits, ci["mean"], digits, ci["low"], digits, ci["high"])


def fmt_diff(d: Dict[str, float], digits: int = 3) -> str:
    if d is None or d.get("n", 0) < 2:
        return "-"
    return "%+.*f [%+.*f, %+.*f]" % (digits, d["mean"], digits, d["low"], digits, d["high"])


def above_zero(d: Optional[Dict[str, float]]) -> bool:
    return bool(d) and d.get("n", 0) >= 2 and d["low"] > 0


def below_zero(d: Optional[Dict[str, float]]) -> bool:
    return bool(d) and d.get("n", 0) >= 2 and d["high"] < 0


def _goal(goal: str, value: str, ci: str, split: str, met: Optional[bool]) -> Dict[str, Any]:
    return {"issue": 17, "goal": goal, "value": value, "ci": ci, "split": split, "met": met}


def goal_rows(gen: Dict[str, Any], policy: str = "deterministic", preset: str = "") -> List[Dict[str, Any]]:
    """Issue 17's goal rows on the generated worlds of ``gen`` (:func:`summarize_gen`) for ``policy``."""
    if not gen:
        return []
    label = split_label(gen)
    who = "default (%s)" % preset if preset else policy
    rows: List[Dict[str, Any]] = []
    both = [gen["groups"].get("%s/%s/%s" % (ALL, sc, policy)) for sc in SCENARIOS]
    both = [g for g in both if g]
    if both:
        k = sum(g["everyone_confirmed"]["k"] for g in both)
        n = sum(g["everyone_confirmed"]["n"] for g in both)
        ev = metrics.wilson_interval(k, n)
        per = ", ".join("%s %s" % (f, fmt_ci(_pool_everyone(gen, f, policy), pct=True)) for f in gen["families"])
        rows.append(_goal("everyone confirmed in >= 95%% of runs (%s, both scenarios)" % who,
                          "%.0f%% of %d runs (%s)" % (100 * ev["mean"], n, per) if n else "-",
                          "%.0f-%.0f%%" % (100 * ev["low"], 100 * ev["high"]) if n else "-", label,
                          bool(n) and ev["mean"] >= GOAL_CONFIRMED))
        fp_runs = [v for sc in SCENARIOS for v in _values(gen, policy, sc, "false_people")]
        fp = metrics.mean_interval(fp_runs)
        rows.append(_goal("<= %.1f false people per run (%s, tracked rule)" % (GOAL_FALSE_PEOPLE, who),
                          "%.2f per run over %d runs" % (fp["mean"], fp["n"]),
                          "%.2f-%.2f" % (fp["low"], fp["high"]) if fp["n"] >= 2 else "-", label,
                          bool(fp["n"]) and fp["mean"] <= GOAL_FALSE_PEOPLE))
        tot = sum(g["robot_driven"]["total"] for g in both)
        obj = sum(g["robot_driven"]["object"] for g in both)
        per_ = sum(g["robot_driven"]["person"] for g in both)
        pr = sum(g["person_robot"]["total"] for g in both)
        runs = sum(g["runs"] for g in both)
        rd = metrics.mean_interval([v for sc in SCENARIOS for v in _values(gen, policy, sc, "robot_driven")])
        rows.append(_goal("0 robot-driven collisions (%s)" % who,
                          "%d in %d runs (robot->object %d, robot->person %d); person->robot %d (not robot-driven)"
                          % (tot, runs, obj, per_, pr),
                          "%.3f-%.3f per run" % (rd["low"], rd["high"]) if rd["n"] >= 2 else "-", label, tot == 0))
    d = gen["danger_vs_discover"].get(policy)
    if d and d["n"]:
        rows.append(_goal("DANGER reaches its first confirmed person in fewer actions than DISCOVER (%s)" % who,
                          "paired DANGER - DISCOVER %+.2f actions over %d (world, seed) pairs" % (d["mean"], d["n"]),
                          "%+.2f, %+.2f" % (d["low"], d["high"]) if d["n"] >= 2 else "-", label, below_zero(d)))
    fam = gen["vs_baseline"].get(GOAL_FAMILY, {})
    for sc in SCENARIOS:
        diffs = fam.get(sc, {}).get(policy)
        if diffs:
            rows.append(baseline_row("%s family" % GOAL_FAMILY, sc, who, diffs, label))
    return rows


def baseline_row(where: str, scenario: str, who: str, diffs: Dict[str, Dict[str, float]], label: str
                 ) -> Dict[str, Any]:
    """Goal row: the default beats every baseline (paired differences of the fraction confirmed)."""
    missing = [b for b in BASELINES if b not in diffs]
    worst = min(diffs, key=lambda b: diffs[b]["low"] if diffs[b]["n"] >= 2 else -np.inf)
    return _goal("%s beats every baseline on the fraction confirmed within the budget, %s, %s" % (who, where, scenario),
                 "paired difference vs " + ", ".join("%s %s" % (b, fmt_diff(diffs[b])) for b in diffs)
                 + ("; not run: %s" % ", ".join(missing) if missing else ""),
                 "weakest: vs %s %s" % (worst, fmt_diff(diffs[worst])), label,
                 not missing and all(above_zero(v) for v in diffs.values()))


def _pool_everyone(gen: Dict[str, Any], family: str, policy: str) -> Dict[str, float]:
    gs = [gen["groups"].get("%s/%s/%s" % (family, sc, policy)) for sc in SCENARIOS]
    gs = [g for g in gs if g]
    return metrics.wilson_interval(sum(g["everyone_confirmed"]["k"] for g in gs),
                                   sum(g["everyone_confirmed"]["n"] for g in gs))


def _values(gen: Dict[str, Any], policy: str, scenario: str, what: str) -> List[float]:
    """Per-run values of one group over all families (``gen["per_run"]``)."""
    return list(gen.get("per_run", {}).get("%s/%s/%s" % (ALL, scenario, policy), {}).get(what, []))


def airport_rows(configs: Dict[str, Any], policy: str = "deterministic", preset: str = "",
                 seeds: Optional[Tuple[int, int]] = None) -> List[Dict[str, Any]]:
    """Issue 17's baseline goal in the airport (suite ``airport`` of ``summarize``'s ``configs``, tracked
    rule, paired by seed)."""
    air = {k: v for k, v in configs.items() if k.startswith("airport/")}
    by_seed = {k.split("/")[3] if k.split("/")[2] == "-" else (k.split("/")[2], k.split("/")[3]):
               v["tracked"].get("fraction_found_by_seed") or {} for k, v in air.items()}
    bases = {b: by_seed[b] for b in BASELINES if b in by_seed}
    if not bases:
        return []
    label = "open (airport_terminal%s)" % (", seeds %d-%d" % seeds if seeds else "")
    who = "default (%s)" % preset if preset else policy
    rows = []
    for sc in SCENARIOS:
        mine = by_seed.get((sc, policy))
        if mine:
            rows.append(baseline_row("airport", sc, who, {b: metrics.paired_difference(mine, v)
                                                          for b, v in bases.items()}, label))
    return rows


def gen_markdown(gen: Dict[str, Any], preset_of: Callable[[str], str], default_policy: str = "deterministic"
                 ) -> List[str]:
    """Markdown lines: the per-family table of every policy, the pooled presets table, the paired comparisons."""
    if not gen:
        return []
    g = gen["groups"]
    lines = ["### Generated worlds: %s" % split_label(gen), "",
             "Worlds per family: %s (`gen_<family>_<seed>`, sim/worldgen.py). Tracked rule throughout (*thesis*: any "
             "detection); a run stops when everyone is confirmed or at the budget. 95%% intervals: Wilson for shares "
             "of runs, Student t for means. *robot-driven collisions*: the robot drove into an object or a person "
             "(events, summed over the runs); *person->robot*: a pedestrian walked into the stopped or slow robot."
             % ", ".join("%s %d" % kv for kv in gen["worlds_per_family"].items()), "",
             "| family | policy | scenario | runs | people | everyone confirmed | fraction confirmed | false people / run "
             "| robot-driven collisions | person->robot | actions to 1st confirmed (never) | walkers confirmed | "
             "fraction found (thesis) | false people (thesis) | actions | distance m |",
             "|---|---|---|---:|---:|---|---|---|---:|---:|---|---:|---|---|---:|---:|"]
    order = [f for f in gen["families"]] + [ALL]
    for fam in order:
        keys = sorted((k for k in g if k.startswith(fam + "/")), key=lambda k: (_policy_rank(k.split("/")[2],
                                                                                             default_policy),
                                                                               k.split("/")[1]))
        for k in keys:
            _, sc, policy = k.split("/")
            s = g[k]
            name = preset_of(policy) if policy.startswith("deterministic") else policy
            lines.append("| %s | %s | %s | %d | %.1f | %s | %s | %s | %d | %d | %s (%d) | %s | %s | %s | %.1f | %.1f |" % (
                "**%s**" % fam if fam == ALL else fam, ("**%s**" % name) if policy == default_policy else name, sc,
                s["runs"], s["people"]["mean"], fmt_ci(s["everyone_confirmed"], pct=True),
                fmt_ci(s["fraction_confirmed"], 3), fmt_ci(s["false_people"]), s["robot_driven"]["total"],
                s["person_robot"]["total"], fmt_ci(s["first_confirmed"]), s["first_confirmed"]["never"],
                "-" if np.isnan(s["walkers_confirmed"]) else "%.0f%% of %d" % (100 * s["walkers_confirmed"],
                                                                             s["walkers"]),
                fmt_ci(s["fraction_found_thesis"], 3), fmt_ci(s["false_people_thesis"], 1), s["actions"]["mean"],
                s["distance_m"]["mean"]))
    lines.append("")
    objs = g.get("%s/%s/%s" % (ALL, SCENARIOS[0], default_policy), {}).get("false_people_objects")
    if objs:
        lines.append("- false people of the default (%s, DANGER, all families) by the obstacle within 0.5 m: %s" % (
            preset_of(default_policy), ", ".join("%s %d" % kv for kv in objs.items())))
    for policy, d in sorted(gen["danger_vs_discover"].items(), key=lambda kv: _policy_rank(kv[0], default_policy)):
        if d["n"]:
            lines.append("- %s: actions to the first confirmed person, paired DANGER - DISCOVER %s over %d (world, seed) "
                         "pairs%s" % (preset_of(policy), fmt_diff(d, 2), d["n"],
                                      " (DANGER fewer)" if below_zero(d) else ", not DANGER fewer"))
    for fam, per_sc in gen["vs_baseline"].items():
        for sc, per_pol in per_sc.items():
            diffs = per_pol.get(default_policy)
            if diffs:
                lines.append("- %s, %s, default %s vs the baselines, paired difference of the fraction confirmed: %s" % (
                    fam, sc, preset_of(default_policy), ", ".join("%s %s%s" % (b, fmt_diff(v), "" if above_zero(v)
                                                                              else " (not above)")
                                                                  for b, v in diffs.items())))
    lines.append("")
    return lines


def presets_table(gen: Dict[str, Any], preset_of: Callable[[str], str], notes: Dict[str, str],
                  default_policy: str = "deterministic") -> List[str]:
    """One table of every policy preset of the campaign over all families and both scenarios (the presets that
    are not the default stay documented experiments here)."""
    if not gen:
        return []
    pols = sorted({k.split("/")[2] for k in gen["groups"] if k.split("/")[2].startswith("deterministic")},
                  key=lambda p: _policy_rank(p, default_policy))
    if len(pols) < 2:
        return []
    lines = ["### Policy presets on the generated worlds (%s)" % split_label(gen), "",
             "Every preset of the campaign, all families, DANGER and DISCOVER pooled (the default in bold). The "
             "presets other than the default are documented experiments: this row is what each does here.", "",
             "| preset | runs | everyone confirmed | fraction confirmed | false people / run | robot-driven "
             "collisions | DANGER - DISCOVER, actions to 1st confirmed | what it changes |",
             "|---|---:|---|---|---|---:|---|---|"]
    for p in pols:
        gs = [gen["groups"].get("%s/%s/%s" % (ALL, sc, p)) for sc in SCENARIOS]
        gs = [x for x in gs if x]
        runs = sum(x["runs"] for x in gs)
        ev = _pool_everyone(gen, ALL, p)
        frac = metrics.mean_std([x["fraction_confirmed"]["mean"] for x in gs])
        fp = metrics.mean_interval([v for sc in SCENARIOS for v in _values(gen, p, sc, "false_people")])
        d = gen["danger_vs_discover"].get(p)
        lines.append("| %s | %d | %s | %.3f | %s | %d | %s | %s |" % (
            ("**%s**" % preset_of(p)) if p == default_policy else preset_of(p), runs, fmt_ci(ev, pct=True),
            frac["mean"], fmt_ci(fp), sum(x["robot_driven"]["total"] for x in gs), fmt_diff(d, 2) if d else "-",
            notes.get(preset_of(p), "")))
    lines.append("")
    return lines


def _policy_rank(policy: str, default_policy: str) -> Tuple[int, str]:
    if policy == default_policy:
        return (0, policy)
    if policy.startswith("deterministic"):
        return (1, policy)
    return (2, "%d" % BASELINES.index(policy) if policy in BASELINES else policy)


RescoreVariant = Tuple[str, Dict[str, Any], Optional[Dict[str, Any]]]

RESCORE_VARIANTS: Tuple[RescoreVariant, ...] = (
    ("as run", {}, None),
    ("thesis window merge (radius 0.5 m)", {}, {"merge": "radius"}),
    ("track merge, mean position", {}, {"moving_position": "mean"}),
    ("track merge, a spread track flagged moving (flag_spread 0.5 m)", {}, {"flag_spread": 0.5}),
    ("footprint veto on (min_footprint_share 0.34)", {"min_footprint_share": 0.34}, None),
    ("without the walker path (min_moving_windows 0)", {"min_moving_windows": 0}, None),
    ("min_moving_windows 1", {"min_moving_windows": 1}, None),
)
"""The variants :func:`rescore` replays recorded snapshots under: (name, confirmation overrides, window overrides
(None: the windows as recorded; a mapping: merged again, evaluation/episode.rewindow))."""


def rescore(records: List[Dict[str, Any]], confirmation: Dict[str, Any],
            variants: Sequence[RescoreVariant] = RESCORE_VARIANTS, window: Optional[Dict[str, Any]] = None,
            conf_thresh: float = 0.35) -> Dict[str, Any]:
    """Offline re-scoring of the generated runs that kept their snapshots (``--record-snapshots``) under
    ``confirmation`` (the campaign's rule, a ConfirmationConfig dict) with each variant's overrides:
    ``{variant: {family: {"runs", "walkers", "walkers_confirmed", "fraction_confirmed", "false_people"}}}``
    (family ``all`` too). A variant with window overrides merges each window's recorded detections again
    (``window``: the campaign's WindowConfig dict, ``conf_thresh`` its detection threshold). The runs' actions
    stay those of the campaign's rule (the policy's own tracker and the stop rule used it), so only the
    scoring changes."""
    from social_active_perception.evaluation.episode import rewindow, score_snapshots
    from social_active_perception.perception.window import WindowConfig
    from social_active_perception.policy.confirmation import ConfirmationConfig

    rs = [r for r in records if r.get("suite") == "gen" and r.get("snapshots") and r["scenario"] in SCENARIOS]
    out: Dict[str, Any] = {}
    for name, over, win in variants:
        cfg = ConfirmationConfig(**dict(confirmation, **over))
        wcfg = None if win is None else WindowConfig.from_mapping(dict(window or {}, **win))
        acc: Dict[str, Dict[str, List[float]]] = {}
        for r in rs:
            snaps = r["snapshots"] if wcfg is None else [rewindow(s, wcfg, conf_thresh) for s in r["snapshots"]]
            s = score_snapshots(snaps, cfg)
            walk = set(r.get("walking_ids") or [])
            n = int(r["n_true_people"])
            for fam in (r["family"], ALL):
                a = acc.setdefault(fam, {"walkers": [], "walkers_confirmed": [], "fraction": [], "fp": [],
                                         "everyone": []})
                a["walkers"].append(len(walk))
                a["walkers_confirmed"].append(len(walk & set(s.found)))
                if n:
                    a["fraction"].append(len(set(s.found)) / float(n))
                    a["everyone"].append(float(len(set(s.found)) == n))
                a["fp"].append(s.false_people)
        out[name] = {fam: {"runs": len(a["fp"]), "walkers": int(sum(a["walkers"])),
                           "walkers_confirmed": int(sum(a["walkers_confirmed"])),
                           "everyone": int(sum(a["everyone"])),
                           "fraction_confirmed": metrics.mean_interval(a["fraction"]),
                           "false_people": metrics.mean_interval(a["fp"])}
                     for fam, a in acc.items()}
    return out


def rescore_markdown(res: Dict[str, Any], label: str) -> List[str]:
    """Markdown table of :func:`rescore` (one row per variant and family)."""
    if not res:
        return []
    lines = ["### Variants of the tracked rule and of the window merge, re-scored offline (%s)" % label, "",
             "The campaign's runs re-scored offline from their recorded perception windows (`--record-snapshots`, "
             "evaluation/episode.score_snapshots; a window variant merges each window's recorded detections again, "
             "evaluation/episode.rewindow) under each variant; the robot's actions are those of the campaign's "
             "rule. *walkers confirmed*: ground-truth walking people matched by a confirmed detection in some window.",
             "", "| variant | family | runs | everyone confirmed | walkers confirmed | fraction confirmed | "
             "false people / run |", "|---|---|---:|---:|---|---|---|"]
    for name, per in res.items():
        for fam in sorted(per, key=lambda f: (f == ALL, f)):
            s = per[fam]
            lines.append("| %s | %s | %d | %s | %s | %s | %s |" % (
                name, "**%s**" % fam if fam == ALL else fam, s["runs"],
                "%d" % s["everyone"] if "everyone" in s else "-",
                "%d of %d" % (s["walkers_confirmed"], s["walkers"]) if s["walkers"] else "-",
                fmt_ci(s["fraction_confirmed"], 3), fmt_ci(s["false_people"])))
    lines.append("")
    return lines


def configs_table(campaigns: Sequence[Tuple[str, List[Dict[str, Any]]]], policy: str = "deterministic",
                  tune_ap: Optional[Dict[str, float]] = None, pipelines: Optional[Dict[str, str]] = None
                  ) -> List[str]:
    """One table of whole configurations (a campaign each, same worlds and seeds), the first the reference:
    ``campaigns`` = [(label, results.jsonl records)]; ``policy`` rows of the generated worlds, both scenarios.
    *vs first* is the paired difference of the fraction confirmed (same world, scenario and seed);
    ``tune_ap[pipeline]`` (optional) the detection tune sets' VOC AP0.5 of the campaign's pipeline
    (``pipelines[label]``)."""
    def key(r: Dict[str, Any]) -> str:
        return "%s/%s/%s" % (r["world"], r["scenario"], r["seed"])

    rows = []
    for label, recs in campaigns:
        rs = [r for r in recs if r.get("suite") == "gen" and r.get("policy") == policy and r["n_true_people"] > 0]
        rows.append((label, rs, {key(r): fraction_confirmed(r) for r in rs}))
    if not rows or not rows[0][1]:
        return []
    ref = rows[0][2]
    lines = ["| configuration | pipeline | detection tune VOC AP0.5 | runs | everyone confirmed | fraction confirmed "
             "| vs first (paired) | false people / run | robot-driven collisions | DANGER - DISCOVER, actions to "
             "1st confirmed |", "|---|---|---|---:|---|---|---|---|---:|---|"]
    for i, (label, rs, frac) in enumerate(rows):
        everyone = sum(1 for r in rs if len(set(r["confirmed_found_ids"])) >= r["n_true_people"])
        pipe = (pipelines or {}).get(label, "")
        ap = (tune_ap or {}).get(pipe)
        a = by_pair([r for r in rs if r["scenario"] == "DANGER"], first_confirmed)
        b = by_pair([r for r in rs if r["scenario"] == "DISCOVER"], first_confirmed)
        lines.append("| %s | %s | %s | %d | %s | %s | %s | %s | %d | %s |" % (
            ("**%s**" % label) if i == 0 else label, ("`%s`" % pipe) if pipe else "-",
            "%.3f" % ap if ap is not None else "-", len(rs),
            fmt_ci(metrics.wilson_interval(everyone, len(rs)), pct=True),
            fmt_ci(metrics.mean_interval(list(frac.values())), 3),
            "-" if i == 0 else fmt_diff(metrics.paired_difference(frac, ref)),
            fmt_ci(metrics.mean_interval([r["confirmed_false_people"] for r in rs])),
            sum(robot_driven(r) for r in rs), fmt_diff(metrics.paired_difference(a, b), 2)))
    lines.append("")
    return lines
