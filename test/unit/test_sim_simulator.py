"""Simulator as a whole: determinism with seeds, config file = code presets, bag output, world plots."""
from __future__ import annotations

import dataclasses
import math
import os

import numpy as np
import pytest

from social_active_perception.io_utils import load_yaml, package_path
from social_active_perception.sim.bag_writer import TOPIC_PEOPLE, TOPIC_SCAN, make_typestore, simulate_to_bag
from social_active_perception.sim.plot import plot_world
from social_active_perception.sim.robot import compose
from social_active_perception.sim.simulator import SimConfig, Simulator, load_sim_config, sim_config_from_dict


def _run(sim, steps=40):
    scans = []
    for k in range(steps):
        sim.step(cmd_v=0.4, cmd_w=0.3 * math.sin(0.1 * k))
        if k % 2 == 0:
            scans.append(sim.scan())
    return np.array(scans), sim.people().positions


def test_same_seed_same_run_and_reset_reproduces():
    a = Simulator.from_world("crowded_people_only", seed=7)
    b = Simulator.from_world("crowded_people_only", seed=7)
    sa, pa = _run(a)
    sb, pb = _run(b)
    np.testing.assert_array_equal(sa, sb)
    np.testing.assert_array_equal(pa, pb)
    a.reset(7)
    sa2, pa2 = _run(a)
    np.testing.assert_array_equal(sa, sa2)
    np.testing.assert_array_equal(pa, pa2)
    c = Simulator.from_world("crowded_people_only", seed=8)
    sc, pc = _run(c)
    assert not np.array_equal(pa, pc)


def test_scanning_does_not_change_how_people_move():
    """Separate random streams: calling scan() more often leaves the people's trajectories unchanged."""
    a = Simulator.from_world("simple_office", seed=3)
    b = Simulator.from_world("simple_office", seed=3)
    for _ in range(40):
        a.step()
        b.step()
        b.scan()
    np.testing.assert_array_equal(a.people().positions, b.people().positions)


def test_scan_shape_dtype_and_people_state():
    sim = Simulator.from_world("airport_terminal", seed=0)
    r = sim.scan()
    assert r.dtype == np.float32 and r.shape == (626,)
    assert np.all((r[np.isfinite(r)] >= 0.05) & (r[np.isfinite(r)] <= 25.0))
    ps = sim.people()
    n = len(ps)
    assert ps.legs.shape == (n, 2, 2) and ps.leg_radii.shape == (n, 2) and ps.ids.dtype == np.uint32
    assert set(ps.kinds) == {"standing", "queue", "group", "walking"}
    assert np.all(ps.group_ids[np.array(ps.kinds) == "group"] >= 0)


def test_config_file_matches_code_presets():
    """config/sim.yaml documents exactly the dataclass defaults (thesis constants in one place each)."""
    assert load_sim_config() == SimConfig()
    data = load_yaml(package_path("config", "sim.yaml"))
    assert data["laser"]["angle_min"] == -1.80437970161 and data["laser"]["n_beams"] == 626
    assert data["people"]["leg_radius_mean"] == 0.0666 and data["people"]["leg_radius_sigma"] == 0.0541


@pytest.mark.parametrize("bad", [{"laser": {"beams": 10}}, {"robot": {"v_maximum": 1}}, {"nonsense": {}},
                                 {"simulation": {"dtt": 0.1}}, {"people": {"leg_radius_mode": "round"}}])
def test_config_rejects_unknown_keys(bad):
    with pytest.raises(ValueError):
        sim_config_from_dict(bad)


def test_config_overrides_beam_count():
    cfg = dataclasses.replace(SimConfig(), laser=dataclasses.replace(SimConfig().laser, n_beams=1252))
    sim = Simulator.from_world("lab_only_obstacles", config=cfg)
    assert sim.scan().shape == (1252,)
    assert sim.laser.config.angle_increment == pytest.approx(2 * 1.80437970161 / 1251, rel=1e-12)


def test_bag_round_trip(tmp_path):
    from rosbags.rosbag1 import Reader

    sim = Simulator.from_world("lab_group_vs_single", seed=1)
    path = os.path.join(str(tmp_path), "run.bag")
    counts = simulate_to_bag(sim, path, 1.0, controller=lambda r, a: (0.3, 0.1))
    assert counts[TOPIC_SCAN] == 10 and counts[TOPIC_PEOPLE] == 10
    assert counts["/mobile_base_controller/odom"] == 20 and counts["/tf"] == 20
    assert counts["/tf_static"] == 1 and counts["/map"] == 1
    ts = make_typestore()
    last = {}
    with Reader(path) as reader:
        topics = {c.topic: c.msgtype for c in reader.connections}
        assert topics[TOPIC_SCAN] == "sensor_msgs/msg/LaserScan"
        assert topics["/tf"] == "tf2_msgs/msg/TFMessage"
        for conn, _t, raw in reader.messages():
            last[conn.topic] = ts.deserialize_ros1(raw, conn.msgtype)
    scan = last[TOPIC_SCAN]
    assert scan.header.frame_id == "base_laser_link" and len(scan.ranges) == 626
    assert scan.angle_min == pytest.approx(-1.80437970161) and scan.range_max == 25.0
    assert scan.angle_increment == pytest.approx(0.00577401509508, abs=1e-9)
    assert [p.kind for p in last[TOPIC_PEOPLE].people] == ["group", "group", "standing"]
    # tf chain map -> odom -> base_footprint reproduces the robot's pose (exact localisation)
    tf = {(t.header.frame_id, t.child_frame_id): t.transform for t in last["/tf"].transforms}

    def pose(tr):
        return [tr.translation.x, tr.translation.y, 2 * math.atan2(tr.rotation.z, tr.rotation.w)]

    chain = compose(pose(tf[("map", "odom")]), pose(tf[("odom", "base_footprint")]))
    odom = last["/mobile_base_controller/odom"]
    assert odom.child_frame_id == "base_footprint" and odom.twist.twist.linear.x == pytest.approx(0.3)
    assert chain[:2] == pytest.approx(sim.robot_pose[:2], abs=0.05)  # last tf is one step before the end
    assert last["/map"].info.width == sim.occupancy_grid().shape[1]


def test_plot_world_writes_png(tmp_path):
    path = os.path.join(str(tmp_path), "w.png")
    plot_world(Simulator.from_world("lab_queue"), path, steps=2)
    with open(path, "rb") as f:
        assert f.read(8) == b"\x89PNG\r\n\x1a\n"
