"""Write a simulated run to a ROS 1 bag with ``rosbags`` (no ROS master, no rospy).

Topics (TIAGo names, frames as on the robot):

* ``/scan_raw`` sensor_msgs/LaserScan (``base_laser_link``, thesis Listing 5.1 geometry), at the laser rate;
* ``/mobile_base_controller/odom`` nav_msgs/Odometry (``odom`` -> ``base_footprint``), every physics step;
* ``/tf`` tf2_msgs/TFMessage: ``map -> odom`` and ``odom -> base_footprint``, every physics step;
* ``/tf_static`` (latched): ``base_footprint -> base_laser_link``;
* ``/map`` nav_msgs/OccupancyGrid (latched), the static world;
* ``/sim/people`` social_active_perception/SimPeople ground truth, with every scan.

The message types come from ``rosbags.typesys`` (``Stores.ROS1_NOETIC``); ``tf2_msgs/TFMessage`` and
the package's own ``msg/SimPerson.msg`` / ``msg/SimPeople.msg`` are registered from their text.
"""
from __future__ import annotations

import math
import os
import tempfile
from typing import Callable, Dict, Optional, Tuple

import numpy as np

from social_active_perception.io_utils import package_path
from social_active_perception.sim.simulator import Simulator

TF_MESSAGE_DEF = "geometry_msgs/TransformStamped[] transforms\n"

TOPIC_SCAN = "/scan_raw"
TOPIC_ODOM = "/mobile_base_controller/odom"
TOPIC_TF = "/tf"
TOPIC_TF_STATIC = "/tf_static"
TOPIC_MAP = "/map"
TOPIC_PEOPLE = "/sim/people"


def make_typestore():
    """ROS 1 Noetic typestore plus tf2_msgs/TFMessage and this package's SimPerson/SimPeople."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    ts = get_typestore(Stores.ROS1_NOETIC)
    add = {}
    if "tf2_msgs/msg/TFMessage" not in ts.types:
        add.update(get_types_from_msg(TF_MESSAGE_DEF, "tf2_msgs/msg/TFMessage"))
    for name in ("SimPerson", "SimPeople"):
        with open(package_path("msg", name + ".msg"), encoding="utf-8") as f:
            add.update(get_types_from_msg(f.read(), "social_active_perception/msg/%s" % name))
    ts.register(add)
    return ts


def wander_command(ranges: np.ndarray, angles: np.ndarray, v_cruise: float = 0.5, w_turn: float = 0.8,
                   clearance: float = 1.0) -> Tuple[float, float]:
    """A deterministic reactive wanderer: cruise ahead, turn towards the freer side near obstacles.

    ``ranges`` / ``angles`` of one scan in ``base_laser_link``; returns ``(v, w)`` for cmd_vel.
    """
    r = np.where(np.isfinite(ranges), ranges, 25.0)
    front = np.abs(angles) < 0.45
    left = np.mean(r[(angles > 0.3) & (angles < 1.6)]) if np.any((angles > 0.3) & (angles < 1.6)) else 0.0
    right = np.mean(r[(angles < -0.3) & (angles > -1.6)]) if np.any((angles < -0.3) & (angles > -1.6)) else 0.0
    side = 1.0 if left >= right else -1.0
    d_front = float(r[front].min()) if front.any() else 25.0
    if d_front < clearance:
        return 0.0, side * w_turn
    slow = min(1.0, (d_front - clearance) / 1.5)
    return v_cruise * max(slow, 0.2), 0.3 * side * max(0.0, 1.0 - slow)


class BagRecorder:
    """Turns simulator state into rosbags messages and writes them to an open rosbag1 Writer."""

    def __init__(self, writer, sim: Simulator, typestore=None, start_time: float = 1.0):
        self.w = writer
        self.sim = sim
        self.ts = typestore or make_typestore()
        self.t0 = float(start_time)
        self.T = self.ts.types
        self.counts: Dict[str, int] = {}
        self._seq: Dict[str, int] = {}
        conn = {}
        for topic, typ, latch in ((TOPIC_SCAN, "sensor_msgs/msg/LaserScan", None),
                                  (TOPIC_ODOM, "nav_msgs/msg/Odometry", None),
                                  (TOPIC_TF, "tf2_msgs/msg/TFMessage", None),
                                  (TOPIC_TF_STATIC, "tf2_msgs/msg/TFMessage", 1),
                                  (TOPIC_MAP, "nav_msgs/msg/OccupancyGrid", 1),
                                  (TOPIC_PEOPLE, "social_active_perception/msg/SimPeople", None)):
            conn[topic] = (writer.add_connection(topic, typ, typestore=self.ts, latching=latch), typ)
        self.conn = conn

    # -- helpers
    def _stamp(self):
        t = self.t0 + self.sim.time
        sec = int(math.floor(t))
        return self.T["builtin_interfaces/msg/Time"](sec=sec, nanosec=int(round((t - sec) * 1e9)) % 1000000000)

    def _ns(self) -> int:
        return int(round((self.t0 + self.sim.time) * 1e9))

    def _header(self, frame: str, topic: str):
        seq = self._seq.get(topic, 0)
        self._seq[topic] = seq + 1
        return self.T["std_msgs/msg/Header"](seq=seq, stamp=self._stamp(), frame_id=frame)

    def _quat(self, yaw: float):
        return self.T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(0.5 * yaw), w=math.cos(0.5 * yaw))

    def _pose(self, x: float, y: float, yaw: float):
        T = self.T
        return T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=0.0),
                                           orientation=self._quat(float(yaw)))

    def _tf(self, parent: str, child: str, x: float, y: float, yaw: float, topic: str):
        T = self.T
        tr = T["geometry_msgs/msg/Transform"](translation=T["geometry_msgs/msg/Vector3"](x=float(x), y=float(y), z=0.0),
                                              rotation=self._quat(float(yaw)))
        return T["geometry_msgs/msg/TransformStamped"](header=self._header(parent, topic), child_frame_id=child,
                                                       transform=tr)

    def _write(self, topic: str, msg) -> None:
        conn, typ = self.conn[topic]
        self.w.write(conn, self._ns(), self.ts.serialize_ros1(msg, typ))
        self.counts[topic] = self.counts.get(topic, 0) + 1

    # -- messages
    def write_static(self) -> None:
        """``/tf_static`` (laser mount) and the latched ``/map``."""
        T = self.T
        lc = self.sim.laser.config
        tf = self._tf("base_footprint", lc.frame_id, lc.mount_x, lc.mount_y, lc.mount_yaw, TOPIC_TF_STATIC)
        self._write(TOPIC_TF_STATIC, T["tf2_msgs/msg/TFMessage"](transforms=[tf]))
        g = self.sim.occupancy_grid()
        info = T["nav_msgs/msg/MapMetaData"](map_load_time=self._stamp(), resolution=float(g.resolution),
                                             width=g.shape[1], height=g.shape[0],
                                             origin=self._pose(g.origin[0], g.origin[1], 0.0))
        msg = T["nav_msgs/msg/OccupancyGrid"](header=self._header("map", TOPIC_MAP), info=info,
                                              data=g.data.reshape(-1).astype(np.int8))
        self._write(TOPIC_MAP, msg)

    def write_odom_tf(self) -> None:
        """``/mobile_base_controller/odom`` and ``/tf`` (map -> odom -> base_footprint) at the current time."""
        T = self.T
        od = self.sim.odometry()
        cov = np.zeros(36, dtype=np.float64)
        twist = T["geometry_msgs/msg/Twist"](linear=T["geometry_msgs/msg/Vector3"](x=od.v, y=0.0, z=0.0),
                                             angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=od.w))
        msg = T["nav_msgs/msg/Odometry"](
            header=self._header("odom", TOPIC_ODOM), child_frame_id="base_footprint",
            pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=self._pose(od.x, od.y, od.yaw), covariance=cov),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=cov.copy()))
        self._write(TOPIC_ODOM, msg)
        mo = self.sim.map_to_odom()
        tfs = [self._tf("map", "odom", mo[0], mo[1], mo[2], TOPIC_TF),
               self._tf("odom", "base_footprint", od.x, od.y, od.yaw, TOPIC_TF)]
        self._write(TOPIC_TF, T["tf2_msgs/msg/TFMessage"](transforms=tfs))

    def write_scan(self, ranges: np.ndarray) -> None:
        """``/scan_raw`` with the Listing 5.1 fields (time_increment = scan_time = 0 as recorded there)."""
        lc = self.sim.laser.config
        msg = self.T["sensor_msgs/msg/LaserScan"](
            header=self._header(lc.frame_id, TOPIC_SCAN), angle_min=float(lc.angle_min),
            angle_max=float(lc.angle_max), angle_increment=float(lc.angle_increment), time_increment=0.0,
            scan_time=0.0, range_min=float(lc.range_min), range_max=float(lc.range_max),
            ranges=np.asarray(ranges, dtype=np.float32), intensities=np.zeros(len(ranges), dtype=np.float32))
        self._write(TOPIC_SCAN, msg)

    def write_people(self) -> None:
        """``/sim/people`` ground truth in ``map``."""
        T = self.T
        ps = self.sim.people()
        people = []
        for i in range(len(ps)):  # one message per person: a loop over people, not beams
            legs = [T["geometry_msgs/msg/Point"](x=float(ps.legs[i, k, 0]), y=float(ps.legs[i, k, 1]), z=0.0)
                    for k in range(2)]
            people.append(T["social_active_perception/msg/SimPerson"](
                id=int(ps.ids[i]), kind=ps.kinds[i], group_id=int(ps.group_ids[i]),
                pose=self._pose(ps.positions[i, 0], ps.positions[i, 1], ps.yaws[i]),
                velocity=T["geometry_msgs/msg/Vector3"](x=float(ps.velocities[i, 0]), y=float(ps.velocities[i, 1]),
                                                        z=0.0),
                legs=legs, leg_radii=ps.leg_radii[i].astype(np.float32)))
        msg = T["social_active_perception/msg/SimPeople"](header=self._header("map", TOPIC_PEOPLE), people=people)
        self._write(TOPIC_PEOPLE, msg)


def simulate_to_bag(sim: Simulator, path: str, duration: float,
                    controller: Optional[Callable[[np.ndarray, np.ndarray], Tuple[float, float]]] = None,
                    start_time: float = 1.0) -> Dict[str, int]:
    """Run ``sim`` for ``duration`` simulated seconds and write the run to the ROS 1 bag ``path``.

    ``controller(ranges, angles) -> (v, w)`` is called on every scan (default :func:`wander_command`)
    and its output sent as cmd_vel. The bag is written to a temporary file and renamed, so ``path``
    never holds a partial bag. Returns the number of messages per topic.
    """
    from rosbags.rosbag1 import Writer

    ctrl = controller or wander_command
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=".bag", dir=folder)
    os.close(fd)
    os.unlink(tmp)  # rosbags refuses to overwrite
    angles = sim.laser.config.angles()
    period = sim.laser.config.scan_time
    try:
        with Writer(tmp) as writer:
            rec = BagRecorder(writer, sim, start_time=start_time)
            rec.write_static()
            next_scan = 0.0
            while sim.time < duration - 1e-9:
                rec.write_odom_tf()
                if sim.time >= next_scan - 1e-9:
                    ranges = sim.scan()
                    rec.write_scan(ranges)
                    rec.write_people()
                    v, w = ctrl(ranges, angles)
                    sim.set_cmd(v, w)
                    next_scan += period
                sim.step()
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return dict(rec.counts)
