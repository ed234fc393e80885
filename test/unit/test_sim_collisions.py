"""Collision events of the simulator (who touched whom, counted once per contact) and the robot as a
source of the social force (pedestrians avoid it)."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from social_active_perception.evaluation.episode import EpisodeResult
from social_active_perception.sim.pedestrians import PEDSIM, robot_power_law_force
from social_active_perception.sim.simulator import (
    COLLISION_CAUSES,
    SimConfig,
    Simulator,
    sim_config_from_dict,
)
from social_active_perception.sim.world import world_from_dict


def world(**extra):
    d = {"name": "c", "bounds": [-4, -4, 14, 4], "robot": {"start": [0.0, 0.0, 0.0]}}
    d.update(extra)
    return world_from_dict(d)


def drive(sim, v, seconds, w=0.0):
    for _ in range(int(round(seconds / sim.config.dt))):
        sim.step(cmd_v=v, cmd_w=w)


def config(**kw) -> SimConfig:
    people = kw.pop("model", None)
    cfg = dataclasses.replace(SimConfig(), **kw)
    if people:
        cfg = dataclasses.replace(cfg, people=dataclasses.replace(cfg.people, model=people))
    return cfg


# ----------------------------------------------------------------------------------------------- social force


def test_power_law_force_worked_head_on():
    """Karamouzas et al. 2014: a walker 3 m from a still robot, walking at it at 1.3 m/s, R = 0.525 m:
    tau = (3 - 0.525) / 1.3 and F = k exp(-tau/tau0) / tau^2 (2/tau + 1/tau0) / |v| straight back."""
    u, dist, rad = 1.3, 3.0, 0.525
    f = robot_power_law_force(np.array([[dist, 0.0]]), np.array([[-u, 0.0]]), np.zeros(2), np.zeros(2), rad)
    tau = (dist - rad) / u
    mag = 1.5 * math.exp(-tau / 3.0) / tau ** 2 * (2 / tau + 1 / 3.0) / u
    np.testing.assert_allclose(f, [[mag, 0.0]], rtol=1e-12)
    # walking away, passing wide, or within R but moving apart: no force
    assert not robot_power_law_force(np.array([[dist, 0.0]]), np.array([[u, 0.0]]), np.zeros(2), np.zeros(2), rad).any()
    assert not robot_power_law_force(np.array([[dist, 1.0]]), np.array([[-u, 0.0]]), np.zeros(2), np.zeros(2), rad).any()
    assert not robot_power_law_force(np.array([[0.3, 0.4]]), np.array([[0.3, 0.4]]), np.zeros(2), np.zeros(2), rad).any()
    # within R and still closing in: the cap, straight away from the robot (the force's limit at c -> 0+)
    f_in = robot_power_law_force(np.array([[0.3, 0.4]]), np.array([[-u, 0.0]]), np.zeros(2), np.zeros(2), rad)
    np.testing.assert_allclose(f_in, [[0.6 * PEDSIM.robot_ttc_max_force, 0.8 * PEDSIM.robot_ttc_max_force]])
    edge = robot_power_law_force(np.array([[rad + 1e-7, 0.0]]), np.array([[-u, 0.0]]), np.zeros(2), np.zeros(2), rad)
    np.testing.assert_allclose(edge, [[PEDSIM.robot_ttc_max_force, 0.0]], rtol=1e-9)


def test_power_law_force_is_minus_the_energy_gradient():
    """F = -grad_x E(tau(x)) checked by central differences (offset, moving robot)."""
    def energy(x, v):
        a, b = v @ v, -(x @ v)
        c = x @ x - 0.525 ** 2
        d = b * b - a * c
        tau = (b - math.sqrt(d)) / a
        return 1.5 * math.exp(-tau / 3.0) / tau ** 2

    x0, vp, vr = np.array([2.0, 0.2]), np.array([-1.1, 0.1]), np.array([0.3, 0.0])
    f = robot_power_law_force(x0[None], vp[None], np.zeros(2), vr, 0.525)[0]
    h = 1e-6
    grad = np.array([(energy(x0 + h * e, vp - vr) - energy(x0 - h * e, vp - vr)) / (2 * h) for e in np.eye(2)])
    np.testing.assert_allclose(f, -grad, rtol=1e-5)
    big = robot_power_law_force(np.array([[0.55, 0.0]]), np.array([[-1.3, 0.0]]), np.zeros(2), np.zeros(2), 0.525)
    assert np.hypot(*big[0]) == pytest.approx(PEDSIM.robot_ttc_max_force)


def head_on(avoid: bool, force: str = "pedsim", model: str = "two_circles", seed: int = 0, suitcase: bool = False):
    """A walker heading straight at a stopped robot 5.5 m ahead (its route passes through the robot)."""
    w = world(robot={"start": [6.0, 0.0, math.pi]},
              people=[{"kind": "walking", "waypoints": [[0.5, 0.0], [11.5, 0.0]], "loop": False}])
    cfg = config(people_avoid_robot=avoid, robot_social_force=force, model=model)
    if suitcase:
        app = dataclasses.replace(cfg.people.appearance, suitcase_prob=1.0)
        cfg = dataclasses.replace(cfg, people=dataclasses.replace(cfg.people, appearance=app))
    sim = Simulator(w, cfg, seed=seed)
    dmin, lateral = np.inf, 0.0
    for _ in range(300):
        sim.step(cmd_v=0.0, cmd_w=0.0)
        d = float(np.hypot(*(sim.peds.pos[0] - sim.robot_pose[:2])))
        if d < dmin:
            dmin, lateral = d, float(sim.peds.pos[0, 1])
    return sim, dmin, lateral


@pytest.mark.parametrize("force", ["pedsim", "power_law"])
def test_walker_swerves_around_a_stopped_robot(force):
    """With the robot in the social force the walker goes round it (sideways at the closest point, no
    contact, and it still reaches the far side); without, it walks into it: one person_robot event."""
    for seed in (0, 1, 2):
        sim, dmin, lateral = head_on(True, force, seed=seed)
        assert sim.collision_events == [] and sim.collision_count == 0
        assert abs(lateral) > 0.4 and dmin > 0.275 + 0.2
        assert sim.peds.pos[0, 0] > 10.0
    sim, dmin, lateral = head_on(False, seed=0)
    assert dmin < 0.1 and sim.collision_count > 3  # touching for several steps ...
    assert [e.cause for e in sim.collision_events] == ["person_robot"]  # ... but one contact
    ev = sim.collision_events[0]
    assert ev.other == "person" and ev.other_id == 0 and ev.robot_speed == 0.0 and ev.other_speed > 1.0
    assert sim.collision_counts() == {"robot_object": 0, "robot_person": 0, "person_robot": 1}


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_power_law_walker_within_reach_of_the_robot_does_not_walk_into_it(side):
    """Issue 17's robot->person contacts in the corridor: a walker 0.46 m from the robot's centre
    (inside R = 0.525 m, e.g. overtaking it) heads across its front while the robot drives at 0.4 m/s.
    Without the force inside R (it used to be 0 there) the walker walked into the robot at 0.4-0.6
    m/s; with the capped push away no contact has the walker closing in at more than 0.2 m/s (what
    is left are swinging legs touching as the walker turns away)."""
    for seed in range(8):
        w = world(people=[{"kind": "walking", "waypoints": [[0.1, -0.45 * side], [1.0, 0.8 * side]],
                           "loop": False, "speed": 1.3}])
        sim = Simulator(w, config(robot_social_force="power_law"), seed=seed)
        drive(sim, 0.4, 3.0)
        assert all(e.other_speed < 0.2 for e in sim.collision_events), (seed, sim.collision_events)


def test_realistic_bodies_walker_with_suitcase_walks_into_the_robot():
    """Realistic bodies: the walker (with a suitcase in tow) and its luggage touch the robot once,
    as one person_robot contact; with the force on, none."""
    sim, _, _ = head_on(False, model="realistic", suitcase=True)
    assert [e.cause for e in sim.collision_events] == ["person_robot"]
    sim, _, _ = head_on(True, "power_law", model="realistic", suitcase=True)
    assert sim.collision_events == []


def test_robot_into_a_wall_counts_one_event_until_it_backs_off():
    """Pushing at a wall for 5 s is one robot_object contact (the step flag is set every step); a small
    jiggle within the release distance does not count again; backing off 0.2 m and driving in again does."""
    sim = Simulator(world(walls=[[[3.0, -4.0], [3.0, 4.0]]]), seed=0)
    drive(sim, 1.0, 5.0)
    assert sim.collision_count > 20
    assert len(sim.collision_events) == 1
    ev = sim.collision_events[0]
    assert (ev.cause, ev.other, ev.other_id) == ("robot_object", "wall", 0) and ev.robot_speed > 0.1
    drive(sim, -0.2, 0.1)   # a few mm back, still within 0.1 m
    drive(sim, 0.3, 1.0)
    assert len(sim.collision_events) == 1
    drive(sim, -0.2, 1.5)   # 0.25 m clear: the contact is over
    drive(sim, 0.5, 3.0)
    assert [e.cause for e in sim.collision_events] == ["robot_object", "robot_object"]
    assert sim.collision_counts()["robot_object"] == 2


def test_robot_into_obstacles_names_them():
    sim = Simulator(world(obstacles=[{"kind": "pillar", "center": [2.0, 0.0]},
                                     {"kind": "table", "center": [0.0, 2.5]}]), seed=0)
    drive(sim, 0.5, 6.0)
    assert [(e.cause, e.other, e.other_id) for e in sim.collision_events] == [("robot_object", "pillar", 0)]
    drive(sim, -0.2, 2.0)
    sim.teleport(0.0, 0.0, math.pi / 2)
    drive(sim, 0.5, 6.0)
    assert [(e.other, e.other_id) for e in sim.collision_events] == [("pillar", 0), ("table", 1)]


@pytest.mark.parametrize("model", ["two_circles", "realistic"])
def test_robot_driving_into_a_standing_person(model):
    """The robot driving at 0.6 m/s into a standing person: one robot_person contact, however long it
    keeps pushing; the person's legs stay clear of the footprint (the motion is blocked)."""
    sim = Simulator(world(people=[{"kind": "standing", "position": [2.0, 0.0]}]), config(model=model), seed=0)
    drive(sim, 0.6, 8.0)
    assert sim.collision_count > 20
    assert [e.cause for e in sim.collision_events] == ["robot_person"]
    assert sim.collision_events[0].robot_speed > 0.1 and sim.collision_events[0].other_id == 0
    assert sim.last_collision_events == []


def test_teleport_and_start_in_contact_are_not_events():
    sim = Simulator(world(walls=[[[3.0, -4.0], [3.0, 4.0]]]), seed=0)
    sim.teleport(2.8, 0.0, 0.0)  # footprint overlaps the wall
    sim.step(cmd_v=0.0, cmd_w=0.0)
    assert sim.collision and sim.collision_events == []
    sim.reset()
    assert sim.collision_events == [] and sim.collision_counts() == {c: 0 for c in COLLISION_CAUSES}


def test_collision_config_and_episode_fields():
    with pytest.raises(ValueError):
        sim_config_from_dict({"simulation": {"robot_social_force": "magnets"}})
    with pytest.raises(ValueError):
        sim_config_from_dict({"simulation": {"robot_driven_speed": -1.0}})
    names = set(EpisodeResult.__dataclass_fields__)
    assert {"collisions_robot_object", "collisions_robot_person", "collisions_person_robot"} <= names
    ev = head_on(False)[0].collision_events[0].to_dict()
    assert set(ev) == {"time", "cause", "other", "other_id", "robot_speed", "other_speed", "position"}
