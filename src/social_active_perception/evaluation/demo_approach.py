"""The demo's approach table: LIKELY share of the points on each person vs laser-person distance.

Issue 7's "done means" (thesis 6.3, qualitative evaluation): as the robot approaches people, the
template classifier's points on them turn from UNDEFINED to LIKELY. ``make demo`` measures it on its
own bag after the run (offline, no ROS master):

- every ``scan_likely`` / ``scan_undefined`` pair (same header stamp) is turned into points in the
  laser frame (``base_laser_link``) and moved into ``map`` with the bag's ``/tf`` + ``/tf_static`` at
  the scan stamp (the simulator's ``map -> odom`` is its localisation estimate: exact with the
  default ``config/sim.yaml``);
- the ground truth ``sim/people`` message nearest the scan stamp gives each person's body centre
  in ``map``;
- per (scan, person): the LIKELY and UNDEFINED points within ``radius`` (default 0.3 m) of the
  centre and the laser-person distance;
- pooled into distance bands ``[lo, hi)`` (default ``>4, 3-4, 2-3, 1-2, <1`` m, far to near):
  LIKELY share = LIKELY / (LIKELY + UNDEFINED) points, per person and overall.

A point within ``radius`` of two people counts for both. A person out of the field of view or
occluded contributes a pair without points (``pairs`` vs ``pairs_with_points``).

The pure part (:func:`pair_counts`, :func:`approach_table`) takes arrays; :func:`read_demo_bag`
reads a bag with ``rosbags`` (not rospy, so this module stays in the ROS-free core). Also a command:
``python -m social_active_perception.evaluation.demo_approach runs/<ts>/demo.bag [--plot out.png]``.
"""
from __future__ import annotations

import argparse
import io
import json
import sys
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Sequence

import numpy as np

from social_active_perception.io_utils import atomic_write_bytes
from social_active_perception.perception.window import laser_to_map, ranges_to_points

DEFAULT_RADIUS = 0.3
"""m: a point within this distance of a person's body centre is "on the person"."""
DEFAULT_EDGES = (1.0, 2.0, 3.0, 4.0)
"""m: band edges; bands are ``[edge_i, edge_i+1)`` plus below the first and from the last on."""
LIKELY_TOPIC = "scan_likely"
UNDEFINED_TOPIC = "scan_undefined"
PEOPLE_TOPIC = "sim/people"


@dataclass
class ScanObservation:
    """One classified scan with what is needed to place it: laser pose in ``map`` and the people.

    ``likely`` / ``undefined``: (K, 2) points in the laser frame; ``laser_pose``: (x, y, yaw) of the
    laser frame in ``map``; ``people``: (P, 2) body centres in ``map`` with their ``ids`` (P,).
    """

    stamp: float
    laser_pose: np.ndarray
    likely: np.ndarray
    undefined: np.ndarray
    people: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    ids: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))


# --------------------------------------------------------------------------- pure computation


def band_labels(edges: Sequence[float] = DEFAULT_EDGES) -> List[str]:
    """Labels of the bands, far to near: ``(1, 2, 3, 4)`` -> ``['>4', '3-4', '2-3', '1-2', '<1']``."""
    e = [float(x) for x in edges]
    if not e or any(b <= a for a, b in zip(e, e[1:])) or e[0] <= 0:
        raise ValueError("band edges must be positive and strictly increasing, got %r" % (edges,))
    near_to_far = ["<%g" % e[0]] + ["%g-%g" % (a, b) for a, b in zip(e, e[1:])] + [">%g" % e[-1]]
    return near_to_far[::-1]


def band_index(distances: Any, edges: Sequence[float] = DEFAULT_EDGES) -> np.ndarray:
    """Index into :func:`band_labels` (far to near) of each distance; a distance on an edge belongs
    to the farther band (``[lo, hi)``)."""
    d = np.asarray(distances, dtype=float).reshape(-1)
    near_index = np.searchsorted(np.asarray(edges, dtype=float), d, side="right")  # 0 = nearest band
    return len(edges) - near_index


def count_near(points_map: np.ndarray, people: np.ndarray, radius: float = DEFAULT_RADIUS) -> np.ndarray:
    """(P,) number of points (K, 2) within ``radius`` (inclusive) of each person (P, 2); all in ``map``."""
    p = np.asarray(points_map, dtype=float).reshape(-1, 2)
    c = np.asarray(people, dtype=float).reshape(-1, 2)
    if p.shape[0] == 0 or c.shape[0] == 0:
        return np.zeros(c.shape[0], dtype=np.int64)
    d2 = np.sum((c[:, None, :] - p[None, :, :]) ** 2, axis=-1)
    return np.count_nonzero(d2 <= radius * radius, axis=1).astype(np.int64)


def pair_counts(observations: Sequence[ScanObservation], radius: float = DEFAULT_RADIUS) -> Dict[str, np.ndarray]:
    """One row per (scan, person): ``stamp``, ``id``, ``distance`` (laser origin to body centre, m),
    ``likely`` and ``undefined`` (points within ``radius``)."""
    cols: Dict[str, List[np.ndarray]] = {"stamp": [], "id": [], "distance": [], "likely": [], "undefined": []}
    for ob in observations:
        people = np.asarray(ob.people, dtype=float).reshape(-1, 2)
        if people.shape[0] == 0:
            continue
        pose = np.asarray(ob.laser_pose, dtype=float).reshape(3)
        cols["stamp"].append(np.full(people.shape[0], float(ob.stamp)))
        cols["id"].append(np.asarray(ob.ids, dtype=np.int64).reshape(-1))
        cols["distance"].append(np.hypot(people[:, 0] - pose[0], people[:, 1] - pose[1]))
        cols["likely"].append(count_near(laser_to_map(ob.likely, pose), people, radius))
        cols["undefined"].append(count_near(laser_to_map(ob.undefined, pose), people, radius))
    dtypes = {"stamp": float, "id": np.int64, "distance": float, "likely": np.int64, "undefined": np.int64}
    return {k: (np.concatenate(v).astype(dtypes[k]) if v else np.zeros(0, dtype=dtypes[k])) for k, v in cols.items()}


def _share(likely: int, undefined: int) -> Optional[float]:
    total = likely + undefined
    return None if total == 0 else round(float(likely) / float(total), 4)


def _bands(rows: Dict[str, np.ndarray], mask: np.ndarray, edges: Sequence[float]) -> List[Dict[str, Any]]:
    labels = band_labels(edges)
    b = band_index(rows["distance"][mask], edges)
    lk = rows["likely"][mask]
    un = rows["undefined"][mask]
    out = []
    for i, label in enumerate(labels):
        sel = b == i
        n_l, n_u = int(lk[sel].sum()), int(un[sel].sum())
        out.append({"band": label, "pairs": int(sel.sum()), "pairs_with_points": int(np.count_nonzero((lk + un)[sel])),
                    "likely": n_l, "undefined": n_u, "likely_share": _share(n_l, n_u)})
    return out


def trend(bands: Sequence[Dict[str, Any]]) -> Dict[str, Any]:
    """Farthest and nearest band with points (bands far to near), their LIKELY shares, the change
    and whether the share never falls from one band with points to the next nearer one."""
    shares = [(b["band"], b["likely_share"]) for b in bands if b["likely_share"] is not None]
    if not shares:
        return {"farthest_band": None, "nearest_band": None, "share_change": None, "rises": False, "monotonic": False}
    change = round(shares[-1][1] - shares[0][1], 4)
    return {"farthest_band": shares[0][0], "nearest_band": shares[-1][0], "share_change": change,
            "rises": bool(len(shares) > 1 and change > 0),
            "monotonic": bool(len(shares) > 1 and all(b >= a for (_, a), (_, b) in zip(shares, shares[1:])))}


def approach_table(observations: Sequence[ScanObservation], radius: float = DEFAULT_RADIUS,
                   edges: Sequence[float] = DEFAULT_EDGES) -> Dict[str, Any]:
    """The approach table (JSON-ready): ``overall`` and ``per_person`` (by id) lists of bands far to
    near with ``pairs``, ``pairs_with_points``, ``likely``, ``undefined``, ``likely_share`` (None
    without points), plus the :func:`trend` of each."""
    rows = pair_counts(observations, radius)
    everyone = np.ones(rows["id"].shape[0], dtype=bool)
    overall = _bands(rows, everyone, edges)
    per_person = {}
    for pid in sorted(set(rows["id"].tolist())):
        bands = _bands(rows, rows["id"] == pid, edges)
        per_person[str(pid)] = {"bands": bands, "trend": trend(bands),
                                "min_distance_m": round(float(rows["distance"][rows["id"] == pid].min()), 3)}
    return {"radius_m": float(radius), "band_edges_m": [float(e) for e in edges], "bands": band_labels(edges),
            "scans": len(observations), "pairs": int(everyone.sum()), "overall": overall, "trend": trend(overall),
            "per_person": per_person}


def format_table(table: Dict[str, Any]) -> str:
    """Plain-text table: one line per band (far to near) with LIKELY / UNDEFINED points and the LIKELY
    share, overall and for each person."""
    def share(b: Dict[str, Any]) -> str:
        return "   -  " if b["likely_share"] is None else "%5.1f%%" % (100.0 * b["likely_share"])

    lines = ["approach: points within %.2f m of each ground-truth person, %d scans, distance bands (m) far -> near"
             % (table["radius_m"], table["scans"])]
    lines.append("  %-8s %s" % ("who", " ".join("%-22s" % b for b in table["bands"])))
    groups = [("overall", table["overall"], table["trend"])]
    groups += [("gt %s" % k, v["bands"], v["trend"]) for k, v in table["per_person"].items()]
    for name, bands, tr in groups:
        cells = " ".join("%-22s" % ("%s L%d/U%d" % (share(b), b["likely"], b["undefined"])) for b in bands)
        change = "" if tr["share_change"] is None else " change %+.1f pts" % (100.0 * tr["share_change"])
        lines.append("  %-8s %s%s" % (name, cells, change))
    return "\n".join(lines)


def plot_approach(table: Dict[str, Any], path: str) -> str:
    """LIKELY share vs distance band (far to near on x): overall (thick) and each person."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = np.arange(len(table["bands"]))
    fig, ax = plt.subplots(figsize=(7, 4))

    def series(bands):
        return np.array([np.nan if b["likely_share"] is None else b["likely_share"] for b in bands], dtype=float)

    for pid, v in table["per_person"].items():
        ax.plot(x, series(v["bands"]), "o--", lw=1, alpha=0.8, label="gt %s" % pid)
    y = series(table["overall"])
    ax.plot(x, y, "ks-", lw=2.5, label="all people")
    for xi, b in zip(x, table["overall"]):
        if b["likely_share"] is not None:
            ax.annotate("%d pts" % (b["likely"] + b["undefined"]), (xi, b["likely_share"]), textcoords="offset points",
                        xytext=(0, 8), ha="center", fontsize=7)
    ax.set_xticks(x)
    ax.set_xticklabels(table["bands"])
    ax.set_xlabel("laser - person distance (m), far -> near")
    ax.set_ylabel("LIKELY / (LIKELY + UNDEFINED) points")
    ax.set_ylim(-0.05, 1.1)
    ax.set_title("points within %.1f m of a person (%d scans)" % (table["radius_m"], table["scans"]), fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())
    return path


# --------------------------------------------------------------------------- the bag


def _ns(header: Any) -> int:
    return int(header.stamp.sec) * 1000000000 + int(header.stamp.nanosec)


def read_demo_bag(path: str, likely_topic: str = LIKELY_TOPIC, undefined_topic: str = UNDEFINED_TOPIC,
                  people_topic: str = PEOPLE_TOPIC, fixed_frame: str = "map", max_dt: float = 0.25) -> List[ScanObservation]:
    """The demo bag as :class:`ScanObservation` s: LIKELY / UNDEFINED scans paired by header stamp,
    the laser pose in ``fixed_frame`` from the bag's tf at the scan stamp, the ``people_topic``
    message nearest in stamp (scans without one within ``max_dt`` s are left out)."""
    from social_active_perception.perception.dr_spaam.cutouts import scan_angles
    from social_active_perception.perception.dr_spaam.data import Scan, read_messages, scan_poses

    scans: Dict[str, Dict[int, Any]] = {likely_topic: {}, undefined_topic: {}}
    people_t: List[int] = []
    people: List[Any] = []
    for topic, _, _, msg in read_messages(path, [likely_topic, undefined_topic, people_topic]):
        if topic == people_topic:
            xy = np.array([[p.pose.position.x, p.pose.position.y] for p in msg.people], dtype=float).reshape(-1, 2)
            people_t.append(_ns(msg.header))
            people.append((xy, np.array([int(p.id) for p in msg.people], dtype=np.int64)))
        else:
            scans[topic][_ns(msg.header)] = msg
    stamps = sorted(set(scans[likely_topic]) & set(scans[undefined_topic]))
    if not stamps or not people:
        return []
    first = [scans[likely_topic][t] for t in stamps]
    placed = [Scan(stamp=1e-9 * t, bag_time=0.0, frame_id=str(m.header.frame_id), angle_min=float(m.angle_min),
                   angle_increment=float(m.angle_increment), range_min=float(m.range_min),
                   range_max=float(m.range_max), ranges=np.zeros(0, dtype=np.float32)) for t, m in zip(stamps, first)]
    poses = scan_poses(path, placed, fixed_frame=fixed_frame)
    pt = np.asarray(people_t, dtype=np.int64)
    order = np.argsort(pt, kind="stable")
    pt = pt[order]
    out: List[ScanObservation] = []
    for t, pose, lk in zip(stamps, poses, first):
        un = scans[undefined_topic][t]
        j = int(np.clip(np.searchsorted(pt, t), 1, len(pt) - 1)) if len(pt) > 1 else 0
        if len(pt) > 1 and abs(pt[j - 1] - t) <= abs(pt[j] - t):
            j -= 1
        if abs(int(pt[j]) - t) > max_dt * 1e9:
            continue
        xy, ids = people[int(order[j])]
        angles = scan_angles(float(lk.angle_min), float(lk.angle_increment), len(lk.ranges))
        angles_u = scan_angles(float(un.angle_min), float(un.angle_increment), len(un.ranges))
        out.append(ScanObservation(stamp=1e-9 * t, laser_pose=np.asarray(pose, dtype=float),
                                   likely=ranges_to_points(np.asarray(lk.ranges, dtype=float), angles),
                                   undefined=ranges_to_points(np.asarray(un.ranges, dtype=float), angles_u),
                                   people=xy, ids=ids))
    return out


def bag_approach_table(path: str, radius: float = DEFAULT_RADIUS, edges: Sequence[float] = DEFAULT_EDGES) -> Dict[str, Any]:
    """:func:`approach_table` of a demo bag (:func:`read_demo_bag`)."""
    table = approach_table(read_demo_bag(path), radius, edges)
    table["bag"] = str(path)
    return table


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(description="The approach table of a `make demo` bag (LIKELY share vs distance).")
    ap.add_argument("bag", help="runs/<timestamp>/demo.bag")
    ap.add_argument("--radius", type=float, default=DEFAULT_RADIUS, help="m around each person (default 0.3)")
    ap.add_argument("--edges", default=",".join("%g" % e for e in DEFAULT_EDGES), help="band edges in m (default 1,2,3,4)")
    ap.add_argument("--plot", default="", help="write the plot (PNG) here")
    ap.add_argument("--json", action="store_true", help="print the table as JSON")
    args = ap.parse_args(argv)
    table = bag_approach_table(args.bag, args.radius, [float(e) for e in args.edges.split(",") if e.strip()])
    print(json.dumps(table, indent=2) if args.json else format_table(table))
    if args.plot:
        print("plot: %s" % plot_approach(table, args.plot))
    return 0


if __name__ == "__main__":
    sys.exit(main())
