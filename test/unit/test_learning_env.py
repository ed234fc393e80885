"""Learning task environment: Table 5.4 state, Table 5.22 actions, Eq 5.20 + navigation reward,
5.8.1 done conditions, gymnasium checks, vector envs, batched detection."""
from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from hypothesis import given, settings
from hypothesis import strategies as hst
from hypothesis.extra.numpy import arrays

from social_active_perception.learning import envs
from social_active_perception.learning import state as st
from social_active_perception.learning.cli import load_learning_config
from social_active_perception.learning.dqn import DQNConfig
from social_active_perception.learning.policy_learning import PolicyLearningConfig
from social_active_perception.learning.robot_env import clip_to_limits
from social_active_perception.learning.sim_env import SimBackend
from social_active_perception.learning.task_env import (
    CRASH_REWARD,
    Move,
    SocialActivePerceptionEnv,
    TaskConfig,
    action_speeds,
)
from social_active_perception.sim.lidar import LaserConfig


# ---------------------------------------------------------------------------- state (Table 5.4, Eq 5.9)
def test_eq_5_9_gives_106_points_and_table_5_4_shape():
    # (110 - (-110)) / 360 * 2 pi * 25 m / (2 * 0.45 m) = 106.66 -> 106
    assert st.max_detections(-110.0, 110.0, 25.0, 0.45) == 106
    assert st.N_POINTS == 106
    assert st.STATE_SHAPE == (212, 3)


def test_padding_rows_and_flags():
    s = st.encode_state([[1.0, 2.0]], [[3.0, 4.0], [5.0, 6.0]])
    assert s.shape == (212, 3) and s.dtype == np.float32
    np.testing.assert_array_equal(s[0], [1.0, 2.0, 1.0])
    np.testing.assert_array_equal(s[1], [500.0, 500.0, 0.0])
    np.testing.assert_array_equal(s[106], [3.0, 4.0, 1.0])
    np.testing.assert_array_equal(s[107], [5.0, 6.0, 1.0])
    np.testing.assert_array_equal(s[108:], np.tile([500.0, 500.0, 0.0], (104, 1)))
    assert s[:, 2].sum() == 3


pts = arrays(np.float64, hst.tuples(hst.integers(0, 106), hst.just(2)),
             elements=hst.floats(-100, 100, allow_nan=False, width=32))


@settings(max_examples=60, deadline=None)
@given(pts, pts)
def test_state_encoding_round_trips(det, und):
    s = st.encode_state(det, und)
    d2, u2 = st.decode_state(s)
    np.testing.assert_array_equal(d2, det.astype(np.float32))
    np.testing.assert_array_equal(u2, und.astype(np.float32))


def test_more_than_106_points_keeps_the_nearest_to_the_robot():
    und = np.c_[np.arange(150, 0, -1, dtype=float), np.zeros(150)]  # x = 150 .. 1
    s = st.encode_state(np.zeros((0, 2)), und, origin=(0.0, 0.0))
    _, u = st.decode_state(s)
    assert len(u) == 106
    np.testing.assert_array_equal(u[:, 0], np.arange(1, 107))


def test_robot_frame_option():
    p = st.to_robot_frame([[1.0, 1.0]], [1.0, 0.0, math.pi / 2])
    np.testing.assert_allclose(p, [[1.0, 0.0]], atol=1e-12)


def test_decode_rejects_bad_shapes():
    with pytest.raises(ValueError):
        st.decode_state(np.zeros((5, 3)))


# ---------------------------------------------------------------------------- actions (Table 5.22)
def test_table_5_22_speeds_are_clipped_to_tiago_limits():
    sp = action_speeds()
    assert sp[Move.FORWARD] == (1.0, 0.0)          # 3.5 m/s > v_max 1.0
    assert sp[Move.TURN_LEFT] == (0.5, 1.0)        # inside the limits
    assert sp[Move.TURN_RIGHT] == (0.5, -1.0)
    assert sp[Move.BACKWARD] == (-0.2, 0.0)        # -3.5 < v_min -0.2
    v, w = clip_to_limits(5.0, -10.0)
    assert v == 1.0 and w == pytest.approx(-math.radians(120.0))
    assert clip_to_limits(float("nan"), float("inf")) == (0.0, 0.0)


class FakeBackend(SimBackend):
    """A robot that stays at the origin; scripted collisions, one ground-truth person."""

    name = "fake"

    def __init__(self, truth=((2.0, 0.0),)):
        self.laser_config = LaserConfig()
        self.truth = np.asarray(truth, dtype=float).reshape(-1, 2)
        self.crash_next = False
        self.commands = []
        self.t = 0.0

    def reset(self, seed):
        self.t = 0.0
        self.commands = []

    def advance(self, duration, v, w):
        self.commands.append((v, w))
        self.t += duration
        c, self.crash_next = self.crash_next, False
        return c

    def scan(self):
        return np.full(self.laser_config.n_beams, np.inf, dtype=np.float32)

    def robot_pose(self):
        return np.zeros(3)

    def laser_pose(self):
        return np.zeros(3)

    def odometry(self):
        return 0.0, 0.0, 0.0, 0.0, 0.0

    def people_truth(self):
        return self.truth

    def time(self):
        return self.t


def fake_env(scenario="DISCOVER", **kw):
    b = FakeBackend(kw.pop("truth", ((20.0, 0.0),)))
    env = SocialActivePerceptionEnv({"scenario": scenario, "start": "world", **kw}, backend=b)
    return env, b


def det(*xy):
    a = np.asarray(xy, dtype=float).reshape(-1, 2)
    return a, np.ones(len(a))


def test_commands_sent_are_the_clipped_speeds():
    env, b = fake_env()
    env.reset(seed=0)
    for m in Move:
        env.step(int(m))
    assert b.commands[1:] == [(1.0, 0.0), (0.5, 1.0), (0.5, -1.0), (-0.2, 0.0)]  # [0] = settle at reset


# ---------------------------------------------------------------------------- reward (Eq 5.20 + navigation)
def test_reward_terms_discover_eq_5_20_plus_navigation():
    env, _ = fake_env("DISCOVER")
    env.reset(seed=0)
    # 0 -> 2 people: dp = 2, common 0, new 2: 1*2 + 0.5*0 + 2*2 = 6; FORWARD +5
    env.begin_step(Move.FORWARD)
    _, r, te, tr, info = env.finish_step(det([1.0, 1.0], [3.0, -1.0]))
    assert (info["r_sap"], info["r_nav"], r) == (6.0, 5.0, 11.0)
    # 2 -> 1 (one kept, one lost): dp = -1, common 1, lost 1: 1*-1 + 0.5*1 - 0.5*1 = -1; TURN LEFT +1
    env.begin_step(Move.TURN_LEFT)
    _, r, _, _, info = env.finish_step(det([1.1, 1.0]))
    assert (info["r_sap"], info["r_nav"], r) == (-1.0, 1.0, 0.0)
    # 1 -> 1 (same person): dp = 0, common 1, lost 0: 0.5; BACKWARD -5
    env.begin_step(Move.BACKWARD)
    _, r, _, _, info = env.finish_step(det([1.0, 1.1]))
    assert r == pytest.approx(0.5 - 5.0)
    assert env.cumulative_reward == pytest.approx(11.0 + 0.0 - 4.5)  # Eq 5.10


def test_reward_terms_danger_eq_5_24_and_crash():
    env, b = fake_env("DANGER")
    env.reset(seed=0)
    env.begin_step(Move.TURN_RIGHT)
    _, r, _, _, info = env.finish_step(det([1.0, 1.0], [3.0, -1.0], [5.0, 5.0]))
    assert info["r_sap"] == 1 * 3 + 1 * 0 + 2 * 3  # dp 3, new 3
    assert r == 9.0 + 1.0
    # 3 -> 1: dp -2, common 1, lost 2: 1*-2 + 1*1 - 2*2 = -5; crash: -200 instead of the move's reward
    b.crash_next = True
    env.begin_step(Move.FORWARD)
    _, r, te, tr, info = env.finish_step(det([1.0, 1.0]))
    assert info["r_sap"] == -5.0 and info["r_nav"] == CRASH_REWARD and r == -205.0
    assert te and not tr and info["done_reason"] == "crash"


# ---------------------------------------------------------------------------- done conditions (5.8.1)
def test_done_max_steps_is_truncation():
    env, _ = fake_env(max_episode_steps=3)
    env.reset(seed=0)
    out = [env.step(Move.TURN_LEFT) for _ in range(3)]
    assert [o[3] for o in out] == [False, False, True]
    assert not any(o[2] for o in out) and out[-1][4]["done_reason"] == "max_steps"


def test_done_all_people_found_and_max_reward():
    env, _ = fake_env(truth=((2.0, 0.0),))
    env.reset(seed=0)
    env.begin_step(Move.FORWARD)
    _, _, te, _, info = env.finish_step(det([2.2, 0.1]))  # within 0.5 m of the only person
    assert te and info["done_reason"] == "all_found" and info["people_found"] == 1
    env, _ = fake_env(max_episode_reward=9.0)
    env.reset(seed=0)
    _, r, te, _, info = env.step(Move.FORWARD)  # +5
    assert not te
    _, r, te, _, info = env.step(Move.FORWARD)  # 10 >= 9
    assert te and info["done_reason"] == "max_reward"


def test_detect_every_k_holds_the_detections():
    env, _ = fake_env(detect_every=2)
    env.reset(seed=0)
    env.begin_step(Move.TURN_LEFT)  # step 1: not due -> injected detections ignored, held (none)
    _, _, _, _, info = env.finish_step(det([1.0, 1.0]))
    assert info["n_detections"] == 0
    env.begin_step(Move.TURN_LEFT)  # step 2: due
    _, _, _, _, info = env.finish_step(det([1.0, 1.0]))
    assert info["n_detections"] == 1


# ---------------------------------------------------------------------------- gymnasium
def test_registered_ids_pass_the_env_checker():
    assert set(envs.ENV_IDS.values()) <= set(gym.registry)
    env = gym.make("SocialActivePerception-Danger-v0", max_episode_steps=20)
    assert env.unwrapped.cfg.scenario == "DANGER"
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


def test_in_process_env_is_reproducible_and_in_space():
    env = envs.make_env("DISCOVER", max_episode_steps=20)
    o1, i1 = env.reset(seed=5)
    a = [env.step(int(m))[0] for m in (0, 1, 0)]
    o2, i2 = env.reset(seed=5)
    b = [env.step(int(m))[0] for m in (0, 1, 0)]
    np.testing.assert_array_equal(o1, o2)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    assert env.observation_space.contains(o1) and i1["n_true_people"] == 95
    assert i1["people_found"] >= 1


def test_batched_vector_env_same_step_autoreset():
    venv = envs.BatchedSapVectorEnv(2, {"scenario": "DISCOVER", "max_episode_steps": 2})
    obs, infos = venv.reset(seed=3)
    assert obs.shape == (2, 212, 3)
    venv.step(np.array([0, 1]))
    obs, rew, term, trunc, infos = venv.step(np.array([1, 0]))
    assert trunc.all() and "final_obs" in infos and infos["final_obs"][0].shape == (212, 3)
    assert (infos["step"] == 0).all()  # the returned observation is the reset one
    venv.close()


def test_detect_batch_equals_per_scan_detection():
    from social_active_perception.perception.dr_spaam.detector import Detector

    drow = Detector(network={"model": "drow3", "width": 0.125}, stride=4)
    sim_env = envs.make_env("DISCOVER")
    sim_env.reset(seed=1)
    scans = []
    for m in (0, 1, 2):
        sim_env.step(m)
        scans.append(sim_env.get_scan().astype(float))
    lc = sim_env.backend.laser_config
    angles = lc.angles()
    batch = envs.detect_batch([drow] * 3, scans, angles, lc.range_min, lc.range_max)
    for r, (xy, conf) in zip(scans, batch):
        xy1, conf1 = drow.detect(r, angles, lc.range_min, lc.range_max)
        np.testing.assert_allclose(xy, xy1, atol=1e-5)
        np.testing.assert_allclose(conf, conf1, atol=1e-6)


# ---------------------------------------------------------------------------- config
def test_config_yaml_matches_code_defaults():
    cfg = load_learning_config()
    assert TaskConfig.from_dict(cfg["env"]) == TaskConfig()
    assert DQNConfig.from_dict(cfg["dqn"]) == DQNConfig()
    assert PolicyLearningConfig.from_dict(cfg["policy_learning"]) == PolicyLearningConfig()
    with pytest.raises(ValueError):
        TaskConfig.from_dict({"wrold": "x"})
    with pytest.raises(ValueError):
        TaskConfig.from_dict({"frame": "odom"})
