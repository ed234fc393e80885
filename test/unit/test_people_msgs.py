"""people conversions (ros/people_msgs.py): TrackedPeople fields, frames, RViz markers; DetectedPeople
to and from arrays (track ids and moving flags round-trip, empty / absent / wrong-length fields), and a
walker's messages through the policy node's window config (merged per track id).

Needs the generated messages of the catkin devel space (.ws, `make setup`); skipped without them."""
from __future__ import annotations

import io
import math
import os
from dataclasses import asdict
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

pytest.importorskip("visualization_msgs.msg")

import social_active_perception

_DEVEL = os.path.join(os.path.dirname(__file__), "..", "..", ".ws", "devel", "lib", "python3", "dist-packages",
                      "social_active_perception")
if os.path.isdir(os.path.join(_DEVEL, "msg")) and os.path.abspath(_DEVEL) not in map(os.path.abspath,
                                                                                      social_active_perception.__path__):
    social_active_perception.__path__.append(os.path.abspath(_DEVEL))  # the generated msg package
msg_pkg = pytest.importorskip("social_active_perception.msg")
if not hasattr(msg_pkg, "TrackedPeople") or "track_ids" not in msg_pkg.DetectedPeople.__slots__:
    pytest.skip("TrackedPeople / DetectedPeople.track_ids not generated: run make setup", allow_module_level=True)

from geometry_msgs.msg import Pose  # noqa: E402
from std_msgs.msg import Header  # noqa: E402
from visualization_msgs.msg import Marker  # noqa: E402

from social_active_perception.perception.tracker import MultiPersonTracker  # noqa: E402
from social_active_perception.perception.window import PerceptionWindow, map_to_laser  # noqa: E402
from social_active_perception.policy.confirmation import load_window_config  # noqa: E402
from social_active_perception.ros.people_msgs import (  # noqa: E402
    DETECTION_MARKER_SEGMENTS,
    UNTRACKED,
    detections_from_msg,
    detections_to_msgs,
    people_markers,
    track_arrays,
    tracks_to_msg,
)


def _tracks():
    """A walker (1 m/s along +x in odom) and a standing person, seen by a laser at (1, 2) facing +y."""
    tr = MultiPersonTracker()
    pose = np.array([1.0, 2.0, math.pi / 2])
    for k in range(20):
        t = 0.1 * k
        walker = np.array([2.0 + 1.0 * t, 5.0])
        still = np.array([0.0, 4.0])
        out = tr.update(t, pose, map_to_laser(np.stack([walker, still]), pose), [0.9, 0.7])
    return out


def test_tracked_people_in_the_fixed_frame_carry_every_field():
    tracks = _tracks()
    header = Header(seq=7, frame_id="base_laser_link")
    header.stamp.secs, header.stamp.nsecs = 12, 500
    msg = tracks_to_msg(tracks, header, fixed_frame_id="odom")
    assert msg.header.frame_id == "odom" and msg.header.stamp.secs == 12 and msg.header.seq == 7
    assert [p.id for p in msg.people] == list(tracks.ids)
    walker = next(p for p in msg.people if p.moving)
    still = next(p for p in msg.people if not p.moving)
    assert walker.pose.position.x == pytest.approx(3.9, abs=0.05) and walker.pose.position.y == pytest.approx(5.0)
    assert walker.velocity.x == pytest.approx(1.0, abs=0.1) and abs(walker.velocity.y) < 0.05
    # heading of a moving person = direction of its velocity (+x: yaw 0)
    assert abs(walker.pose.orientation.z) < 0.05 and walker.pose.orientation.w == pytest.approx(1.0, abs=1e-3)
    assert still.pose.orientation.w == 1.0 and still.pose.orientation.z == 0.0
    assert still.pose.position.x == pytest.approx(0.0) and still.pose.position.y == pytest.approx(4.0)
    for p, i in zip(msg.people, range(len(tracks))):
        assert p.confidence == pytest.approx(tracks.confidence[i], rel=1e-6)
        assert p.hits == 20 and p.detected and p.age == pytest.approx(1.9, rel=1e-6)
        assert p.time_since_detection == 0.0
    assert len(tracks_to_msg(tracks, header, min_confidence=1.1).people) == 0


def test_tracked_people_in_the_laser_frame_rotate_positions_and_velocities():
    tracks = _tracks()
    header = Header(frame_id="base_laser_link")
    msg = tracks_to_msg(tracks, header, frame="laser")
    assert msg.header.frame_id == "base_laser_link"
    walker = next(p for p in msg.people if p.moving)
    # laser at (1, 2) facing +y: odom (3.9, 5) is 3 m ahead and 2.9 m to the right (y < 0)
    assert walker.pose.position.x == pytest.approx(3.0, abs=1e-6) and walker.pose.position.y == pytest.approx(-2.9, abs=0.05)
    # odom +x motion is towards the laser's right: -y in its axes
    assert walker.velocity.y == pytest.approx(-1.0, abs=0.1) and abs(walker.velocity.x) < 0.05
    with pytest.raises(ValueError, match="frame"):
        track_arrays(tracks, "map")


def test_markers_one_cylinder_label_and_arrow_per_person_after_a_delete_all():
    tracks = _tracks()
    msg = tracks_to_msg(tracks, Header(frame_id="odom"))
    arr = people_markers(msg, threshold=0.8)
    assert [m.action for m in arr.markers[:3]] == [Marker.DELETEALL] * 3
    rest = arr.markers[3:]
    assert len(rest) == 3 * len(msg.people)
    by_type = {t: [m for m in rest if m.type == t] for t in (Marker.CYLINDER, Marker.TEXT_VIEW_FACING, Marker.ARROW)}
    assert all(len(v) == len(msg.people) for v in by_type.values())
    walker = next(p for p in msg.people if p.moving)
    arrow = next(m for m in by_type[Marker.ARROW] if m.id == walker.id)
    assert arrow.points[1].x - arrow.points[0].x == pytest.approx(walker.velocity.x)
    label = next(m for m in by_type[Marker.TEXT_VIEW_FACING] if m.id == walker.id)
    assert label.text.startswith("%d*" % walker.id)
    cyl = next(m for m in by_type[Marker.CYLINDER] if m.id == walker.id)
    assert cyl.header.frame_id == "odom" and cyl.color.g > cyl.color.r  # above the threshold: green
    assert all(m.lifetime.to_sec() > 0 for m in rest)


def _wire(msg):
    """``msg`` serialised and read back, as a subscriber receives it."""
    buf = io.BytesIO()
    msg.serialize(buf)
    return type(msg)().deserialize(buf.getvalue())


def test_detections_round_trip_positions_confidences_moving_flags_and_track_ids():
    header = Header(seq=3, frame_id="base_laser_link")
    xy = np.array([[1.25, -0.5], [2.0, 0.75], [3.5, 1.0]])
    det, arr, mk = detections_to_msgs(header, xy, [0.9, 0.5, 0.375], moving=[True, False, False],
                                      track_ids=[4, UNTRACKED, 7])
    assert det.track_ids == [4, -1, 7] and det.moving == [True, False, False]
    assert arr.header.frame_id == mk.header.frame_id == "base_laser_link" and len(arr.poses) == 3
    assert len(mk.points) == 3 * 2 * DETECTION_MARKER_SEGMENTS  # a circle of segments per detection
    got, problems = detections_from_msg(_wire(det))
    assert problems == []
    np.testing.assert_array_equal(got.xy, xy)  # float64 on the wire
    np.testing.assert_array_equal(got.conf, np.float32([0.9, 0.5, 0.375]).astype(float))  # float32 on the wire
    assert got.moving.dtype == bool and got.moving.tolist() == [True, False, False]
    assert got.track_ids.dtype == np.int64 and got.track_ids.tolist() == [4, -1, 7]


def test_no_tracker_gives_empty_fields_read_back_as_unknown():
    det, _, mk = detections_to_msgs(Header(frame_id="laser"), [[1.0, 0.0]], [0.8])
    assert det.moving == [] and det.track_ids == []
    got, problems = detections_from_msg(_wire(det))
    assert problems == [] and got.moving is None and got.track_ids is None and got.conf.tolist() == [0.800000011920929]
    empty, _, mk = detections_to_msgs(Header(frame_id="laser"), np.zeros((0, 2)), [], moving=[], track_ids=[])
    assert empty.poses == [] and empty.track_ids == [] and mk.points == []
    got, problems = detections_from_msg(_wire(empty))
    assert problems == [] and got.xy.shape == (0, 2) and got.track_ids is None


def test_absent_fields_an_older_publisher_are_unknown():
    pose = Pose()
    pose.position.x, pose.position.y = 2.0, -1.0
    got, problems = detections_from_msg(SimpleNamespace(poses=[pose], confidences=[0.7]))
    assert problems == [] and got.moving is None and got.track_ids is None
    assert got.xy.tolist() == [[2.0, -1.0]] and got.conf.tolist() == [0.7]


def test_wrong_length_track_ids_are_ignored_and_said_the_detections_kept():
    det, _, _ = detections_to_msgs(Header(frame_id="laser"), [[1.0, 0.0], [2.0, 0.0]], [0.8, 0.6],
                                   moving=[True, False], track_ids=[5, 6])
    det.track_ids = [5]
    got, problems = detections_from_msg(_wire(det))
    assert problems == [("detections_track_ids_length", "2 poses but 1 track_ids: track_ids ignored")]
    assert got.track_ids is None and got.moving.tolist() == [True, False] and len(got.conf) == 2
    det.moving, det.track_ids = [True], [5, 6]
    got, problems = detections_from_msg(_wire(det))
    assert [k for k, _ in problems] == ["detections_moving_length"] and got.moving is None
    assert got.track_ids.tolist() == [5, 6]


def test_poses_and_confidences_of_different_lengths_drop_the_message():
    det, _, _ = detections_to_msgs(Header(frame_id="laser"), [[1.0, 0.0], [2.0, 0.0]], [0.8, 0.6], track_ids=[1, 2])
    det.confidences = [0.8]
    got, problems = detections_from_msg(_wire(det))
    assert got is None and problems == [("detections_length", "2 poses but 1 confidences: message dropped")]


def test_publishing_fields_of_the_wrong_length_is_refused():
    with pytest.raises(ValueError, match="1 track ids for 2 detections"):
        detections_to_msgs(Header(), [[1.0, 0.0], [2.0, 0.0]], [0.8, 0.6], track_ids=[3])
    with pytest.raises(ValueError, match="3 moving flags for 2 detections"):
        detections_to_msgs(Header(), [[1.0, 0.0], [2.0, 0.0]], [0.8, 0.6], moving=[True] * 3)
    with pytest.raises(ValueError, match="1 confidences for 2 detections"):
        detections_to_msgs(Header(), [[1.0, 0.0], [2.0, 0.0]], [0.8])


@given(n_poses=st.integers(0, 4), n_conf=st.integers(0, 4), n_moving=st.integers(0, 4), n_ids=st.integers(0, 4),
       ids=st.lists(st.integers(-2**31, 2**31 - 1), min_size=4, max_size=4),
       x=st.floats(allow_nan=True, allow_infinity=True))
def test_any_field_lengths_never_raise_and_give_consistent_arrays(n_poses, n_conf, n_moving, n_ids, ids, x):
    poses = []
    for _ in range(n_poses):
        p = Pose()
        p.position.x = x
        poses.append(p)
    msg = SimpleNamespace(poses=poses, confidences=[0.5] * n_conf, moving=[True] * n_moving, track_ids=ids[:n_ids])
    got, problems = detections_from_msg(msg)
    if n_poses != n_conf:
        assert got is None and [k for k, _ in problems] == ["detections_length"]
        return
    assert got.xy.shape == (n_poses, 2) and got.conf.shape == (n_poses,)
    assert (got.moving is None) == (n_moving != n_poses or n_moving == 0)
    assert (got.track_ids is None) == (n_ids != n_poses or n_ids == 0)
    if got.track_ids is not None:
        assert got.track_ids.tolist() == ids[:n_ids]
    expected = {"detections_moving_length"} if n_moving and n_moving != n_poses else set()
    expected |= {"detections_track_ids_length"} if n_ids and n_ids != n_poses else set()
    assert {k for k, _ in problems} == expected


def _walker_window(with_ids: bool):
    """policy_node's window (the experiments' config/policy.yaml ``window``) fed one 1 s window of a walker:
    10 scans, 0.13 m apart along +x (1.3 m/s), one track id, as dr_spaam_node publishes them."""
    window = PerceptionWindow(0.15, conf_thresh=0.35, min_support=1, **asdict(load_window_config()))
    for k in range(10):
        det, _, _ = detections_to_msgs(Header(frame_id="laser"), [[2.0 + 0.13 * k, 1.0]], [0.8],
                                       moving=[k >= 3] if with_ids else None, track_ids=[12] if with_ids else None)
        got, _ = detections_from_msg(_wire(det))
        window.add_detections((0.0, 0.0, 0.0), got.xy, got.conf, got.moving, got.track_ids)
    return window.snapshot()


def test_a_walkers_window_with_track_ids_is_one_person_at_its_last_detection():
    assert load_window_config().merge == "track"  # the experiments' default the node now uses
    snap = _walker_window(with_ids=True)
    assert snap.people.shape == (1, 2) and snap.people_support.tolist() == [10]
    np.testing.assert_allclose(snap.people[0], [2.0 + 0.13 * 9, 1.0])  # moved: at its latest detection
    assert snap.moving().tolist() == [True]
    # without track ids (a pipeline without tracker) the thesis' 0.5 m radius merge cuts it into pieces
    radius = _walker_window(with_ids=False)
    assert len(radius.people) == 3 and radius.people_support.tolist() == [4, 4, 2]
