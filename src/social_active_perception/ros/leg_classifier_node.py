"""ROS node around the template leg classifier (thesis Alg 13).

Subscribes ``scan`` (sensor_msgs/LaserScan; remap to ``scan_raw``), publishes ``scan_likely`` and
``scan_undefined`` (LaserScan copies holding only LIKELY / UNDEFINED points, inf elsewhere) and
``points_likely`` / ``points_undefined`` (PointCloud2 in the scan frame, for RViz).

Private parameters (defaults: ``config/leg_classifier.yaml``, preset ``thesis``):
  ~classifier/preset (str, "thesis"; "adaptive" | "denoised" | "approach", leg_classifier.PRESETS),
  ~classifier/template/{mu_r, sigma_r, norm_factor, likely_sigmas, undefined_sigmas,
  likely_min_points}, ~classifier/grouping/{mode, min_distance, min_points, adaptive_base,
  adaptive_factor, split_on_invalid}, ~classifier/smoothing/{mode, extent},
  ~classifier/circle_fit ("thesis"|"circumcircle"|"least_squares"|"geometric"). Keys given override
  the preset's values. ~max_beams (int, 4096): a scan with more beams is not classified (bounded
  work per scan): its scan_likely / scan_undefined are all inf and the point clouds empty.

A bad configuration ends the node with one line naming the parameter (exit 2); an unusable scan
gives a throttled warning per fault kind (``ros/throttle.FaultLog``) and no output.
"""
from __future__ import annotations

import numpy as np
import rospy
from sensor_msgs.msg import LaserScan, PointCloud2

from social_active_perception.perception import leg_classifier as lc
from social_active_perception.perception.dr_spaam.cutouts import MAX_BEAMS, check_scan_size
from social_active_perception.ros.laser import ScanError, scan_to_arrays, scan_with_ranges, xy_to_pointcloud2
from social_active_perception.ros.params import ParamReader, build_node
from social_active_perception.ros.throttle import FaultLog


class LegClassifierNode:
    def __init__(self) -> None:
        params = ParamReader()
        self.params = lc.ClassifierParams.from_dict(params.get_tree("classifier"))
        self.max_beams = params.get_int("max_beams", MAX_BEAMS, ge=1)
        self.faults = FaultLog(period=10.0, prefix=rospy.get_name() + ": ")
        params.used["classifier(effective)"] = {
            "template": dict(self.params.template.__dict__),
            "grouping": dict(self.params.grouping.__dict__),
            "circle_fit": self.params.circle_fit,
        }
        params.log(rospy.get_name())
        self.pub_likely = rospy.Publisher("scan_likely", LaserScan, queue_size=1)
        self.pub_undefined = rospy.Publisher("scan_undefined", LaserScan, queue_size=1)
        self.pub_points_likely = rospy.Publisher("points_likely", PointCloud2, queue_size=1)
        self.pub_points_undefined = rospy.Publisher("points_undefined", PointCloud2, queue_size=1)
        self.sub = rospy.Subscriber("scan", LaserScan, self.on_scan, queue_size=1, buff_size=2**22)

    def on_scan(self, msg: LaserScan) -> None:
        pubs = (self.pub_likely, self.pub_undefined, self.pub_points_likely, self.pub_points_undefined)
        if not any(p.get_num_connections() for p in pubs):
            return  # nobody listens
        try:
            scan = scan_to_arrays(msg)
        except ScanError as e:
            self.faults.warn("bad_scan", "dropping unusable scan: %s" % e, 5.0)
            return
        too_large = check_scan_size(len(scan.ranges), self.max_beams)
        if too_large:
            self.faults.warn("too_many_beams", too_large)
            self.publish_empty(msg)
            return
        if scan.length_mismatch:
            self.faults.warn("length_mismatch", "%d ranges disagree with the scan's angles; using angle_min + i * "
                             "increment" % len(scan.ranges), 30.0)
        out = lc.classify_scan(
            scan.ranges, scan.angle_min, scan.angle_increment, scan.range_min, scan.range_max, self.params
        )
        self.pub_likely.publish(scan_with_ranges(msg, out.likely_ranges))
        self.pub_undefined.publish(scan_with_ranges(msg, out.undefined_ranges))
        if self.pub_points_likely.get_num_connections():
            self.pub_points_likely.publish(xy_to_pointcloud2(msg.header, out.points_of(lc.LABEL_LIKELY)))
        if self.pub_points_undefined.get_num_connections():
            self.pub_points_undefined.publish(xy_to_pointcloud2(msg.header, out.points_of(lc.LABEL_UNDEFINED)))

    def publish_empty(self, msg: LaserScan) -> None:
        """Outputs of a scan that was not classified: every beam inf, no points."""
        inf = np.full(len(msg.ranges), np.inf, dtype=np.float32)
        self.pub_likely.publish(scan_with_ranges(msg, inf))
        self.pub_undefined.publish(scan_with_ranges(msg, inf))
        for pub in (self.pub_points_likely, self.pub_points_undefined):
            if pub.get_num_connections():
                pub.publish(xy_to_pointcloud2(msg.header, np.zeros((0, 2))))


def main() -> None:
    build_node("leg_classifier", LegClassifierNode)
    rospy.spin()
