"""Active-perception policy node: thesis Algorithm 15 as a loop over move_base goals.

Each step: collect ``~aggregation_window`` s of perception (``scan_likely``, ``scan_undefined``
LaserScans and ``detections`` DetectedPeople, transformed into ``map`` with tf at their stamps;
with ``~leg_footprint`` also the raw ``scan``, whose per-beam median gives each person's outline for
the tracked rule's footprint veto, perception/footprint.py) ->
snapshot (:class:`perception.window.PerceptionWindow`) -> reward of the previous action (Eq 5.20)
-> decide (cluster, score, choose: :class:`policy.DeterministicPolicy`) -> send the goal to
``move_base`` and wait for the outcome -> publish ``policy/decision`` and log the step.

Publishes ``policy/decision`` (PolicyDecision, one per step, after the action's outcome),
``policy/goal`` (PoseStamped, when the goal is sent), ``policy/clusters`` and ``policy/memory``
(MarkerArray). Reads ``map`` (latched; for map-aware goals).

Private parameters:
  ~scenario (DISCOVER | DANGER, default DISCOVER), ~policy (deterministic | learned | dqn: the goal
  comes from the learn_policy / train_dqn checkpoint ~model, learning/adapters.py), ~model (""),
  ~preset (config/policy.yaml preset, default social), ~max_actions (20),
  ~max_time (600 s of ROS time), ~aggregation_window (1.0 s), ~conf_thresh (0.35),
  ~point_resolution (0.15 m), ~min_support (1 scan), ~dry_run (false: decide and publish, send no
  goal), ~log_file ("" = none; JSON lines, one flushed line per step), ~shutdown_when_done (false),
  ~map_frame (map), ~base_frame (base_footprint), ~move_base_action (move_base; PAL: /move_base),
  ~server_timeout (30 s), ~result_timeout (90 s),
  ~start_delay (2 s), ~leg_footprint (true: subscribe to ``scan`` for the outline of the people's
  legs; the people-first presets use it through config/policy.yaml ``confirmation``).
"""
from __future__ import annotations

import json
import math
import os
import threading
from dataclasses import replace
from typing import Any, Dict, Optional

import numpy as np
import rospy
import tf2_ros
from geometry_msgs.msg import Point, PoseStamped
from nav_msgs.msg import OccupancyGrid as OccupancyGridMsg
from sensor_msgs.msg import LaserScan
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from social_active_perception.msg import DetectedPeople, PolicyDecision
from social_active_perception.perception.footprint import footprint_json
from social_active_perception.perception.window import PerceptionWindow, ranges_to_points
from social_active_perception.policy import DeterministicPolicy, load_policy_config
from social_active_perception.ros.grid_msgs import GridMsgError, grid_from_msg, pose2d_from_transform
from social_active_perception.ros.laser import ScanError, scan_to_arrays
from social_active_perception.ros.move_base_client import SUCCEEDED, MoveBaseClient
from social_active_perception.ros.params import ParamReader, build_node
from social_active_perception.ros.sim_msgs import quaternion_from_yaw

POLICIES = ("deterministic", "learned", "dqn")


def _finite(v: float) -> float:
    """Message-safe float: +-inf (the max over no group, Eq 5.15-5.16) as +-1e308."""
    return float(v) if math.isfinite(v) else -1e308 if v < 0 else 1e308


def json_safe(obj: Any) -> Any:
    """Recursively replace non-finite floats (JSON has none) by None."""
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.ndarray):
        return json_safe(obj.tolist())
    return obj


class JsonLinesLog:
    """Append-only step log: each record is one line, written in one call, flushed and fsynced."""

    def __init__(self, path: str) -> None:
        os.makedirs(os.path.dirname(os.path.abspath(path)) or ".", exist_ok=True)
        self.f = open(path, "a", encoding="utf-8")

    def write(self, record: Dict[str, Any]) -> None:
        self.f.write(json.dumps(json_safe(record), sort_keys=True, allow_nan=False) + "\n")
        self.f.flush()
        os.fsync(self.f.fileno())

    def close(self) -> None:
        self.f.close()


class PolicyNode:
    def __init__(self) -> None:
        p = ParamReader()
        self.scenario = str(p.get("scenario", "DISCOVER")).upper()
        self.policy_name = str(p.get("policy", "deterministic"))
        if self.policy_name not in POLICIES:
            raise ValueError("~policy must be one of %s, got %r" % (POLICIES, self.policy_name))
        self.learned = None  # learning/adapters.py: goal from a learned model (rewards still Eq 5.20)
        if self.policy_name != "deterministic":
            from social_active_perception.learning.adapters import make_learned_adapter

            self.learned = make_learned_adapter(self.policy_name, str(p.get("model", "")))
        preset = str(p.get("preset", "social"))
        self.max_actions = int(p.get("max_actions", 20))
        self.max_time = float(p.get("max_time", 600.0))
        self.window_s = float(p.get("aggregation_window", 1.0))
        self.dry_run = bool(p.get("dry_run", False))
        self.log_path = str(p.get("log_file", ""))
        self.shutdown_when_done = bool(p.get("shutdown_when_done", False))
        self.map_frame = str(p.get("map_frame", "map"))
        self.base_frame = str(p.get("base_frame", "base_footprint"))
        self.start_delay = float(p.get("start_delay", 2.0))
        self.window = PerceptionWindow(float(p.get("point_resolution", 0.15)), 0.5,
                                       float(p.get("conf_thresh", 0.35)), int(p.get("min_support", 1)))
        self.leg_footprint = bool(p.get("leg_footprint", True))  # raw scans for the people's leg outlines
        config = load_policy_config(overrides={"preset": preset, "scenario": self.scenario})
        self.policy = DeterministicPolicy(self.scenario, config)
        self.client = None if self.dry_run else MoveBaseClient(
            str(p.get("move_base_action", "move_base")), float(p.get("server_timeout", 30.0)),
            float(p.get("result_timeout", 90.0)))
        p.log(rospy.get_name())

        self.lock = threading.Lock()
        self.collecting = False
        self.tf_buffer = tf2_ros.Buffer(rospy.Duration(30.0))
        self.tf_listener = tf2_ros.TransformListener(self.tf_buffer)
        self.pub_decision = rospy.Publisher("policy/decision", PolicyDecision, queue_size=10)
        self.pub_goal = rospy.Publisher("policy/goal", PoseStamped, queue_size=1, latch=True)
        self.pub_clusters = rospy.Publisher("policy/clusters", MarkerArray, queue_size=1, latch=True)
        self.pub_memory = rospy.Publisher("policy/memory", MarkerArray, queue_size=1, latch=True)
        rospy.Subscriber("scan_likely", LaserScan, self.on_scan, callback_args="likely", queue_size=5)
        rospy.Subscriber("scan_undefined", LaserScan, self.on_scan, callback_args="undefined", queue_size=5)
        rospy.Subscriber("detections", DetectedPeople, self.on_detections, queue_size=5)
        if self.leg_footprint:
            rospy.Subscriber("scan", LaserScan, self.on_raw_scan, queue_size=1)
        rospy.Subscriber("map", OccupancyGridMsg, self.on_map, queue_size=1)
        self.log = JsonLinesLog(self.log_path) if self.log_path else None

    # ---------------------------------------------------------------- inputs
    def laser_pose(self, frame: str, stamp: rospy.Time) -> Optional[np.ndarray]:
        try:
            t = self.tf_buffer.lookup_transform(self.map_frame, frame, stamp, rospy.Duration(0.2))
        except (tf2_ros.LookupException, tf2_ros.ConnectivityException, tf2_ros.ExtrapolationException) as e:
            rospy.logwarn_throttle(5.0, "%s: no tf %s -> %s: %s" % (rospy.get_name(), self.map_frame, frame, e))
            return None
        return pose2d_from_transform(t.transform)

    def scan_and_pose(self, msg: LaserScan, kind: str):
        """(scan arrays, laser pose in map) of a scan of the window, or None (not collecting, bad scan, no tf)."""
        if not self.collecting:
            return None
        try:
            scan = scan_to_arrays(msg)
        except ScanError as e:
            rospy.logwarn_throttle(5.0, "%s: dropping %s scan: %s" % (rospy.get_name(), kind, e))
            return None
        pose = self.laser_pose(msg.header.frame_id, msg.header.stamp)
        return None if pose is None else (scan, pose)

    def on_scan(self, msg: LaserScan, kind: str) -> None:
        got = self.scan_and_pose(msg, kind)
        if got is None:
            return
        scan, pose = got
        pts = ranges_to_points(scan.ranges, scan.angles)
        with self.lock:
            if kind == "likely":
                self.window.add_points(pose, likely_laser=pts)
            else:
                self.window.add_points(pose, undefined_laser=pts)

    def on_raw_scan(self, msg: LaserScan) -> None:
        """Raw scans of the window, for the people's outline (perception/footprint.py)."""
        got = self.scan_and_pose(msg, "raw")
        if got is not None:
            with self.lock:
                self.window.add_ranges(got[1], got[0].ranges, got[0].angles)

    def on_detections(self, msg: DetectedPeople) -> None:
        if not self.collecting:
            return
        if len(msg.poses) != len(msg.confidences):
            rospy.logwarn_throttle(5.0, "%s: %d poses but %d confidences: dropped"
                                   % (rospy.get_name(), len(msg.poses), len(msg.confidences)))
            return
        pose = self.laser_pose(msg.header.frame_id, msg.header.stamp)
        if pose is None:
            return
        xy = np.array([[q.position.x, q.position.y] for q in msg.poses], dtype=float).reshape(-1, 2)
        with self.lock:
            self.window.add_detections(pose, xy, np.asarray(msg.confidences, dtype=float))

    def on_map(self, msg: OccupancyGridMsg) -> None:
        try:
            grid = grid_from_msg(msg)
        except GridMsgError as e:
            rospy.logwarn("%s: ignoring map: %s" % (rospy.get_name(), e))
            return
        with self.lock:
            self.policy.set_map(grid)

    def robot_pose(self) -> Optional[np.ndarray]:
        try:
            t = self.tf_buffer.lookup_transform(self.map_frame, self.base_frame, rospy.Time(0), rospy.Duration(1.0))
        except (tf2_ros.LookupException, tf2_ros.ConnectivityException, tf2_ros.ExtrapolationException) as e:
            rospy.logwarn_throttle(5.0, "%s: no robot pose: %s" % (rospy.get_name(), e))
            return None
        return pose2d_from_transform(t.transform)

    # ---------------------------------------------------------------- loop
    def collect(self):
        with self.lock:
            self.window.clear()
        self.collecting = True
        rospy.sleep(self.window_s)
        self.collecting = False
        with self.lock:
            return self.window.snapshot()

    def run(self) -> None:
        rospy.sleep(self.start_delay)
        if self.client is not None and not self.client.wait_for_server():
            rospy.logwarn("%s: no move_base server yet; goals will report NO_SERVER until it appears"
                          % rospy.get_name())
        t0 = rospy.get_time()
        step = 0
        outcome = ""
        previous = None
        while not rospy.is_shutdown():
            snap = self.collect()
            if rospy.is_shutdown():
                break
            terms = None
            if previous is not None:
                terms = self.policy.observe(snap.people, succeeded=(outcome == SUCCEEDED or self.dry_run))
                self.publish_decision(previous, step - 1, outcome, terms, snap)
            if step >= self.max_actions or rospy.get_time() - t0 >= self.max_time:
                rospy.loginfo("%s: done after %d actions, %.1f s" % (rospy.get_name(), step, rospy.get_time() - t0))
                break
            robot = self.robot_pose()
            if robot is None:
                continue
            decision = self.policy.decide(robot, snap.likely, snap.undefined, snap.people, snap.people_confidence,
                                          rospy.get_time() - t0, footprint=snap.footprint(),
                                          outline_radius=snap.outline_radius(), view=snap.view)
            if self.learned is not None:
                goal, _ = self.learned.decide(robot, snap)
                decision = replace(decision, goal=goal, target_kind=None, target_cluster=None, target_centroid=None,
                                   fallback="goal from the %s model" % self.policy_name)
            self.publish_clusters(decision)
            outcome = self.execute(decision)
            previous = decision
            step += 1
        if self.log is not None:
            self.log.close()
        if self.client is not None:
            self.client.cancel()
        if self.shutdown_when_done:
            rospy.signal_shutdown("policy finished")

    def execute(self, decision) -> str:
        if decision.goal is None:
            return "NO_GOAL"
        g = decision.goal
        msg = PoseStamped()
        msg.header.frame_id = self.map_frame
        msg.header.stamp = rospy.Time.now()
        msg.pose.position.x, msg.pose.position.y = float(g[0]), float(g[1])
        msg.pose.orientation = quaternion_from_yaw(float(g[2]))
        self.pub_goal.publish(msg)
        if self.client is None:
            rospy.sleep(self.window_s)
            return "DRY_RUN"
        return self.client.go_to(float(g[0]), float(g[1]), float(g[2]), self.map_frame)

    # ---------------------------------------------------------------- outputs
    def publish_decision(self, d, step: int, outcome: str, terms, snap) -> None:
        m = PolicyDecision()
        m.header.stamp = rospy.Time.now()
        m.header.frame_id = self.map_frame
        m.scenario = self.scenario
        m.policy = self.policy_name
        m.step = step
        m.action = int(d.action)
        m.action_name = d.action.name
        m.priorities = [float(v) for v in d.priorities]
        m.utilities = [_finite(v) for v in d.max_utilities]
        m.weighted_utilities = [_finite(v) for v in d.weighted]
        m.target_cluster = -1 if d.target_cluster is None else int(d.target_cluster)
        if d.target_centroid is not None:
            m.target_centroid = Point(float(d.target_centroid[0]), float(d.target_centroid[1]), 0.0)
        if d.goal is not None:
            m.goal.header = m.header
            m.goal.pose.position.x, m.goal.pose.position.y = float(d.goal[0]), float(d.goal[1])
            m.goal.pose.orientation = quaternion_from_yaw(float(d.goal[2]))
        m.outcome = outcome
        m.reward = float(terms.delta_reward)
        m.cumulative_reward = float(terms.cumulative_reward)
        m.people_detected = int(terms.current)
        m.people_common = int(terms.common)
        m.people_new = int(terms.new)
        m.people_lost = int(terms.lost)
        m.memory_size = len(self.policy.memory.memory_list)
        self.pub_decision.publish(m)
        self.publish_memory()
        if self.log is not None:
            record = {"step": step, "time": rospy.get_time(), "scenario": self.scenario, "policy": self.policy_name,
                      "outcome": outcome, "decision": d.to_dict(),
                      "reward": {k: float(getattr(terms, k)) for k in
                                 ("delta_p", "common", "new", "lost", "delta_reward", "cumulative_reward")},
                      "state_after": {"likely": snap.likely.round(3).tolist(),
                                      "undefined": snap.undefined.round(3).tolist(),
                                      "people": snap.people.round(3).tolist(),
                                      "confidences": snap.people_confidence.round(3).tolist(),
                                      "footprint": [footprint_json(v) for v in snap.footprint()],
                                      "outline_radius": [footprint_json(v) for v in snap.outline_radius()]}}
            self.log.write(record)

    def publish_clusters(self, d) -> None:
        out = MarkerArray()
        clear = Marker()
        clear.action = Marker.DELETEALL
        out.markers.append(clear)
        stamp = rospy.Time.now()
        for kind, table, rgb in (("likely", d.likely, (0.1, 0.9, 0.1)), ("undefined", d.undefined, (0.95, 0.2, 0.1))):
            for k in range(table.n_clusters):
                c = table.centroids[k]
                chosen = d.target_kind is not None and d.target_kind.lower() == kind and d.target_cluster == k
                m = Marker()
                m.header.frame_id, m.header.stamp = self.map_frame, stamp
                m.ns, m.id, m.type, m.action = "clusters_" + kind, k, Marker.CYLINDER, Marker.ADD
                m.pose.position.x, m.pose.position.y = float(c[0]), float(c[1])
                m.pose.orientation.w = 1.0
                m.scale.x = m.scale.y = 0.6 if chosen else 0.4
                m.scale.z = 0.05
                m.color = ColorRGBA(rgb[0], rgb[1], rgb[2], 0.9 if chosen else 0.35)
                out.markers.append(m)
                t = Marker()
                t.header = m.header
                t.ns, t.id, t.type, t.action = "clusters_" + kind + "_text", k, Marker.TEXT_VIEW_FACING, Marker.ADD
                t.pose.position.x, t.pose.position.y, t.pose.position.z = float(c[0]), float(c[1]), 0.6
                t.pose.orientation.w = 1.0
                t.scale.z = 0.22
                t.color = ColorRGBA(1.0, 1.0, 1.0, 0.9)
                t.text = "%s x=%d U=%.2f" % (kind[0].upper(), int(table.x[k]), _finite(float(table.utility[k])))
                out.markers.append(t)
        self.pub_clusters.publish(out)

    def publish_memory(self) -> None:
        out = MarkerArray()
        clear = Marker()
        clear.action = Marker.DELETEALL
        out.markers.append(clear)
        stamp = rospy.Time.now()
        for pid, (x, y) in sorted(self.policy.memory.memory_list.items()):
            t = Marker()
            t.header.frame_id, t.header.stamp = self.map_frame, stamp
            t.ns, t.id, t.type, t.action = "memory", int(pid), Marker.TEXT_VIEW_FACING, Marker.ADD
            t.pose.position.x, t.pose.position.y, t.pose.position.z = float(x), float(y), 0.3
            t.pose.orientation.w = 1.0
            t.scale.z = 0.15
            t.color = ColorRGBA(0.6, 0.8, 1.0, 0.9)
            t.text = str(pid)
            out.markers.append(t)
        self.pub_memory.publish(out)


def main() -> None:
    node = build_node("active_perception_policy", PolicyNode)
    def loop() -> None:
        try:
            node.run()
        except rospy.ROSInterruptException:
            pass  # shutdown while sleeping or waiting: nothing to report

    worker = threading.Thread(target=loop, name="policy_loop", daemon=True)
    worker.start()
    rospy.spin()
