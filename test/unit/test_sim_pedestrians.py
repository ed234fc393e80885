"""Social force model (PedSim's Helbing-Molnar / Moussaid form) and the leg model of the simulator."""
from __future__ import annotations

import math

import numpy as np
import pytest

from social_active_perception.sim.geometry.raycast import segments_intersect
from social_active_perception.sim.pedestrians import (
    PEDSIM,
    Pedestrians,
    draw_desired_speeds,
    obstacle_force,
    social_force,
    social_force_pairs,
)
from social_active_perception.sim.simulator import PeopleConfig, Simulator, draw_leg_radii
from social_active_perception.sim.world import world_from_dict

ROOM = [[0.0, 0.0], [10.0, 0.0], [10.0, 6.0], [0.0, 6.0]]


def make_peds(pos, waypoints, loop=False, speed=1.34, group=None):
    n = len(pos)
    wps = np.array(waypoints, dtype=float).reshape(n, -1, 2)
    return Pedestrians(np.array(pos, dtype=float), np.zeros(n), np.full(n, speed), np.ones(n, bool),
                       np.full(n, -1) if group is None else np.array(group), wps, np.full(n, wps.shape[1]),
                       np.full(n, loop), np.full((n, 2), 0.0666))


def test_pedsim_parameters():
    """Thesis 3.1.4 / issue: desired speed N(1.34, 0.26), tau = 0.5 s, agent radius 0.35 m (PedSim)."""
    assert (PEDSIM.speed_mean, PEDSIM.speed_sigma) == (1.34, 0.26)
    assert PEDSIM.relaxation_time == 0.5 and PEDSIM.agent_radius == 0.35
    assert (PEDSIM.force_social, PEDSIM.force_obstacle, PEDSIM.sigma_obstacle) == (5.1, 10.0, 0.2)
    assert (PEDSIM.lambda_importance, PEDSIM.gamma, PEDSIM.n, PEDSIM.n_prime) == (2.0, 0.35, 2.0, 3.0)


def test_social_force_worked_pair():
    """Moussaid-Helbing 2009 as in libpedsim: i at 0 walking (1, 0) towards a still j at (2, 0):
    t = 2 (1, 0) + (1, 0) = (3, 0), B = 0.35 * 3, theta = 0 -> f = (-exp(-2 / 1.05), 0)."""
    fx, fy = social_force_pairs(np.array([2.0]), np.array([0.0]), np.array([1.0]), np.array([0.0]))
    assert fx[0] == pytest.approx(-math.exp(-2.0 / 1.05), rel=1e-12)
    assert fy[0] == pytest.approx(0.0, abs=1e-15)
    # an offset neighbour adds the angular term, which pushes i to the side away from j
    fx2, fy2 = social_force_pairs(np.array([2.0]), np.array([0.3]), np.array([1.0]), np.array([0.0]))
    assert fx2[0] < 0 and fy2[0] < 0
    # summed over neighbours; oneself and far agents contribute nothing
    pos = np.array([[0.0, 0.0]])
    f = social_force(pos, np.array([[1.0, 0.0]]), np.array([[0.0, 0.0], [2.0, 0.0], [50.0, 0.0]]),
                     np.zeros((3, 2)), max_range=10.0)
    np.testing.assert_allclose(f, [[-math.exp(-2.0 / 1.05), 0.0]], rtol=1e-12)


def test_obstacle_force_worked():
    """libpedsim obstacle force: exp(-(d - 0.35) / 0.2) away from the closest point; d = 1 m -> exp(-3.25)."""
    f = obstacle_force(np.array([[3.0, 1.0]]), np.array([[0.0, 0.0, 10.0, 0.0]]), np.zeros((0, 3)))
    np.testing.assert_allclose(f, [[0.0, math.exp(-3.25)]], rtol=1e-12)
    fc = obstacle_force(np.array([[0.0, 1.5]]), np.zeros((0, 4)), np.array([[0.0, 0.0, 0.5]]))
    np.testing.assert_allclose(fc, [[0.0, math.exp(-(1.0 - 0.35) / 0.2)]], rtol=1e-12)


def test_desired_speed_and_leg_radius_draws():
    rng = np.random.default_rng(1)
    v = draw_desired_speeds(rng, 100000)
    assert np.mean(v) == pytest.approx(1.34, abs=0.005)
    assert np.std(v) == pytest.approx(0.26, abs=0.01)
    cfg = PeopleConfig()
    r = draw_leg_radii(rng, 100000, cfg)
    assert r.min() == 0.04 and r.max() == 0.10
    # clip: the mass below 0.04 lands on the bound, Phi((0.04 - 0.0666) / 0.0541) = 0.3115
    assert np.mean(r == 0.04) == pytest.approx(0.3115, abs=0.01)
    rt = draw_leg_radii(rng, 20000, PeopleConfig(leg_radius_mode="truncate"))
    assert rt.min() > 0.04 and rt.max() < 0.10


def test_agent_reaches_goal_and_stops():
    """A single walker with a non-looping route reaches its last waypoint in ~ distance / v0 and stops."""
    peds = make_peds([[1.0, 3.0]], [[[1.0, 3.0], [9.0, 3.0]]], loop=False, speed=1.2)
    segs = np.array([[0.0, 0.0, 10.0, 0.0], [0.0, 6.0, 10.0, 6.0]])
    t, dt = 0.0, 0.05
    while peds.moving[0] and t < 20.0:
        peds.step(dt, segs, np.zeros((0, 3)))
        t += dt
    assert not peds.moving[0]
    assert np.hypot(*(peds.pos[0] - [9.0, 3.0])) < PEDSIM.waypoint_radius + 0.05
    assert 8.0 / 1.2 < t < 8.0 / 1.2 + 2.0
    for _ in range(60):
        peds.step(dt, segs, np.zeros((0, 3)))
    assert np.hypot(*peds.vel[0]) < 0.05


def test_agents_keep_distance_head_on():
    """Two walkers swapping places along a corridor pass each other without their bodies touching."""
    peds = make_peds([[1.0, 3.0], [9.0, 3.05]], [[[1.0, 3.0], [9.0, 3.0]], [[9.0, 3.05], [1.0, 3.05]]])
    segs = np.array([[0.0, 1.5, 10.0, 1.5], [0.0, 4.5, 10.0, 4.5]])
    rng = np.random.default_rng(0)
    dmin = np.inf
    for _ in range(400):
        peds.step(0.05, segs, np.zeros((0, 3)), rng=rng)
        dmin = min(dmin, float(np.hypot(*(peds.pos[0] - peds.pos[1]))))
    assert dmin > 0.5
    assert peds.pos[0, 0] > 8.0 and peds.pos[1, 0] < 2.0


def test_groups_keep_together():
    """A walking group of three stays within ~1.5 m of its centre while it walks a loop."""
    world = world_from_dict({"name": "g", "bounds": [-1, -1, 21, 11],
                             "walls": [{"points": [[0, 0], [20, 0], [20, 10], [0, 10]], "closed": True}],
                             "robot": {"start": [1, 1, 0]},
                             "people": [{"kind": "walking", "group_size": 3,
                                         "waypoints": [[3, 5], [17, 5], [17, 8], [3, 8]]}]})
    sim = Simulator(world, seed=2)
    worst = 0.0
    for _ in range(600):
        sim.step()
        p = sim.peds.pos
        worst = max(worst, float(np.hypot(*(p - p.mean(axis=0)).T).max()))
    assert worst < 1.5
    assert len(set(sim.people().group_ids.tolist())) == 1 and sim.people().group_ids[0] >= 0


def test_never_pass_through_walls_10000_steps():
    """20 crowd walkers in a room split by a wall with a door, 10,000 steps (500 s): no step crosses a wall
    and everybody stays inside the room."""
    world = world_from_dict({
        "name": "walls", "bounds": [-0.5, -0.5, 10.5, 6.5], "robot": {"start": [0.6, 0.6, 0.0]},
        "walls": [{"points": ROOM, "closed": True}, [[5.0, 0.0], [5.0, 2.5]], [[5.0, 3.5], [5.0, 6.0]]],
        "obstacles": [{"kind": "pillar", "center": [2.5, 3.0]}, {"kind": "table", "center": [7.5, 3.0]}],
        "people": [{"kind": "crowd", "count": 20, "area": [0.5, 0.5, 9.5, 5.5], "n_waypoints": 5}]})
    sim = Simulator(world, seed=5)
    segs = world.static_segments
    circles = world.static_circles
    crossings = 0
    for _ in range(10000):
        before = sim.peds.pos.copy()
        sim.peds.step(0.05, segs, circles, rng=sim._rng_sfm)
        crossings += int(segments_intersect(before, sim.peds.pos, segs).sum())
    p = sim.peds.pos
    assert crossings == 0
    assert np.all((p > 0.0) & (p[:, 0:1] < 10.0) & (p[:, 1:2] < 6.0))
    assert np.all(np.hypot(p[:, 0] - 2.5, p[:, 1] - 3.0) > 0.3)
    assert np.all(sim.peds.moving)  # looping crowd routes keep everybody walking


def test_legs_swing_while_walking_and_rest_when_standing():
    peds = make_peds([[1.0, 3.0]], [[[1.0, 3.0], [30.0, 3.0]]])
    seps = []
    for _ in range(60):
        peds.step(0.05, np.zeros((0, 4)), np.zeros((0, 3)))
        legs = peds.legs()[0]
        seps.append(float(legs[0, 0] - legs[1, 0]))  # fore-aft offset of left vs right leg along +x
    seps = np.array(seps[20:])
    assert seps.max() > 0.2 and seps.min() < -0.2  # antiphase swing of ~ +-2 * 0.25 m
    legs = peds.legs()[0]
    assert abs(abs(legs[0, 1] - legs[1, 1]) - 2 * PEDSIM.leg_half_spacing) < 0.02  # across the heading
    standing = Pedestrians(np.array([[0.0, 0.0]]), np.array([0.0]), np.array([1.3]), np.array([False]),
                           np.array([-1]), np.zeros((1, 0, 2)), np.array([0]), np.array([False]),
                           np.array([[0.07, 0.07]]))
    l0 = standing.legs().copy()
    standing.step(0.05, np.zeros((0, 4)), np.zeros((0, 3)))
    np.testing.assert_array_equal(standing.legs(), l0)
    np.testing.assert_allclose(l0[0], [[0.0, 0.10], [0.0, -0.10]])
