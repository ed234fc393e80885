"""run_experiments --compare-classifiers: suite naming, job plan, comparison table (pure logic, no simulator)."""
from __future__ import annotations

import argparse
import math

from social_active_perception.evaluation import experiments


def _result(suite, world, scenario, seed, n, found, first, conf_found, conf_first, fp, cfp, actions):
    return {"suite": suite, "world": world, "scenario": scenario, "policy": "deterministic", "seed": seed,
            "n_true_people": n, "found_ids": found, "first_found_action": first, "false_people": fp,
            "confirmed_found_ids": conf_found, "first_confirmed_action": conf_first, "confirmed_false_people": cfp,
            "false_people_objects": {}, "confirmed_false_people_objects": {}, "actions": 3, "sim_time": 10.0,
            "wall_time": 1.0, "distance": 2.0, "collisions": 0, "distance_confidence": [], "action_names": actions}


def test_suite_name_round_trip_and_lab_detection():
    assert experiments.suite_name("lab", "approach") == "lab~approach"
    assert experiments.suite_name("lab_tracked", None) == "lab_tracked"
    assert experiments.split_suite("lab_tracked~denoised") == ("lab_tracked", "denoised")
    assert experiments.split_suite("airport") == ("airport", None)
    assert experiments._is_lab("lab~approach") and experiments._is_lab("lab_tracked")
    assert not experiments._is_lab("airport")
    assert experiments.compared_classifiers("adaptive", ["approach", "adaptive", "approach", "denoised"]) == [
        "approach", "denoised"]
    assert experiments.compared_classifiers("adaptive", None) == []


def test_plan_jobs_adds_lab_suites_per_compared_classifier_only():
    args = argparse.Namespace(suite="all", lab_stop_rules=["any", "tracked"], compare_presets=["social_confirm"],
                              worlds=["lab_queue"], scenarios=["DANGER", "DISCOVER"], seeds=2, airport_seeds=1,
                              classifier="adaptive", compare_classifiers=["approach", "adaptive"],
                              learned_model=None, dqn_model=None)
    jobs = experiments.plan_jobs(args)
    extra = [j for j in jobs if "~" in j[0]]
    # 2 rules x 1 world x 2 scenarios x 2 seeds, main policy preset only, the main classifier not repeated
    assert len(extra) == 8
    assert {j[0] for j in extra} == {"lab~approach", "lab_tracked~approach"}
    assert {j[3] for j in extra} == {"deterministic"}
    main_lab = [j for j in jobs if j[0] in ("lab", "lab_tracked")]
    assert len(main_lab) == 16  # 2 rules x 2 policies (deterministic, @social_confirm) x 2 scenarios x 2 seeds
    assert len({experiments.run_key(*j) for j in jobs}) == len(jobs)  # no key collides
    assert sum(1 for j in jobs if j[0] == "airport") == 2 * 2 + 4  # 2 deterministic x 2 scenarios + 4 baselines


def test_plan_jobs_first_seed_shifts_every_suite():
    args = argparse.Namespace(suite="all", lab_stop_rules=["tracked"], compare_presets=[], worlds=["lab_queue"],
                              scenarios=["DANGER"], seeds=2, airport_seeds=1, first_seed=20, classifier="adaptive",
                              compare_classifiers=[], learned_model=None, dqn_model=None)
    jobs = experiments.plan_jobs(args)
    assert sorted({j[4] for j in jobs if j[0] == "lab_tracked"}) == [20, 21]
    assert {j[4] for j in jobs if j[0] == "airport"} == {20}


def _comparison_records():
    recs = []
    for seed in range(2):
        # main classifier: DANGER first detection after 2 actions, DISCOVER after 1; same first action
        recs.append(_result("lab", "lab_queue", "DANGER", seed, 2, [0, 1], {"0": 2, "1": 3}, [], {}, 0, 0,
                            ["GO_UNDEFINED"]))
        recs.append(_result("lab", "lab_queue", "DISCOVER", seed, 2, [0], {"0": 1}, [], {}, 1, 0, ["GO_UNDEFINED"]))
        recs.append(_result("lab", "lab_only_obstacles", "DANGER", seed, 0, [], {}, [], {}, 3, 1, ["SCANNING"]))
        recs.append(_result("lab", "lab_only_obstacles", "DISCOVER", seed, 0, [], {}, [], {}, 1, 0, ["SCANNING"]))
        # compared classifier: DANGER 0 actions, DISCOVER 2 (seed 0) / never (seed 1); different first actions
        recs.append(_result("lab~approach", "lab_queue", "DANGER", seed, 2, [0, 1], {"0": 0, "1": 1}, [], {}, 0, 0,
                            ["GO_LIKELY"]))
        recs.append(_result("lab~approach", "lab_queue", "DISCOVER", seed, 2, [0, 1] if seed == 0 else [],
                            {"0": 2, "1": 2} if seed == 0 else {}, [], {}, 0, 0, ["GO_UNDEFINED"]))
        recs.append(_result("lab~approach", "lab_only_obstacles", "DANGER", seed, 0, [], {}, [], {}, 0, 0,
                            ["SCANNING"]))
    # another policy preset's runs must not enter the comparison
    other = _result("lab", "lab_queue", "DANGER", 0, 2, [0, 1], {"0": 9, "1": 9}, [], {}, 7, 7, ["SCANNING"])
    other["policy"] = "deterministic@social_confirm"
    return recs + [other]


def test_classifier_comparison_numbers():
    comp = experiments.classifier_comparison(_comparison_records(), "adaptive", ["approach", "adaptive"])
    assert set(comp) == {"lab"}  # no lab_tracked records
    main, app = comp["lab"]["adaptive"], comp["lab"]["approach"]
    assert list(comp["lab"]) == ["adaptive", "approach"]  # main first
    assert main["runs"] == 8 and app["runs"] == 6
    assert main["DANGER"]["mean"] == 2.0 and main["DISCOVER"]["mean"] == 1.0 and main["danger_fewer"] is False
    assert app["DANGER"]["mean"] == 0.0 and app["DISCOVER"]["mean"] == 2.0 and app["danger_fewer"] is True
    assert app["DISCOVER"]["runs"] == 2 and app["DISCOVER"]["never"] == 1
    assert main["same_first"] == {"pairs": 4, "first_identical": 4}
    assert app["same_first"] == {"pairs": 2, "first_identical": 0}
    assert main["all_found"] == 0.5  # DANGER 2/2 runs, DISCOVER 0/2 (found 1 of 2)
    assert main["all_found_lowest"] == {"world": "lab_queue", "scenario": "DISCOVER", "fraction": 0.0}
    assert app["all_found"] == 0.75
    fp = main["false_people"]
    assert fp["any"]["lab_only_obstacles"]["mean"] == 2.0  # (3 + 1) / 2 per seed
    assert fp["tracked"]["lab_only_obstacles"]["mean"] == 0.5
    assert fp["any"]["all"]["mean"] == 1.25  # (0+1+3+1) x 2 / 8
    assert math.isnan(fp["any"]["lab_occlusion_object"]["mean"])  # world not run
    assert app["false_people"]["any"]["lab_only_obstacles"]["mean"] == 0.0


def test_classifier_table_rows():
    comp = experiments.classifier_comparison(_comparison_records(), "adaptive", ["approach"])
    lines = experiments.classifier_table(comp, "adaptive")
    rows = [ln for ln in lines if ln.startswith("| adaptive") or ln.startswith("| approach")]
    assert len(rows) == 2
    assert rows[0].startswith("| adaptive (main) | 8 | 2.00 +- 0.00 (0 never) | 1.00 +- 0.00 (0 never) | **no** | 4 / 4 "
                              "| 50% (0% queue/DISCOVER) | 2.00 +- 1.00 / 0.50 +- 0.50 | - / - | 1.25 +- 1.09 / ")
    assert rows[1].startswith("| approach | 6 | 0.00 +- 0.00 (0 never) | 2.00 +- 0.00 (1 never) | yes | 0 / 2 | 75% ")
    assert all(ln.count("|") == lines[2].count("|") for ln in rows)  # as many cells as the header
    assert experiments.classifier_table({}, "adaptive") == []


def test_results_markdown_has_the_comparison_section():
    recs = _comparison_records()
    s = experiments.summarize(recs)
    s["classifier_comparison"] = experiments.classifier_comparison(recs, "adaptive", ["approach"])
    md = experiments.results_markdown(s, "run_experiments --x", {
        "detection": "template", "checkpoint": None, "classifier": "adaptive", "policy_preset": "social",
        "conf_thresh": 0.35, "max_actions": 15, "airport_budget": 120.0,
        "confirmation": experiments.load_confirmation_config().to_dict()}, [])
    assert "### Leg classifier presets compared" in md
    assert "| adaptive (main) | 8 |" in md and "| approach | 6 |" in md
    # the compared suites do not leak into the main lab tables
    main_table = md.split("### Leg classifier presets compared")[0]
    assert "lab~approach" not in main_table and "| approach |" not in main_table
