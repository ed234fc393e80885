"""Chapter 6 metrics (Eq 6.1-6.2) and the in-process episode runner / experiment bookkeeping."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from social_active_perception.evaluation import experiments, metrics
from social_active_perception.evaluation.episode import (
    DeterministicAdapter,
    EpisodeConfig,
    PerceptionPipeline,
    StaticAdapter,
    match_to_truth,
    run_episode,
)
from social_active_perception.policy import DeterministicPolicy, load_policy_config


def test_accuracy_eq_6_1_with_people():
    # 3 people, 10 runs: 8 runs found all three, 2 runs found two -> (8*3 + 2*2) / 30
    found = [3] * 8 + [2] * 2
    assert metrics.accuracy_eq_6_1(found, 3, [0] * 10) == pytest.approx(28 / 30)


def test_accuracy_eq_6_1_without_people_scores_false_positives():
    # only obstacles: 1 - (runs with a false person) / runs
    assert metrics.accuracy_eq_6_1([0] * 10, 0, [0] * 7 + [2, 1, 1]) == pytest.approx(0.7)
    assert metrics.accuracy_eq_6_1([0], 0, [0]) == 1.0
    with pytest.raises(ValueError):
        metrics.accuracy_eq_6_1([], 3, [])


def test_actions_to_first_and_max():
    r = {"first_found_action": {"0": 2, "4": 0, "7": 5}}
    assert metrics.actions_to_first(r) == 0.0
    assert metrics.actions_to_max(r) == 5.0
    assert math.isnan(metrics.actions_to_first({"first_found_action": {}}))


def test_paired_difference_by_hand():
    # differences 0.1, 0.2, 0.3 on the common seeds "1", "2", "3" ("4" has no partner)
    a = {"1": 0.5, "2": 0.6, "3": 0.9, "4": 1.0}
    b = {"1": 0.4, "2": 0.4, "3": 0.6}
    d = metrics.paired_difference(a, b)
    # mean 0.2, sample sd 0.1, t(0.975, 2) = 4.302653, half width 4.302653 * 0.1 / sqrt(3) = 0.248414
    assert d["n"] == 3 and d["mean"] == pytest.approx(0.2)
    assert d["low"] == pytest.approx(0.2 - 0.248414, abs=1e-6) and d["high"] == pytest.approx(0.448414, abs=1e-6)
    one = metrics.paired_difference({"1": 1.0}, {"1": 0.5})
    assert one["n"] == 1 and one["mean"] == 0.5 and math.isnan(one["low"])
    assert metrics.paired_difference({}, {"1": 0.5})["n"] == 0


def test_wilson_interval_by_hand():
    # 14 of 16, z = 1.959964: centre (p + z^2/2n) / (1 + z^2/n) = 0.802397, half width 0.162625
    w = metrics.wilson_interval(14, 16)
    assert w["k"] == 14 and w["n"] == 16 and w["mean"] == 0.875
    assert w["low"] == pytest.approx(0.639772, abs=1e-5) and w["high"] == pytest.approx(0.965023, abs=1e-5)
    # all 10 of 10: the upper bound is 1, the lower n / (n + z^2) (never 1, unlike the normal approximation)
    w = metrics.wilson_interval(10, 10)
    assert w["high"] == pytest.approx(1.0) and w["low"] == pytest.approx(10 / (10 + 1.959964 ** 2), abs=1e-6)
    assert math.isnan(metrics.wilson_interval(0, 0)["mean"])
    with pytest.raises(ValueError):
        metrics.wilson_interval(3, 2)
    # the mean interval of one sample is the paired difference's
    m = metrics.mean_interval([0.1, 0.2, 0.3])
    assert m["mean"] == pytest.approx(0.2) and m["high"] == pytest.approx(0.448414, abs=1e-6)


def test_correlation_of_a_perfect_line():
    d = np.linspace(1, 6, 20)
    c = metrics.distance_confidence_correlation(np.stack([d, 0.97 - 0.04 * d], axis=1))
    assert c["correlation"] == pytest.approx(-1.0)
    assert c["slope"] == pytest.approx(-0.04) and c["intercept"] == pytest.approx(0.97)


def test_match_to_truth_is_one_to_one_within_radius():
    det = np.array([[0.0, 0.0], [0.1, 0.0], [5.0, 5.0]])
    truth = np.array([[0.05, 0.0], [3.0, 0.0]])
    di, ti, un = match_to_truth(det, truth, 0.5)
    assert len(di) == 1 and ti.tolist() == [0]
    assert sorted(un.tolist()) == sorted(set(range(3)) - set(di.tolist()))


def _policy(scenario):
    cfg = load_policy_config(overrides={"preset": "social", "scenario": scenario, "seed": 0})
    return DeterministicAdapter(DeterministicPolicy(scenario, cfg))


def test_episode_is_deterministic_and_bounded():
    cfg = EpisodeConfig(world="lab_occlusion_target", scenario="DANGER", seed=3, max_actions=3, max_time=60.0,
                        stop_when_all_found=False)
    a = run_episode(cfg, PerceptionPipeline.from_config("leg_pairs", overrides={"classifier": "adaptive"}), _policy("DANGER"))
    b = run_episode(cfg, PerceptionPipeline.from_config("leg_pairs", overrides={"classifier": "adaptive"}), _policy("DANGER"))
    assert a.actions == b.actions == 3
    assert a.found_ids == b.found_ids and a.distance == b.distance and a.sim_time == b.sim_time
    assert 0 <= a.people_found <= a.n_true_people == 1
    assert a.distance > 0.0  # the policy's goals moved the robot
    assert sum(a.nav_outcomes.values()) == 3
    assert a.steps[0]["action_index"] == 0 and "action" in a.steps[0]


def test_static_baseline_never_moves():
    cfg = EpisodeConfig(world="lab_queue", seed=0, max_actions=2, stop_when_all_found=False)
    r = run_episode(cfg, PerceptionPipeline.from_config("leg_pairs", overrides={"classifier": "thesis"}), StaticAdapter())
    assert r.distance == 0.0 and r.nav_outcomes == {"NO_GOAL": 2}


def test_results_resume_and_section_replace(tmp_path):
    p = tmp_path / "results.jsonl"
    p.write_text(json.dumps({"key": "lab/w/DANGER/deterministic/0"}) + "\n" + '{"key": "cut')  # an interrupted line
    assert set(experiments.load_done(str(p))) == {"lab/w/DANGER/deterministic/0"}
    md = tmp_path / "RESULTS.md"
    md.write_text("# Results\n\n## Detection\n\nkeep me\n\n## Experiments (thesis chapter 6)\n\nold\n\n## Other\n\nx\n")
    experiments.replace_section(str(md), "## Experiments (thesis chapter 6)", "## Experiments (thesis chapter 6)\n\nnew")
    text = md.read_text()
    assert "keep me" in text and "new" in text and "old" not in text and "## Other" in text


# ---------------------------------------------------------------------------- detection definitions
def _rec(k, robot, people, conf, truth, ids=None):
    people = np.asarray(people, dtype=float).reshape(-1, 2)
    truth = np.asarray(truth, dtype=float).reshape(-1, 2)
    return {"action_index": k, "sim_time": float(k), "robot": list(robot), "people": people.tolist(),
            "conf": list(conf), "support": [10] * len(people), "n_scans": 10, "truth": truth.tolist(),
            "truth_ids": list(ids if ids is not None else range(len(truth)))}


def test_scorer_matches_one_to_one_so_one_detection_finds_one_person():
    from social_active_perception.evaluation.episode import score_snapshots
    from social_active_perception.policy.confirmation import THESIS

    # two people 0.4 m apart, one detection between them: one person found, not two
    s = score_snapshots([_rec(0, [0, 0, 0], [[3.0, 0.2]], [0.9], [[3.0, 0.0], [3.0, 0.4]])], THESIS)
    assert len(s.found) == 1 and s.false_people == 0
    # two detections on one person: one person found, the other detection is a false positive
    s = score_snapshots([_rec(0, [0, 0, 0], [[3.0, 0.0], [3.1, 0.1]], [0.9, 0.8], [[3.0, 0.05]])], THESIS)
    assert len(s.found) == 1 and s.false_detections == 1 and s.false_people == 1


def test_false_people_are_counted_among_confirmed_detections_only():
    from social_active_perception.evaluation.episode import score_snapshots
    from social_active_perception.policy.confirmation import THESIS, ConfirmationConfig

    tracked = ConfirmationConfig(rule="tracked")
    # a cone misfires once (0.6) and then never again while the robot moves: a false person for the
    # thesis rule, none for the tracked rule
    recs = [_rec(0, [0, 0, 0], [[2.0, 1.0]], [0.6], []), _rec(1, [1, 0, 0], [], [], []),
            _rec(2, [1.5, 0, 0], [], [], [])]
    assert score_snapshots(recs, THESIS).false_people == 1
    assert score_snapshots(recs, tracked).false_people == 0
    # one that stays confident from every viewpoint is a false person under both rules
    recs = [_rec(k, [0.6 * k, 0, 0], [[4.0, 1.0]], [0.9], []) for k in range(3)]
    assert score_snapshots(recs, tracked).false_people == 1


def test_first_detection_vs_first_confirmation():
    from social_active_perception.evaluation.episode import score_snapshots
    from social_active_perception.policy.confirmation import THESIS, ConfirmationConfig

    # seen from the start pose (action 0), confirmed after the first action moved the robot 1 m
    recs = [_rec(0, [0, 0, 0], [[3.0, 0.0]], [0.8], [[3.0, 0.0]], [7]),
            _rec(1, [1, 0, 0], [[3.0, 0.0]], [0.85], [[3.0, 0.0]], [7])]
    thesis = score_snapshots(recs, THESIS)
    tracked = score_snapshots(recs, ConfirmationConfig(rule="tracked"))
    assert thesis.found == {7: 0} and tracked.found == {7: 1}
    result = {"first_found_action": {"7": 0}, "first_confirmed_action": {"7": 1}}
    assert metrics.actions_to_first(result) == 0.0
    assert metrics.actions_to_first(result, "tracked") == 1.0
    with pytest.raises(ValueError):
        metrics.actions_to_first(result, "sometimes")


def test_nearest_object_kinds():
    from social_active_perception.evaluation.episode import nearest_object_kinds
    from social_active_perception.sim.world import load_world

    w = load_world("lab_only_obstacles")
    cone = next(o for o in w.obstacles if o.kind == "cone")
    desk = next(o for o in w.obstacles if o.kind == "small_desk")
    places = [cone.center + [cone.radius + 0.1, 0.0], desk.center, [0.5, 0.5]]
    assert nearest_object_kinds(w, places) == {"cone": 1, "small_desk": 1, "other": 1}


def test_episode_scores_both_rules_and_stop_rule():
    cfg = EpisodeConfig(world="lab_occlusion_target", scenario="DANGER", seed=0, max_actions=3, max_time=60.0,
                        stop_rule="tracked")
    r = run_episode(cfg, PerceptionPipeline.from_config("leg_pairs", overrides={"classifier": "adaptive"}), _policy("DANGER"), record_snapshots=True)
    assert len(r.snapshots) == r.actions + 1
    assert set(r.confirmed_found_ids) <= set(r.found_ids)  # confirmed implies detected
    for pid, k in r.first_confirmed_action.items():
        assert k >= max(1, r.first_found_action[pid])  # confirming needs a move
    with pytest.raises(ValueError):
        EpisodeConfig(world="lab_queue", stop_rule="never")


def _result(suite, world, scenario, policy, seed, n, found, first, conf_found, conf_first, fp, cfp):
    return {"suite": suite, "world": world, "scenario": scenario, "policy": policy, "seed": seed,
            "n_true_people": n, "found_ids": found, "first_found_action": first, "false_people": fp,
            "confirmed_found_ids": conf_found, "first_confirmed_action": conf_first, "confirmed_false_people": cfp,
            "false_people_objects": {"cone": fp} if fp else {}, "confirmed_false_people_objects": {},
            "actions": 3, "sim_time": 10.0, "wall_time": 1.0, "distance": 2.0, "collisions": 0,
            "distance_confidence": []}


def test_summary_and_goal_checks():
    recs = []
    for seed in range(2):
        recs.append(_result("lab_tracked", "lab_queue", "DANGER", "deterministic", seed, 1, [0], {"0": 0},
                            [0], {"0": 1}, 0, 0))
        recs.append(_result("lab_tracked", "lab_queue", "DISCOVER", "deterministic", seed, 1, [0], {"0": 0},
                            [0], {"0": 3}, 0, 0))
        recs.append(_result("lab_tracked", "lab_only_obstacles", "DANGER", "deterministic", seed, 0, [], {},
                            [], {}, 2, 0))
        recs.append(_result("airport", "airport_terminal", "DANGER", "deterministic", seed, 10, list(range(8)), {},
                            list(range(5)), {}, 9, 1))
        recs.append(_result("airport", "airport_terminal", "-", "nearest", seed, 10, list(range(9)), {},
                            list(range(4)), {}, 9, 1))
    s = experiments.summarize(recs)
    fd = s["first_detection"]["lab_tracked"]["deterministic"]
    assert fd["DANGER"]["mean"] == 1.0 and fd["DISCOVER"]["mean"] == 3.0
    checks = {g: ok for g, _, ok in experiments.goal_checks(s)}
    assert checks["lab: DANGER reaches its first detection in fewer actions than DISCOVER "
                  "(suite `lab_tracked`, tracked rule, deterministic)"] is True
    assert checks["lab: zero false people in lab_only_obstacles (suite `lab_tracked`, tracked rule, deterministic)"]
    air = s["configs"]["airport/airport_terminal/DANGER/deterministic"]
    assert air["any"]["fraction_found"]["mean"] == 0.8 and air["tracked"]["fraction_found"]["mean"] == 0.5
    assert checks["airport: fraction of people found higher than every baseline (any rule, deterministic DANGER)"] \
        is False  # 0.8 < nearest 0.9
    assert checks["airport: fraction of people confirmed higher than every baseline "
                  "(tracked rule, deterministic DANGER)"] is True  # 0.5 > 0.4
    md = experiments.results_markdown(s, "run_experiments --x", {
        "detection": "template", "checkpoint": None, "classifier": "adaptive", "policy_preset": "social",
        "conf_thresh": 0.35, "max_actions": 15, "airport_budget": 120.0,
        "confirmation": experiments.load_confirmation_config().to_dict()}, [])
    assert "| **no** |" in md and "tracked rule" in md and "How to read these numbers:" in md
    assert md.startswith("## Experiments (thesis chapter 6)\n")
    md2 = experiments.results_markdown(s, "run_experiments --x", {
        "detection": "drspaam", "checkpoint": "m.pt", "hybrid": True, "classifier": "denoised",
        "policy_preset": "social", "conf_thresh": 0.35, "max_actions": 15, "airport_budget": 120.0,
        "confirmation": experiments.load_confirmation_config().to_dict()}, [], section="Experiments: hybrid")
    assert md2.startswith("## Experiments: hybrid\n") and "drspaam (m.pt) on the leg classifier's scan_likely" in md2


def test_detection_description_and_section_slug():
    raw = experiments.detection_description({"detection": "drspaam", "checkpoint": "a.pt", "hybrid": False})
    assert raw == 'drspaam (a.pt) on the raw scan ("DR-SPAAM only", `--raw`)'
    assert experiments.detection_description({"detection": "template"}).startswith("template")
    assert experiments.section_slug("Experiments: the thesis' hybrid detection") == \
        "experiments_the_thesis_hybrid_detection"
    assert experiments.section_slug("::") == "section"


def test_make_policy_presets_and_same_action_count():
    a = experiments.make_policy("deterministic@social_confirm", "DANGER", 0, {"policy_preset": "social"})
    b = experiments.make_policy("deterministic", "DANGER", 0, {"policy_preset": "social"})
    assert a.name == "deterministic@social_confirm" and a.policy.config.people_first_active
    assert b.name == "deterministic" and not b.policy.config.people_first
    assert a.policy.confirmation == experiments.load_confirmation_config()
    recs = []
    for seed, (danger, discover) in enumerate([(["GO_LIKELY*"], ["GO_UNDEFINED"]), (["SCANNING"], ["SCANNING"])]):
        for sc, acts in (("DANGER", danger), ("DISCOVER", discover)):
            r = _result("lab", "lab_queue", sc, "deterministic", seed, 1, [0], {"0": 0}, [], {}, 0, 0)
            r["action_names"] = acts
            recs.append(r)
    sa = experiments.summarize(recs)["same_actions"]["lab"]["deterministic"]
    assert sa == {"pairs": 2, "identical": 1, "first_identical": 1}


def test_airport_goal_needs_the_paired_interval_above_zero():
    def cfg(values):
        ms = metrics.mean_std(list(values.values()))
        both = {"fraction_found": ms, "fraction_found_by_seed": values}
        return {"any": both, "tracked": both}

    base = {"0": 0.40, "1": 0.50, "2": 0.60}
    summary = {"configs": {
        "airport/airport_terminal/-/nearest": cfg(base),
        "airport/airport_terminal/DANGER/deterministic": cfg({"0": 0.50, "1": 0.60, "2": 0.70}),  # +0.1 on every seed
        "airport/airport_terminal/DISCOVER/deterministic": cfg({"0": 0.70, "1": 0.35, "2": 0.60}),  # +0.05 on average
    }}
    checks = {g: (v, ok) for g, v, ok in experiments.goal_checks(summary)}
    danger = checks["airport: fraction of people found higher than every baseline (any rule, deterministic DANGER)"]
    discover = checks["airport: fraction of people found higher than every baseline (any rule, deterministic DISCOVER)"]
    assert danger[1] is True and "paired difference +0.100" in danger[0]
    assert discover[1] is False and "not distinguishable" in discover[0]  # higher mean, interval [-0.53, +0.63]


def test_all_found_goal_pools_the_runs_of_each_scenario():
    def cfg(fraction, runs=10):
        row = {"n_true_people": 1, "runs": runs, "all_found_fraction": fraction}
        return {"tracked": row, "any": row}

    summary = {"configs": {
        "lab_tracked/lab_queue/DANGER/deterministic": cfg(0.9),
        "lab_tracked/lab_occlusion_target/DANGER/deterministic": cfg(1.0),
        "lab_tracked/lab_queue/DISCOVER/deterministic": cfg(0.8),
        "lab_tracked/lab_occlusion_target/DISCOVER/deterministic": cfg(1.0),
    }}
    checks = {g: (v, ok) for g, v, ok in experiments.goal_checks(summary)}
    value, ok = checks["lab: all people found in >= 95% of runs, both scenarios "
                       "(suite `lab_tracked`, tracked rule, deterministic)"]
    # DANGER (9 + 10) / 20 = 95% meets it, DISCOVER (8 + 10) / 20 = 90% does not
    assert value == "DANGER 95%, DISCOVER 90% of the runs with people; lowest configuration 80% (lab_queue/DISCOVER)"
    assert ok is False
    summary["configs"]["lab_tracked/lab_queue/DISCOVER/deterministic"] = cfg(0.9)
    checks = {g: ok for g, _, ok in experiments.goal_checks(summary)}
    assert checks["lab: all people found in >= 95% of runs, both scenarios "
                  "(suite `lab_tracked`, tracked rule, deterministic)"] is True
