"""Differential drive limits (TIAGo), collisions, odometry drift and map -> odom of the simulator."""
from __future__ import annotations

import math

import numpy as np
import pytest

from social_active_perception.sim.robot import (
    TIAGO,
    DiffDrive,
    LocalizationError,
    OdometryNoise,
    compose,
    integrate_unicycle,
    inverse,
)
from social_active_perception.sim.simulator import SimConfig, Simulator
from social_active_perception.sim.world import world_from_dict


def open_world(**extra):
    d = {"name": "open", "bounds": [-20, -20, 20, 20], "robot": {"start": [0.0, 0.0, 0.0]}}
    d.update(extra)
    return world_from_dict(d)


def run(sim, v, w, seconds):
    for _ in range(int(round(seconds / sim.config.dt))):
        sim.step(cmd_v=v, cmd_w=w)


def test_tiago_limits_preset():
    assert (TIAGO.v_min, TIAGO.v_max) == (-0.2, 1.0)
    assert TIAGO.w_max == pytest.approx(math.radians(120)) and TIAGO.alpha_max == pytest.approx(math.radians(120))
    assert TIAGO.a_max == 1.0 and TIAGO.footprint_radius == 0.275 and TIAGO.cmd_timeout == 0.25


def test_velocity_and_acceleration_limits():
    sim = Simulator(open_world(), seed=0)
    run(sim, 5.0, 0.0, 0.5)
    assert sim.robot_velocity[0] == pytest.approx(0.5, abs=1e-9)  # 1.0 m/s^2
    run(sim, 5.0, 0.0, 1.5)
    assert sim.robot_velocity[0] == pytest.approx(1.0)  # v_max
    sim.reset()
    run(sim, -3.0, 0.0, 1.0)
    assert sim.robot_velocity[0] == pytest.approx(-0.2)  # v_min
    sim.reset()
    run(sim, 0.0, 10.0, 0.5)
    assert sim.robot_velocity[1] == pytest.approx(math.radians(60), abs=1e-9)  # 120 deg/s^2
    run(sim, 0.0, -10.0, 3.0)
    assert sim.robot_velocity[1] == pytest.approx(-math.radians(120))  # |w| <= 120 deg/s


def test_cmd_timeout_stops_the_base():
    sim = Simulator(open_world(), seed=0)
    run(sim, 1.0, 0.0, 1.0)
    v_before = sim.robot_velocity[0]
    for _ in range(5):  # 0.25 s without command: still the old command
        sim.step()
    assert sim.robot_velocity[0] >= v_before
    for _ in range(30):  # then commanded 0: decelerates at 1 m/s^2 to rest
        sim.step()
    assert sim.robot_velocity == (0.0, 0.0)


def test_exact_arc_integration():
    pose = np.array([1.0, 2.0, 0.3])
    p = pose
    for _ in range(100):
        p = integrate_unicycle(p, 0.5, 2 * math.pi / 10.0, 0.1)  # one full turn in 10 s
    np.testing.assert_allclose(p, pose, atol=1e-9)
    half = integrate_unicycle([0.0, 0.0, 0.0], 1.0, 1.0, math.pi)
    np.testing.assert_allclose(half, [0.0, 2.0, -math.pi], atol=1e-12)


def test_diffdrive_clips_command():
    dd = DiffDrive([0, 0, 0])
    dd.set_cmd(3.0, -9.0, 0.0)
    assert dd.cmd_v == 1.0 and dd.cmd_w == pytest.approx(-math.radians(120))
    dd.set_cmd(float("nan"), 0.1, 0.0)
    assert dd.cmd_v == 0.0


def test_collision_with_wall_stops_robot():
    """Driving at a wall 3 m ahead: the robot stops with its footprint touching, the flag is set."""
    sim = Simulator(open_world(walls=[[[3.0, -5.0], [3.0, 5.0]]]), seed=0)
    flags = []
    for _ in range(120):
        flags.append(sim.step(cmd_v=1.0, cmd_w=0.0))
    assert any(flags) and sim.collision and sim.collision_count > 0
    x = sim.robot_pose[0]
    assert 3.0 - 0.275 - 0.06 < x < 3.0 - 0.275
    assert sim.robot_velocity[0] == 0.0
    run(sim, -0.2, 0.0, 1.0)  # backing away is allowed and clears the flag
    assert not sim.collision and sim.robot_pose[0] < x - 0.1


def test_collision_with_a_persons_legs():
    sim = Simulator(open_world(people=[{"kind": "standing", "position": [2.0, 0.0], "leg_radius": 0.06}]), seed=0)
    run(sim, 0.6, 0.0, 6.0)
    assert sim.collision_count > 0
    legs = sim.people().legs[0]
    d = np.hypot(*(legs - sim.robot_pose[:2]).T).min()
    assert d > 0.275 + 0.06 - 0.05


def test_exact_odometry_and_map_to_odom():
    sim = Simulator(world_from_dict({"name": "o", "bounds": [-10, -10, 10, 10], "robot": {"start": [2.0, 1.0, 0.5]}}),
                    seed=0)
    run(sim, 0.5, 0.4, 4.0)
    od = sim.odometry()
    start = np.array([2.0, 1.0, 0.5])
    np.testing.assert_allclose(compose(start, [od.x, od.y, od.yaw]), sim.robot_pose, atol=1e-9)
    np.testing.assert_allclose(compose(sim.map_to_odom(), [od.x, od.y, od.yaw]), sim.robot_pose, atol=1e-9)
    np.testing.assert_allclose(sim.map_to_odom(), start, atol=1e-9)
    assert (od.v, od.w) == pytest.approx(sim.robot_velocity)


def test_odometry_drift_and_localisation_error():
    cfg = SimConfig(odometry=OdometryNoise(v_scale=0.1), localization=LocalizationError(sigma_xy=0.2, sigma_yaw=0.05))
    sim = Simulator(open_world(), config=cfg, seed=3)
    run(sim, 1.0, 0.0, 5.0)
    od = sim.odometry()
    assert od.x == pytest.approx(1.1 * sim.robot_pose[0], rel=1e-9)  # 10 % scale error
    est = compose(sim.map_to_odom(), [od.x, od.y, od.yaw])
    err = np.hypot(*(est[:2] - sim.robot_pose[:2]))
    assert 0.0 < err < 1.5
    assert np.allclose(compose(inverse(est), est), 0.0, atol=1e-12)


def test_teleport():
    sim = Simulator(open_world(), seed=0)
    run(sim, 0.5, 0.0, 1.0)
    sim.teleport(5.0, -3.0, 1.0)
    np.testing.assert_allclose(sim.robot_pose, [5.0, -3.0, 1.0])
    assert sim.robot_velocity == (0.0, 0.0)
    od = sim.odometry()
    np.testing.assert_allclose(compose(sim.map_to_odom(), [od.x, od.y, od.yaw]), sim.robot_pose, atol=1e-9)
