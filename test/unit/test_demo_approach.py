"""The demo's approach table (evaluation/demo_approach.py) on hand-made geometry: exact counts."""
from __future__ import annotations

import math

import numpy as np
import pytest

from social_active_perception.evaluation.demo_approach import (
    ScanObservation,
    approach_table,
    band_index,
    band_labels,
    count_near,
    format_table,
    pair_counts,
    plot_approach,
    read_demo_bag,
    trend,
)


def test_band_labels_far_to_near_and_edges_go_to_the_farther_band():
    assert band_labels() == [">4", "3-4", "2-3", "1-2", "<1"]
    assert band_labels([0.5, 2.5]) == [">2.5", "0.5-2.5", "<0.5"]
    d = [0.5, 1.0, 1.99, 3.0, 4.0, 7.0]
    assert [band_labels()[i] for i in band_index(d)] == ["<1", "1-2", "1-2", "3-4", ">4", ">4"]
    for bad in ([], [2.0, 1.0], [0.0, 1.0], [1.0, 1.0]):
        with pytest.raises(ValueError):
            band_labels(bad)


def test_count_near_is_per_person_and_a_point_near_two_people_counts_for_both():
    people = np.array([[0.0, 0.0], [0.5, 0.0], [10.0, 10.0]])
    points = np.array([[0.25, 0.0], [-0.29, 0.0], [0.0, 0.31], [0.79, 0.0], [5.0, 5.0]])
    # (0.25, 0) is 0.25 from both of the first two people
    assert count_near(points, people, 0.3).tolist() == [2, 2, 0]
    assert count_near(np.zeros((0, 2)), people).tolist() == [0, 0, 0]
    assert count_near(points, np.zeros((0, 2))).tolist() == []


def _observation(stamp, laser_pose, likely_polar, undefined_polar, people, ids):
    def pts(polar):
        p = np.asarray(polar, dtype=float).reshape(-1, 2)
        return np.stack([p[:, 0] * np.cos(p[:, 1]), p[:, 0] * np.sin(p[:, 1])], axis=1)

    return ScanObservation(stamp=stamp, laser_pose=np.asarray(laser_pose, dtype=float), likely=pts(likely_polar),
                           undefined=pts(undefined_polar), people=np.asarray(people, dtype=float),
                           ids=np.asarray(ids, dtype=np.int64))


# Robot approaching person 3 (at (6, 2) in map) along y = 2 facing +x; person 8 at (2, 7), seen at
# 90 deg from the laser. Points are given as (range, bearing) in the laser frame.
PEOPLE = [[6.0, 2.0], [2.0, 7.0]]
IDS = [3, 8]


def _run():
    return [
        # laser at (1, 2): person 3 at 5 m (>4): 3 UNDEFINED points on it, 1 far from everyone;
        # person 8 at hypot(1, 5) = 5.10 m, out of view (no points)
        _observation(0.0, (1.0, 2.0, 0.0), [], [(5.0, 0.0), (4.9, 0.01), (5.1, -0.01), (2.0, 1.0)], PEOPLE, IDS),
        # laser at (3.5, 2): person 3 at 2.5 m (2-3): 2 LIKELY + 1 UNDEFINED
        _observation(1.0, (3.5, 2.0, 0.0), [(2.5, 0.0), (2.4, 0.02)], [(2.6, 0.0)], PEOPLE, IDS),
        # laser at (5.2, 2) turned to +y (yaw pi/2): person 3, 0.8 m away in map +x, is at bearing
        # -pi/2 in the laser frame: 4 LIKELY on it (one 0.08 m to the side); person 8, (-3.2, +5) m
        # away in map, is at laser (5, 3.2), 5.94 m: 1 UNDEFINED point at its centre
        _observation(2.0, (5.2, 2.0, math.pi / 2), [(0.8, -math.pi / 2), (0.75, -math.pi / 2), (0.85, -math.pi / 2),
                                                    (0.8, -math.pi / 2 + 0.1)],
                     [(math.hypot(3.2, 5.0), math.atan2(3.2, 5.0))], PEOPLE, IDS),
    ]


def test_pair_counts_exact():
    rows = pair_counts(_run(), radius=0.3)
    assert rows["id"].tolist() == [3, 8, 3, 8, 3, 8]
    assert rows["distance"] == pytest.approx([5.0, math.hypot(1, 5), 2.5, math.hypot(1.5, 5), 0.8, math.hypot(3.2, 5)])
    assert rows["likely"].tolist() == [0, 0, 2, 0, 4, 0]
    assert rows["undefined"].tolist() == [3, 0, 1, 0, 0, 1]


def test_approach_table_bands_shares_and_trend():
    t = approach_table(_run(), radius=0.3)
    assert t["bands"] == [">4", "3-4", "2-3", "1-2", "<1"] and t["scans"] == 3 and t["pairs"] == 6
    overall = {b["band"]: b for b in t["overall"]}
    assert overall[">4"] == {"band": ">4", "pairs": 4, "pairs_with_points": 2, "likely": 0, "undefined": 4,
                             "likely_share": 0.0}
    assert overall["2-3"] == {"band": "2-3", "pairs": 1, "pairs_with_points": 1, "likely": 2, "undefined": 1,
                              "likely_share": round(2 / 3, 4)}
    assert overall["<1"]["likely"] == 4 and overall["<1"]["likely_share"] == 1.0
    assert overall["3-4"]["likely_share"] is None and overall["1-2"]["pairs"] == 0
    assert t["trend"] == {"farthest_band": ">4", "nearest_band": "<1", "share_change": 1.0, "rises": True,
                          "monotonic": True}
    p3 = {b["band"]: b for b in t["per_person"]["3"]["bands"]}
    assert (p3[">4"]["undefined"], p3["2-3"]["likely"], p3["<1"]["likely"]) == (3, 2, 4)
    assert t["per_person"]["3"]["min_distance_m"] == 0.8
    p8 = t["per_person"]["8"]
    assert [b["likely_share"] for b in p8["bands"]] == [0.0, None, None, None, None]
    assert p8["trend"]["rises"] is False and p8["trend"]["farthest_band"] == ">4"


def test_trend_of_a_falling_or_empty_table():
    bands = [{"band": "a", "likely_share": 0.8}, {"band": "b", "likely_share": None}, {"band": "c", "likely_share": 0.9},
             {"band": "d", "likely_share": 0.5}]
    tr = trend(bands)
    assert tr["share_change"] == pytest.approx(-0.3) and not tr["rises"] and not tr["monotonic"]
    assert trend([{"band": "a", "likely_share": None}])["rises"] is False
    empty = approach_table([])
    assert empty["pairs"] == 0 and all(b["likely_share"] is None for b in empty["overall"])
    assert empty["per_person"] == {} and empty["trend"]["nearest_band"] is None


def test_format_and_plot(tmp_path):
    t = approach_table(_run())
    text = format_table(t)
    lines = text.splitlines()
    assert lines[2].split()[:3] == ["overall", "0.0%", "L0/U4"]
    assert "66.7% L2/U1" in lines[2] and "100.0% L4/U0" in lines[2] and "change +100.0 pts" in lines[2]
    assert lines[3].startswith("  gt 3") and lines[4].startswith("  gt 8")
    path = plot_approach(t, str(tmp_path / "approach.png"))
    with open(path, "rb") as f:
        assert f.read(8) == b"\x89PNG\r\n\x1a\n"


# ---------------------------------------------------------------- reading a demo bag


def _write_bag(path):
    from rosbags.rosbag1 import Writer

    from social_active_perception.sim.bag_writer import make_typestore

    ts = make_typestore()
    T = ts.types

    def stamp(t):
        return T["builtin_interfaces/msg/Time"](sec=int(t), nanosec=int(round((t - int(t)) * 1e9)))

    def header(frame, t):
        return T["std_msgs/msg/Header"](seq=0, stamp=stamp(t), frame_id=frame)

    def tf(parent, child, x, y, yaw, t):
        tr = T["geometry_msgs/msg/Transform"](translation=T["geometry_msgs/msg/Vector3"](x=x, y=y, z=0.0),
                                              rotation=T["geometry_msgs/msg/Quaternion"](
                                                  x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2)))
        return T["geometry_msgs/msg/TransformStamped"](header=header(parent, t), child_frame_id=child, transform=tr)

    def scan(t, ranges):
        r = np.asarray(ranges, dtype=np.float32)
        return T["sensor_msgs/msg/LaserScan"](header=header("base_laser_link", t), angle_min=-math.pi / 2,
                                              angle_max=math.pi / 2, angle_increment=math.pi / 4, time_increment=0.0,
                                              scan_time=0.0, range_min=0.05, range_max=25.0, ranges=r,
                                              intensities=np.zeros(len(r), dtype=np.float32))

    def people(t, xy):
        ps = []
        for i, (x, y) in enumerate(xy):
            pose = T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
                                               orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0))
            legs = [T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0)] * 2
            ps.append(T["social_active_perception/msg/SimPerson"](
                id=10 + i, kind="standing", group_id=-1, pose=pose,
                velocity=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0), legs=legs,
                leg_radii=np.full(2, 0.07, dtype=np.float32)))
        return T["social_active_perception/msg/SimPeople"](header=header("map", t), people=ps)

    inf = float("inf")
    with Writer(path) as w:
        c = {topic: (w.add_connection(topic, typ, typestore=ts), typ) for topic, typ in (
            ("/tf", "tf2_msgs/msg/TFMessage"), ("/tf_static", "tf2_msgs/msg/TFMessage"),
            ("scan_likely", "sensor_msgs/msg/LaserScan"), ("scan_undefined", "sensor_msgs/msg/LaserScan"),
            ("sim/people", "social_active_perception/msg/SimPeople"))}

        def write(topic, t, msg):
            conn, typ = c[topic]
            w.write(conn, int(round((100.0 + t) * 1e9)), ts.serialize_ros1(msg, typ))

        write("/tf_static", 0.0, T["tf2_msgs/msg/TFMessage"](transforms=[tf("base_footprint", "base_laser_link",
                                                                              0.202, 0.0, 0.0, 0.0)]))
        # t = 1: base at (1, 0) facing +y (map -> odom (1, 0, 0), odom -> base (0, 0, pi/2)):
        # laser at (1, 0.202) facing +y. People 10 at (1, 3.202) (3 m ahead), 11 at (0.5, 0.202) (0.5 m left).
        # t = 2: the robot moved 1 m ahead (laser at (1, 1.202)); person 10 is 2 m ahead, 11 walked
        # along (0.5, 1.202). The people messages are 0.05 s after the scans (the nearest is taken).
        for t, y in ((1.0, 0.0), (2.0, 1.0)):
            write("/tf", t, T["tf2_msgs/msg/TFMessage"](transforms=[tf("map", "odom", 1.0, 0.0, 0.0, t),
                                                                     tf("odom", "base_footprint", 0.0, y, math.pi / 2, t)]))
            write("sim/people", t + 0.05, people(t + 0.05, [(1.0, 3.202), (0.5, 0.202 + y)]))
        # beams at -90, -45, 0, +45, +90 deg
        write("scan_likely", 1.0, scan(1.0, [inf, inf, inf, inf, 0.45]))          # 1 LIKELY on 11
        write("scan_undefined", 1.0, scan(1.0, [1.0, inf, 2.8, inf, inf]))       # 1 UNDEFINED on 10 (0.2 m off)
        write("scan_likely", 2.0, scan(2.0, [inf, inf, 2.0, inf, 0.5]))          # 1 LIKELY on 10, 1 on 11
        write("scan_undefined", 2.0, scan(2.0, [inf, inf, 1.9, inf, inf]))       # 1 UNDEFINED on 10
        write("scan_likely", 3.0, scan(3.0, [inf, inf, 2.0, inf, inf]))          # no UNDEFINED partner: dropped


def test_read_demo_bag_places_points_in_map_with_the_bags_tf(tmp_path):
    from pathlib import Path

    bag = tmp_path / "demo.bag"
    _write_bag(Path(bag))
    obs = read_demo_bag(str(bag))
    assert [o.stamp for o in obs] == pytest.approx([1.0, 2.0])
    assert obs[0].laser_pose == pytest.approx([1.0, 0.202, math.pi / 2])
    assert obs[1].laser_pose == pytest.approx([1.0, 1.202, math.pi / 2])
    assert obs[0].ids.tolist() == [10, 11] and obs[0].people == pytest.approx(np.array([[1.0, 3.202], [0.5, 0.202]]))
    t = approach_table(obs, radius=0.3)
    p10 = {b["band"]: b for b in t["per_person"]["10"]["bands"]}
    p11 = {b["band"]: b for b in t["per_person"]["11"]["bands"]}
    assert (p10["3-4"]["likely"], p10["3-4"]["undefined"]) == (0, 1)  # 3.0 m: the farther band
    assert (p10["2-3"]["likely"], p10["2-3"]["undefined"]) == (1, 1)  # 2.0 m
    assert (p11["<1"]["likely"], p11["<1"]["undefined"], p11["<1"]["pairs"]) == (2, 0, 2)
    assert t["trend"]["share_change"] == pytest.approx(1.0) and t["trend"]["rises"]


def test_read_demo_bag_without_the_topics_fails(tmp_path):
    from pathlib import Path

    from rosbags.rosbag1 import Writer

    from social_active_perception.sim.bag_writer import make_typestore

    bag = tmp_path / "empty.bag"
    with Writer(Path(bag)) as w:
        w.add_connection("/other", "std_msgs/msg/String", typestore=make_typestore())
    with pytest.raises(KeyError, match="scan_likely"):
        read_demo_bag(str(bag))
