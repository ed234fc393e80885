"""Active-perception policy node: thesis Algorithm 15 as a loop over move_base goals.

Each step: collect ``~aggregation_window`` s of perception (``scan_likely``, ``scan_undefined``
LaserScans and ``detections`` DetectedPeople, transformed into ``map`` with tf at their stamps;
with ``~leg_footprint`` also the raw ``scan``, whose per-beam median gives each person's outline for
the tracked rule's footprint veto, perception/footprint.py) ->
snapshot (:class:`perception.window.PerceptionWindow`, built with the experiments' window config:
config/policy.yaml ``window``, ``policy.confirmation.load_window_config``, logged at start-up as
``effective: window``; with ``merge: track`` a window's detections are merged per pipeline track id -
DetectedPeople ``track_ids`` - first, the poses of a message without track ids by radius, said once)
-> reward of the previous action (Eq 5.20)
-> decide (cluster, score, choose: :class:`policy.DeterministicPolicy`) -> send the goal to
``move_base`` and wait for the outcome -> publish ``policy/decision`` and log the step.

Goals are sent only when :class:`policy.goal_safety.GoalGate` allows it (a map, a fresh scan and
classified scan, a fresh ``map -> base_footprint`` transform, optionally a good localisation, not
paused, not backing off after navigation failures, not stopped after ``~max_aborts`` of them in a
row); while a goal is active the node watches it (pause, sensors, ``~result_timeout``) and cancels
it, also on shutdown and when the policy thread fails (the node then exits with status 1).

Publishes ``policy/decision`` (PolicyDecision, one per step, after the action's outcome),
``policy/goal`` (PoseStamped, when the goal is sent), ``policy/clusters`` and ``policy/memory``
(MarkerArray), ``policy/status`` (std_msgs/String, latched: one JSON object, see
:meth:`PolicyNode.publish_status`, on every change of state or reason). Reads ``map`` (latched; for
map-aware goals and the map rule), ``scan`` (raw LaserScan: its stamps for the scan rule, with
``~leg_footprint`` also its ranges), ``policy/pause`` (std_msgs/Bool: true pauses, cancelling the
active goal; false resumes; remap it to the robot's e-stop state), ``amcl_pose``
(PoseWithCovarianceStamped, only with ``~max_position_std`` > 0).

Private parameters:
  ~scenario (DISCOVER | DANGER, default DISCOVER), ~policy (deterministic | learned | dqn: the goal
  comes from the learn_policy / train_dqn checkpoint ~model, learning/adapters.py), ~model (""),
  ~preset (config/policy.yaml preset, default social), ~max_actions (20),
  ~max_time (600 s of ROS time), ~aggregation_window (1.0 s), ~conf_thresh (0.35),
  ~point_resolution (0.15 m), ~min_support (1 scan), ~dry_run (false: decide and publish, send no
  goal), ~log_file ("" = none; JSON lines, one flushed line per step), ~shutdown_when_done (false),
  ~map_frame (map), ~base_frame (base_footprint), ~move_base_action (move_base; PAL: /move_base),
  ~server_timeout (30 s), ~result_timeout (60 s: a goal without a result by then is cancelled),
  ~start_delay (2 s), ~leg_footprint (true: use the ranges of ``scan`` for the outline of the people's
  legs; the people-first presets use it through config/policy.yaml ``confirmation``).
  Goal safety (policy/goal_safety.py): ~require_map (true), ~max_scan_age (0.5 s), ~max_tf_age
  (1.0 s), ~max_position_std (0 m = no localisation check; > 0 reads amcl_pose, e.g. 0.3), ~max_yaw_std
  (0 rad = yaw not checked), ~max_aborts (5), ~backoff_initial (2 s), ~backoff_factor (2),
  ~backoff_max (60 s), ~watch_grace (1 s).
A bad parameter ends the node with one line naming it and exit status 2 (ros/params.build_node).
"""
from __future__ import annotations

import json
import math
import os
import sys
import threading
import traceback
from dataclasses import asdict, replace
from typing import Any, Callable, Dict, Optional

import numpy as np
import rospy
import tf2_ros
from geometry_msgs.msg import Point, PoseStamped, PoseWithCovarianceStamped
from nav_msgs.msg import OccupancyGrid as OccupancyGridMsg
from sensor_msgs.msg import LaserScan
from std_msgs.msg import Bool, ColorRGBA, String
from visualization_msgs.msg import Marker, MarkerArray

from social_active_perception.msg import DetectedPeople, PolicyDecision
from social_active_perception.perception.footprint import footprint_json
from social_active_perception.perception.window import PerceptionWindow, ranges_to_points
from social_active_perception.policy import DeterministicPolicy, cluster_points, load_policy_config
from social_active_perception.policy.confirmation import load_window_config
from social_active_perception.policy.goal_safety import STOPPED, GoalGate, SafetyConfig, Verdict
from social_active_perception.ros.grid_msgs import GridMsgError, grid_from_msg, pose2d_from_transform
from social_active_perception.ros.laser import ScanError, scan_to_arrays
from social_active_perception.ros.move_base_client import SUCCEEDED, MoveBaseClient
from social_active_perception.ros.params import ParamReader, build_node
from social_active_perception.ros.people_msgs import detections_from_msg
from social_active_perception.ros.sim_msgs import quaternion_from_yaw
from social_active_perception.ros.throttle import FaultLog

POLICIES = ("deterministic", "learned", "dqn")
SCENARIOS = ("DISCOVER", "DANGER")
POLL_PERIOD = 0.1
"""s between two checks of the goal gate while waiting (ROS time)."""
LABEL_BELOW = -0.55
"""m (map y) from the chosen cluster to its label: below it in RViz's top-down view; the
simulator's ground-truth labels sit above their person (ros/sim_msgs.py)."""
LABEL_RIGHT = 0.45
"""m (map x) from a memory place to its label."""
MEMORY_LABEL_RADIUS = 0.6
"""m: remembered points closer than this (Ward distance) share one label."""


def short_number(v: float) -> str:
    """A utility for a label: 3 significant digits, no exponent below 1e6 (``16838``, ``1.92``)."""
    if not math.isfinite(v):
        return "-inf" if v < 0 else "inf"
    return "%.0f" % v if abs(v) >= 100 else "%.3g" % v


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def param(p: ParamReader, name: str, default: Any, kind: str, ok: Optional[Callable[[Any], bool]] = None,
          must: str = "") -> Any:
    """``~name`` through ``p.get`` as ``kind`` (float | int | bool | str), checked by ``ok``;
    ValueError naming the parameter (``must`` says what it must be) otherwise."""
    raw = p.get(name, default)
    value: Any = raw
    if kind == "float":
        good = _is_number(raw) and math.isfinite(float(raw))
        value = float(raw) if good else None
    elif kind == "int":
        good = _is_number(raw) and float(raw) == int(raw)
        value = int(raw) if good else None
    elif kind == "bool":
        if isinstance(raw, str) and raw.strip().lower() in ("true", "false"):
            raw = raw.strip().lower() == "true"
        good = isinstance(raw, bool)
        value = raw
    else:
        good = isinstance(raw, str)
        value = str(raw) if good else None
    if not good or (ok is not None and not ok(value)):
        text = must or {"float": "a finite number", "int": "an integer", "bool": "true or false",
                        "str": "a string"}[kind]
        raise ValueError("~%s must be %s, got %r" % (name, text, raw))
    return value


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
        self.scenario = param(p, "scenario", "DISCOVER", "str", lambda v: v.upper() in SCENARIOS,
                              "one of %s" % (SCENARIOS,)).upper()
        self.policy_name = param(p, "policy", "deterministic", "str", lambda v: v in POLICIES,
                                 "one of %s" % (POLICIES,))
        model = param(p, "model", "", "str")
        preset = param(p, "preset", "social", "str", lambda v: bool(v.strip()), "a config/policy.yaml preset name")
        self.max_actions = param(p, "max_actions", 20, "int", lambda v: v >= 1, "an integer >= 1")
        self.max_time = param(p, "max_time", 600.0, "float", lambda v: v > 0, "a number of seconds > 0")
        self.window_s = param(p, "aggregation_window", 1.0, "float", lambda v: v > 0, "a number of seconds > 0")
        point_resolution = param(p, "point_resolution", 0.15, "float", lambda v: v >= 0, "a number of metres >= 0")
        conf_thresh = param(p, "conf_thresh", 0.35, "float", lambda v: 0 <= v <= 1, "a number in [0, 1]")
        min_support = param(p, "min_support", 1, "int", lambda v: v >= 1, "an integer >= 1")
        self.dry_run = param(p, "dry_run", False, "bool")
        self.log_path = param(p, "log_file", "", "str")
        self.shutdown_when_done = param(p, "shutdown_when_done", False, "bool")
        self.map_frame = param(p, "map_frame", "map", "str", lambda v: bool(v.strip()), "a frame name")
        self.base_frame = param(p, "base_frame", "base_footprint", "str", lambda v: bool(v.strip()), "a frame name")
        self.start_delay = param(p, "start_delay", 2.0, "float", lambda v: v >= 0, "a number of seconds >= 0")
        self.leg_footprint = param(p, "leg_footprint", True, "bool")  # raw scans for the people's leg outlines
        action = param(p, "move_base_action", "move_base", "str", lambda v: bool(v.strip()), "an action name")
        server_timeout = param(p, "server_timeout", 30.0, "float", lambda v: v > 0, "a number of seconds > 0")
        result_timeout = param(p, "result_timeout", 60.0, "float", lambda v: v > 0, "a number of seconds > 0")
        defaults = SafetyConfig()
        safety = {}
        for name in ("max_scan_age", "max_tf_age", "max_position_std", "max_yaw_std", "backoff_initial",
                     "backoff_factor", "backoff_max", "watch_grace"):
            safety[name] = param(p, name, getattr(defaults, name), "float")
        safety["max_aborts"] = param(p, "max_aborts", defaults.max_aborts, "int")
        safety["require_map"] = param(p, "require_map", defaults.require_map, "bool")
        self.gate = GoalGate(SafetyConfig(**safety))  # ValueError naming the parameter
        try:  # how a window's detections become its people: the experiments' config (config/policy.yaml window)
            self.window_config = load_window_config()
        except (ValueError, TypeError) as e:
            raise ValueError("config/policy.yaml window: %s" % e) from None
        self.window = PerceptionWindow.from_config(self.window_config, point_resolution, conf_thresh, min_support)
        self.faults = FaultLog(period=5.0, prefix=rospy.get_name() + ": ")
        self._radius_fallback_logged = False
        try:
            config = load_policy_config(overrides={"preset": preset, "scenario": self.scenario})
        except (KeyError, ValueError) as e:
            raise ValueError("~preset %r: %s" % (preset, e)) from None
        self.policy = DeterministicPolicy(self.scenario, config)
        self.learned = None  # learning/adapters.py: goal from a learned model (rewards still Eq 5.20)
        if self.policy_name != "deterministic":
            if not model:
                raise ValueError("~model must name a checkpoint with ~policy %s" % self.policy_name)
            from social_active_perception.learning.adapters import make_learned_adapter

            try:
                self.learned = make_learned_adapter(self.policy_name, model)
            except Exception as e:  # missing, truncated, foreign or unpicklable file: one line
                raise ValueError("~model %r cannot be loaded as a %s checkpoint: %s: %s"
                                 % (model, self.policy_name, type(e).__name__, str(e).splitlines()[0] if str(e) else "")) from None
        self.log = None
        if self.log_path:
            try:
                self.log = JsonLinesLog(self.log_path)
            except OSError as e:
                raise ValueError("~log_file %r cannot be opened for appending: %s" % (self.log_path, e.strerror or e)) from None
        self.client = None if self.dry_run else MoveBaseClient(action, server_timeout, result_timeout)
        p.used["effective"] = {"window": asdict(self.window_config)}
        p.log(rospy.get_name())

        self.lock = threading.Lock()
        self.collecting = False
        self.state = "starting"
        self.step = 0
        self._status_key = None
        self._status_lock = threading.Lock()
        self.tf_buffer = tf2_ros.Buffer(rospy.Duration(30.0))
        self.tf_listener = tf2_ros.TransformListener(self.tf_buffer)
        self.pub_status = rospy.Publisher("policy/status", String, queue_size=1, latch=True)
        self.pub_decision = rospy.Publisher("policy/decision", PolicyDecision, queue_size=10)
        self.pub_goal = rospy.Publisher("policy/goal", PoseStamped, queue_size=1, latch=True)
        self.pub_clusters = rospy.Publisher("policy/clusters", MarkerArray, queue_size=1, latch=True)
        self.pub_memory = rospy.Publisher("policy/memory", MarkerArray, queue_size=1, latch=True)
        self.publish_status(self.gate.check(rospy.get_time()))
        rospy.Subscriber("scan_likely", LaserScan, self.on_scan, callback_args="likely", queue_size=5)
        rospy.Subscriber("scan_undefined", LaserScan, self.on_scan, callback_args="undefined", queue_size=5)
        rospy.Subscriber("detections", DetectedPeople, self.on_detections, queue_size=5)
        rospy.Subscriber("scan", LaserScan, self.on_raw_scan, queue_size=1)
        rospy.Subscriber("map", OccupancyGridMsg, self.on_map, queue_size=1)
        rospy.Subscriber("policy/pause", Bool, self.on_pause, queue_size=10)
        if self.gate.config.max_position_std > 0:
            rospy.Subscriber("amcl_pose", PoseWithCovarianceStamped, self.on_pose_estimate, queue_size=1)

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
        with self.lock:
            self.gate.perception(msg.header.stamp.to_sec())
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
        """Raw scans: their stamps for the scan rule; with ``~leg_footprint`` their ranges, for the
        people's outline (perception/footprint.py)."""
        with self.lock:
            self.gate.scan(msg.header.stamp.to_sec())
        if not self.leg_footprint:
            return
        got = self.scan_and_pose(msg, "raw")
        if got is not None:
            with self.lock:
                self.window.add_ranges(got[1], got[0].ranges, got[0].angles)

    def on_detections(self, msg: DetectedPeople) -> None:
        """A scan's detections into the window, with the pipeline tracker's moving flags and track ids as
        the experiments pass them (evaluation/episode.py ``perceive``): poses without ``track_ids`` (a
        pipeline without tracker, a scan the tracker skipped) are merged by radius (said once)."""
        if not self.collecting:
            return
        got, problems = detections_from_msg(msg)
        for kind, text in problems:  # a bad field: the message (or that field) is dropped, the node goes on
            self.faults.warn(kind, text)
        if got is None:
            return
        if got.track_ids is None and len(got.conf) and self.window_config.merge == "track" \
                and not self._radius_fallback_logged:
            self._radius_fallback_logged = True
            rospy.logwarn("%s: detections without track_ids (a pipeline without tracker, or a scan it did not "
                          "track): the window merges them by radius (merge_radius %.2f m), not per track as "
                          "config/policy.yaml window merge: track; said once"
                          % (rospy.get_name(), self.window_config.merge_radius))
        pose = self.laser_pose(msg.header.frame_id, msg.header.stamp)
        if pose is None:
            return
        with self.lock:
            self.window.add_detections(pose, got.xy, got.conf, got.moving, got.track_ids)

    def on_map(self, msg: OccupancyGridMsg) -> None:
        try:
            grid = grid_from_msg(msg)
        except GridMsgError as e:
            rospy.logwarn("%s: ignoring map: %s" % (rospy.get_name(), e))
            return
        with self.lock:
            self.policy.set_map(grid)
            self.gate.map_received(rospy.get_time())

    def on_pause(self, msg: Bool) -> None:
        """``policy/pause``: true pauses (the active goal is cancelled at once), false resumes."""
        with self.lock:
            changed = self.gate.set_paused(bool(msg.data))
        if not changed:
            return
        if msg.data:
            rospy.logwarn("%s: paused by policy/pause%s" % (
                rospy.get_name(), ": cancelling the active goal" if self.client is not None and self.client.active else ""))
            if self.client is not None:
                self.client.cancel("paused")
        else:
            rospy.loginfo("%s: pause released: resuming" % rospy.get_name())
        self.publish_status()

    def on_pose_estimate(self, msg: PoseWithCovarianceStamped) -> None:
        with self.lock:
            self.gate.localisation(msg.pose.covariance)

    def robot_pose(self) -> Optional[np.ndarray]:
        try:
            t = self.tf_buffer.lookup_transform(self.map_frame, self.base_frame, rospy.Time(0), rospy.Duration(1.0))
        except (tf2_ros.LookupException, tf2_ros.ConnectivityException, tf2_ros.ExtrapolationException) as e:
            rospy.logwarn_throttle(5.0, "%s: no robot pose: %s" % (rospy.get_name(), e))
            return None
        return pose2d_from_transform(t.transform)

    # ---------------------------------------------------------------- goal gate
    def refresh_tf(self) -> None:
        """Feed the gate the stamp of the newest ``map_frame -> base_frame`` transform (None: none)."""
        try:
            t = self.tf_buffer.lookup_transform(self.map_frame, self.base_frame, rospy.Time(0))
            stamp: Optional[float] = t.header.stamp.to_sec()
        except (tf2_ros.LookupException, tf2_ros.ConnectivityException, tf2_ros.ExtrapolationException):
            stamp = None
        with self.lock:
            self.gate.tf(stamp)

    def check_gate(self) -> Verdict:
        self.refresh_tf()
        with self.lock:
            return self.gate.check(rospy.get_time())

    def watch_goal(self) -> Optional[str]:
        """While a goal is active (MoveBaseClient's ``watch``): a reason to cancel it, or None."""
        self.refresh_tf()
        with self.lock:
            v = self.gate.watch(rospy.get_time())
        return None if v.ok else "%s: %s" % (v.code, v.reason)

    def wait_until_allowed(self, t0: float) -> bool:
        """Poll the gate every POLL_PERIOD s until it allows a goal: False on shutdown, when the
        goals are stopped (``~max_aborts``) or when ``~max_time`` runs out while waiting."""
        last_code, last_log = None, 0.0
        while not rospy.is_shutdown():
            v = self.check_gate()
            if v.ok:
                if last_code is not None:
                    rospy.loginfo("%s: goals allowed again" % rospy.get_name())
                return True
            if v.code != last_code:
                log = rospy.logerr if v.code == STOPPED else rospy.logwarn
                log("%s: no goal: %s" % (rospy.get_name(), v.reason))
                last_code, last_log = v.code, rospy.get_time()
            elif rospy.get_time() - last_log >= 10.0:
                rospy.logwarn("%s: still no goal: %s" % (rospy.get_name(), v.reason))
                last_log = rospy.get_time()
            self.state = "stopped" if v.code == STOPPED else "waiting"
            self.publish_status(v)
            if v.code == STOPPED:
                return False
            if rospy.get_time() - t0 >= self.max_time:
                rospy.loginfo("%s: ~max_time %.1f s ran out while waiting" % (rospy.get_name(), self.max_time))
                return False
            rospy.sleep(POLL_PERIOD)
        return False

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
        outcome = ""
        previous = None
        finished = "done"
        while not rospy.is_shutdown():
            if not self.wait_until_allowed(t0):
                finished = "stopped" if self.gate.stopped else "done"
                break
            self.state = "running"
            self.publish_status()
            snap = self.collect()
            if rospy.is_shutdown():
                break
            terms = None
            if previous is not None:
                terms = self.policy.observe(snap.people, succeeded=(outcome == SUCCEEDED or self.dry_run))
                self.publish_decision(previous, self.step - 1, outcome, terms, snap)
                previous = None
            if self.step >= self.max_actions or rospy.get_time() - t0 >= self.max_time:
                rospy.loginfo("%s: done after %d actions, %.1f s" % (rospy.get_name(), self.step, rospy.get_time() - t0))
                break
            robot = self.robot_pose()
            if robot is None:
                continue
            decision = self.policy.decide(robot, snap.likely, snap.undefined, snap.people, snap.people_confidence,
                                          rospy.get_time() - t0, footprint=snap.footprint(),
                                          outline_radius=snap.outline_radius(), view=snap.view,
                                          moving=snap.moving())
            if self.learned is not None:
                goal, _ = self.learned.decide(robot, snap)
                decision = replace(decision, goal=goal, target_kind=None, target_cluster=None, target_centroid=None,
                                   fallback="goal from the %s model" % self.policy_name)
            self.publish_clusters(decision)
            v = self.check_gate()  # the world may have changed while the window was collected
            if not v.ok:
                rospy.logwarn("%s: decision dropped (%s): %s" % (rospy.get_name(), v.code, v.reason))
                continue
            outcome = self.execute(decision)
            previous = decision
            self.step += 1
        self.state = finished
        self.publish_status()
        if self.log is not None:
            self.log.close()
        if self.client is not None:
            self.client.cancel("the policy loop ended")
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
        with self.lock:
            self.gate.goal_started()
        self.publish_status()
        outcome = self.client.go_to(float(g[0]), float(g[1]), float(g[2]), self.map_frame, watch=self.watch_goal)
        with self.lock:
            self.gate.goal_outcome(outcome, rospy.get_time())
            if self.gate.stopped:
                self.state = "stopped"
        if outcome != SUCCEEDED:
            rospy.logwarn("%s: goal (%.2f, %.2f) ended %s: %s" % (rospy.get_name(), float(g[0]), float(g[1]), outcome,
                                                              self.client.last_text))
        self.publish_status()
        return outcome

    def fail(self, error: BaseException) -> None:
        """The policy thread died: cancel the active goal, publish the error, log it (fatal)."""
        rospy.logfatal("%s: the policy loop failed, shutting down (exit status 1): %s: %s\n%s"
                       % (rospy.get_name(), type(error).__name__, error, traceback.format_exc()))
        if self.client is not None:
            self.client.cancel("the policy loop failed")
        self.state = "error"
        self.publish_status(error="%s: %s" % (type(error).__name__, error))

    # ---------------------------------------------------------------- outputs
    def publish_status(self, verdict: Optional[Verdict] = None, error: str = "") -> None:
        """``policy/status`` (latched String): JSON with ``state`` (starting | waiting | running |
        done | stopped | error), ``step``, ``dry_run``, ``error`` and :meth:`GoalGate.status`
        (``allowed``, ``code``, ``reason``, ``retry_in``, ``paused``, ``stopped``,
        ``failures_in_a_row``, ``max_aborts``, ``goals_sent``, ``last_outcome``, ``map``,
        ``scan_age``, ``tf_age``, ``config``). Published when state, code, step, pause or the
        goal count change."""
        if verdict is None:
            verdict = self.check_gate()  # with a fresh tf stamp
        now = rospy.get_time()
        with self.lock:
            status = self.gate.status(now, verdict)
        status.update({"state": self.state, "step": self.step, "dry_run": self.dry_run, "error": error,
                       "node": rospy.get_name(), "time": round(now, 3)})
        key = (status["state"], status["code"], status["step"], status["paused"], status["goals_sent"],
               status["last_outcome"], error)
        with self._status_lock:
            if key == self._status_key:
                return
            self._status_key = key
            self.pub_status.publish(String(data=json.dumps(json_safe(status), sort_keys=True)))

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
        """``policy/clusters``: a disc per LIKELY (green) / UNDEFINED (red) cluster, the chosen one
        larger and opaque; ONE text, on the chosen cluster, offset below it in the top-down view
        (``LABEL_BELOW``) so it does not cover the people's own labels."""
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
                if not chosen:
                    continue
                t = Marker()
                t.header = m.header
                t.ns, t.id, t.type, t.action = "clusters_target_text", 0, Marker.TEXT_VIEW_FACING, Marker.ADD
                t.pose.position.x, t.pose.position.y, t.pose.position.z = float(c[0]), float(c[1]) + LABEL_BELOW, 0.6
                t.pose.orientation.w = 1.0
                t.scale.z = 0.22
                t.color = ColorRGBA(1.0, 1.0, 1.0, 0.9)
                t.text = "target U=%s" % short_number(float(table.utility[k]))  # the disc colour says LIKELY / UNDEFINED
                out.markers.append(t)
        self.pub_clusters.publish(out)

    def publish_memory(self) -> None:
        """``policy/memory``: every remembered point as a small light-blue sphere, and one short
        label per place (points within ``MEMORY_LABEL_RADIUS`` share it, policy/clustering.py): the
        number of points remembered there, offset to the right (``LABEL_RIGHT``)."""
        out = MarkerArray()
        clear = Marker()
        clear.action = Marker.DELETEALL
        out.markers.append(clear)
        items = sorted(self.policy.memory.memory_list.items())
        if items:
            stamp = rospy.Time.now()
            xy = np.array([v for _, v in items], dtype=float).reshape(-1, 2)
            xy = xy[np.isfinite(xy).all(axis=1)]
            dots = Marker()
            dots.header.frame_id, dots.header.stamp = self.map_frame, stamp
            dots.ns, dots.id, dots.type, dots.action = "memory", 0, Marker.SPHERE_LIST, Marker.ADD
            dots.pose.orientation.w = 1.0
            dots.scale.x = dots.scale.y = dots.scale.z = 0.08
            dots.color = ColorRGBA(0.6, 0.8, 1.0, 0.9)
            dots.points = [Point(float(x), float(y), 0.3) for x, y in xy]
            out.markers.append(dots)
            groups = cluster_points(xy, MEMORY_LABEL_RADIUS, backend="scipy") if len(xy) else None
            for k in range(0 if groups is None else len(groups.sizes)):
                t = Marker()
                t.header = dots.header
                t.ns, t.id, t.type, t.action = "memory_text", k, Marker.TEXT_VIEW_FACING, Marker.ADD
                cx, cy = groups.centroids[k]
                t.pose.position.x, t.pose.position.y, t.pose.position.z = float(cx) + LABEL_RIGHT, float(cy), 0.3
                t.pose.orientation.w = 1.0
                t.scale.z = 0.15
                t.color = ColorRGBA(0.6, 0.8, 1.0, 0.9)
                t.text = "m%d" % int(groups.sizes[k])
                out.markers.append(t)
        self.pub_memory.publish(out)


def main() -> None:
    node = build_node("active_perception_policy", PolicyNode)
    failed = []

    def loop() -> None:
        try:
            node.run()
        except rospy.ROSInterruptException:
            pass  # shutdown while sleeping or waiting: nothing to report
        except BaseException as e:  # any error ends the node loudly
            failed.append(e)
            node.fail(e)
            rospy.signal_shutdown("the policy loop failed")

    worker = threading.Thread(target=loop, name="policy_loop", daemon=True)
    worker.start()
    rospy.spin()
    if failed:
        sys.exit(1)


def format_status(status: Dict[str, Any]) -> str:
    """One line of a ``policy/status`` object (``rosrun social_active_perception policy_status``)."""
    return ("[%.1f] %s %s%s: %s | step %s, goals sent %s, last %s, failures in a row %s/%s, scan age %s s, "
            "tf age %s s%s" % (
                float(status.get("time") or 0.0), status.get("state"), "goals allowed" if status.get("allowed")
                else "NO GOALS (%s)" % status.get("code"), " [dry run]" if status.get("dry_run") else "",
                status.get("reason"), status.get("step"), status.get("goals_sent"), status.get("last_outcome") or "-",
                status.get("failures_in_a_row"), status.get("max_aborts"), status.get("scan_age"), status.get("tf_age"),
                (" | ERROR " + status["error"]) if status.get("error") else ""))


def status_main() -> None:
    """``policy_status [--once]``: print ``policy/status`` as one line per change (``--once``: the
    latched one, then exit)."""
    once = "--once" in rospy.myargv()[1:]
    rospy.init_node("policy_status", anonymous=True)
    got = threading.Event()

    def show(msg: String) -> None:
        try:
            print(format_status(json.loads(msg.data)), flush=True)
        except (ValueError, TypeError, AttributeError) as e:
            print("unreadable policy/status %r: %s" % (msg.data[:200], e), flush=True)
        got.set()

    rospy.Subscriber("policy/status", String, show, queue_size=20)
    if once:
        while not got.wait(0.2) and not rospy.is_shutdown():
            pass
        return
    rospy.spin()

