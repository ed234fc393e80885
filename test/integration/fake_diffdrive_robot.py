#!/usr/bin/env python3
"""Test-only fake TIAGo base for the navigation rostests (the real simulator is stage_sim_node).

Integrates ``cmd_vel`` (Twist) as a unicycle at ``~rate`` Hz (zero velocity when no command came
for ``~cmd_timeout`` s), and publishes:
  ``odom`` nav_msgs/Odometry (odom -> base_footprint), tf ``map -> odom`` (``~map_odom`` offset,
  unless ``~publish_map_tf`` is false) and ``odom -> base_footprint``, static
  ``base_footprint -> base_laser_link`` (x = 0.202 m), ``map`` (latched OccupancyGrid: 8 x 6 m at
  0.05 m, border walls, a wall at x = 4 m from y = 0 to 4 m, a box at x 6-7 m, y 3-4 m),
  ``scan`` (LaserScan from base_laser_link ray cast against the map and against the scan-only
  discs set on ``fake/obstacles`` (PoseArray: position x, y = centre, z = radius)),
  ``fake/ground_truth`` (Odometry of base_footprint in map, with the executed velocity).
"""
from __future__ import annotations

import math
import threading

import numpy as np
import rospy
import tf2_ros
from geometry_msgs.msg import PoseArray, TransformStamped, Twist
from nav_msgs.msg import OccupancyGrid, Odometry
from sensor_msgs.msg import LaserScan

RES = 0.05
W, H = 160, 120  # 8 x 6 m
LASER_X = 0.202
N_BEAMS = 626
ANGLE_MIN = -1.80437970161
ANGLE_INC = 0.00577401509508


def make_map() -> np.ndarray:
    d = np.zeros((H, W), dtype=np.int8)
    d[0, :] = d[-1, :] = d[:, 0] = d[:, -1] = 100
    d[0:80, 79:81] = 100  # wall at x = 3.95-4.05 m, y = 0-4 m
    d[60:80, 120:140] = 100  # box x 6-7 m, y 3-4 m
    return d


def compose(a, b):
    c, s = math.cos(a[2]), math.sin(a[2])
    return np.array([a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], a[2] + b[2]])


def inverse(a):
    c, s = math.cos(a[2]), math.sin(a[2])
    return np.array([-c * a[0] - s * a[1], s * a[0] - c * a[1], -a[2]])


def transform(parent, child, pose, stamp) -> TransformStamped:
    t = TransformStamped()
    t.header.stamp = stamp
    t.header.frame_id = parent
    t.child_frame_id = child
    t.transform.translation.x, t.transform.translation.y = float(pose[0]), float(pose[1])
    t.transform.rotation.z, t.transform.rotation.w = math.sin(pose[2] / 2), math.cos(pose[2] / 2)
    return t


class FakeRobot:
    def __init__(self) -> None:
        self.rate = float(rospy.get_param("~rate", 50.0))
        self.cmd_timeout = float(rospy.get_param("~cmd_timeout", 0.5))
        self.pose = np.array(rospy.get_param("~start", [1.0, 1.0, 0.0]), dtype=float)  # map frame
        self.map_odom = np.array(rospy.get_param("~map_odom", [0.3, -0.2, 0.1]), dtype=float)
        self.publish_map_tf = bool(rospy.get_param("~publish_map_tf", True))
        self.grid = make_map()
        self.occ = self.grid >= 50
        self.discs = np.empty((0, 3))
        self.cmd = (0.0, 0.0)
        self.cmd_time = -1e9
        self.lock = threading.Lock()
        self.tf = tf2_ros.TransformBroadcaster()
        self.static_tf = tf2_ros.StaticTransformBroadcaster()
        self.static_tf.sendTransform(transform("base_footprint", "base_laser_link", (LASER_X, 0.0, 0.0),
                                               rospy.Time.now()))
        self.pub_odom = rospy.Publisher("odom", Odometry, queue_size=5)
        self.pub_truth = rospy.Publisher("fake/ground_truth", Odometry, queue_size=5)
        self.pub_scan = rospy.Publisher("scan", LaserScan, queue_size=2)
        self.pub_map = rospy.Publisher("map", OccupancyGrid, queue_size=1, latch=True)
        self.pub_map.publish(self.map_msg())
        rospy.Subscriber("cmd_vel", Twist, self.on_cmd, queue_size=5)
        rospy.Subscriber("fake/obstacles", PoseArray, self.on_obstacles, queue_size=1)

    def map_msg(self) -> OccupancyGrid:
        m = OccupancyGrid()
        m.header.frame_id = "map"
        m.header.stamp = rospy.Time.now()
        m.info.resolution = RES
        m.info.width, m.info.height = W, H
        m.info.origin.orientation.w = 1.0
        m.data = self.grid.ravel().tolist()
        return m

    def on_cmd(self, msg: Twist) -> None:
        with self.lock:
            self.cmd = (msg.linear.x, msg.angular.z)
            self.cmd_time = rospy.get_time()

    def on_obstacles(self, msg: PoseArray) -> None:
        with self.lock:
            self.discs = np.array([[p.position.x, p.position.y, p.position.z] for p in msg.poses]).reshape(-1, 3)

    def ranges(self, laser) -> np.ndarray:
        a = laser[2] + ANGLE_MIN + ANGLE_INC * np.arange(N_BEAMS)
        t = np.arange(0.05, 10.0, RES / 2)
        px = laser[0] + np.cos(a)[:, None] * t[None, :]
        py = laser[1] + np.sin(a)[:, None] * t[None, :]
        cols = np.floor(px / RES).astype(int)
        rows = np.floor(py / RES).astype(int)
        inside = (rows >= 0) & (rows < H) & (cols >= 0) & (cols < W)
        hit = np.ones_like(inside)
        hit[inside] = self.occ[rows[inside], cols[inside]]
        first = np.argmax(hit, axis=1)
        r = np.where(hit.any(axis=1), t[first], np.inf)
        with self.lock:
            discs = self.discs.copy()
        for cx, cy, rad in discs:  # ray-circle intersection, vectorised over beams
            dx, dy = laser[0] - cx, laser[1] - cy
            b = dx * np.cos(a) + dy * np.sin(a)
            disc = b * b - (dx * dx + dy * dy - rad * rad)
            s = -b - np.sqrt(np.maximum(disc, 0.0))
            ok = (disc >= 0) & (s > 0)
            r = np.where(ok & (s < r), s, r)
        return r

    def run(self) -> None:
        rate = rospy.Rate(self.rate)
        last = rospy.get_time()
        k = 0
        scan_every = max(1, int(round(self.rate / 10.0)))
        while not rospy.is_shutdown():
            now = rospy.get_time()
            dt = now - last
            last = now
            with self.lock:
                v, w = self.cmd if now - self.cmd_time <= self.cmd_timeout else (0.0, 0.0)
            th = self.pose[2]
            self.pose = np.array([self.pose[0] + v * dt * math.cos(th + 0.5 * w * dt),
                                  self.pose[1] + v * dt * math.sin(th + 0.5 * w * dt),
                                  math.atan2(math.sin(th + w * dt), math.cos(th + w * dt))])
            stamp = rospy.Time.now()
            odom_pose = compose(inverse(self.map_odom), self.pose)
            tfs = [transform("odom", "base_footprint", odom_pose, stamp)]
            if self.publish_map_tf:
                tfs.append(transform("map", "odom", self.map_odom, stamp))
            self.tf.sendTransform(tfs)
            for pub, frame, p in ((self.pub_odom, "odom", odom_pose), (self.pub_truth, "map", self.pose)):
                o = Odometry()
                o.header.stamp = stamp
                o.header.frame_id = frame
                o.child_frame_id = "base_footprint"
                o.pose.pose.position.x, o.pose.pose.position.y = float(p[0]), float(p[1])
                o.pose.pose.orientation.z, o.pose.pose.orientation.w = math.sin(p[2] / 2), math.cos(p[2] / 2)
                o.twist.twist.linear.x, o.twist.twist.angular.z = v, w
                pub.publish(o)
            if k % scan_every == 0:
                laser = compose(self.pose, (LASER_X, 0.0, 0.0))
                scan = LaserScan()
                scan.header.stamp = stamp
                scan.header.frame_id = "base_laser_link"
                scan.angle_min = ANGLE_MIN
                scan.angle_increment = ANGLE_INC
                scan.angle_max = ANGLE_MIN + ANGLE_INC * (N_BEAMS - 1)
                scan.range_min, scan.range_max = 0.05, 25.0
                scan.ranges = self.ranges(laser).astype(np.float32).tolist()
                self.pub_scan.publish(scan)
            k += 1
            try:
                rate.sleep()
            except rospy.ROSInterruptException:
                break


if __name__ == "__main__":
    rospy.init_node("fake_diffdrive_robot")
    FakeRobot().run()
