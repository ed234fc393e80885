"""Path follower on a simulated unicycle: convergence, TIAGo limits, obstacle stop, stuck, timeout."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from social_active_perception.navigation.follower import (
    ABORTED_BLOCKED,
    ABORTED_STUCK,
    ABORTED_TIMEOUT,
    ACTIVE,
    BLOCKED,
    ROTATE,
    SUCCEEDED,
    TIAGO_LIMITS,
    FollowerConfig,
    PathFollower,
    VelocityLimiter,
    VelocityLimits,
    obstacle_distance_ahead,
    obstacle_distance_along_arc,
    people_speed_cap,
    wrap_angle,
)
from social_active_perception.navigation.grid import OccupancyGrid
from social_active_perception.navigation.planner import GlobalPlanner, PlannerConfig

DT = 0.05  # 20 Hz, the node's default controller_frequency


def unicycle(pose, v, w, dt):
    """Exact arc integration of (v, w) for dt from pose [x, y, yaw]."""
    x, y, th = pose
    if abs(w) < 1e-9:
        return np.array([x + v * dt * math.cos(th), y + v * dt * math.sin(th), wrap_angle(th)])
    th2 = th + w * dt
    return np.array([x + v / w * (math.sin(th2) - math.sin(th)), y - v / w * (math.cos(th2) - math.cos(th)),
                     wrap_angle(th2)])


def drive(follower, pose, t_max=60.0, obstacles_fn=None, dt=DT, move=True):
    """Closed loop: follower -> limiter -> unicycle. Returns (final command, pose, sent commands)."""
    lim = VelocityLimiter(follower.limits)
    pose = np.asarray(pose, dtype=float)
    sent = [(0.0, 0.0)]
    t = 0.0
    cmd = None
    while t <= t_max:
        obs = obstacles_fn(pose) if obstacles_fn else None
        cmd = follower.step(pose, t, lim.last, obs)
        if cmd.done:
            sent.append((0.0, 0.0))  # the stop the node sends at the end
            break
        v, w = lim.limit(cmd.v, cmd.w, dt)
        sent.append((v, w))
        if move:
            pose = unicycle(pose, v, w, dt)
        t += dt
    return cmd, pose, np.asarray(sent)


def assert_within_limits(sent, limits=TIAGO_LIMITS, dt=DT):
    v, w = sent[:, 0], sent[:, 1]
    eps = 1e-9
    assert (v >= limits.v_min - eps).all() and (v <= limits.v_max + eps).all()
    assert (np.abs(w) <= limits.w_max + eps).all()
    assert (np.abs(np.diff(v)) <= limits.a_max * dt + eps).all()
    assert (np.abs(np.diff(w)) <= limits.alpha_max * dt + eps).all()


def test_tiago_limits_preset():
    assert TIAGO_LIMITS == VelocityLimits(-0.2, 1.0, math.radians(120), 1.0, math.radians(120))


def test_limiter_clamps_rate_limits_and_ignores_nan():
    lim = VelocityLimiter()
    assert lim.limit(5.0, 5.0, 0.1) == pytest.approx((0.1, math.radians(12)))
    for _ in range(100):
        v, w = lim.limit(5.0, -5.0, 0.1)
    assert (v, w) == pytest.approx((1.0, -math.radians(120)))
    lim.reset()
    assert lim.limit(-1.0, 0.0, 1.0) == pytest.approx((-0.2, 0.0))
    assert lim.limit(float("nan"), float("inf"), 1.0) == pytest.approx((0.0, 0.0))
    assert lim.limit(1.0, 1.0, 0.0) == (0.0, 0.0)  # no time passed: no change


@settings(max_examples=40, deadline=None)
@given(gx=st.floats(-4, 4), gy=st.floats(-4, 4), gyaw=st.floats(-math.pi, math.pi),
       yaw0=st.floats(-math.pi, math.pi), max_v=st.floats(0.2, 1.0))
def test_converges_to_the_goal_within_tolerance_and_never_exceeds_the_limits(gx, gy, gyaw, yaw0, max_v):
    cfg = FollowerConfig(max_vel_x=max_v)
    goal = [gx, gy, gyaw]
    f = PathFollower([[0.0, 0.0], [gx, gy]], goal, cfg)
    cmd, pose, sent = drive(f, [0.0, 0.0, yaw0], t_max=80.0)
    assert cmd.status == SUCCEEDED
    assert math.hypot(pose[0] - gx, pose[1] - gy) <= cfg.xy_tolerance
    assert abs(wrap_angle(pose[2] - gyaw)) <= cfg.yaw_tolerance
    assert_within_limits(sent)  # including the final stop


def test_follows_a_planned_path_round_a_wall():
    d = np.zeros((80, 120), dtype=np.int8)  # 6 x 4 m at 0.05
    d[0, :] = d[-1, :] = d[:, 0] = d[:, -1] = 100
    d[:56, 60] = 100  # wall from the bottom up to y = 2.8 m
    grid = OccupancyGrid(d, 0.05)
    planner = GlobalPlanner(grid, PlannerConfig())
    out = planner.plan((1.0, 1.0), (5.0, 1.0))
    assert out.ok
    f = PathFollower(out.path, [5.0, 1.0, -math.pi / 2])
    poses = []

    def record(p):
        poses.append(p.copy())
        return None

    cmd, pose, sent = drive(f, [1.0, 1.0, 0.0], t_max=90.0, obstacles_fn=record)
    assert cmd.status == SUCCEEDED
    assert_within_limits(sent)
    poses = np.asarray(poses)
    # The robot never entered the inflated wall (a little tracking slack: half the prune margin).
    wall_x = grid.cell_to_world([0], [60])[0, 0]
    near = np.abs(poses[:, 0] - wall_x) < 0.275
    assert (poses[near, 1] > 2.8 + 0.275 - 0.03).all()


def test_final_in_place_rotation():
    f = PathFollower([[0.0, 0.0]], [0.0, 0.0, math.pi * 0.9])
    cmd, pose, sent = drive(f, [0.0, 0.0, 0.0])
    assert cmd.status == SUCCEEDED and cmd.phase == ROTATE
    assert np.abs(sent[:, 0]).max() == 0.0  # no translation at all
    assert abs(wrap_angle(pose[2] - math.pi * 0.9)) <= 0.1
    assert_within_limits(sent)


def test_obstacle_distance_ahead_analytic():
    pts = np.array([[1.0, 0.0], [0.6, 0.5], [2.0, 0.1], [-0.5, 0.0], [np.nan, 0.0], [0.5, -0.31]])
    # the disc of radius 0.33 touches (0.5, -0.31) after 0.5 - sqrt(0.33^2 - 0.31^2)
    assert obstacle_distance_ahead(pts, 0.33) == pytest.approx(0.5 - math.sqrt(0.33 ** 2 - 0.31 ** 2))
    assert obstacle_distance_ahead(pts[:3], 0.3) == pytest.approx(1.0 - 0.3)  # straight ahead: x - radius
    assert obstacle_distance_ahead(pts[2:3], 0.3) == pytest.approx(2.0 - math.sqrt(0.3 ** 2 - 0.1 ** 2))
    assert obstacle_distance_ahead(np.empty((0, 2)), 0.3) == math.inf
    assert obstacle_distance_ahead(pts[3:5], 0.3) == math.inf  # behind, NaN


def test_a_point_beside_the_robot_does_not_stop_it():
    # A wall corner the path passes closely: 0.25 m ahead of the centre, 0.29 m to the side.
    # The disc (0.275 + 0.02) touches it only after 0.196 m, more than the stop distance
    # (the front of the footprint is already level with it: a stopping box would block here).
    corner = np.array([[0.25, -0.29], [0.27, -0.29]])
    free = obstacle_distance_ahead(corner, 0.295, min_points=1)
    assert free == pytest.approx(0.25 - math.sqrt(0.295 ** 2 - 0.29 ** 2))
    assert free > FollowerConfig().stop_distance
    f = PathFollower([[0.0, 0.0], [5.0, 0.0]], [5.0, 0.0, 0.0], FollowerConfig())
    cmd = f.step([0.0, 0.0, 0.0], 0.0, (0.3, 0.0), corner)
    assert cmd.status == ACTIVE and cmd.v > 0.0
    # but the same corner 0.1 m further in (0.19 m to the side) does
    cmd = f.step([0.0, 0.0, 0.0], 0.05, (0.3, 0.0), corner * [1.0, 0.19 / 0.29])
    assert cmd.status == BLOCKED and cmd.v == 0.0


def test_obstacle_distance_along_an_arc_analytic():
    r = 1.0  # left turn about (0, 1)
    on_arc = np.array([[math.sin(math.pi / 4), 1 - math.cos(math.pi / 4)]])
    assert obstacle_distance_along_arc(on_arc, 1 / r, 0.3) == pytest.approx(math.pi / 4 - 0.3)
    # same point mirrored for a right turn
    mirrored = on_arc * [1, -1]
    assert obstacle_distance_along_arc(mirrored, -1 / r, 0.3) == pytest.approx(math.pi / 4 - 0.3)
    # 0.2 m outside the arc (radius 1.2 about the centre): touched sqrt(0.3^2 - 0.2^2) before its projection
    outside = np.array([[1.2 * math.sin(math.pi / 4), 1 - 1.2 * math.cos(math.pi / 4)]])
    assert obstacle_distance_along_arc(outside, 1 / r, 0.3) == pytest.approx(math.pi / 4 - math.sqrt(0.05))
    # straight ahead is off a tight left arc (lateral 0.618 m) but on a straight course
    ahead = np.array([[1.0, 0.0]])
    assert obstacle_distance_along_arc(ahead, 2.0, 0.3) == math.inf
    assert obstacle_distance_along_arc(ahead, 0.0, 0.3) == pytest.approx(1.0 - 0.3)
    assert obstacle_distance_along_arc(mirrored, 1 / r, 0.3) == math.inf  # behind a left turn
    assert obstacle_distance_along_arc(np.empty((0, 2)), 1.0, 0.3) == math.inf


def test_people_speed_cap_analytic():
    """creep + decel * clearance / people_speed, clearance of the min_points-th nearest point to the
    footprint disc in any direction (beside and behind too); overlap counts as 0; off / empty: inf."""
    pts = np.array([[0.0, 0.675], [-0.5, -0.475], [1.0, 0.0], [np.nan, 0.0]])  # clearances 0.4, 0.415, 0.725
    assert people_speed_cap(pts, 0.275, 1.0, 0.1, 0.6) == pytest.approx(0.1 + 0.6 * 0.4)
    assert people_speed_cap(pts, 0.275, 2.0, 0.1, 0.6, min_points=2) == pytest.approx(
        0.1 + 0.6 * (math.hypot(0.5, 0.475) - 0.275) / 2.0)
    assert people_speed_cap(np.array([[0.2, 0.0]]), 0.275, 1.0, 0.05, 0.6) == pytest.approx(0.05)
    assert people_speed_cap(pts, 0.275, 0.0, 0.1, 0.6) == math.inf
    assert people_speed_cap(np.empty((0, 2)), 0.275, 1.0, 0.1, 0.6) == math.inf
    assert people_speed_cap(pts[:1], 0.275, 1.0, 0.1, 0.6, min_points=2) == math.inf


def test_a_person_beside_the_path_caps_the_speed_but_a_wall_does_not():
    """The same point beside the corridor: as an obstacle it leaves the cruise speed; as a person
    (``people``) it caps it at creep + a_max * decel_fraction * clearance / people_speed."""
    cfg = FollowerConfig(obstacle_min_points=1)
    beside = np.array([[0.3, 0.6]])  # outside the swept corridor (half width 0.295)
    f = PathFollower([[0.0, 0.0], [5.0, 0.0]], [5.0, 0.0, 0.0], cfg)
    assert f.step([0.0, 0.0, 0.0], 0.0, (0.5, 0.0), beside).v == pytest.approx(cfg.max_vel_x)
    f = PathFollower([[0.0, 0.0], [5.0, 0.0]], [5.0, 0.0, 0.0], cfg)
    cmd = f.step([0.0, 0.0, 0.0], 0.0, (0.5, 0.0), beside, people=beside)
    assert cmd.status == ACTIVE
    assert cmd.v == pytest.approx(0.1 + 0.6 * (math.hypot(0.3, 0.6) - 0.275) / 1.0)


def test_obstacle_stop_triggers_and_releases():
    cfg = FollowerConfig(obstacle_min_points=1)
    f = PathFollower([[0.0, 0.0], [5.0, 0.0]], [5.0, 0.0, 0.0], cfg)
    ahead = np.array([[0.295 + 0.1, 0.0]])  # 0.1 m free travel for the disc (0.275 + 0.02): < 0.15 m
    cmd = f.step([0.0, 0.0, 0.0], 0.0, (0.3, 0.0), ahead)
    assert cmd.status == BLOCKED and cmd.v == 0.0 and cmd.w == 0.0
    assert cmd.obstacle_distance == pytest.approx(0.1)
    beside = np.array([[0.4, 0.5], [0.4, -0.5]])  # outside the corridor (half width 0.325)
    cmd = f.step([0.0, 0.0, 0.0], 0.05, (0.3, 0.0), beside)
    assert cmd.status == ACTIVE and cmd.v > 0.0
    far = np.array([[0.295 + 0.15 + 0.1, 0.0]])  # 0.1 m of room: v <= sqrt(2 * 0.6 * 1.0 * 0.1)
    cmd = f.step([0.0, 0.0, 0.0], 0.1, (0.3, 0.0), far)
    assert cmd.status == ACTIVE and 0.0 < cmd.v <= math.sqrt(0.12) + 1e-12


def test_robot_stops_before_an_obstacle_on_the_path_and_aborts_after_blocked_timeout():
    cfg = FollowerConfig(max_vel_x=1.0, blocked_timeout=3.0, obstacle_min_points=1)
    f = PathFollower([[0.0, 0.0], [6.0, 0.0]], [6.0, 0.0, 0.0], cfg)
    box = np.array([3.0, 0.0])  # an obstacle point on the path, in the map frame

    def scan(pose):
        c, s = math.cos(pose[2]), math.sin(pose[2])
        d = box - pose[:2]
        return np.array([[c * d[0] + s * d[1], -s * d[0] + c * d[1]]])

    cmd, pose, sent = drive(f, [0.0, 0.0, 0.0], t_max=30.0, obstacles_fn=scan)
    assert cmd.status == ABORTED_BLOCKED
    assert_within_limits(sent[:-1])  # braking for the obstacle respected the deceleration limit
    assert box[0] - pose[0] >= cfg.footprint_radius + 0.05  # stopped with room left (0.15 m of free travel)


def test_single_noisy_return_does_not_stop_the_robot():
    pts = np.array([[0.4, 0.0], [1.0, 0.05], [1.1, -0.05]])
    assert obstacle_distance_ahead(pts, 0.3, min_points=1) == pytest.approx(0.4 - 0.3)
    assert obstacle_distance_ahead(pts, 0.3, min_points=2) == pytest.approx(1.0 - math.sqrt(0.3 ** 2 - 0.05 ** 2))
    assert obstacle_distance_ahead(pts[:1], 0.3, min_points=2) == math.inf
    f = PathFollower([[0.0, 0.0], [5.0, 0.0]], [5.0, 0.0, 0.0], FollowerConfig())
    cmd = f.step([0.0, 0.0, 0.0], 0.0, (0.3, 0.0), pts[:1])  # one return closer than the stop distance
    assert cmd.status == ACTIVE and cmd.v > 0.0


def test_stuck_and_timeout():
    f = PathFollower([[0.0, 0.0], [3.0, 0.0]], [3.0, 0.0, 0.0], FollowerConfig(stuck_timeout=2.0))
    cmd, _, _ = drive(f, [0.0, 0.0, 0.0], t_max=10.0, move=False)  # wheels spin, robot does not move
    assert cmd.status == ABORTED_STUCK
    f = PathFollower([[0.0, 0.0], [30.0, 0.0]], [30.0, 0.0, 0.0], FollowerConfig(timeout=5.0))
    cmd, pose, _ = drive(f, [0.0, 0.0, 0.0], t_max=20.0)
    assert cmd.status == ABORTED_TIMEOUT and pose[0] < 30.0


def test_config_validation():
    with pytest.raises(ValueError):
        FollowerConfig(xy_tolerance=0.0)
    with pytest.raises(ValueError):
        FollowerConfig(lookahead_min=2.0, lookahead_max=1.0)
    with pytest.raises(KeyError):
        FollowerConfig.from_dict({"xy_tol": 0.1})
    with pytest.raises(ValueError):
        VelocityLimits(v_min=0.1)
    with pytest.raises(ValueError):
        PathFollower([[0, 0]], [1.0, float("nan"), 0.0])
    assert FollowerConfig.from_dict({"xy_tolerance": 0.2}).xy_tolerance == 0.2
