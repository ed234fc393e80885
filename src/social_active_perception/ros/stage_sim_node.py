"""ROS node around the simulator core: publishes what the real TIAGo base publishes.

Publishes (relative names; launch files remap): ``scan_raw`` (LaserScan, thesis Listing 5.1),
``mobile_base_controller/odom`` (Odometry), ``/tf`` (map -> odom -> base_footprint),
``/tf_static`` (base_footprint -> base_laser_link), ``/clock`` (sim time; run the rest with
``use_sim_time``), ``map`` (latched OccupancyGrid of the static world), ``sim/people``
(SimPeople ground truth, evaluation only), ``sim/collision`` (std_msgs/Bool), ``sim/collision_events``
(std_msgs/String, one JSON object per contact: ``Simulator.collision_events``), ``sim/world_markers``
(latched) and ``sim/people_markers`` (MarkerArray for RViz).
Subscribes ``mobile_base_controller/cmd_vel`` (Twist; the core enforces TIAGo's velocity and
acceleration limits and the 0.25 s command timeout).
Services: ``~reset`` (ResetSim, optional seed), ``~teleport`` (Teleport, map frame), ``~pause``
(std_srvs/SetBool), ``~step`` (StepSim, while paused).

Private parameters (defaults in ``config/sim.yaml`` for the physics; here for the node):
  ~world (required: a name in worlds/ or a path), ~config (sim yaml, default the package's),
  ~seed (0), ~speedup (1.0; 0 = as fast as possible), ~start_paused (false),
  ~people_rate (10 Hz, > 0), ~marker_rate (2 Hz, > 0), ~map_resolution (m, 0 = the world's, else
  >= 0.01), ~frames/{map: map, odom: odom, base: base_footprint}. A bad value, a missing or invalid
  world or config file ends the node with one line naming it (exit 2).
"""
from __future__ import annotations

import json
import math
import threading
import time

import rospy
import tf2_ros
from geometry_msgs.msg import Twist
from nav_msgs.msg import OccupancyGrid as OccupancyGridMsg
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan
from std_msgs.msg import Bool, String
from std_srvs.srv import SetBool, SetBoolResponse
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import MarkerArray

from social_active_perception.config_checks import ConfigError, Rule
from social_active_perception.io_utils import package_path
from social_active_perception.msg import SimPeople
from social_active_perception.ros import sim_msgs
from social_active_perception.ros.grid_msgs import grid_to_msg
from social_active_perception.ros.params import ParamReader, build_node
from social_active_perception.ros.throttle import FaultLog
from social_active_perception.sim.simulator import Simulator, load_sim_config
from social_active_perception.sim.world import load_world
from social_active_perception.srv import (
    ResetSim,
    ResetSimResponse,
    StepSim,
    StepSimResponse,
    Teleport,
    TeleportResponse,
)

MIN_MAP_RESOLUTION = 0.01
"""m, finest ~map_resolution (the published map's cells grow with 1 / resolution^2)."""


class StageSimNode:
    def __init__(self) -> None:
        p = ParamReader()
        world_name = p.get_str("world", nonempty=True)
        config_path = p.get_str("config", package_path("config", "sim.yaml"), nonempty=True)
        self.seed = p.get_int("seed", 0, ge=0, le=2**32 - 1)
        self.speedup = p.get_float("speedup", 1.0, ge=0, le=1000.0)  # 0 = as fast as possible
        self.paused = p.get_bool("start_paused", False)
        self.people_period = 1.0 / p.get_float("people_rate", 10.0, gt=0, le=1000.0)
        self.marker_period = 1.0 / p.get_float("marker_rate", 2.0, gt=0, le=1000.0)
        map_resolution = p.get_float("map_resolution", 0.0, ge=0, le=10.0)
        if 0 < map_resolution < MIN_MAP_RESOLUTION:
            raise ConfigError("~map_resolution must be 0 (the world's) or >= %g m, got %r"
                              % (MIN_MAP_RESOLUTION, map_resolution))
        frames = p.get_tree("frames")
        frame = Rule("str", nonempty=True)
        self.map_frame = frame.check("~frames/map", frames.get("map", "map"))
        self.odom_frame = frame.check("~frames/odom", frames.get("odom", "odom"))
        self.base_frame = frame.check("~frames/base", frames.get("base", "base_footprint"))
        unknown = sorted(set(frames) - {"map", "odom", "base"})
        if unknown:
            raise ConfigError("~frames: unknown key(s) %s (allowed: base, map, odom)" % unknown)

        world = p.load("world", load_world, world_name)
        config = p.load("config", load_sim_config, config_path)
        self.sim = Simulator(world, config, seed=self.seed)
        self.laser = self.sim.laser.config
        self.map_resolution = map_resolution or None
        p.used["effective"] = {
            "world": self.sim.world.name, "dt": self.sim.config.dt, "laser_beams": self.laser.n_beams,
            "laser_rate_hz": self.laser.rate_hz, "laser_frame": self.laser.frame_id,
            "people": len(self.sim.people()),
        }
        p.log(rospy.get_name())

        self.lock = threading.Lock()
        self.faults = FaultLog(period=10.0, prefix=rospy.get_name() + ": ")
        self.pub_clock = rospy.Publisher("/clock", Clock, queue_size=1)
        self.pub_scan = rospy.Publisher("scan_raw", LaserScan, queue_size=1)
        self.pub_odom = rospy.Publisher("mobile_base_controller/odom", Odometry, queue_size=1)
        self.pub_tf = rospy.Publisher("/tf", TFMessage, queue_size=10)
        self.pub_map = rospy.Publisher("map", OccupancyGridMsg, queue_size=1, latch=True)
        self.pub_people = rospy.Publisher("sim/people", SimPeople, queue_size=1)
        self.pub_collision = rospy.Publisher("sim/collision", Bool, queue_size=1)
        self.pub_collision_events = rospy.Publisher("sim/collision_events", String, queue_size=10)
        self.pub_world_markers = rospy.Publisher("sim/world_markers", MarkerArray, queue_size=1, latch=True)
        self.pub_people_markers = rospy.Publisher("sim/people_markers", MarkerArray, queue_size=1)
        self.static_tf = tf2_ros.StaticTransformBroadcaster()
        rospy.Subscriber("mobile_base_controller/cmd_vel", Twist, self.on_cmd_vel, queue_size=1)
        rospy.Service("~reset", ResetSim, self.on_reset)
        rospy.Service("~teleport", Teleport, self.on_teleport)
        rospy.Service("~pause", SetBool, self.on_pause)
        rospy.Service("~step", StepSim, self.on_step)
        self._publish_static()
        self._reset_schedule()

    # ---------------------------------------------------------------- callbacks
    def on_cmd_vel(self, msg: Twist) -> None:
        v, w = msg.linear.x, msg.angular.z
        if not (math.isfinite(v) and math.isfinite(w)):
            self.faults.warn("bad_cmd_vel", "ignoring non-finite cmd_vel (%r, %r)" % (v, w), 5.0)
            return
        with self.lock:
            self.sim.set_cmd(v, w)  # limits and timeout are enforced by the core's DiffDrive

    def on_reset(self, req) -> ResetSimResponse:
        with self.lock:
            if req.use_seed:
                self.seed = int(req.seed)
            self.sim.reset(self.seed)
            self._reset_schedule()
            self._publish_static()
            t = self.sim.time
        return ResetSimResponse(True, "reset %s with seed %d" % (self.sim.world.name, self.seed), t)

    def on_teleport(self, req) -> TeleportResponse:
        values = (req.x, req.y, req.yaw)
        if not all(math.isfinite(v) for v in values):
            return TeleportResponse(False, "non-finite pose %r" % (values,))
        with self.lock:
            self.sim.teleport(*values)
        return TeleportResponse(True, "robot at (%.3f, %.3f, %.3f)" % values)

    def on_pause(self, req) -> SetBoolResponse:
        with self.lock:
            self.paused = bool(req.data)
            self._wall_anchor = None  # re-anchor real-time pacing after a pause
        return SetBoolResponse(True, "paused" if self.paused else "running")

    def on_step(self, req) -> StepSimResponse:
        with self.lock:
            if not self.paused:
                return StepSimResponse(False, "not paused: call ~pause first", self.sim.time)
            for _ in range(int(req.steps)):
                self._step_and_publish()
            return StepSimResponse(True, "stepped %d" % req.steps, self.sim.time)

    # ---------------------------------------------------------------- loop
    def _reset_schedule(self) -> None:
        t = self.sim.time
        self.next_scan = t
        self.next_people = t
        self.next_markers = t
        self._wall_anchor = None

    def _publish_static(self) -> None:
        stamp = sim_msgs.stamp_from_sim_time(self.sim.time)
        lc = self.laser
        self.static_tf.sendTransform(
            sim_msgs.transform_msg(self.base_frame, lc.frame_id, lc.mount_x, lc.mount_y, lc.mount_yaw, stamp))
        grid = self.sim.occupancy_grid(self.map_resolution)
        self.pub_map.publish(grid_to_msg(grid, frame_id=self.map_frame, stamp=stamp))
        self.pub_world_markers.publish(sim_msgs.world_markers(self.sim.world, stamp, self.map_frame))

    def _step_and_publish(self) -> None:
        """One physics step and what is due at the new time (call with the lock held)."""
        collided = self.sim.step()
        for ev in self.sim.last_collision_events:  # rare: one message per contact
            self.pub_collision_events.publish(String(json.dumps(ev.to_dict())))
        t = self.sim.time
        stamp = sim_msgs.stamp_from_sim_time(t)
        self.pub_clock.publish(Clock(clock=stamp))
        odom = self.sim.odometry()
        mo = self.sim.map_to_odom()
        self.pub_tf.publish(TFMessage([
            sim_msgs.transform_msg(self.map_frame, self.odom_frame, mo[0], mo[1], mo[2], stamp),
            sim_msgs.transform_msg(self.odom_frame, self.base_frame, odom.x, odom.y, odom.yaw, stamp),
        ]))
        self.pub_odom.publish(sim_msgs.odom_msg(odom, stamp, self.odom_frame, self.base_frame))
        eps = 1e-9
        if t + eps >= self.next_scan:
            self.next_scan += self.laser.scan_time
            if self.pub_scan.get_num_connections():  # the ray casting is the cost: only when listened to
                self.pub_scan.publish(sim_msgs.scan_msg(self.sim.scan(), self.laser, stamp))
            self.pub_collision.publish(Bool(collided))
        if t + eps >= self.next_people:
            self.next_people += self.people_period
            if self.pub_people.get_num_connections():
                self.pub_people.publish(sim_msgs.people_msg(self.sim.people(), stamp, self.map_frame))
        if t + eps >= self.next_markers:
            self.next_markers += self.marker_period
            if self.pub_people_markers.get_num_connections():
                self.pub_people_markers.publish(
                    sim_msgs.people_markers(self.sim.people(), stamp, self.map_frame, 2.0 * self.marker_period))

    def spin(self) -> None:
        dt = self.sim.config.dt
        while not rospy.is_shutdown():
            with self.lock:
                if self.paused:
                    sleep = 0.02
                else:
                    self._step_and_publish()
                    sleep = 0.0
                    if self.speedup > 0:
                        now = time.monotonic()
                        if self._wall_anchor is None:
                            self._wall_anchor = (now, self.sim.time)
                        w0, s0 = self._wall_anchor
                        sleep = w0 + (self.sim.time - s0) / self.speedup - now
                        if sleep < -1.0:  # fell behind by a second: do not try to catch up in a burst
                            self._wall_anchor = (now, self.sim.time)
            if sleep > 0:
                time.sleep(min(sleep, 10 * dt))


def main() -> None:
    node = build_node("stage_sim", StageSimNode)
    node.spin()
