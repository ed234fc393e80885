"""config/policy.yaml and the named presets (thesis constants in one place)."""
from __future__ import annotations

import pytest

from social_active_perception.io_utils import load_yaml
from social_active_perception.policy.config import (
    DEFAULT_CONFIG_PATH,
    PRESET_OVERRIDES,
    PRESETS,
    PolicyConfig,
    config_from_mapping,
    load_policy_config,
)
from social_active_perception.policy.deterministic import DeterministicPolicy


def test_yaml_is_the_thesis_examples_preset_and_its_presets_match_the_code():
    assert DEFAULT_CONFIG_PATH.endswith("config/policy.yaml")
    assert load_policy_config() == PRESETS["thesis_examples"]
    raw = load_yaml(DEFAULT_CONFIG_PATH)
    assert raw["presets"] == PRESET_OVERRIDES
    for name, cfg in PRESETS.items():
        assert load_policy_config(overrides={"preset": name}) == cfg


def test_thesis_constants():
    c = PRESETS["thesis_examples"]
    assert c.priorities == {"DANGER": [1.0, 0.5, 0.1], "DISCOVER": [0.5, 1.0, 0.1]}  # Eq 5.8
    assert c.reward_weights["DISCOVER"] == [[1.0, 0.5, 2.0], [1.0, 0.5, -0.5]]  # Eq 5.23
    assert c.reward_weights["DANGER"] == [[1.0, 1.0, 2.0], [1.0, 1.0, -2.0]]  # Eq 5.24
    assert (c.epsilon, c.distance_threshold, c.approach_distance, c.scan_distance) == (1e-15, 2.4, 1.2, 0.5)
    t = PRESETS["table_5_23"]
    assert (t.approach_distance, t.scan_distance, t.distance_threshold) == (3.6, 1.0, 2.4)
    assert PRESETS["social"].feasible_goals and not c.feasible_goals


def test_overrides_preset_and_errors():
    c = load_policy_config(overrides={"scenario": "danger", "preset": "table_5_23", "epsilon": "1e-12"})
    assert (c.scenario, c.approach_distance, c.epsilon) == ("DANGER", 3.6, 1e-12)
    assert DeterministicPolicy(config=c).priorities.tolist() == [1.0, 0.5, 0.1]
    assert DeterministicPolicy("DISCOVER", c).scenario == "DISCOVER"
    assert config_from_mapping({"preset": "table_5_23"}, {"approach_distance": 2.0}).approach_distance == 2.0
    with pytest.raises(ValueError, match="unknown policy parameter"):
        config_from_mapping({"distance_treshold": 2.0})
    with pytest.raises(ValueError, match="preset"):
        config_from_mapping({"preset": "nope"})
    with pytest.raises(ValueError):
        config_from_mapping({}, {"feasible_goals": "yes"})
    with pytest.raises(ValueError):
        PolicyConfig(utility_form="cubic")
    with pytest.raises(ValueError):
        PolicyConfig(priorities={"DANGER": [1.0, 0.5]}, scenario="DANGER")
    with pytest.raises(ValueError):
        PolicyConfig(scenario="RESCUE")
