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
from social_active_perception.perception import leg_classifier as lc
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
    a = run_episode(cfg, PerceptionPipeline(lc.PRESETS["adaptive"]), _policy("DANGER"))
    b = run_episode(cfg, PerceptionPipeline(lc.PRESETS["adaptive"]), _policy("DANGER"))
    assert a.actions == b.actions == 3
    assert a.found_ids == b.found_ids and a.distance == b.distance and a.sim_time == b.sim_time
    assert 0 <= a.people_found <= a.n_true_people == 1
    assert a.distance > 0.0  # the policy's goals moved the robot
    assert sum(a.nav_outcomes.values()) == 3
    assert a.steps[0]["action_index"] == 0 and "action" in a.steps[0]


def test_static_baseline_never_moves():
    cfg = EpisodeConfig(world="lab_queue", seed=0, max_actions=2, stop_when_all_found=False)
    r = run_episode(cfg, PerceptionPipeline(), StaticAdapter())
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
