"""A fake TIAGo for tests and dry runs: the robot's topics, tf and move_base, without a robot.

Publishes what the real robot's driver, localisation and navigation give ``tiago.launch``:

* ``scan_raw`` (LaserScan, ``~rate`` 15 Hz, SICK TiM571 geometry +-110 deg at 1/3 deg, frame
  ``base_laser_link``): the room's walls and the people's legs of :class:`sim.fake_scene.FakeScene`
  seen from the robot's pose, N(0, ``~noise_sigma``) noise (numpy Generator seeded by ``~seed``);
* tf: ``map -> odom`` (only while ``~localised``) and ``odom -> base_footprint`` on ``/tf`` at ``~tf_rate`` (stamped
  ``now - ~tf_delay``: a positive delay makes a stale tf), ``base_footprint -> base_laser_link``
  on ``/tf_static``; ``mobile_base_controller/odom`` (Odometry) at ``~tf_rate``;
* ``map`` (OccupancyGrid of the empty room, latched) when ``~publish_map``;
* ``amcl_pose`` (PoseWithCovarianceStamped, 2 Hz) when ``~amcl_pose_std`` > 0 (that std in x and y);
* the ``move_base`` action (move_base_msgs/MoveBaseAction): every goal is accepted (a new goal
  preempts the active one, as move_base does) and, ``~move_base_delay`` s later, ends by
  ``~move_base_mode``: ``succeed`` (the robot is put at the goal when ``~teleport``), ``abort``,
  ``hang`` (never ends; a cancel ends it) or ``reject`` (rejected at once).

Switchable at run time (a test publishes, latched or not): ``fake_tiago/scan_enabled`` (Bool: false
stops the laser), ``fake_tiago/tf_enabled`` (Bool: false stops ``/tf``), ``fake_tiago/localised``
(Bool: false stops ``map -> odom``, as before AMCL is initialised), ``fake_tiago/move_base_mode``
(String). ``fake_tiago/events`` (String, one JSON object per event: ``goal``, ``cancel``, ``result``
with the goal's x, y, the outcome and the ROS time) tells a test what move_base saw.

Private parameters (defaults): ~rate (15 Hz), ~noise_sigma (0.01 m), ~seed (0), ~room
([-2, -3.5, 7, 3.5] m: xmin, ymin, xmax, ymax in map), ~people ([[2.0, 0.7], [3.0, -0.6],
[5.0, 1.5]] m in map: 2 and 3 m ahead, where the leg classifier's ``approach`` preset finds LIKELY
points, and one at 5 m, UNDEFINED), ~robot_pose ([0, 0, 0]: x, y, yaw of base_footprint in map),
~publish_map (true), ~scan_enabled (true), ~tf_enabled (true), ~localised (true), ~tf_rate (30 Hz), ~tf_delay (0 s),
~amcl_pose_std (0 m = no amcl_pose), ~move_base_mode (succeed), ~move_base_delay (1.0 s),
~teleport (true). A bad parameter: one line naming it, exit 2.
"""
from __future__ import annotations

import json
import math
import threading
from typing import Any, List, Optional

import actionlib
import numpy as np
import rospy
import tf2_ros
from actionlib_msgs.msg import GoalStatus
from geometry_msgs.msg import PoseWithCovarianceStamped
from move_base_msgs.msg import MoveBaseAction, MoveBaseResult
from nav_msgs.msg import OccupancyGrid as OccupancyGridMsg
from nav_msgs.msg import Odometry
from sensor_msgs.msg import LaserScan
from std_msgs.msg import Bool, String

from social_active_perception.ros.grid_msgs import compose2d, grid_to_msg, pose2d_from_pose
from social_active_perception.ros.params import ParamReader, build_node
from social_active_perception.ros.sim_msgs import quaternion_from_yaw, transform_msg
from social_active_perception.sim.fake_scene import TIM571, FakeScene

MODES = ("succeed", "abort", "hang", "reject")


def _floats(value: Any, n: Optional[int], name: str) -> List[float]:
    """A list of ``n`` (any number when None) finite floats, or ValueError naming ``~name``."""
    try:
        out = [float(v) for v in value]
    except (TypeError, ValueError):
        raise ValueError("~%s must be a list of numbers, got %r" % (name, value)) from None
    if (n is not None and len(out) != n) or not all(math.isfinite(v) for v in out):
        raise ValueError("~%s must be %s finite numbers, got %r" % (name, n if n is not None else "", value))
    return out


def _number(p: ParamReader, name: str, default: float, minimum: float, strict: bool = False) -> float:
    raw = p.get(name, default)
    ok = isinstance(raw, (int, float)) and not isinstance(raw, bool) and math.isfinite(float(raw))
    if not ok or float(raw) < minimum or (strict and float(raw) <= minimum):
        raise ValueError("~%s must be a number %s %g, got %r" % (name, ">" if strict else ">=", minimum, raw))
    return float(raw)


def _flag(p: ParamReader, name: str, default: bool) -> bool:
    raw = p.get(name, default)
    if not isinstance(raw, bool):
        raise ValueError("~%s must be true or false, got %r" % (name, raw))
    return raw


class FakeTiago:
    def __init__(self) -> None:
        p = ParamReader()
        self.rate = _number(p, "rate", 15.0, 0.0, strict=True)
        self.noise_sigma = _number(p, "noise_sigma", 0.01, 0.0)
        seed = p.get("seed", 0)
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ValueError("~seed must be an integer >= 0, got %r" % (seed,))
        self.rng = np.random.default_rng(seed)
        room = _floats(p.get("room", [-2.0, -3.5, 7.0, 3.5]), 4, "room")
        people_raw = p.get("people", [[2.0, 0.7], [3.0, -0.6], [5.0, 1.5]])
        if not isinstance(people_raw, (list, tuple)):
            raise ValueError("~people must be a list of [x, y], got %r" % (people_raw,))
        people = tuple(tuple(_floats(q, 2, "people")) for q in people_raw)
        self.pose = np.array(_floats(p.get("robot_pose", [0.0, 0.0, 0.0]), 3, "robot_pose"))
        try:
            self.scene = FakeScene(room=tuple(room), people=people, viewpoint=(self.pose[0], self.pose[1]))
        except ValueError as e:
            raise ValueError("~room / ~people: %s" % e) from None
        self.publish_map = _flag(p, "publish_map", True)
        self.scan_enabled = _flag(p, "scan_enabled", True)
        self.tf_enabled = _flag(p, "tf_enabled", True)
        self.localised = _flag(p, "localised", True)
        self.tf_rate = _number(p, "tf_rate", 30.0, 0.0, strict=True)
        self.tf_delay = _number(p, "tf_delay", 0.0, 0.0)
        self.amcl_pose_std = _number(p, "amcl_pose_std", 0.0, 0.0)
        self.mode = str(p.get("move_base_mode", "succeed"))
        if self.mode not in MODES:
            raise ValueError("~move_base_mode must be one of %s, got %r" % (MODES, self.mode))
        self.delay = _number(p, "move_base_delay", 1.0, 0.0)
        self.teleport = _flag(p, "teleport", True)
        p.log(rospy.get_name())

        self.laser = TIM571
        self.lock = threading.Lock()
        self.active = None  # (goal handle, due time) of the goal in progress
        self.pub_scan = rospy.Publisher("scan_raw", LaserScan, queue_size=1)
        self.pub_odom = rospy.Publisher("mobile_base_controller/odom", Odometry, queue_size=1)
        self.pub_events = rospy.Publisher("fake_tiago/events", String, queue_size=50)
        self.pub_pose = rospy.Publisher("amcl_pose", PoseWithCovarianceStamped, queue_size=1)
        self.tf_pub = tf2_ros.TransformBroadcaster()
        self.static_pub = tf2_ros.StaticTransformBroadcaster()
        mx, my, myaw = self.laser.mount
        self.static_pub.sendTransform(transform_msg("base_footprint", "base_laser_link", mx, my, myaw, rospy.Time.now()))
        if self.publish_map:
            self.pub_map = rospy.Publisher("map", OccupancyGridMsg, queue_size=1, latch=True)
            self.pub_map.publish(grid_to_msg(self.scene.occupancy(), "map", rospy.Time.now()))
        rospy.Subscriber("fake_tiago/scan_enabled", Bool, self.on_flag, callback_args="scan_enabled", queue_size=5)
        rospy.Subscriber("fake_tiago/tf_enabled", Bool, self.on_flag, callback_args="tf_enabled", queue_size=5)
        rospy.Subscriber("fake_tiago/localised", Bool, self.on_flag, callback_args="localised", queue_size=5)
        rospy.Subscriber("fake_tiago/move_base_mode", String, self.on_mode, queue_size=5)
        self.server = actionlib.ActionServer("move_base", MoveBaseAction, self.on_goal, self.on_cancel, auto_start=False)
        self.server.start()
        self.timers = [rospy.Timer(rospy.Duration(1.0 / self.rate), self.publish_scan),
                       rospy.Timer(rospy.Duration(1.0 / self.tf_rate), self.publish_tf),
                       rospy.Timer(rospy.Duration(0.05), self.step_goals)]
        if self.amcl_pose_std > 0:
            self.timers.append(rospy.Timer(rospy.Duration(0.5), self.publish_pose))

    # ---------------------------------------------------------------- controls
    def on_flag(self, msg: Bool, name: str) -> None:
        with self.lock:
            setattr(self, name, bool(msg.data))
        rospy.loginfo("%s: %s = %s" % (rospy.get_name(), name, bool(msg.data)))

    def on_mode(self, msg: String) -> None:
        if msg.data not in MODES:
            rospy.logwarn("%s: unknown move_base mode %r ignored (%s)" % (rospy.get_name(), msg.data, MODES))
            return
        with self.lock:
            self.mode = msg.data
        rospy.loginfo("%s: move_base mode = %s" % (rospy.get_name(), msg.data))

    def event(self, kind: str, gh, **extra: Any) -> None:
        pose = gh.get_goal().target_pose.pose
        record = {"event": kind, "t": rospy.get_time(), "x": pose.position.x, "y": pose.position.y,
                  "id": gh.get_goal_id().id}
        record.update(extra)
        self.pub_events.publish(String(data=json.dumps(record, sort_keys=True)))

    # ---------------------------------------------------------------- sensors
    def robot_pose(self) -> np.ndarray:
        with self.lock:
            return self.pose.copy()

    def publish_scan(self, _event=None) -> None:
        with self.lock:
            enabled = self.scan_enabled
        if not enabled or self.pub_scan.get_num_connections() == 0:
            return
        laser_pose = compose2d(self.robot_pose(), self.laser.mount)
        ranges = self.scene.ranges(laser_pose, self.laser, self.noise_sigma, self.rng)
        msg = LaserScan()
        msg.header.stamp = rospy.Time.now()
        msg.header.frame_id = "base_laser_link"
        msg.angle_min, msg.angle_max = self.laser.angle_min, self.laser.angle_max
        msg.angle_increment = self.laser.angle_increment
        msg.scan_time = 1.0 / self.rate
        msg.range_min, msg.range_max = self.laser.range_min, self.laser.range_max
        msg.ranges = ranges.tolist()
        self.pub_scan.publish(msg)

    def publish_tf(self, _event=None) -> None:
        with self.lock:
            enabled, localised = self.tf_enabled, self.localised
        if not enabled:
            return
        stamp = rospy.Time.now() - rospy.Duration(self.tf_delay)
        x, y, yaw = self.robot_pose()
        transforms = [transform_msg("odom", "base_footprint", x, y, yaw, stamp)]
        if localised:
            transforms.append(transform_msg("map", "odom", 0.0, 0.0, 0.0, stamp))
        self.tf_pub.sendTransform(transforms)
        odom = Odometry()
        odom.header.stamp, odom.header.frame_id, odom.child_frame_id = stamp, "odom", "base_footprint"
        odom.pose.pose.position.x, odom.pose.pose.position.y = float(x), float(y)
        odom.pose.pose.orientation = quaternion_from_yaw(float(yaw))
        self.pub_odom.publish(odom)

    def publish_pose(self, _event=None) -> None:
        x, y, yaw = self.robot_pose()
        msg = PoseWithCovarianceStamped()
        msg.header.stamp, msg.header.frame_id = rospy.Time.now(), "map"
        msg.pose.pose.position.x, msg.pose.pose.position.y = float(x), float(y)
        msg.pose.pose.orientation = quaternion_from_yaw(float(yaw))
        cov = [0.0] * 36
        cov[0] = cov[7] = self.amcl_pose_std ** 2
        cov[35] = 0.01
        msg.pose.covariance = cov
        self.pub_pose.publish(msg)

    # ---------------------------------------------------------------- move_base
    def on_goal(self, gh) -> None:
        with self.lock:
            mode = self.mode
            previous = self.active
            self.active = None
        if previous is not None and previous[0].get_goal_status().status == GoalStatus.ACTIVE:
            previous[0].set_canceled(MoveBaseResult(), "preempted by a new goal")
            self.event("result", previous[0], outcome="PREEMPTED")
        self.event("goal", gh, mode=mode, frame=gh.get_goal().target_pose.header.frame_id)
        if mode == "reject":
            gh.set_rejected(MoveBaseResult(), "fake move_base: rejected (mode reject)")
            self.event("result", gh, outcome="REJECTED")
            return
        gh.set_accepted("fake move_base: accepted (mode %s)" % mode)
        with self.lock:
            self.active = (gh, rospy.get_time() + self.delay, mode)

    def on_cancel(self, gh) -> None:
        self.event("cancel", gh)
        with self.lock:
            if self.active is not None and self.active[0].get_goal_id().id == gh.get_goal_id().id:
                self.active = None
        if gh.get_goal_status().status in (GoalStatus.ACTIVE, GoalStatus.PENDING, GoalStatus.PREEMPTING,
                                           GoalStatus.RECALLING):
            gh.set_canceled(MoveBaseResult(), "fake move_base: cancelled")
            self.event("result", gh, outcome="PREEMPTED")

    def step_goals(self, _event=None) -> None:
        with self.lock:
            active = self.active
            if active is None or active[2] == "hang" or rospy.get_time() < active[1]:
                return
            self.active = None
        gh, _, mode = active
        if mode == "succeed":
            if self.teleport:
                goal = gh.get_goal().target_pose
                with self.lock:
                    self.pose = pose2d_from_pose(goal.pose)  # map -> odom is the identity here
            gh.set_succeeded(MoveBaseResult(), "fake move_base: reached")
            self.event("result", gh, outcome="SUCCEEDED")
        else:
            gh.set_aborted(MoveBaseResult(), "fake move_base: aborted (mode abort)")
            self.event("result", gh, outcome="ABORTED")


def main() -> None:
    build_node("fake_tiago", FakeTiago)
    rospy.spin()
