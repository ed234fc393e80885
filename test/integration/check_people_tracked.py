#!/usr/bin/env python3
"""rostest check: ``people_tracked`` of dr_spaam_node on a clip of a real training bag (people_tracked.test).

The clip: ``positive_4_extracted.bag`` (training data, ../shared/data/README.md), bag time
``START`` .. ``START + DURATION`` s (the extracted bag stores about 1 ms of bag time per scan; the scans'
header stamps keep the recording's 7.5 Hz), played by ``rosbag play --start --duration -r RATE`` so the
node sees about 9 scans/s. Its labels (``/leg_cluster_positions``, leg positions in the scan frame, one
PoseArray per scan, in the scans' order) are read from the same bag with ``rosbags`` and keyed by the
scan's header stamp. The bag has no tf: a static ``odom -> right_laser`` transform (not the identity) is
published here, and the labels are moved into ``odom`` with it.

Checked: messages arrive in ``odom`` with the scans' stamps; positions, velocities finite, confidences
in [0, 1] and >= the node's ``tracked_min_confidence`` (its ``conf_thresh``); a track within
``NEAR`` m of a labelled leg in most labelled scans, and that track keeps its id from message to
message; markers in ``odom``. ``detections`` (DetectedPeople) carry one ``track_ids`` entry per pose
(issue 17, one pipeline: what the policy's window merges by): the detection at the labelled person has a
track id in most scans, keeps it from scan to scan and it is the id of that person's ``people_tracked``
track. Then scans in a frame without tf: ``detections`` keep coming, nothing goes to ``people_tracked``,
one throttled warning. The geometric node (no tracker) advertises no ``people_tracked`` and publishes
empty ``track_ids`` / ``moving``.
"""
from __future__ import annotations

import math
import os
import subprocess
import sys
import threading
import time
import unittest
from pathlib import Path

import numpy as np
import rospy
import rostest
import tf2_ros
from geometry_msgs.msg import TransformStamped
from rosgraph_msgs.msg import Log
from sensor_msgs.msg import LaserScan
from visualization_msgs.msg import MarkerArray

from social_active_perception.io_utils import package_path
from social_active_perception.msg import DetectedPeople, TrackedPeople
from social_active_perception.perception.window import laser_to_map
from social_active_perception.ros.grid_msgs import quaternion_from_yaw

PKG = "social_active_perception"
BAG = os.path.abspath(os.environ.get("SAP_SHARED_DATA", package_path("..", "shared", "data")))
BAG = os.path.join(BAG, "real", "leg_tracker_training", "positive_4_extracted.bag")
START, DURATION, RATE = 0.055, 0.04, 0.01  # bag s, bag s, rosbag play -r (about 39 scans in 4 s)
LASER_FRAME = "right_laser"
POSE = np.array([1.0, 2.0, 0.5])  # odom <- right_laser (x, y, yaw), published as tf_static here
NEAR = 0.5  # m, a track this close to a labelled leg is at the person
NS = "/tracked"


def stamp_key(stamp) -> int:
    return int(stamp.secs) * 10**9 + int(stamp.nsecs)


def read_labels(path: str):
    """{scan header stamp (ns): (K, 2) labelled leg positions in the laser frame} of the whole bag."""
    from rosbags.highlevel import AnyReader

    stamps, legs = [], []
    with AnyReader([Path(path)]) as reader:
        conns = [c for c in reader.connections if c.topic in ("/training_scan", "/leg_cluster_positions")]
        for conn, _, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.topic == "/training_scan":
                stamps.append(int(msg.header.stamp.sec) * 10**9 + int(msg.header.stamp.nanosec))
            else:
                legs.append(np.array([[p.position.x, p.position.y] for p in msg.poses], dtype=float).reshape(-1, 2))
    assert len(stamps) == len(legs), "%d scans, %d label messages" % (len(stamps), len(legs))
    return dict(zip(stamps, legs))


def nearest_id(xy, ids, legs):
    """The id of the point of ``xy`` (K, 2) nearest a labelled leg (``legs`` (L, 2), same frame) when within
    NEAR and the id is a track's (>= 0), else None."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    if not len(xy) or not len(legs):
        return None
    d = np.min(np.hypot(xy[:, None, 0] - legs[None, :, 0], xy[:, None, 1] - legs[None, :, 1]), axis=1)
    i = int(np.argmin(d))
    return int(ids[i]) if d[i] <= NEAR and int(ids[i]) >= 0 else None


class Collector:
    """Every message of one topic, in arrival order."""

    def __init__(self, topic, cls):
        self.lock = threading.Lock()
        self.msgs = []
        self.sub = rospy.Subscriber(topic, cls, self.cb, queue_size=200)

    def cb(self, msg):
        with self.lock:
            self.msgs.append(msg)

    def get(self):
        with self.lock:
            return list(self.msgs)

    def wait(self, pred, timeout):
        deadline = time.time() + timeout
        while time.time() < deadline and not rospy.is_shutdown():
            got = [m for m in self.get() if pred(m)]
            if got:
                return got
            time.sleep(0.05)
        return [m for m in self.get() if pred(m)]


class TestPeopleTracked(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("check_people_tracked")
        cls.logs = Collector("/rosout", Log)
        if not os.path.isfile(BAG):
            raise unittest.SkipTest("%s is absent (../shared/data)" % BAG)
        cls.labels = read_labels(BAG)
        cls.tf = tf2_ros.StaticTransformBroadcaster()
        t = TransformStamped()
        t.header.stamp = rospy.Time.now()
        t.header.frame_id = "odom"
        t.child_frame_id = LASER_FRAME
        t.transform.translation.x, t.transform.translation.y = float(POSE[0]), float(POSE[1])
        t.transform.rotation = quaternion_from_yaw(float(POSE[2]))
        cls.tf.sendTransform(t)
        cls.tracked = Collector(NS + "/people_tracked", TrackedPeople)
        cls.markers = Collector(NS + "/people_tracked_rviz", MarkerArray)
        cls.detections = Collector(NS + "/detections", DetectedPeople)
        cls.plain_detections = Collector("/plain/detections", DetectedPeople)
        cls.scan_pub = rospy.Publisher("/training_scan", LaserScan, queue_size=5)
        deadline = time.time() + 45.0  # the node loads torch and the checkpoint
        while time.time() < deadline and not (cls.scan_pub.get_num_connections() >= 2
                                              and cls.tracked.sub.get_num_connections()
                                              and cls.plain_detections.sub.get_num_connections()):
            time.sleep(0.1)
        assert cls.tracked.sub.get_num_connections(), "%s/people_tracked has no publisher" % NS
        assert cls.scan_pub.get_num_connections() >= 2, "the nodes did not subscribe to /training_scan"
        time.sleep(0.5)  # the node's tf listener gets the latched tf_static
        player = subprocess.run(["rosbag", "play", "-q", "--start", str(START), "--duration", str(DURATION),
                                 "-r", str(RATE), BAG, "--topics", "/training_scan"],
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, timeout=60)
        assert player.returncode == 0, player.stderr.decode(errors="replace")[-500:]
        time.sleep(1.0)  # the last scans go through the node
        cls.msgs = cls.tracked.get()

    def test_1_messages_arrive_in_the_fixed_frame_with_the_scans_stamps(self):
        self.assertGreaterEqual(len(self.msgs), 10, "people_tracked messages: %d" % len(self.msgs))
        for m in self.msgs:
            self.assertEqual(m.header.frame_id, "odom")
            self.assertIn(stamp_key(m.header.stamp), self.labels, "a stamp that is no scan of the bag")
            for p in m.people:
                vals = (p.pose.position.x, p.pose.position.y, p.velocity.x, p.velocity.y, p.confidence, p.age)
                self.assertTrue(all(math.isfinite(v) for v in vals), vals)
                self.assertGreaterEqual(p.confidence, 0.35 - 1e-6)  # ~tracked_min_confidence = conf_thresh
                self.assertLessEqual(p.confidence, 1.0)
                self.assertLessEqual(math.hypot(p.velocity.x, p.velocity.y), 2.5 + 1e-6)  # tracker max_speed
                self.assertGreaterEqual(p.hits, 1)
        stamps = [stamp_key(m.header.stamp) for m in self.msgs]
        self.assertEqual(stamps, sorted(stamps), "messages out of order")

    def _near_track_ids(self):
        """{stamp: id of the track nearest a labelled leg when within NEAR, else None} per message with labels."""
        out = {}
        for m in self.msgs:
            legs = self.labels[stamp_key(m.header.stamp)]
            if len(legs):
                out[stamp_key(m.header.stamp)] = nearest_id([[p.pose.position.x, p.pose.position.y] for p in m.people],
                                                             [p.id for p in m.people], laser_to_map(legs, POSE))
        return out

    def assert_found_and_kept(self, near, what):
        """The person has an id in >= 60 % of the labelled messages and keeps it in >= 80 % of consecutive pairs."""
        self.assertGreaterEqual(len(near), 10, "labelled %s messages: %d" % (what, len(near)))
        found = [i for i in near if i is not None]
        self.assertGreaterEqual(len(found), 0.6 * len(near), "%s at the person in %d of %d: %s"
                                % (what, len(found), len(near), near))
        pairs = [(a, b) for a, b in zip(near[:-1], near[1:]) if a is not None and b is not None]
        same = sum(a == b for a, b in pairs)
        self.assertGreaterEqual(len(pairs), 5, near)
        self.assertGreaterEqual(same, 0.8 * len(pairs), "%s id kept in %d of %d consecutive pairs: %s"
                                % (what, same, len(pairs), near))

    def test_2_a_track_sits_at_the_labelled_person_and_keeps_its_id(self):
        near = [v for _, v in sorted(self._near_track_ids().items())]
        print("people_tracked: %d messages, near-person track ids %s" % (len(self.msgs), near), file=sys.stderr)
        self.assert_found_and_kept(near, "track")

    def test_2b_detections_carry_the_track_ids_of_people_tracked(self):
        dets = [m for m in self.detections.get() if stamp_key(m.header.stamp) in self.labels]
        self.assertGreaterEqual(len(dets), 10, "detections of the bag's scans: %d" % len(dets))
        for m in dets:  # every bag scan has the fixed-frame pose: the tracker ran on each
            self.assertEqual(len(m.track_ids), len(m.poses), m.track_ids)
            self.assertEqual(len(m.moving), len(m.poses))
            self.assertTrue(all(i >= -1 for i in m.track_ids), m.track_ids)
        near = {}
        for m in dets:
            legs = self.labels[stamp_key(m.header.stamp)]
            if len(legs):
                near[stamp_key(m.header.stamp)] = nearest_id([[q.position.x, q.position.y] for q in m.poses],
                                                             m.track_ids, legs)
        ids = [v for _, v in sorted(near.items())]
        print("detections: %d messages, near-person track ids %s" % (len(dets), ids), file=sys.stderr)
        self.assert_found_and_kept(ids, "detection")
        tracked = self._near_track_ids()
        both = [(near[k], tracked[k]) for k in near if k in tracked and near[k] is not None and tracked[k] is not None]
        self.assertGreaterEqual(len(both), 5, both)
        agree = sum(a == b for a, b in both)
        self.assertGreaterEqual(agree, 0.8 * len(both), "detection id == people_tracked id in %d of %d scans: %s"
                                % (agree, len(both), both))

    def test_3_markers_in_the_fixed_frame(self):
        got = self.markers.wait(lambda m: len(m.markers) > 3, timeout=5.0)
        self.assertTrue(got, "no MarkerArray with a track on %s/people_tracked_rviz" % NS)
        self.assertTrue(all(mk.header.frame_id == "odom" for mk in got[-1].markers))

    def test_4_a_frame_without_tf_gives_detections_but_no_tracks(self):
        last = max(self.labels)  # the bag's last scan stamp; the no-tf scans come after it
        msg = LaserScan()
        msg.header.frame_id = "laser_without_tf"
        msg.angle_min, msg.angle_increment = -0.75 * math.pi, 1.5 * math.pi / 767
        msg.angle_max = msg.angle_min + 767 * msg.angle_increment
        msg.range_min, msg.range_max = 0.05, 30.0
        msg.ranges = [4.0] * 768
        for k in range(5):
            t = last + (k + 1) * 133_000_000
            msg.header.stamp = rospy.Time(t // 10**9, t % 10**9)
            self.scan_pub.publish(msg)
            time.sleep(0.3)
        dets = self.detections.wait(lambda m: m.header.frame_id == "laser_without_tf", timeout=20.0)
        self.assertTrue(dets, "no detections for scans without tf: the node stopped?")
        time.sleep(0.5)
        self.assertFalse([m for m in self.tracked.get() if stamp_key(m.header.stamp) > last],
                         "people_tracked for scans without the fixed-frame pose")
        warns = self.logs.wait(lambda m: m.name == NS + "/dr_spaam" and "laser_without_tf" in m.msg, timeout=5.0)
        self.assertEqual(len(warns), 1, [m.msg for m in warns])  # five scans, one throttled line

    def test_5_a_pipeline_without_tracker_publishes_no_people_tracked(self):
        topics = dict(rospy.get_published_topics())
        self.assertNotIn("/plain/people_tracked", topics)
        self.assertIn("/plain/detections", topics)  # the node runs (its start-up line says "has no tracker")
        plain = [m for m in self.plain_detections.get() if stamp_key(m.header.stamp) in self.labels]
        self.assertGreaterEqual(len(plain), 10, "geometric detections of the bag's scans: %d" % len(plain))
        self.assertTrue(any(m.poses for m in plain), "the geometric pipeline detected nobody")
        self.assertTrue(all(len(m.track_ids) == 0 and len(m.moving) == 0 for m in plain), "track ids without a tracker")


if __name__ == "__main__":
    rostest.rosrun(PKG, "check_people_tracked", TestPeopleTracked, sys.argv)
