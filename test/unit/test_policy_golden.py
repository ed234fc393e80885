"""The deterministic policy reproduces its recorded golden outputs exactly (test/unit/policy_golden.py).

Recorded before the thesis core and the ``people_first`` extension were split (policy/deterministic.py,
policy/people_first.py): every preset x both scenarios in lab worlds, a crowd and the airport. The
replay feeds the recorded inputs to a policy built from the recorded configs, so it tests the policy
code alone; the end-to-end checks run episodes and a small campaign again.
"""
from __future__ import annotations

import json

import numpy as np
import policy_golden as pg
import pytest

GOLDEN = pg.load_golden()
REPLAY = [r for r in GOLDEN["episodes"] if r["replay"]]
BY_CASE = {pg.case_id(r["case"]): r for r in GOLDEN["episodes"]}


def test_goldens_cover_every_preset_scenario_and_the_people_first_modes():
    cases = {(r["case"]["preset"], r["case"]["scenario"]) for r in REPLAY}
    assert cases == {(p, s) for p in pg.PRESETS for s in pg.SCENARIOS}
    decisions = [c["out"] for r in REPLAY for c in r["calls"] if c["op"] == "decide"]
    fallbacks = {d["fallback"] for d in decisions}
    assert "people_first" in fallbacks and "" in fallbacks
    assert {d["target_kind"] for d in decisions} >= {"PERSON", "LIKELY", "UNDEFINED"}
    # the crowd mode's re-viewing hop (a PERSON goal 1 m from the robot) and single approaches both occur
    auto = [r for r in REPLAY if r["case"]["preset"] == "social_confirm_auto" and r["case"]["world"] == "crowded_people_only"]
    assert auto and any(c["out"]["fallback"] == "people_first" for r in auto for c in r["calls"] if c["op"] == "decide")
    assert len(decisions) >= 100


@pytest.mark.parametrize("record", REPLAY, ids=[pg.case_id(r["case"]) for r in REPLAY])
def test_replayed_decisions_match_the_goldens(record):
    assert pg.replay_case(record) == []


def test_replay_notices_a_changed_policy():
    """The replay is sensitive: one changed people_first constant changes recorded decisions."""
    records = [r for r in REPLAY if r["policy_config"]["people_first"]]
    changed = []
    for r in records:
        cfg = dict(r["policy_config"], people_first_attempts=r["policy_config"]["people_first_attempts"] + 3)
        changed.append(bool(pg.replay_case(dict(r, policy_config=cfg))))
    assert any(changed)
    r = next(r for r in REPLAY if r["case"]["preset"] == "social")
    cfg = dict(r["policy_config"], approach_distance=r["policy_config"]["approach_distance"] + 0.1)
    assert pg.replay_case(dict(r, policy_config=cfg))


@pytest.mark.parametrize("world,scenario,preset,seed", pg.EPISODES_E2E)
def test_episodes_end_to_end_match_the_goldens(world, scenario, preset, seed):
    golden = BY_CASE["%s/%s/%s/%d" % (world, scenario, preset, seed)]
    verdict, messages = pg.compare_episode(golden, pg.run_case(golden["case"], confirmation=golden["confirmation"]))
    if verdict == "inputs":
        pytest.skip("the policy's inputs changed before any of its answers did (simulator, perception, navigation "
                    "or config changed): %s; the replay tests still check the policy. Re-record with "
                    "`.venv/bin/python test/unit/policy_golden.py --write` if that change was intended" % messages)
    assert verdict == "same", messages


def test_campaign_results_match_the_goldens(tmp_path):
    """The golden campaign's runs in one world (the same plan order as the recorded file's)."""
    want_recs = [r for r in GOLDEN["campaign"]["results"] if r["world"] == pg.CAMPAIGN_TEST_WORLD]
    # with the tracked rule the goldens were recorded with (config/policy.yaml's may have changed since)
    recorded = next(r["confirmation"] for r in GOLDEN["episodes"])
    runs = pg.run_campaign(["--jobs", "1", "--worlds", pg.CAMPAIGN_TEST_WORLD], str(tmp_path), recorded)
    # fields added to the results after the recording (e.g. the collision causes) are not compared
    got = [pg.canonical({k: r.get(k) for k in w}) for r, w in zip(runs, want_recs)] + \
        [pg.canonical(r) for r in runs[len(want_recs):]]
    want = [pg.canonical(r) for r in want_recs]
    assert len(want) == 4
    if got != want:
        world, scenario, preset, seed = pg.EPISODES_E2E[0]
        golden = BY_CASE["%s/%s/%s/%d" % (world, scenario, preset, seed)]
        if pg.compare_episode(golden, pg.run_case(golden["case"], confirmation=golden["confirmation"]))[0] == "inputs":
            pytest.skip("the episodes' inputs changed (not the policy); re-record the goldens if intended")
    assert [json.loads(r)["key"] for r in got] == [json.loads(r)["key"] for r in want]
    for a, b in zip(got, want):
        assert a == b, json.loads(a)["key"]


def test_golden_arrays_round_trip_exactly():
    a = np.array([[0.1, 1.0 / 3.0], [np.nan, -np.inf]])
    back = pg.dec(json.loads(json.dumps(pg.enc(a))))
    assert back.shape == a.shape and np.array_equal(back, a, equal_nan=True)
    assert pg.dec(None) is None


def test_golden_config_dicts_rebuild_the_same_configs():
    from social_active_perception.policy import PolicyConfig
    from social_active_perception.policy.confirmation import ConfirmationConfig

    r = REPLAY[0]
    cfg = PolicyConfig(**r["policy_config"]).to_dict()
    assert {k: cfg[k] for k in r["policy_config"]} == r["policy_config"]
    # policy keys added after the recording (none since the last --write) take the code's defaults
    defaults = {k: f.default for k, f in PolicyConfig.__dataclass_fields__.items()}
    assert all(v == defaults[k] for k, v in cfg.items() if k not in r["policy_config"])
    assert r["policy_config"]["people_need_sight"] is True  # recorded with the sight rule of people_first
    conf = ConfirmationConfig(**r["confirmation"]).to_dict()
    assert {k: conf[k] for k in r["confirmation"]} == r["confirmation"]
    # confirmation keys added after a recording would take the code's defaults (none since the last --write);
    # the walker path (min_moving_windows) acts only on the perception tracker's moving flags, which the
    # recordings (pipelines without a tracker) do not have
    conf_defaults = {k: f.default for k, f in ConfirmationConfig.__dataclass_fields__.items()}
    assert all(v == conf_defaults[k] for k, v in conf.items() if k not in r["confirmation"])
    assert r["confirmation"]["min_moving_windows"] == 2
