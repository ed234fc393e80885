"""ROS node of the perception pipeline (perception/pipeline.py): person detections from one scan topic.

Runs the :class:`..perception.pipeline.PerceptionPipeline` named by ``~pipeline`` (config/perception.yaml:
leg classifier -> DR-SPAAM / DROW3 / geometric detector -> fusion -> static scene -> map prior ->
tracker -> threshold), the same object the experiments and ``detect_bag`` / ``evaluate_detector`` run.
Subscribes ``scan`` (sensor_msgs/LaserScan, remap it to the RAW scan, e.g. ``scan_raw``: a pipeline
that wants the classifier's ``scan_likely`` - the thesis' hybrid - computes it itself). Publishes, for
every scan while anybody listens:

- ``detections`` (social_active_perception/DetectedPeople, :func:`.people_msgs.detections_to_msgs`):
  header = the scan's header, one pose per person in the scan frame (identity orientation),
  confidences >= the pipeline's ``conf_thresh``; when the tracker ran on the scan, per pose its
  ``moving`` flag and ``track_ids`` (the id of its track, as on ``people_tracked``; -1: no track),
  else both empty;
- ``dr_spaam_detections`` (geometry_msgs/PoseArray), same poses;
- ``dr_spaam_rviz`` (visualization_msgs/Marker LINE_LIST): a circle of 0.2 m per detection;

and, when the pipeline has the tracker (a ``+track`` pipeline, or ``~tracker: true``):

- ``people_tracked`` (social_active_perception/TrackedPeople, :func:`.people_msgs.tracks_to_msg`):
  header.stamp = the scan's stamp, header.frame_id = ``~fixed_frame``; per live track with confidence
  >= ``~tracked_min_confidence``: id (kept while the track lives), position and velocity (m, m/s) in the
  fixed frame, confidence, age, hits, moving, detected, time since detection. The shape leg_tracker's
  and SPENCER's users consume (README "People detection on bags"); published for every scan the tracker
  ran on (also with no track: an empty list), nothing for a scan without the fixed-frame pose;
- ``people_tracked_rviz`` (visualization_msgs/MarkerArray, :func:`.people_msgs.people_markers`):
  a cylinder, id text and velocity arrow per published track, in the fixed frame.

A pipeline without the tracker says so once at start-up and advertises neither topic.

A scan the pipeline cannot use (bad geometry, empty, every range inf/NaN/0, ranges of the wrong
length) gives *empty* outputs with the scan's header and a throttled warning; the node never dies on
one. Nothing is computed while nobody subscribes to any output.

Stages with time (static scene, tracker) need the laser pose in ``~fixed_frame`` (odom): looked up in
tf at the scan stamp (waiting up to ``~tf_timeout`` s; no fall-back to the latest transform, which
would smear a moving robot's scene). Without it (tf missing or later than ``~tf_timeout``) the scan's
detections go out without those stages, the tracker is not updated by that scan and nothing goes to
``people_tracked`` (a throttled warning; tracks survive gaps up to the tracker's ``max_time_gap``). The map prior needs ``map`` (OccupancyGrid, latched) and tf ``~map_frame`` <-
scan frame; without them it does nothing.

Private parameters (defaults: ``config/perception.yaml``):
  ~pipeline (str, "" = the YAML's ``default``), ~perception_config (str, the YAML), ~threads (int, 1:
  torch CPU threads, as benchmarked; 0 = torch's default, all cores), ~fixed_frame (str, odom),
  ~map_frame (str, map), ~tf_timeout (float s, 0.1); overrides of the pipeline's keys, each only when
  set: ~checkpoint (str; relative paths are resolved against the package), ~conf_thresh (float),
  ~classifier (str, a leg classifier preset), ~stride (int), ~nms_radius (float m), ~veto_preset
  (str: fusion veto with that classifier preset, "" = the pipeline's fusion), ~veto_extent (float m),
  ~static_scene (bool) and ~static_scene_<key> (config/perception.yaml ``static_scene``), ~tracker (bool);
  ~tracked_min_confidence (float in [0, 1], default: the pipeline's ``conf_thresh``): tracks below it are
  left out of ``people_tracked`` (0 = every live track);
  ~max_beams (int, 4096): a scan with more beams gives empty outputs and the warning "scan has N beams >
  max_beams M: skipped" (bounded work per scan). A bad value, a config file or checkpoint that does not
  load ends the node with one line naming it (exit 2); warnings are throttled per fault kind (FaultLog).
"""
from __future__ import annotations

from typing import Any, Optional, Tuple

import numpy as np
import rospy
import tf2_ros
from geometry_msgs.msg import PoseArray
from nav_msgs.msg import OccupancyGrid as OccupancyGridMsg
from sensor_msgs.msg import LaserScan
from visualization_msgs.msg import Marker, MarkerArray

from social_active_perception.msg import DetectedPeople, TrackedPeople
from social_active_perception.perception.dr_spaam.cutouts import MAX_BEAMS, check_scan_size
from social_active_perception.perception.pipeline import (
    DEFAULT_CONFIG_PATH,
    PerceptionPipeline,
    PipelineConfig,
)
from social_active_perception.ros.grid_msgs import GridMsgError, grid_from_msg
from social_active_perception.ros.laser import ScanError, scan_to_arrays
from social_active_perception.ros.params import ParamReader, build_node
from social_active_perception.ros.people_msgs import detections_to_msgs, people_markers, tracks_to_msg
from social_active_perception.ros.pipeline_params import laser_pose_from_transform, node_overrides
from social_active_perception.ros.throttle import FaultLog, fault_kind


class DrSpaamNode:
    def __init__(self) -> None:
        params = ParamReader()
        name = params.get_str("pipeline", "") or None
        config_path = params.get_str("perception_config", DEFAULT_CONFIG_PATH) or DEFAULT_CONFIG_PATH
        threads = params.get_int("threads", 1, ge=0, le=1024)  # 0 = torch's default
        self.max_beams = params.get_int("max_beams", MAX_BEAMS, ge=1)
        overrides = node_overrides(params.get)
        config = params.load("perception_config", lambda path: PipelineConfig.from_config(name, path, overrides),
                             config_path)
        if config.detector_kind == "dr_spaam" and threads:
            import torch

            torch.set_num_threads(threads)
        self.pipeline = PerceptionPipeline(config)
        self.fixed_frame = params.get_str("fixed_frame", "odom", nonempty=True).strip().lstrip("/")
        self.map_frame = params.get_str("map_frame", "map", nonempty=True).strip().lstrip("/")
        self.tf_timeout = params.get_float("tf_timeout", 0.1, ge=0)
        self.tracked_min_confidence = params.get_float("tracked_min_confidence", config.conf_thresh, ge=0, le=1)
        self.faults = FaultLog(period=10.0, prefix=rospy.get_name() + ": ")
        self.use_map = bool(config.map_prior.get("enabled"))
        self.tf_buffer: Optional[tf2_ros.Buffer] = None
        if config.needs_pose or self.use_map:
            self.tf_buffer = tf2_ros.Buffer(cache_time=rospy.Duration(10.0))
            self.tf_listener = tf2_ros.TransformListener(self.tf_buffer)
        self._last_stamp: Optional[float] = None
        self.last: Any = None  # the last scan's PerceptionResult
        params.used["effective"] = {"pipeline": config.as_dict(), "checkpoint": self._checkpoint_path()}
        params.log(rospy.get_name())
        self.pub_det = rospy.Publisher("detections", DetectedPeople, queue_size=1)
        self.pub_arr = rospy.Publisher("dr_spaam_detections", PoseArray, queue_size=1)
        self.pub_rviz = rospy.Publisher("dr_spaam_rviz", Marker, queue_size=1)
        self.pub_tracked: Optional[rospy.Publisher] = None
        self.pub_tracked_rviz: Optional[rospy.Publisher] = None
        if self.pipeline.tracker is not None:
            self.pub_tracked = rospy.Publisher("people_tracked", TrackedPeople, queue_size=1)
            self.pub_tracked_rviz = rospy.Publisher("people_tracked_rviz", MarkerArray, queue_size=1)
        else:
            rospy.loginfo("%s: pipeline %s has no tracker: people_tracked is not published (use a +track pipeline "
                          "or ~tracker: true)", rospy.get_name(), config.name)
        if self.use_map:
            rospy.Subscriber("map", OccupancyGridMsg, self.on_map, queue_size=1)
        self.sub = rospy.Subscriber("scan", LaserScan, self.on_scan, queue_size=1, buff_size=2**22)

    def _checkpoint_path(self) -> str:
        d = self.pipeline.config.detector
        if self.pipeline.config.detector_kind != "dr_spaam":
            return ""
        from social_active_perception.perception.pipeline import resolve_package_file

        return resolve_package_file(str(d.get("checkpoint", "")))

    def _warn(self, reason: str) -> None:
        self.faults.warn(fault_kind(reason), "unusable scan (%s): publishing no detections" % reason)

    def on_map(self, msg: OccupancyGridMsg) -> None:
        try:
            grid = grid_from_msg(msg)
        except (GridMsgError, ValueError) as e:
            self.faults.warn("map_" + getattr(e, "kind", "bad"), "bad map (%s): keeping the previous one" % e)
            return
        self.pipeline.set_map(grid)

    def _pose(self, target: str, msg: LaserScan) -> Optional[np.ndarray]:
        """``[x, y, yaw]`` of the scan frame in ``target`` at the scan stamp, None (throttled warning) without tf."""
        if self.tf_buffer is None:
            return None
        frame = msg.header.frame_id.lstrip("/")
        try:
            tr = self.tf_buffer.lookup_transform(target, frame, msg.header.stamp, rospy.Duration(self.tf_timeout))
            return laser_pose_from_transform(tr.transform)
        except (tf2_ros.TransformException, ValueError) as e:
            self.faults.warn("no_tf %s %s" % (target, frame), "no transform %s <- %r at %.3f (%s): the stages that "
                             "need it are skipped" % (target, frame, msg.header.stamp.to_sec(), e))
            return None

    def detect(self, msg: LaserScan) -> Tuple[np.ndarray, np.ndarray, Optional[str]]:
        """Published detections of one scan (never raises): (xy, conf, reason or None); the last
        result's tracks / moving flags stay in ``self.last``."""
        empty = (np.zeros((0, 2)), np.zeros(0))
        self.last = None
        try:
            scan = scan_to_arrays(msg)
        except ScanError as e:
            return empty[0], empty[1], str(e)
        if scan.length_mismatch:
            return empty[0], empty[1], "%d ranges disagree with the scan's angles" % len(scan.ranges)
        too_large = check_scan_size(len(scan.ranges), self.max_beams)  # bounded work per scan
        if too_large:
            return empty[0], empty[1], too_large
        stamp = msg.header.stamp.to_sec()
        if self._last_stamp is not None and stamp < self._last_stamp:
            self.pipeline.reset()  # time went backwards (a bag restarted): forget memory, scene, tracks
        self._last_stamp = stamp
        pose = self._pose(self.fixed_frame, msg) if self.pipeline.needs_pose else None
        map_pose = self._pose(self.map_frame, msg) if self.use_map else None
        tracker = self.pipeline.tracker
        if tracker is not None and pose is None:
            # without the fixed-frame pose the tracker would take the laser frame for the fixed one:
            # this scan skips it (its detections are published untracked)
            self.pipeline.tracker = None
        try:
            res = self.pipeline.process(scan.ranges, scan.angles, scan.range_min, scan.range_max, stamp,
                                        pose, map_pose, points=False)
        except Exception as e:  # a bad scan must never kill the node
            return empty[0], empty[1], "pipeline error: %s" % e
        finally:
            self.pipeline.tracker = tracker
        self.last = res
        return res.people_xy, res.people_conf, res.error

    def _publish_tracks(self, msg: LaserScan) -> None:
        """``people_tracked`` (+ markers) of the scan just processed, when the tracker ran on it."""
        tracks = None if self.last is None else self.last.tracks
        if tracks is None or self.pub_tracked is None or self.pub_tracked_rviz is None:
            return
        if not (self.pub_tracked.get_num_connections() or self.pub_tracked_rviz.get_num_connections()):
            return  # only the detections are listened to (the tracker still ran: its state stays current)
        out = tracks_to_msg(tracks, msg.header, frame="fixed", fixed_frame_id=self.fixed_frame,
                            min_confidence=self.tracked_min_confidence)
        self.pub_tracked.publish(out)
        if self.pub_tracked_rviz.get_num_connections():
            self.pub_tracked_rviz.publish(people_markers(out, threshold=self.pipeline.config.conf_thresh))

    def on_scan(self, msg: LaserScan) -> None:
        pubs = [p for p in (self.pub_det, self.pub_arr, self.pub_rviz, self.pub_tracked, self.pub_tracked_rviz) if p]
        if not any(p.get_num_connections() for p in pubs):
            return  # nobody listens
        xy, conf, reason = self.detect(msg)
        if reason:
            self._warn(reason)
        moving = track_ids = None
        if self.last is not None and self.last.tracks is not None:  # the tracker ran on this scan
            moving, track_ids = self.last.people_moving, self.last.people_track_id
        self._publish_tracks(msg)
        det, arr, mk = detections_to_msgs(msg.header, xy, conf, moving, track_ids)
        self.pub_det.publish(det)
        self.pub_arr.publish(arr)
        if self.pub_rviz.get_num_connections():
            if not len(xy):
                mk.action = Marker.DELETE
            self.pub_rviz.publish(mk)


def main() -> None:
    build_node("dr_spaam", DrSpaamNode)
    rospy.spin()
