"""run_experiments on generated worlds: the tune / test split CLI, the generated-world report and its goal
rows, and the ## Goals table of docs/RESULTS.md (tools/results_summary.py). Pure logic, no simulator."""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

import pytest

from social_active_perception import goals_table
from social_active_perception.evaluation import experiments, gen_report
from social_active_perception.evaluation.factory import BASELINES
from social_active_perception.sim import worldgen

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))


def _args(**kw):
    base = dict(suite="gen", lab_stop_rules=["tracked"], compare_presets=["social"], worlds=None,
                scenarios=["DANGER", "DISCOVER"], seeds=1, airport_seeds=1, first_seed=0, classifier="denoised",
                compare_classifiers=[], learned_model=None, dqn_model=None, split="tune", families=None,
                worlds_per_family=3, gen_seeds=2, baseline_families=["hall"])
    base.update(kw)
    return argparse.Namespace(**base)


def test_plan_jobs_runs_the_first_worlds_of_the_split_and_baselines_in_their_families():
    jobs = experiments.plan_jobs(_args())
    worlds = sorted({j[1] for j in jobs})
    assert worlds == sorted(worldgen.split_world_names("tune", None, 3))
    assert {worldgen.parse_world_name(w)[1] for w in worlds} == {10000, 10001, 10002}
    # 4 families x 3 worlds x 2 run seeds x 2 presets x 2 scenarios, + hall: 3 worlds x 2 seeds x 4 baselines
    assert len([j for j in jobs if j[3].startswith("deterministic")]) == 4 * 3 * 2 * 2 * 2
    base = [j for j in jobs if j[3] in BASELINES]
    assert len(base) == 3 * 2 * len(BASELINES) and {j[2] for j in base} == {"-"}
    assert all(j[1].startswith("gen_hall_") for j in base)
    assert len({experiments.run_key(*j) for j in jobs}) == len(jobs)
    # world seed by world seed: a campaign stopped early has every family
    order = list(dict.fromkeys(j[1] for j in jobs))
    assert order[:4] == ["gen_lab_10000", "gen_office_10000", "gen_corridor_10000", "gen_hall_10000"]
    test = experiments.plan_jobs(_args(split="test", families=["corridor"], worlds_per_family=2, gen_seeds=1))
    assert sorted({j[1] for j in test}) == ["gen_corridor_20000", "gen_corridor_20001"]
    # gen+airport: the split's worlds and the airport, no lab configuration
    both = experiments.plan_jobs(_args(suite="gen+airport", split="test", worlds_per_family=1, gen_seeds=1))
    assert {j[0] for j in both} == {"gen", "airport"}
    # no --split: no generated worlds, even with --suite all; the airport has the coverage baseline
    none = experiments.plan_jobs(_args(suite="all", split=None, worlds=["lab_queue"]))
    assert not [j for j in none if j[0] == "gen"]
    assert {j[3] for j in none if j[0] == "airport"} >= set(BASELINES)


def test_every_record_says_its_split_and_seed_range():
    assert experiments.world_split("gen_office_20007") == {"split": "test", "split_seeds": [20000, 20099],
                                                          "family": "office", "world_seed": 20007}
    assert experiments.world_split("gen_hall_10003")["split"] == "tune"
    assert experiments.world_split("lab_queue") == {"split": "open", "split_seeds": None, "family": None,
                                                    "world_seed": None}


@pytest.mark.parametrize("argv", [
    ["--suite", "gen"],  # no split
    ["--suite", "gen+airport"],
    ["--suite", "gen", "--split", "tune", "--worlds-per-family", "0"],
    ["--suite", "gen", "--split", "tune", "--worlds-per-family", "101"],  # the split has 100 seeds
    ["--suite", "gen", "--split", "validation"],
    ["--suite", "gen", "--split", "tune", "--families", "kitchen"],
    ["--suite", "gen", "--split", "tune", "--pipeline", "no_such_pipeline"],
])
def test_cli_rejects_bad_split_arguments(argv, capsys):
    with pytest.raises(SystemExit) as e:
        experiments.main(argv + ["--results-md", ""])
    assert e.value.code == 2
    assert "error" in capsys.readouterr().err


def test_default_pipeline_name_resolves_to_the_perception_config():
    from social_active_perception.io_utils import load_yaml, package_path

    default = load_yaml(package_path("config", "perception.yaml"))["default"]
    assert experiments.resolve_pipeline("default") == default
    assert experiments.resolve_pipeline("default+track") == default + "+track"
    assert experiments.resolve_pipeline("leg_pairs") == "leg_pairs"


def _rec(world, scenario, policy, seed, n, confirmed, fp=0, first=None, robot_object=0, person_robot=0):
    fam, wseed = worldgen.parse_world_name(world)
    return {"suite": "gen", "world": world, "scenario": scenario, "policy": policy, "seed": seed,
            "n_true_people": n, "found_ids": list(range(n)), "confirmed_found_ids": list(range(confirmed)),
            "first_found_action": {}, "first_confirmed_action": {} if first is None else {"0": first},
            "false_people": fp + 2, "confirmed_false_people": fp, "confirmed_false_people_objects": {},
            "walking_ids": [0], "actions": 5, "sim_time": 50.0, "distance": 3.0,
            "collisions_robot_object": robot_object, "collisions_robot_person": 0,
            "collisions_person_robot": person_robot, "split": "test", "split_seeds": [20000, 20099],
            "family": fam, "world_seed": wseed}


def _campaign():
    recs = []
    for i in range(4):
        for fam in ("lab", "hall"):
            w = "gen_%s_%d" % (fam, 20000 + i)
            recs.append(_rec(w, "DANGER", "deterministic", 0, 4, 4, first=1))
            recs.append(_rec(w, "DISCOVER", "deterministic", 0, 4, 3 if i == 0 else 4, fp=1 if i == 0 else 0,
                             first=3 + i % 2, person_robot=1))
            if fam == "hall":
                recs.append(_rec(w, "-", "static", 0, 4, 0))
                recs.append(_rec(w, "-", "random", 0, 4, 1 + i % 2))
                recs.append(_rec(w, "-", "nearest", 0, 4, 2))
                recs.append(_rec(w, "-", "coverage", 0, 4, 3 if i < 2 else 1, robot_object=1))
    return recs


def test_generated_report_goal_rows_with_intervals():
    gen = gen_report.summarize_gen(_campaign())
    assert gen["families"] == ["lab", "hall"] and gen["world_seeds"] == [20000, 20003]
    assert gen_report.split_label(gen) == "test (world seeds 20000-20003 of 20000-20099, run seed 0)"
    allg = gen["groups"]["all/DISCOVER/deterministic"]
    assert allg["everyone_confirmed"]["k"] == 6 and allg["everyone_confirmed"]["n"] == 8
    assert "all/-/static" not in gen["groups"] and "hall/-/static" in gen["groups"]  # baselines per family only
    rows = {r["goal"].split(" (")[0]: r for r in gen_report.goal_rows(gen, "deterministic", "social_confirm_auto")}
    ev = rows["everyone confirmed in >= 95% of runs"]
    assert ev["met"] is False and ev["value"].startswith("88% of 16 runs")  # 14 of 16
    assert rows["<= 0.1 false people per run"]["value"] == "0.12 per run over 16 runs"
    coll = rows["0 robot-driven collisions"]
    assert coll["met"] is True and "person->robot 8" in coll["value"]  # the pedestrians' own are apart
    dd = rows["DANGER reaches its first confirmed person in fewer actions than DISCOVER"]
    assert dd["met"] is True and "-2.50 actions over 8" in dd["value"]  # DANGER 1, DISCOVER 3 or 4
    hall = [r for r in gen_report.goal_rows(gen, "deterministic") if "hall family" in r["goal"]]
    # DANGER confirms everyone: above every baseline on every world; DISCOVER ties coverage on one world and the
    # paired interval over 4 worlds reaches below zero
    assert [r["met"] for r in hall] == [True, False]
    assert "vs static +1.000 [+1.000, +1.000]" in hall[0]["value"] and "weakest: vs coverage" in hall[0]["ci"]
    md = "\n".join(gen_report.gen_markdown(gen, lambda p: "social_confirm_auto" if p == "deterministic" else p))
    assert "| hall | coverage | - | 4 |" in md and "| **all** | **social_confirm_auto** | DANGER | 8 |" in md


def test_airport_goal_rows_pair_by_seed_against_every_baseline():
    def cfg(by_seed):
        return {"tracked": {"fraction_found_by_seed": by_seed}, "any": {}}

    configs = {"airport/airport_terminal/DANGER/deterministic": cfg({"0": 0.5, "1": 0.6, "2": 0.7}),
               "airport/airport_terminal/-/static": cfg({"0": 0.0, "1": 0.0, "2": 0.0}),
               "airport/airport_terminal/-/nearest": cfg({"0": 0.4, "1": 0.5, "2": 0.6})}
    rows = gen_report.airport_rows(configs, "deterministic", "x", (0, 2))
    assert len(rows) == 1 and rows[0]["split"] == "open (airport_terminal, seeds 0-2)"
    assert rows[0]["met"] is False and "not run: random, coverage" in rows[0]["value"]


def test_goals_table_from_goal_files(tmp_path):
    d = tmp_path / "results"
    row = {"issue": 17, "goal": "g1", "value": "0.5", "ci": "0.4-0.6", "split": "test", "met": True}
    goals_table.write_goal_file(str(d / "experiments_test.json"), [row], "run_experiments --split test",
                                section="Experiments: test range")
    goals_table.write_goal_file(str(d / "detection.json"), [dict(row, issue=15, goal="AP", met=None)], "evaluate_detector")
    md = tmp_path / "RESULTS.md"
    md.write_text("# Results\n\n## Detection\n\ntext\n\n## Experiments: test range\n\nlong\n")
    assert goals_table.update_results_md(str(md), str(d))
    text = md.read_text()
    assert text.index("## Goals") < text.index("## Detection")  # the first section
    assert "| 15 | AP | 0.5 | 0.4-0.6 | test | - | `detection` |" in text
    assert "| 17 | g1 | 0.5 | 0.4-0.6 | test | yes | [experiments_test](#experiments-test-range) |" in text
    assert text.index("| 15 |") < text.index("| 17 |") and text.endswith("long\n")
    # an expected file that is absent (the Ray speed-up) gives pending rows naming its command, nothing measured
    assert "| 17 | a 2-worker Ray run >= 1.7x the throughput of 1 worker | pending: `benchmarks/bench_campaign.py` " \
        "| - | - | - | `campaign_speedup` |" in text
    assert goals_table.is_current(str(md), str(d)) and not goals_table.update_results_md(str(md), str(d))
    goals_table.write_goal_file(str(d / "experiments_test.json"), [dict(row, met=False)], "run_experiments")
    assert not goals_table.is_current(str(md), str(d))
    goals_table.update_results_md(str(md), str(d))
    assert md.read_text().count("## Goals") == 1 and "| 17 | g1 | 0.5 | 0.4-0.6 | test | **no** |" in md.read_text()
    with pytest.raises(goals_table.GoalFileError):
        goals_table.write_goal_file(str(d / "bad.json"), [{"goal": "x"}], "cmd")
    (d / "threshold_choice.json").write_text(json.dumps({"chosen": 0.75}))  # other data beside them: skipped
    # the detection report's own JSON (perception/dr_spaam/report.py goals) is read as issue 15's rows
    det = goals_table.detection_goal_file({"goals": [{"id": "real_span_vs_floor", "text": "span AP / floor",
                                                      "pipeline": "recommended", "value": 1.62, "target": 1.5,
                                                      "op": ">=", "met": True}]}, "detection.json")
    assert det["rows"] == [{"issue": 15, "goal": "span AP / floor >= 1.5 (pipeline recommended)", "value": "1.620",
                            "ci": "-", "split": "real bag general_tracking_moving_1 (evaluation only)", "met": True}]
    with pytest.raises(goals_table.GoalFileError, match="goals"):
        goals_table.detection_goal_file({"goals": [{"id": "x"}]}, "detection.json")
    assert [f["name"] for f in goals_table.load_goal_files(str(d))] == ["detection", "experiments_test"]
    (d / "bad.json").write_text(json.dumps({"command": "c", "rows": [dict(row, met="maybe")]}))
    with pytest.raises(goals_table.GoalFileError, match="bad.json"):
        goals_table.load_goal_files(str(d))


def test_results_summary_check_passes_on_the_shipped_results():
    p = subprocess.run([sys.executable, os.path.join(ROOT, "tools", "results_summary.py"), "--check"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr


def test_recommended_configuration_is_read_from_config_and_checked(tmp_path):
    rec = experiments.load_recommended()
    assert set(rec) == {"pipeline", "policy_preset", "confirmation"}
    from social_active_perception.perception.pipeline import PipelineConfig
    from social_active_perception.policy import load_policy_config

    assert PipelineConfig.from_config(experiments.resolve_pipeline(rec["pipeline"])).tracker.get("enabled")
    assert load_policy_config(overrides={"preset": rec["policy_preset"]}).people_first  # a shipped preset
    bad = tmp_path / "experiments.yaml"
    for text, word in (("other: 1\n", "recommended"), ("recommended: {pipeline: x, policy_preset: y, z: 1}\n", "z"),
                       ("recommended: {pipeline: '', policy_preset: y}\n", "recommended/pipeline"),
                       ("recommended: {pipeline: x, policy_preset: y, confirmation: [1]}\n", "confirmation")):
        bad.write_text(text)
        with pytest.raises(ValueError, match=word):
            experiments.load_recommended(str(bad))


def test_rescore_confirms_a_recorded_walker_only_with_the_walker_path():
    from social_active_perception.policy.confirmation import load_confirmation_config

    def snap(k, moving):
        xy = [[3.0, -2.0 + 6.0 * k]]  # 6 m between windows: never the same place twice
        return {"action_index": k, "sim_time": 5.0 * k, "robot": [0.0, 0.0, 0.0], "people": xy, "conf": [0.9],
                "footprint": None, "outline_radius": None, "view": None, "moving": [moving], "truth": xy,
                "truth_ids": [7]}

    run = dict(_rec("gen_corridor_10000", "DANGER", "deterministic", 0, 1, 0), walking_ids=[7],
               snapshots=[snap(k, True) for k in range(3)])
    still = dict(run, world="gen_corridor_10001", walking_ids=[], snapshots=[snap(k, False) for k in range(3)])
    rule = load_confirmation_config(overrides={"rule": "tracked", "min_moving_windows": 2}).to_dict()
    res = gen_report.rescore([run, still], rule)
    off, two = res["without the walker path (min_moving_windows 0)"], res["as run"]
    assert off["corridor"]["walkers_confirmed"] == 0 and off["all"]["fraction_confirmed"]["mean"] == 0.0
    assert two["corridor"]["walkers"] == 1 and two["corridor"]["walkers_confirmed"] == 1
    assert two["all"]["fraction_confirmed"]["mean"] == 0.5  # the walker, not the unflagged detections
    assert two["all"]["false_people"]["mean"] == 0.0
    assert "| as run | corridor | 2 | 1 | 1 of 1 |" in "\n".join(gen_report.rescore_markdown(res, "tune"))


def test_budget_curve_counts_people_confirmed_within_each_budget():
    a = dict(_rec("gen_lab_10000", "DANGER", "deterministic", 0, 4, 3), actions=20,
             first_confirmed_action={"0": 0, "1": 4, "2": 12})
    b = dict(_rec("gen_hall_10000", "DISCOVER", "deterministic", 0, 2, 2), actions=9,
             first_confirmed_action={"5": 3, "6": 9})  # stopped early: everyone confirmed at action 9
    other = dict(_rec("gen_hall_10000", "-", "static", 0, 2, 2), first_confirmed_action={"5": 0, "6": 0})
    curve = gen_report.budget_curve([a, b, other], experiments.budget_steps(20) + [30])
    assert sorted(curve) == ["all", "hall", "lab"] and sorted(curve["all"]) == [5, 10, 15, 20]  # 30 > the runs' 20
    assert curve["lab"][5]["fraction_confirmed"]["mean"] == 0.5 and curve["lab"][15]["fraction_confirmed"]["mean"] == 0.75
    assert curve["hall"][5]["fraction_confirmed"]["mean"] == 0.5 and curve["hall"][10]["everyone"]["k"] == 1
    assert curve["all"][10]["fraction_confirmed"]["mean"] == pytest.approx(0.5 * (0.5 + 1.0))
    md = "\n".join(gen_report.budget_markdown(curve, "tune", "social_confirm_auto"))
    assert "| lab | 1 | 0.500 (0%) | 0.500 (0%) | 0.750 (0%) | 0.750 (0%) |" in md
    assert "| **all** | 2 | 0.500 (0%) | 0.750 (50%) |" in md
    assert experiments.budget_steps(60) == [5, 10, 15, 20, 30, 40, 50, 60] and experiments.budget_steps(12) == [5, 10, 12]


def test_configs_table_pairs_every_configuration_with_the_first():
    ref = [r for r in _campaign() if r["policy"] == "deterministic"]
    other = [dict(r, confirmed_found_ids=list(range(r["n_true_people"] - 1)), confirmed_false_people=2,
                  collisions_robot_object=1) for r in ref]
    lines = gen_report.configs_table([("a", ref), ("b", other)], tune_ap={"p": 0.5}, pipelines={"a": "p", "b": "q"})
    head, rule, row_a, row_b = lines[:4]
    assert head.count("|") == rule.count("|") == row_a.count("|") == row_b.count("|")
    cells_a = [c.strip() for c in row_a.split("|")[1:-1]]
    cells_b = [c.strip() for c in row_b.split("|")[1:-1]]
    assert cells_a[:4] == ["**a**", "`p`", "0.500", "16"] and cells_b[:4] == ["b", "`q`", "-", "16"]
    # reference: 14 of 16 runs everyone confirmed (DISCOVER of seed 20000 misses one in lab and hall); b: none
    assert cells_a[4].startswith("88%") and cells_b[4].startswith("0%")
    # b confirms 3 of 4 in every run: paired -0.25 in 14 runs, 0 in the 2 where the reference also had 3
    assert cells_a[6] == "-" and cells_b[6].startswith("%+.3f [" % ((14 * -0.25) / 16))
    assert cells_b[7].startswith("2.00") and cells_b[8] == "16" and cells_a[8] == "0"
    assert gen_report.configs_table([("empty", [])]) == []
