"""ROS back-end of the learning sim env: ``stage_sim_node`` (or a robot) through topics and services.

The only module of ``learning/`` that imports rospy (inside :class:`RosBackend`, so importing this
module without ROS works). Lock-step with a paused ``stage_sim_node``:

* ``advance(duration, v, w)``: publish ``mobile_base_controller/cmd_vel`` (Twist), call
  ``<sim>/step`` (StepSim) with ``round(duration / physics_dt)`` physics steps, wait for the
  ``scan_raw`` stamped at the new sim time; collision = any ``sim/collision`` True meanwhile;
* ``reset(seed)``: ``<sim>/reset`` (ResetSim with the seed); ``teleport``: ``<sim>/teleport``;
* poses from tf (``map`` -> ``base_footprint`` / ``base_laser_link``), odometry from
  ``mobile_base_controller/odom``, ground truth from ``sim/people`` (scoring only);
* random start poses from the node's world (``<sim>/world`` parameter), like the in-process back-end.

On a real robot (no step service) use ``lockstep=False``: ``advance`` then publishes the command
for ``duration`` s of ROS time and collisions come from ``sim/collision`` if anything publishes it.
"""
from __future__ import annotations

import math
import threading
import time
from typing import Optional

import numpy as np

from social_active_perception.learning.sim_env import SimBackend
from social_active_perception.sim.lidar import LaserConfig


class RosBackend(SimBackend):
    name = "ros"

    def __init__(self, sim_node: str = "/stage_sim", physics_dt: float = 0.05, timeout: float = 10.0,
                 lockstep: bool = True, start_clearance: float = 0.8, people_clearance: float = 1.2) -> None:
        import rospy
        import tf2_ros
        from geometry_msgs.msg import Twist
        from nav_msgs.msg import Odometry
        from sensor_msgs.msg import LaserScan
        from std_msgs.msg import Bool

        from social_active_perception.msg import SimPeople

        if not rospy.core.is_initialized():
            rospy.init_node("sap_learning_env", anonymous=True)
        self.rospy = rospy
        self.Twist = Twist
        self.sim_node = sim_node.rstrip("/")
        self.physics_dt = float(physics_dt)
        self.timeout = float(timeout)
        self.lockstep = bool(lockstep)
        self.start_clearance, self.people_clearance = float(start_clearance), float(people_clearance)
        self.lock = threading.Lock()
        self._scan = None
        self._odom = None
        self._people: Optional[np.ndarray] = None
        self._collided = False
        self.tf_buffer = tf2_ros.Buffer(rospy.Duration(30.0))
        self.tf_listener = tf2_ros.TransformListener(self.tf_buffer)
        self.pub_cmd = rospy.Publisher("mobile_base_controller/cmd_vel", Twist, queue_size=1)
        rospy.Subscriber("scan_raw", LaserScan, self._on_scan, queue_size=1)
        rospy.Subscriber("mobile_base_controller/odom", Odometry, self._on_odom, queue_size=1)
        rospy.Subscriber("sim/people", SimPeople, self._on_people, queue_size=1)
        rospy.Subscriber("sim/collision", Bool, self._on_collision, queue_size=10)
        self._world = None
        if self.lockstep:
            from std_srvs.srv import SetBool

            from social_active_perception.srv import ResetSim, StepSim, Teleport

            for s in ("reset", "pause", "step", "teleport"):
                rospy.wait_for_service(self.sim_node + "/" + s, timeout=self.timeout)
            self.srv_reset = rospy.ServiceProxy(self.sim_node + "/reset", ResetSim)
            self.srv_pause = rospy.ServiceProxy(self.sim_node + "/pause", SetBool)
            self.srv_step = rospy.ServiceProxy(self.sim_node + "/step", StepSim)
            self.srv_teleport = rospy.ServiceProxy(self.sim_node + "/teleport", Teleport)
            self.srv_pause(True)
            world = rospy.get_param(self.sim_node + "/world", None)
            if world:
                from social_active_perception.sim.world import load_world

                self._world = load_world(world)
        msg = self._wait_scan(None)
        n = len(msg.ranges)
        self.laser_config = LaserConfig(n_beams=n, angle_min=msg.angle_min,
                                        angle_max=msg.angle_min + (n - 1) * msg.angle_increment,
                                        range_min=msg.range_min, range_max=msg.range_max)
        self.laser_frame = msg.header.frame_id or "base_laser_link"

    # ------------------------------------------------------------------ callbacks
    def _on_scan(self, msg) -> None:
        with self.lock:
            self._scan = msg

    def _on_odom(self, msg) -> None:
        with self.lock:
            self._odom = msg

    def _on_people(self, msg) -> None:
        xy = np.array([[p.pose.position.x, p.pose.position.y] for p in msg.people], dtype=float).reshape(-1, 2)
        with self.lock:
            self._people = xy

    def _on_collision(self, msg) -> None:
        if msg.data:
            with self.lock:
                self._collided = True

    # ------------------------------------------------------------------ helpers
    def _wait_scan(self, after: Optional[float]):
        """The first scan stamped at or after ``after`` s (None: any scan). Steps the paused sim if needed."""
        deadline = time.monotonic() + self.timeout
        kicked = False
        while time.monotonic() < deadline and not self.rospy.is_shutdown():
            with self.lock:
                msg = self._scan
            if msg is not None and (after is None or msg.header.stamp.to_sec() >= after - 1e-6):
                return msg
            if self.lockstep and not kicked and after is None and time.monotonic() > deadline - self.timeout + 1.0:
                self.srv_step(2)  # a paused node publishes nothing: step once to get a first scan
                kicked = True
            time.sleep(0.002)
        raise TimeoutError("no scan_raw%s within %.1f s" % ("" if after is None else " at t >= %.2f" % after,
                                                             self.timeout))

    def _lookup(self, frame: str) -> np.ndarray:
        from social_active_perception.ros.grid_msgs import pose2d_from_transform

        t = self.tf_buffer.lookup_transform("map", frame, self.rospy.Time(0), self.rospy.Duration(self.timeout))
        return pose2d_from_transform(t.transform)

    # ------------------------------------------------------------------ SimBackend
    def reset(self, seed: Optional[int]) -> None:
        if self.lockstep:
            self.srv_reset(seed is not None, 0 if seed is None else int(seed))
        with self.lock:
            self._collided = False

    def teleport(self, x: float, y: float, yaw: float) -> bool:
        if not self.lockstep:
            return False
        return bool(self.srv_teleport(float(x), float(y), float(yaw)).success)

    def advance(self, duration: float, v: float, w: float) -> bool:
        cmd = self.Twist()
        cmd.linear.x, cmd.angular.z = float(v), float(w)
        with self.lock:
            self._collided = False
        self.pub_cmd.publish(cmd)
        if self.lockstep:
            time.sleep(0.01)  # let the node receive the command before stepping (wall time: the clock is paused)
            n = max(1, int(round(duration / self.physics_dt)))
            t = float(self.srv_step(n).sim_time)
            self._wait_scan(t - 0.5 / max(1e-6, self.laser_config.rate_hz) - 1e-6)
        else:
            self.rospy.sleep(duration)
        time.sleep(0.005)  # the collision flag of the last scan period
        with self.lock:
            return self._collided

    def scan(self) -> np.ndarray:
        with self.lock:
            msg = self._scan
        return np.asarray(msg.ranges, dtype=np.float32)

    def robot_pose(self) -> np.ndarray:
        return self._lookup("base_footprint")

    def laser_pose(self) -> np.ndarray:
        return self._lookup(self.laser_frame)

    def odometry(self):
        with self.lock:
            o = self._odom
        if o is None:
            return 0.0, 0.0, 0.0, 0.0, 0.0
        q = o.pose.pose.orientation
        yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
        return (o.pose.pose.position.x, o.pose.pose.position.y, yaw, o.twist.twist.linear.x, o.twist.twist.angular.z)

    def people_truth(self) -> Optional[np.ndarray]:
        with self.lock:
            return None if self._people is None else self._people.copy()

    def time(self) -> float:
        with self.lock:
            msg = self._scan
        return 0.0 if msg is None else msg.header.stamp.to_sec()

    def sample_start(self, rng: np.random.Generator, tries: int = 50) -> Optional[np.ndarray]:
        w = self._world
        if w is None:
            return None
        xmin, ymin, xmax, ymax = w.bounds
        people = self.people_truth()
        for _ in range(tries):
            cand = np.c_[rng.uniform(xmin, xmax, 64), rng.uniform(ymin, ymax, 64)]
            ok = w.clearance(cand) >= self.start_clearance
            if people is not None and people.shape[0]:
                d = np.hypot(cand[:, None, 0] - people[None, :, 0], cand[:, None, 1] - people[None, :, 1])
                ok &= d.min(axis=1) >= self.people_clearance
            if ok.any():
                p = cand[int(np.argmax(ok))]
                return np.array([p[0], p[1], rng.uniform(-math.pi, math.pi)])
        return None

    def close(self) -> None:
        self.pub_cmd.publish(self.Twist())
        if self.lockstep:
            try:
                self.srv_pause(False)
            except Exception:  # the node may already be gone at shutdown
                pass
