"""Simulation navigation: a move_base_msgs/MoveBaseAction server like PAL's ``move_base``.

Per goal: transform the target to ``~global_frame`` (``map``), check it (free on the map inflated
by the robot radius, reachable), plan (A* / Dijkstra, :mod:`social_active_perception.navigation.planner`),
publish the plan, follow it (pure pursuit, :mod:`social_active_perception.navigation.follower`)
with the obstacle stop from the (median-filtered) scan, replan round the scan's obstacles off the
map when blocked (:mod:`social_active_perception.navigation.executor`, the same code the
simulator's episodes drive with; each new plan is published too), and end SUCCEEDED within the
goal tolerances, ABORTED (no map, no pose, infeasible goal, no plan, blocked too long, stuck,
timeout, bad frame) or PREEMPTED (cancel or a new goal). Every end, and shutdown, sends a zero twist; every motion command goes
through the TIAGo velocity/acceleration limiter. cmd_vel is only published while a goal runs.

A map message that fails validation (``grid_msgs.grid_from_msg``: NaN origin, resolution <= 0,
width x height != len(data), more than ``~max_map_cells`` cells, values outside {-1, 0..100}) is
ignored and the last good map stays in use; each fault kind is logged once per 10 s
(``ros/throttle.FaultLog``), as are tf / scan faults.

Topics (relative; launch/nav_server.launch remaps):
  sub ``map`` nav_msgs/OccupancyGrid (latched), ``odom`` nav_msgs/Odometry
  (-> mobile_base_controller/odom), ``scan`` sensor_msgs/LaserScan (-> scan_raw);
  pub ``cmd_vel`` geometry_msgs/Twist (-> mobile_base_controller/cmd_vel),
  ``<action_name>/plan`` nav_msgs/Path (latched); action ``<action_name>`` (``move_base``).

Robot pose: tf2 ``global_frame -> robot_base_frame`` (latest, must be newer than
``transform_tolerance``). Fallback (``~odom_fallback``, default on): when that lookup fails but a
``global_frame -> odom_frame`` transform was seen before, the pose is that last ``map -> odom``
composed with the newest ``odom`` message; this bridges gaps of a slow localiser without ever
using odometry alone as a map pose. No pose for ``tf_timeout`` s aborts the goal; a missing tf is
logged (throttled), never fatal. Goals in another frame are transformed with tf2 (latest);
an unknown frame aborts with its reason.

Private parameters (defaults: config/navigation.yaml): ``~action_name``, ``~global_frame``,
``~robot_base_frame``, ``~odom_frame``, ``~controller_frequency`` (Hz), ``~transform_tolerance``,
``~tf_timeout``, ``~map_timeout``, ``~scan_timeout`` (s), ``~obstacle_stop`` (bool),
``~odom_fallback`` (bool), ``~max_map_cells`` (int, 4096 x 4096: a bigger map is ignored), ``~planner/*`` (:class:`~social_active_perception.navigation.planner.PlannerConfig`),
``~controller/*`` (:class:`~social_active_perception.navigation.follower.FollowerConfig`),
``~limits/*`` (:class:`~social_active_perception.navigation.follower.VelocityLimits`).
"""
from __future__ import annotations

import dataclasses
import threading
from typing import Optional, Tuple

import actionlib
import numpy as np
import rospy
import tf2_ros
from geometry_msgs.msg import PoseStamped, Twist
from move_base_msgs.msg import MoveBaseAction, MoveBaseFeedback, MoveBaseResult
from nav_msgs.msg import OccupancyGrid as OccupancyGridMsg
from nav_msgs.msg import Odometry, Path
from sensor_msgs.msg import LaserScan

from social_active_perception.navigation import follower as fl
from social_active_perception.navigation.executor import GoalExecution
from social_active_perception.navigation.planner import GlobalPlanner, PlannerConfig, path_length
from social_active_perception.ros.grid_msgs import (
    MAX_MAP_CELLS,
    GridMsgError,
    compose2d,
    grid_from_msg,
    path_to_msg,
    pose2d_from_pose,
    pose2d_from_transform,
    pose_from_pose2d,
    scan_points_in_base,
)
from social_active_perception.ros.laser import ScanError, scan_to_arrays
from social_active_perception.ros.params import ParamReader, build_node
from social_active_perception.ros.throttle import FaultLog


class NavServerNode:
    def __init__(self) -> None:
        params = ParamReader()
        self.action_name = params.get_str("action_name", "move_base", nonempty=True)
        self.global_frame = params.get_str("global_frame", "map", nonempty=True).lstrip("/")
        self.robot_frame = params.get_str("robot_base_frame", "base_footprint", nonempty=True).lstrip("/")
        self.odom_frame = params.get_str("odom_frame", "odom", nonempty=True).lstrip("/")
        self.rate_hz = params.get_float("controller_frequency", 20.0, gt=0, le=1000.0)
        self.transform_tolerance = params.get_float("transform_tolerance", 0.5, gt=0)
        self.tf_timeout = params.get_float("tf_timeout", 5.0, gt=0)
        self.map_timeout = params.get_float("map_timeout", 5.0, ge=0)
        self.scan_timeout = params.get_float("scan_timeout", 0.5, gt=0)
        self.obstacle_stop = params.get_bool("obstacle_stop", True)
        self.odom_fallback = params.get_bool("odom_fallback", True)
        self.max_map_cells = params.get_int("max_map_cells", MAX_MAP_CELLS, ge=1)
        self.planner_config = PlannerConfig.from_dict(params.get_tree("planner"))
        self.follower_config = fl.FollowerConfig.from_dict(params.get_tree("controller"))
        self.limits = fl.VelocityLimits.from_dict(params.get_tree("limits"))
        self.faults = FaultLog(period=10.0, prefix=rospy.get_name() + ": ")
        params.used["planner(effective)"] = dict(self.planner_config.__dict__)
        params.used["controller(effective)"] = dict(self.follower_config.__dict__)
        params.used["limits(effective)"] = dict(self.limits.__dict__)
        params.log(rospy.get_name())

        self.limiter = fl.VelocityLimiter(self.limits)
        self._lock = threading.Lock()
        self._planner: Optional[GlobalPlanner] = None
        self._map_frame = self.global_frame
        self._odom: Optional[Tuple[float, np.ndarray]] = None  # (stamp s, [x, y, yaw] in odom)
        self._map_odom: Optional[np.ndarray] = None  # last seen global_frame -> odom_frame
        self._scan: Optional[LaserScan] = None
        self._laser_pose: Optional[Tuple[str, np.ndarray]] = None  # (frame, pose in robot frame)
        self._last_cmd_time: Optional[float] = None

        self.tf_buffer = tf2_ros.Buffer(cache_time=rospy.Duration(30.0))
        self.tf_listener = tf2_ros.TransformListener(self.tf_buffer)
        self.pub_cmd = rospy.Publisher("cmd_vel", Twist, queue_size=1)
        self.pub_plan = rospy.Publisher(self.action_name + "/plan", Path, queue_size=1, latch=True)
        rospy.Subscriber("map", OccupancyGridMsg, self.on_map, queue_size=1, buff_size=2**24)
        rospy.Subscriber("odom", Odometry, self.on_odom, queue_size=1)
        rospy.Subscriber("scan", LaserScan, self.on_scan, queue_size=1, buff_size=2**22)
        rospy.on_shutdown(self.stop)
        self.server = actionlib.SimpleActionServer(self.action_name, MoveBaseAction,
                                                   execute_cb=self.execute, auto_start=False)
        self.server.start()
        rospy.loginfo("%s: serving %s", rospy.get_name(), rospy.resolve_name(self.action_name))

    # ------------------------------------------------------------------ inputs
    def on_map(self, msg: OccupancyGridMsg) -> None:
        """A new map replaces the planner's; a bad one is ignored (the last good map stays), one
        throttled line per fault kind (GridMsgError.kind)."""
        keep = "keeping the last good map" if self._planner is not None else "no map yet"
        try:
            grid = grid_from_msg(msg, max_cells=self.max_map_cells)
        except GridMsgError as e:
            self.faults.error("map_" + e.kind, "ignoring map: %s (%s)" % (e, keep))
            return
        frame = msg.header.frame_id.lstrip("/") or self.global_frame
        if frame != self.global_frame:
            self.faults.error("map_frame", "ignoring map in frame %r (global_frame is %r; %s)"
                              % (frame, self.global_frame, keep))
            return
        t0 = rospy.get_time()
        planner = GlobalPlanner(grid, self.planner_config)
        with self._lock:
            self._planner = planner
        rospy.loginfo("%s: map %d x %d at %.3f m (inflation %.3f m) ready in %.2f s", rospy.get_name(),
                      grid.shape[1], grid.shape[0], grid.resolution, self.planner_config.robot_radius,
                      rospy.get_time() - t0)

    def on_odom(self, msg: Odometry) -> None:
        try:
            pose = pose2d_from_pose(msg.pose.pose)
        except GridMsgError:
            return
        with self._lock:
            self._odom = (msg.header.stamp.to_sec(), pose)

    def on_scan(self, msg: LaserScan) -> None:
        with self._lock:
            self._scan = msg

    # ------------------------------------------------------------------ tf
    def _lookup(self, target: str, source: str) -> Optional[Tuple[float, np.ndarray]]:
        """(stamp s, pose of ``source`` in ``target``) or None; never raises on tf errors."""
        try:
            tr = self.tf_buffer.lookup_transform(target, source, rospy.Time(0))
            return tr.header.stamp.to_sec(), pose2d_from_transform(tr.transform)
        except (tf2_ros.TransformException, GridMsgError) as e:
            self.faults.warn("no_tf %s %s" % (target, source), "no tf %s -> %s: %s" % (target, source, e), 5.0)
            return None

    def robot_pose(self) -> Optional[np.ndarray]:
        """[x, y, yaw] of the robot in global_frame, or None (see the module docstring)."""
        now = rospy.get_time()
        tr = self._lookup(self.global_frame, self.robot_frame)
        if tr is not None:
            stamp, pose = tr
            # stamp 0 = a static transform chain: always current.
            if stamp == 0.0 or now - stamp <= self.transform_tolerance:
                mo = self._lookup(self.global_frame, self.odom_frame) if self.odom_fallback else None
                if mo is not None:
                    self._map_odom = mo[1]
                return pose
            self.faults.warn("old_tf", "tf %s -> %s is %.2f s old (tolerance %.2f s)" % (
                self.global_frame, self.robot_frame, now - stamp, self.transform_tolerance), 5.0)
        if self.odom_fallback and self._map_odom is not None:
            with self._lock:
                odom = self._odom
            if odom is not None and now - odom[0] <= self.transform_tolerance:
                self.faults.warn("odom_fallback", "robot pose from the last %s -> %s and odometry" % (
                    self.global_frame, self.odom_frame))
                return compose2d(self._map_odom, odom[1])
        return None

    def _goal_in_global(self, target: PoseStamped) -> Tuple[Optional[np.ndarray], str]:
        try:
            pose = pose2d_from_pose(target.pose)
        except GridMsgError as e:
            return None, "goal orientation: %s" % e
        if not np.isfinite(pose).all():
            return None, "goal pose is not finite"
        frame = target.header.frame_id.lstrip("/")
        if frame in ("", self.global_frame):
            return pose, ""
        deadline = rospy.get_time() + self.tf_timeout
        while not rospy.is_shutdown():
            try:
                tr = self.tf_buffer.lookup_transform(self.global_frame, frame, rospy.Time(0))
                return compose2d(pose2d_from_transform(tr.transform), pose), ""
            except tf2_ros.TransformException as e:
                if rospy.get_time() > deadline:
                    return None, "cannot transform the goal from %r to %r: %s" % (frame, self.global_frame, e)
            rospy.sleep(0.05)
        return None, "shutting down"

    def scan_points(self) -> Optional[np.ndarray]:
        """Newest scan as points in robot_base_frame, None when stale or not transformable."""
        with self._lock:
            msg = self._scan
        if msg is None:
            return None
        age = rospy.get_time() - msg.header.stamp.to_sec()
        if age > self.scan_timeout:
            self.faults.warn("old_scan", "scan is %.2f s old: obstacle stop inactive" % age)
            return None
        frame = msg.header.frame_id.lstrip("/")
        if self._laser_pose is None or self._laser_pose[0] != frame:
            if frame == self.robot_frame:
                self._laser_pose = (frame, np.zeros(3))
            else:
                tr = self._lookup(self.robot_frame, frame)
                if tr is None:
                    return None
                self._laser_pose = (frame, tr[1])  # the laser is fixed on the base: cache it
        try:
            scan = scan_to_arrays(msg)
            scan = dataclasses.replace(scan, ranges=fl.median_ranges(
                scan.ranges, int(self.follower_config.scan_median_window)))
            return scan_points_in_base(scan, self._laser_pose[1])
        except ScanError as e:
            self.faults.warn("bad_scan", "unusable scan: %s" % e)
            return None

    # ------------------------------------------------------------------ commands
    def send(self, v: float, w: float) -> Tuple[float, float]:
        """Publish a motion command through the TIAGo limiter (the limits are enforced here)."""
        now = rospy.get_time()
        dt = 1.0 / self.rate_hz if self._last_cmd_time is None else now - self._last_cmd_time
        dt = min(max(dt, 0.0), 2.0 / self.rate_hz)  # a late cycle must not allow a bigger jump
        self._last_cmd_time = now
        v, w = self.limiter.limit(v, w, dt)
        tw = Twist()
        tw.linear.x, tw.angular.z = v, w
        self.pub_cmd.publish(tw)
        return v, w

    def stop(self) -> None:
        """Zero twist (end of a goal, cancel, shutdown); the next motion ramps up from 0."""
        self.limiter.reset()
        self._last_cmd_time = None
        try:
            self.pub_cmd.publish(Twist())
        except rospy.ROSException:
            pass

    # ------------------------------------------------------------------ action
    def _end(self, outcome: str, text: str) -> None:
        self.stop()
        result = MoveBaseResult()
        if outcome == "SUCCEEDED":
            rospy.loginfo("%s: goal succeeded: %s", rospy.get_name(), text)
            self.server.set_succeeded(result, text)
        elif outcome == "PREEMPTED":
            rospy.loginfo("%s: goal preempted: %s", rospy.get_name(), text)
            self.server.set_preempted(result, text)
        else:
            rospy.logwarn("%s: goal aborted: %s", rospy.get_name(), text)
            self.server.set_aborted(result, text)

    def _wait(self, what, timeout: float):
        """Poll ``what()`` until it is not None, the goal is preempted or ``timeout`` s pass."""
        deadline = rospy.get_time() + timeout
        while not rospy.is_shutdown():
            value = what()
            if value is not None or self.server.is_preempt_requested() or rospy.get_time() > deadline:
                return value
            rospy.sleep(0.05)
        return None

    def execute(self, goal) -> None:
        try:
            self._execute(goal)
        except rospy.ROSInterruptException:
            self.stop()
            if self.server.is_active():
                self.server.set_aborted(MoveBaseResult(), "shutting down")
        except Exception as e:  # a bug must not leave the robot driving: stop, abort, keep serving
            self.stop()
            rospy.logerr("%s: goal failed with %s: %s", rospy.get_name(), type(e).__name__, e)
            if self.server.is_active():
                self.server.set_aborted(MoveBaseResult(), "internal error: %s: %s" % (type(e).__name__, e))

    def _execute(self, goal) -> None:
        self.stop()
        target, err = self._goal_in_global(goal.target_pose)
        if target is None:
            return self._end("ABORTED", err)
        rospy.loginfo("%s: new goal (%.3f, %.3f, %.3f) in %s", rospy.get_name(), target[0], target[1],
                      target[2], self.global_frame)

        def planner():
            with self._lock:
                return self._planner

        plan_on = self._wait(planner, self.map_timeout)
        if self.server.is_preempt_requested():
            return self._end("PREEMPTED", "cancelled before planning")
        if plan_on is None:
            return self._end("ABORTED", "no map on %s within %.1f s" % (rospy.resolve_name("map"), self.map_timeout))
        pose = self._wait(self.robot_pose, self.tf_timeout)
        if self.server.is_preempt_requested():
            return self._end("PREEMPTED", "cancelled before planning")
        if pose is None:
            return self._end("ABORTED", "no robot pose (tf %s -> %s) within %.1f s" % (
                self.global_frame, self.robot_frame, self.tf_timeout))
        t0 = rospy.get_time()
        execution = GoalExecution(plan_on, target, self.follower_config, self.limits)
        plan = execution.start(pose)
        if not plan.ok:
            return self._end("ABORTED", "no plan: %s (%s)" % (plan.message, plan.status))
        rospy.loginfo("%s: plan %.2f m, %d vertices, %d cells expanded, %.3f s", rospy.get_name(),
                      plan.length, len(plan.path), plan.expanded, rospy.get_time() - t0)
        self.pub_plan.publish(path_to_msg(plan.path, self.global_frame, rospy.Time.now(), float(target[2])))

        rate = rospy.Rate(self.rate_hz)
        last_pose_t = rospy.get_time()
        feedback = MoveBaseFeedback()
        feedback.base_position.header.frame_id = self.global_frame
        while not rospy.is_shutdown():
            if self.server.is_preempt_requested():
                reason = "new goal" if self.server.is_new_goal_available() else "cancelled"
                return self._end("PREEMPTED", reason)
            now = rospy.get_time()
            pose = self.robot_pose()
            if pose is None:
                self.stop()
                if now - last_pose_t > self.tf_timeout:
                    return self._end("ABORTED", "lost the robot pose (tf %s -> %s) for %.1f s" % (
                        self.global_frame, self.robot_frame, self.tf_timeout))
                rate.sleep()
                continue
            last_pose_t = now
            obstacles = self.scan_points() if self.obstacle_stop else None
            cmd = execution.step(pose, now, self.limiter.last, obstacles)
            if execution.new_path is not None:
                rospy.loginfo("%s: blocked: replanned round %s (%.2f m)", rospy.get_name(),
                              "the scan's obstacles off the map", path_length(execution.new_path))
                self.pub_plan.publish(path_to_msg(execution.new_path, self.global_frame, rospy.Time.now(),
                                                  float(target[2])))
            if cmd.status == fl.SUCCEEDED:
                return self._end("SUCCEEDED", "reached (%.3f m, %.3f rad from the goal)" % (
                    cmd.distance_to_goal, abs(cmd.yaw_error)))
            if cmd.done:
                text = {fl.ABORTED_BLOCKED: "blocked by an obstacle for more than %.1f s"
                        % self.follower_config.blocked_timeout,
                        fl.ABORTED_STUCK: "stuck (no motion for %.1f s)" % self.follower_config.stuck_timeout,
                        fl.ABORTED_TIMEOUT: "timeout (%.1f s)" % self.follower_config.timeout}[cmd.status]
                return self._end("ABORTED", text)
            if cmd.status == fl.BLOCKED:
                self.faults.warn("blocked", "obstacle %.2f m ahead: waiting" % cmd.obstacle_distance, 2.0)
            self.send(cmd.v, cmd.w)
            feedback.base_position.header.stamp = rospy.Time.now()
            feedback.base_position.pose = pose_from_pose2d(pose)
            self.server.publish_feedback(feedback)
            rate.sleep()
        self.stop()
        if self.server.is_active():
            self.server.set_aborted(MoveBaseResult(), "shutting down")


def main() -> None:
    build_node("nav_server", NavServerNode)
    rospy.spin()
