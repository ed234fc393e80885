"""Pure conversions of the perception pipeline's people to and from ROS messages: a scan's detections
to ``detections`` (social_active_perception/DetectedPeople, with the tracker's moving flags and track ids),
``dr_spaam_detections`` (PoseArray) and a Marker (:func:`detections_to_msgs`, dr_spaam_node) and back
to arrays for the policy's perception window (:func:`detections_from_msg`, policy_node); the tracker's
output (:class:`..perception.tracker.Tracks`) to ``people_tracked`` (TrackedPeople) and RViz markers.

Frames: ``frame="fixed"`` publishes positions and velocities in the tracker's fixed frame
(``fixed_frame_id``, e.g. ``odom``; what leg_tracker / SPENCER users expect of ``people_tracked``);
``frame="laser"`` in the scan's frame (``laser_frame_id``), velocities rotated into its axes (they
stay the people's motion over the ground, the robot's own motion is not added).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, List, Optional, Tuple

import numpy as np
import rospy
from geometry_msgs.msg import Point, Pose, PoseArray
from std_msgs.msg import Header
from visualization_msgs.msg import Marker, MarkerArray

from social_active_perception.msg import DetectedPeople, TrackedPeople, TrackedPerson
from social_active_perception.ros.sim_msgs import _marker as sim_marker
from social_active_perception.ros.sim_msgs import quaternion_from_yaw

FRAMES = ("fixed", "laser")
MARKER_DIAMETER = 0.35  # m, cylinder per track
MARKER_HEIGHT = 1.6  # m, scaled by the confidence
MARKER_LIFETIME = 0.5  # s: a marker not refreshed disappears
DETECTION_MARKER_RADIUS = 0.2  # m, the circle drawn per detection on dr_spaam_rviz
DETECTION_MARKER_SEGMENTS = 12
UNTRACKED = -1
"""``track_ids`` value of a detection no track took (PerceptionResult.people_track_id's convention)."""


def _per_pose(values: Any, n: int, name: str) -> List[Any]:
    """``values`` (K,) as a list for a per-pose field; None = empty (unknown); ValueError for another length."""
    if values is None:
        return []
    v = np.asarray(values).reshape(-1)
    if v.size != n:
        raise ValueError("%d %s for %d detections" % (v.size, name, n))
    return v.tolist()


def detections_to_msgs(header: Any, xy: np.ndarray, conf: np.ndarray, moving: Optional[np.ndarray] = None,
                       track_ids: Optional[np.ndarray] = None) -> Tuple[DetectedPeople, PoseArray, Marker]:
    """The three output messages of one scan: DetectedPeople, PoseArray, a LINE_LIST Marker (a circle of
    ``DETECTION_MARKER_RADIUS`` per detection). ``xy`` (K, 2) in the scan frame (``header.frame_id``);
    ``moving`` (K,) the tracker's flags and ``track_ids`` (K,) its track per detection (``UNTRACKED`` = -1:
    none), each None = no tracker on this scan: an empty field. ValueError when a field's length is not K."""
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    conf = np.asarray(conf, dtype=np.float64).reshape(-1)
    if len(conf) != len(xy):
        raise ValueError("%d confidences for %d detections" % (len(conf), len(xy)))
    flags = [bool(m) for m in _per_pose(moving, len(xy), "moving flags")]
    ids = [int(t) for t in _per_pose(track_ids, len(xy), "track ids")]
    poses = []
    for x, y in xy:  # loop over detections (a handful)
        p = Pose()
        p.position.x, p.position.y, p.position.z = float(x), float(y), 0.0
        p.orientation.w = 1.0
        poses.append(p)
    det = DetectedPeople(header=header, poses=poses, confidences=[float(c) for c in conf], moving=flags,
                         track_ids=ids)
    arr = PoseArray(header=header, poses=list(poses))
    mk = Marker()
    mk.header = header
    mk.ns = "dr_spaam"
    mk.id = 0
    mk.type = Marker.LINE_LIST
    mk.action = Marker.ADD
    mk.pose.orientation.w = 1.0
    mk.scale.x = 0.03
    mk.color.r, mk.color.g, mk.color.b, mk.color.a = 1.0, 0.0, 0.0, 1.0
    if len(xy):
        ang = np.linspace(0.0, 2.0 * math.pi, DETECTION_MARKER_SEGMENTS + 1)
        cx, cy = DETECTION_MARKER_RADIUS * np.cos(ang), DETECTION_MARKER_RADIUS * np.sin(ang)
        seg = np.stack([np.stack([cx[:-1], cy[:-1]], 1), np.stack([cx[1:], cy[1:]], 1)], 1).reshape(-1, 2)
        pts = (xy[:, None, :] + seg[None, :, :]).reshape(-1, 2)
        mk.points = [Point(x=float(a), y=float(b), z=0.0) for a, b in pts]
    return det, arr, mk


@dataclass(frozen=True)
class ReceivedDetections:
    """One DetectedPeople message as the arrays of ``PerceptionWindow.add_detections`` (scan frame).

    ``xy`` (K, 2) m, ``conf`` (K,); ``moving`` (K,) bool or None (unknown); ``track_ids`` (K,) int64
    (``UNTRACKED`` = -1: no track) or None (no tracker on that scan: the window merges these by radius)."""

    xy: np.ndarray
    conf: np.ndarray
    moving: Optional[np.ndarray]
    track_ids: Optional[np.ndarray]


def _optional_field(msg: Any, name: str, n: int, dtype: Any, problems: List[Tuple[str, str]]) -> Optional[np.ndarray]:
    """A per-pose field of ``msg`` as (n,) ``dtype``; None when absent or empty (unknown), and when its length
    is not n (then a problem is noted: the field is ignored, the detections are kept)."""
    values = getattr(msg, name, None)
    if values is None or len(values) == 0:
        return None
    if len(values) != n:
        problems.append(("detections_%s_length" % name, "%d poses but %d %s: %s ignored"
                         % (n, len(values), name, name)))
        return None
    return np.asarray(list(values), dtype=dtype).reshape(n)


def detections_from_msg(msg: Any) -> Tuple[Optional[ReceivedDetections], List[Tuple[str, str]]]:
    """(detections, problems) of a DetectedPeople message (any object with its fields; ``moving`` and
    ``track_ids`` may be absent, as from an older publisher); problems: (fault kind, one line) each, for a
    throttled warning. Poses and confidences of different lengths: (None, [problem]): the message is
    skipped. ``moving`` / ``track_ids`` of another length than the poses: that field is ignored (None) and
    a problem noted; the detections still count (without track ids the window merges them by radius)."""
    poses = list(getattr(msg, "poses", None) or [])
    confidences = list(getattr(msg, "confidences", None) or [])
    if len(poses) != len(confidences):
        return None, [("detections_length", "%d poses but %d confidences: message dropped"
                       % (len(poses), len(confidences)))]
    n = len(poses)
    problems: List[Tuple[str, str]] = []
    moving = _optional_field(msg, "moving", n, bool, problems)
    track_ids = _optional_field(msg, "track_ids", n, np.int64, problems)
    xy = np.array([[q.position.x, q.position.y] for q in poses], dtype=float).reshape(-1, 2)
    return ReceivedDetections(xy, np.asarray(confidences, dtype=float).reshape(n), moving, track_ids), problems


def track_arrays(tracks: Any, frame: str = "fixed") -> Tuple[np.ndarray, np.ndarray]:
    """``(positions (N, 2), velocities (N, 2))`` of the tracks in ``frame`` (``fixed`` / ``laser``)."""
    if frame not in FRAMES:
        raise ValueError("frame must be one of %s, got %r" % (FRAMES, frame))
    if frame == "fixed":
        return np.asarray(tracks.xy_fixed, dtype=np.float64), np.asarray(tracks.velocity, dtype=np.float64)
    return np.asarray(tracks.xy_laser, dtype=np.float64), np.asarray(tracks.velocity_laser, dtype=np.float64)


def tracks_to_msg(tracks: Any, header: Header, frame: str = "fixed", fixed_frame_id: str = "odom",
                  laser_frame_id: str = "", min_confidence: float = 0.0) -> TrackedPeople:
    """TrackedPeople of one scan: ``header.stamp`` kept, ``frame_id`` set to the chosen frame
    (``laser_frame_id`` defaults to ``header.frame_id``); tracks below ``min_confidence`` left out."""
    xy, vel = track_arrays(tracks, frame)
    out = TrackedPeople()
    out.header = Header(seq=header.seq, stamp=header.stamp,
                        frame_id=fixed_frame_id if frame == "fixed" else (laser_frame_id or header.frame_id))
    conf = np.asarray(tracks.confidence, dtype=np.float64)
    for i in np.flatnonzero(conf >= min_confidence):  # loop over tracks (a handful)
        p = TrackedPerson()
        p.id = int(tracks.ids[i])
        p.pose.position.x, p.pose.position.y = float(xy[i, 0]), float(xy[i, 1])
        moving = bool(tracks.moving[i])
        yaw = math.atan2(vel[i, 1], vel[i, 0]) if moving else 0.0
        p.pose.orientation = quaternion_from_yaw(yaw)
        p.velocity.x, p.velocity.y = float(vel[i, 0]), float(vel[i, 1])
        p.confidence = float(conf[i])
        p.age = float(tracks.age[i])
        p.hits = int(tracks.hits[i])
        p.moving = moving
        p.detected = bool(tracks.detected[i])
        p.time_since_detection = float(tracks.time_since_detection[i])
        out.people.append(p)
    return out


def _marker(header: Header, ns: str, mid: int, mtype: int, rgba: Tuple[float, float, float, float]) -> Marker:
    m = sim_marker(ns, mid, mtype, header.frame_id, header.stamp, rgba)
    m.lifetime = rospy.Duration(MARKER_LIFETIME)
    return m


def confidence_color(conf: float, threshold: float) -> Tuple[float, float, float, float]:
    """Green at or above ``threshold``, grey-to-orange below (more opaque = more confident)."""
    c = float(min(max(conf, 0.0), 1.0))
    if c >= threshold:
        return (0.1, 0.9, 0.2, 0.5 + 0.5 * c)
    return (1.0, 0.6, 0.1, 0.2 + 0.5 * c)


def people_markers(msg: TrackedPeople, threshold: float = 0.5) -> MarkerArray:
    """RViz markers of a TrackedPeople: a cylinder per person (height ~ confidence, green at or above
    ``threshold``), its id (and ``*`` when moving) as text, a velocity arrow (1 s of motion).
    Starts with a DELETEALL of its namespaces so that tracks that died disappear."""
    out = MarkerArray()
    for ns in ("people_tracked", "people_tracked_ids", "people_tracked_velocity"):
        clear = Marker()
        clear.header = msg.header
        clear.ns = ns
        clear.action = Marker.DELETEALL
        out.markers.append(clear)
    for p in msg.people:  # loop over tracks (a handful)
        rgba = confidence_color(p.confidence, threshold)
        h = max(0.05, MARKER_HEIGHT * float(p.confidence))
        cyl = _marker(msg.header, "people_tracked", int(p.id), Marker.CYLINDER, rgba)
        cyl.pose.position = Point(p.pose.position.x, p.pose.position.y, 0.5 * h)
        cyl.scale.x = cyl.scale.y = MARKER_DIAMETER
        cyl.scale.z = h
        out.markers.append(cyl)
        txt = _marker(msg.header, "people_tracked_ids", int(p.id), Marker.TEXT_VIEW_FACING, (1.0, 1.0, 1.0, 0.9))
        txt.pose.position = Point(p.pose.position.x, p.pose.position.y, h + 0.2)
        txt.scale.z = 0.25
        txt.text = "%d%s %.2f" % (p.id, "*" if p.moving else "", p.confidence)
        out.markers.append(txt)
        arrow = _marker(msg.header, "people_tracked_velocity", int(p.id), Marker.ARROW, (0.2, 0.6, 1.0, 0.9))
        arrow.scale.x, arrow.scale.y, arrow.scale.z = 0.05, 0.1, 0.1  # shaft, head diameter, head length
        start = Point(p.pose.position.x, p.pose.position.y, 0.1)
        arrow.points = [start, Point(start.x + p.velocity.x, start.y + p.velocity.y, 0.1)]
        out.markers.append(arrow)
    return out
