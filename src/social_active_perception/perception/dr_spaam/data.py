"""Readers of the real 2D-LiDAR bags in ``../shared/data/real`` (ROS 1 bags, read with rosbags).

No ROS install needed. Message types missing from rosbags' Noetic type store (e.g.
``leg_tracker/Person``) are registered from the definition stored in the bag's connection record.

Label formats found in the bags (see ``../shared/data/README.md``):

- ``leg_tracker_benchmarks/general_tracking_moving_1.bag.zip`` (**evaluation only**, never train on
  it): ``/scan`` LaserScan (frame ``left_laser``, 768 beams, -2.3562 .. +2.3501 rad, increment
  0.0061359 rad, range 0.03-11 m; 873 scans, each with ~280 inf, ~15 NaN, 36 zero ranges) and
  ``/ground_truth_people_tracks`` ``leg_tracker/Person`` (``geometry_msgs/Pose pose``,
  ``uint32 id``, no header): one message per annotated person (153 in 123 scans, ids 1-6 and
  1000-1006), position in the laser frame. Each is written at the bag-time midpoint between its
  scan and the next, so it belongs to the latest scan whose *bag time* precedes it
  (``assign="latest_before"``). Annotated bearings: -80 .. +12 deg (:data:`EVAL_FOV_DEG`); scans
  without an annotation there contain nobody there.
- ``leg_tracker_training/positive_*_extracted.bag``: strictly alternating
  ``/leg_cluster_positions`` PoseArray (header stamp 0, frame ``right_laser``) then its
  ``/training_scan`` LaserScan (same 768-beam layout): the k-th PoseArray labels the k-th scan
  (``assign="order"``). Poses are the centroids of *leg* clusters (1-4 per scan, 0.1-5 m),
  within ~1 cm of the scan points; not person centres (see :func:`legs_to_people`).
- ``leg_tracker_training/negative_2.bag``: ``/left_scan``, ``/right_scan``, ``/rear_scan``
  (768 beams), nobody present: every scan is a negative.
- ``leg_tracker_training/demo_stationary_simple_environment.bag``: ``/scan`` (512 beams,
  -pi/2 .. +1.5647 rad, range_max 5.6 m), unlabelled.

All positions are metres in the scan's own frame; angles radians. Ranges are returned raw (inf,
NaN, 0 kept) -- sanitise with :func:`.cutouts.sanitize_ranges`.
"""
from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
import warnings
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, Iterator, List, Optional, Sequence, Tuple

import numpy as np

from .cutouts import scan_angles

EVAL_BAG = os.path.join("leg_tracker_benchmarks", "general_tracking_moving_1.bag.zip")
"""Hand-annotated evaluation bag (relative to ``<data root>/real``). Evaluation only."""
EVAL_SCAN_TOPIC = "/scan"
EVAL_GT_TOPIC = "/ground_truth_people_tracks"
EVAL_FOV_DEG = (-80.0, 12.0)
"""Bearing window (deg) annotated in general_tracking_moving_1 (restrict detections and GT)."""
POSITIVE_BAGS = tuple("positive_%d_extracted.bag" % i for i in (1, 2, 3, 4, 6, 7))
POSITIVE_SCAN_TOPIC = "/training_scan"
POSITIVE_LABEL_TOPIC = "/leg_cluster_positions"
NEGATIVE_BAG = "negative_2.bag"
NEGATIVE_SCAN_TOPICS = ("/left_scan", "/right_scan", "/rear_scan")
UNLABELLED_BAG = "demo_stationary_simple_environment.bag"
UNLABELLED_SCAN_TOPIC = "/scan"
TRAINING_DIR = "leg_tracker_training"


@dataclass
class Scan:
    """One sensor_msgs/LaserScan (raw ranges), with its header stamp and bag time (s)."""

    stamp: float
    bag_time: float
    frame_id: str
    angle_min: float
    angle_increment: float
    range_min: float
    range_max: float
    ranges: np.ndarray
    topic: str = ""

    @property
    def angles(self) -> np.ndarray:
        return scan_angles(self.angle_min, self.angle_increment, len(self.ranges))


@dataclass
class LabelledScan:
    """A scan with positions (M, 2) in its frame (people or legs, see the reader) and ids (M,)."""

    scan: Scan
    xy: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    ids: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))


def default_data_root() -> str:
    """``$SAP_SHARED_DATA`` or ``<repo>/../shared/data``."""
    from social_active_perception.io_utils import PACKAGE_ROOT

    return os.path.abspath(os.environ.get("SAP_SHARED_DATA", os.path.join(PACKAGE_ROOT, "..", "shared", "data")))


def real_path(*parts: str, root: Optional[str] = None) -> str:
    """Path under ``<data root>/real``."""
    return os.path.join(root or default_data_root(), "real", *parts)


def training_bags(root: Optional[str] = None) -> Dict[str, List[str]]:
    """Existing training bags: ``{"positive": [...], "negative": [...], "unlabelled": [...]}``.

    Never lists the evaluation bag.
    """
    d = real_path(TRAINING_DIR, root=root)
    out = {
        "positive": [os.path.join(d, b) for b in POSITIVE_BAGS],
        "negative": [os.path.join(d, NEGATIVE_BAG)],
        "unlabelled": [os.path.join(d, UNLABELLED_BAG)],
    }
    return {k: [p for p in v if os.path.isfile(p)] for k, v in out.items()}


class BagError(ValueError):
    """A bag that cannot be read: missing, a directory, unreadable, not a ROS 1 bag, truncated or
    damaged, or without the topic asked for. The message is one line naming the file (and topic)."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class BagTopicError(BagError, KeyError):
    """The bag has no such topic (a KeyError too, as before)."""


def check_bag_path(path: str) -> None:
    """BagError unless ``path`` is an existing, readable regular file."""
    if not os.path.exists(path):
        raise BagError("%s: no such file" % path)
    if os.path.isdir(path):
        raise BagError("%s: is a directory, not a ROS 1 bag file" % path)
    if not os.access(path, os.R_OK):
        raise BagError("%s: permission denied" % path)


@contextlib.contextmanager
def bag_file(path: str, tmp_dir: Optional[str] = None) -> Iterator[str]:
    """Yield a readable ``.bag`` path; a ``.zip`` is extracted to a temporary folder, removed after.
    BagError (naming the file) when it is missing, a directory, unreadable or a zip without a bag."""
    path = str(path)
    check_bag_path(path)
    if not path.endswith(".zip"):
        yield path
        return
    tmp = tempfile.mkdtemp(prefix="sap-bag-", dir=tmp_dir)
    try:
        try:
            with zipfile.ZipFile(path) as zf:
                names = [n for n in zf.namelist() if n.endswith(".bag") and not n.startswith("__MACOSX")]
                if not names:
                    raise BagError("%s holds no .bag file" % path)
                zf.extract(names[0], tmp)
        except (zipfile.BadZipFile, zipfile.LargeZipFile, EOFError, OSError) as e:
            raise BagError("%s: not a readable zip file (%s)" % (path, " ".join(str(e).split()))) from None
        yield os.path.join(tmp, names[0])
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _reader_error(path: str, exc: BaseException) -> BagError:
    text = " ".join(str(exc).split()) or type(exc).__name__
    if "index looks damaged" in text or "could not be read" in text.lower():
        return BagError("%s: truncated or damaged bag (%s; `rosbag reindex` may repair it)" % (path, text))
    return BagError("%s: not a readable ROS 1 bag (%s: %s)" % (path, type(exc).__name__, text))


@contextlib.contextmanager
def open_bag(path: str) -> Iterator[Any]:
    """An open rosbags ``Reader`` of a ``.bag`` or ``.bag.zip``; every failure to open it (missing,
    a directory, not a bag, truncated: its index is at the end) is a BagError naming the file."""
    from rosbags.rosbag1 import Reader

    with bag_file(path) as bag:
        reader = Reader(Path(bag))
        try:
            reader.open()
        except Exception as e:  # rosbags' ReaderError, but also decode errors on garbage
            raise _reader_error(str(path), e) from None
        try:
            yield reader
        finally:
            reader.close()


def _connections(reader: Any, path: str, topics: Sequence[str]) -> List[Any]:
    """The reader's connections of ``topics``; BagTopicError names the ones the bag does not have."""
    conns = [c for c in reader.connections if c.topic in set(topics)]
    missing = set(topics) - {c.topic for c in conns}
    if missing:
        raise BagTopicError("%s: no topic %s (has %s)" % (path, sorted(missing), sorted({c.topic for c in reader.connections})))
    return conns


def iter_messages(path: str, topics: Sequence[str]) -> Iterator[Tuple[str, int, str, Any]]:
    """Messages of ``topics`` in bag-time order, read as they are needed: (topic, bag time ns,
    msgtype, message). BagError when the bag cannot be opened or a message cannot be read (a
    damaged chunk), naming the file and how many messages were read before."""
    with open_bag(path) as reader:
        store = _typestore(reader)
        conns = _connections(reader, str(path), topics)
        n = 0
        it = reader.messages(connections=conns)
        while True:
            try:
                c, t, raw = next(it)
                msg = store.deserialize_ros1(raw, c.msgtype)
            except StopIteration:
                return
            except Exception as e:  # a damaged chunk: rosbags / serde / struct / decompression errors
                raise BagError("%s: damaged after %d messages (%s: %s)" % (
                    path, n, type(e).__name__, " ".join(str(e).split()))) from None
            n += 1
            yield c.topic, int(t), c.msgtype, msg


def check_topics(path: str, topics: Sequence[str]) -> Dict[str, int]:
    """``{topic: message count}`` from the bag's index; BagError when it cannot be opened,
    BagTopicError naming the topics it does not have."""
    with open_bag(path) as reader:
        conns = _connections(reader, str(path), topics)
        return {t: sum(int(c.msgcount) for c in conns if c.topic == t) for t in topics}


def _typestore(reader: Any) -> Any:
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    for c in reader.connections:
        if c.msgtype not in store.types:
            text = getattr(c.msgdef, "data", c.msgdef)
            store.register(get_types_from_msg(text, c.msgtype))
    return store


def _stamp(header: Any) -> float:
    return float(header.stamp.sec) + 1e-9 * float(header.stamp.nanosec)


def _to_scan(msg: Any, bag_time_ns: int, topic: str) -> Scan:
    return Scan(
        stamp=_stamp(msg.header),
        bag_time=1e-9 * bag_time_ns,
        frame_id=str(msg.header.frame_id),
        angle_min=float(msg.angle_min),
        angle_increment=float(msg.angle_increment),
        range_min=float(msg.range_min),
        range_max=float(msg.range_max),
        ranges=np.asarray(msg.ranges, dtype=np.float32).copy(),
        topic=topic,
    )


def bag_topics(path: str) -> Dict[str, Tuple[str, int]]:
    """``{topic: (msgtype, count)}`` of a bag (``.zip`` accepted)."""
    with open_bag(path) as reader:
        out: Dict[str, Tuple[str, int]] = {}
        for c in reader.connections:
            t, n = out.get(c.topic, (c.msgtype, 0))
            out[c.topic] = (t, n + int(c.msgcount))
        return out


def read_messages(path: str, topics: Sequence[str]) -> List[Tuple[str, int, str, Any]]:
    """All messages of ``topics`` in bag-time order: (topic, bag time ns, msgtype, message).

    Types missing from rosbags' Noetic store are registered from the bag's connection records;
    BagTopicError (a KeyError) names the topics the bag does not have, BagError a bag that cannot
    be read (:func:`iter_messages`)."""
    return list(iter_messages(path, topics))


def iter_scans(path: str, topics: Any = "/scan") -> Iterator[Scan]:
    """LaserScans of one topic or several (interleaved by bag time), read as they are needed."""
    topics = [topics] if isinstance(topics, str) else list(topics)
    for topic, t, _, m in iter_messages(path, topics):
        yield _to_scan(m, t, topic)


def read_scans(path: str, topics: Any = "/scan") -> List[Scan]:
    """LaserScans of one topic or several (interleaved by bag time)."""
    return list(iter_scans(path, topics))


def _positions(msg: Any, msgtype: str) -> Tuple[np.ndarray, np.ndarray]:
    """(xy (M, 2), ids (M,)) of a PoseArray / Person / PersonArray-like message."""
    if hasattr(msg, "poses"):
        xy = np.array([[p.position.x, p.position.y] for p in msg.poses], dtype=np.float64).reshape(-1, 2)
        return xy, np.full(len(xy), -1, dtype=np.int64)
    if hasattr(msg, "people"):
        xy = np.array([[p.pose.position.x, p.pose.position.y] for p in msg.people], dtype=np.float64).reshape(-1, 2)
        ids = np.array([int(getattr(p, "id", -1)) for p in msg.people], dtype=np.int64)
        return xy, ids
    if hasattr(msg, "pose"):
        return (
            np.array([[msg.pose.position.x, msg.pose.position.y]], dtype=np.float64),
            np.array([int(getattr(msg, "id", -1))], dtype=np.int64),
        )
    raise TypeError("%s carries no positions (poses / people / pose)" % msgtype)


def read_labelled(path: str, scan_topic: str, label_topic: str, assign: str = "latest_before") -> List[LabelledScan]:
    """Every scan of ``scan_topic`` with the positions of ``label_topic`` assigned to it.

    Label messages: geometry_msgs/PoseArray (all positions of one scan), or one-person messages
    with a ``pose`` (e.g. leg_tracker/Person, several per scan), or ``people[]`` arrays.
    ``assign``:

    - ``"latest_before"``: a label belongs to the latest scan whose bag time is <= the label's bag
      time (general_tracking_moving_1); labels before the first scan are dropped.
    - ``"order"``: the k-th label message belongs to the k-th scan (positive_*_extracted).
    - ``"nearest_stamp"``: the scan whose header stamp is nearest the label's header stamp.

    Scans without a label get empty arrays.
    """
    if assign not in ("latest_before", "order", "nearest_stamp"):
        raise ValueError("assign must be latest_before, order or nearest_stamp")
    msgs = read_messages(path, [scan_topic, label_topic])
    scans = [_to_scan(m, t, topic) for topic, t, _, m in msgs if topic == scan_topic]
    labels = [(t, mt, m) for topic, t, mt, m in msgs if topic == label_topic]
    xy_lists: List[List[np.ndarray]] = [[] for _ in scans]
    id_lists: List[List[np.ndarray]] = [[] for _ in scans]
    if scans and labels:
        bag_t = np.array([s.bag_time for s in scans])
        stamps = np.array([s.stamp for s in scans])
        for k, (t, mt, m) in enumerate(labels):
            if assign == "order":
                i = k
            elif assign == "latest_before":
                i = int(np.searchsorted(bag_t, 1e-9 * t, side="right")) - 1
            else:
                i = int(np.argmin(np.abs(stamps - _stamp(m.header))))
            if not 0 <= i < len(scans):
                continue
            xy, ids = _positions(m, mt)
            xy_lists[i].append(xy)
            id_lists[i].append(ids)
    out = []
    for s, xs, ids in zip(scans, xy_lists, id_lists):
        xy = np.concatenate(xs, axis=0) if xs else np.zeros((0, 2))
        ii = np.concatenate(ids) if ids else np.zeros(0, dtype=np.int64)
        out.append(LabelledScan(s, xy, ii))
    return out


def read_positive(path: str) -> List[LabelledScan]:
    """A ``positive_*_extracted.bag``: scans with their *leg* positions (``xy``, ids = -1)."""
    return read_labelled(path, POSITIVE_SCAN_TOPIC, POSITIVE_LABEL_TOPIC, assign="order")


def read_negative(path: str, topics: Sequence[str] = NEGATIVE_SCAN_TOPICS) -> List[LabelledScan]:
    """``negative_2.bag``: scans of the three lasers, none with a person."""
    return [LabelledScan(s) for s in read_scans(path, list(topics))]


def read_evaluation(root: Optional[str] = None, path: Optional[str] = None) -> List[LabelledScan]:
    """general_tracking_moving_1 (unzipped to a temporary folder): all 873 scans + GT people.

    **Evaluation only.** Restrict detections and GT to :data:`EVAL_FOV_DEG`
    (:func:`.metrics.bearing_mask`).
    """
    return read_labelled(path or real_path(EVAL_BAG, root=root), EVAL_SCAN_TOPIC, EVAL_GT_TOPIC, assign="latest_before")


def legs_to_people(legs_xy: Any, max_leg_distance: float = 0.6) -> np.ndarray:
    """Person centres from leg positions (M, 2): greedy pairing of mutually closest legs.

    Legs closer than ``max_leg_distance`` are paired (closest pairs first) and replaced by their
    midpoint; an unpaired leg is a person on its own (the other leg occluded). A heuristic for
    training targets from the leg-labelled bags; loops over legs (a handful per scan).
    """
    legs = np.asarray(legs_xy, dtype=np.float64).reshape(-1, 2)
    m = len(legs)
    if m < 2:
        return legs.copy()
    d = np.hypot(legs[:, None, 0] - legs[None, :, 0], legs[:, None, 1] - legs[None, :, 1])
    d[np.tril_indices(m)] = np.inf
    used = np.zeros(m, dtype=bool)
    people = []
    for flat in np.argsort(d, axis=None):
        i, j = divmod(int(flat), m)
        if not np.isfinite(d[i, j]) or d[i, j] > max_leg_distance:
            break
        if used[i] or used[j]:
            continue
        used[i] = used[j] = True
        people.append(0.5 * (legs[i] + legs[j]))
    people.extend(legs[~used])
    return np.asarray(people, dtype=np.float64).reshape(-1, 2)


def static_background(scans: Sequence[Scan], tolerance: float = 0.05, min_stable: float = 0.9,
                      min_static_share: float = 0.5) -> np.ndarray:
    """Beams that hit the static scene, for scans of a *stationary* scanner: (T, N) bool.

    A beam's background range is its median over the recording; the beam is *stable* if it is
    within ``tolerance`` (m) of that median in at least ``min_stable`` of the scans (walls and
    furniture; a beam swept by walking people is not; scans without a return on the beam are not
    counted). A stable beam is background in a scan when
    its range there is within ``tolerance`` of the median. Such points are certain negatives
    (nobody stands still on one beam for 90 % of a recording in the leg_tracker bags), which the
    authors' bearing-window labels leave unsupervised outside +-15 deg.

    Raises ValueError when fewer than ``min_static_share`` of the beams are stable (the scanner
    moved, the median is no background) or the scans differ in beam count.
    """
    if not scans:
        return np.zeros((0, 0), dtype=bool)
    if len({len(s.ranges) for s in scans}) != 1:
        raise ValueError("static_background needs scans with one beam count")
    r = np.stack([np.asarray(s.ranges, dtype=np.float64) for s in scans])
    ok = np.isfinite(r) & (r > 0)
    r = np.where(ok, r, np.nan)
    with warnings.catch_warnings():  # beams without any return: "All-NaN slice"
        warnings.simplefilter("ignore", RuntimeWarning)
        med = np.nanmedian(r, axis=0)
    near = ok & (np.abs(r - med[None]) < tolerance)
    returns = ok.mean(axis=0) >= 0.5
    stable = returns & (near.sum(axis=0) >= min_stable * np.maximum(1, ok.sum(axis=0)))
    share = stable.sum() / max(1, returns.sum())
    if share < min_static_share:
        raise ValueError("only %.0f%% of the beams with returns are stable: the scanner is not stationary"
                         % (100 * share))
    return near & stable[None]


def _yaw(q: Any) -> float:
    return float(np.arctan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z)))


def laser_poses(path: str, scans: Sequence[Scan], fixed_frame: str = "odom") -> Tuple[np.ndarray, str]:
    """``(poses (T, 3), source)``: :func:`scan_poses` from the bag's tf, or, when the bag's tf does not
    reach ``fixed_frame`` (the training bags have none), scan-matching odometry of the scans
    themselves (perception/scan_odometry.py)."""
    try:
        return scan_poses(path, scans, fixed_frame), "the bag's %s tf" % fixed_frame
    except KeyError:
        from social_active_perception.perception.scan_odometry import odometry_poses

        return odometry_poses(list(scans))[0], "scan-matching odometry (no %s tf in the bag)" % fixed_frame


def scan_poses(path: str, scans: Sequence[Scan], fixed_frame: str = "odom") -> np.ndarray:
    """Planar pose ``(x, y, yaw)`` of each scan's frame in ``fixed_frame`` at its stamp: (T, 3).

    From the bag's ``/tf`` (and ``/tf_static`` if present): the chain of transforms from the scan
    frame up to ``fixed_frame``; each link is taken at the sample nearest the scan stamp (the bags'
    odometry runs at ~100 Hz). Raises KeyError when the chain does not reach ``fixed_frame``.
    """
    topics = [t for t in ("/tf", "/tf_static") if t in bag_topics(path)]
    if "/tf" not in topics:
        raise KeyError("no /tf in %s" % path)
    links: Dict[str, Tuple[str, List[float], List[Tuple[float, float, float]]]] = {}
    for _, _, _, msg in read_messages(path, topics):
        for tr in msg.transforms:
            parent = tr.header.frame_id.strip("/")
            child = tr.child_frame_id.strip("/")
            entry = links.setdefault(child, (parent, [], []))
            entry[1].append(_stamp(tr.header))
            entry[2].append((tr.transform.translation.x, tr.transform.translation.y, _yaw(tr.transform.rotation)))
    series = {c: (p, np.asarray(ts), np.asarray(v)) for c, (p, ts, v) in links.items()}
    out = np.zeros((len(scans), 3))
    for k, s in enumerate(scans):
        frame = s.frame_id.strip("/")
        x, y, yaw = 0.0, 0.0, 0.0  # pose of the scan frame in `frame`
        seen = set()
        while frame != fixed_frame:
            if frame not in series or frame in seen:
                raise KeyError("no tf chain from %s to %s in %s" % (s.frame_id, fixed_frame, path))
            seen.add(frame)
            parent, ts, vals = series[frame]
            j = int(np.argmin(np.abs(ts - s.stamp))) if ts.size > 1 else 0
            px, py, pyaw = vals[j]
            c, sn = np.cos(pyaw), np.sin(pyaw)
            x, y, yaw = px + c * x - sn * y, py + sn * x + c * y, pyaw + yaw
            frame = parent
        out[k] = (x, y, yaw)
    return out
