"""The demo's scoring of a policy log against ground truth (needs the ROS environment: imports ros/)."""
from __future__ import annotations

import json

import numpy as np

from social_active_perception.ros.demo import score_run


class FakeMonitor:
    def __init__(self, truth):
        self.truth = truth

    def truth_at(self, t):
        return self.truth, [7]


def test_score_run_counts_found_and_false_people(tmp_path):
    log = tmp_path / "log.jsonl"
    rec = {"step": 0, "time": 1.0, "outcome": "SUCCEEDED", "decision": {"action_name": "GO_UNDEFINED"},
           "reward": {"delta_reward": 0.0, "cumulative_reward": 0.0},
           "state_after": {"people": [[5.0, 5.0]]}}
    rec2 = dict(rec, step=1, time=2.0, state_after={"people": [[1.1, 1.0], [5.1, 5.0]]},
                reward={"delta_reward": 3.0, "cumulative_reward": 3.0})
    log.write_text(json.dumps(rec) + "\n" + json.dumps(rec2) + "\n")
    s = score_run(str(log), FakeMonitor(np.array([[1.0, 1.0]])))
    assert s["actions"] == 2 and s["true_people"] == 1
    assert s["people_found"] == 1 and s["found_at_action"] == {"7": 2}
    assert s["false_people"] == 1  # (5, 5) and (5.1, 5) are one place
    assert s["accuracy_eq_6_1"] == 1.0
    assert [x["found_so_far"] for x in s["steps"]] == [0, 1]
