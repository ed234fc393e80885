"""Evaluation protocols of the person detector (ROS-free): pipelines, real bag, simulated scenes.

Pipelines (:class:`Pipeline`), all on one scan in its own frame:

- ``dr_spaam``: the detector on the raw scan ("DR-SPAAM only", thesis 4.4);
- ``hybrid``: the template leg classifier (preset ``thesis`` or ``adaptive``) and the detector on
  its ``scan_likely`` ("pre-processing + DR-SPAAM", the thesis' choice);
- ``template``: the classifier alone, LIKELY group centres with their Eq 4.5 score divided by the
  template's peak as confidence;
- ``gated`` (beyond the thesis, late fusion): the detector on the raw scan, keeping only the
  detections with a LIKELY or UNDEFINED beam of the classifier within ``fusion.GATE_RADIUS``; the
  classifier vetoes detections on what it rejects (walls, big segments) instead of blanking the
  detector's input, so DR-SPAAM keeps the context of the whole scan;
- ``veto`` (beyond the thesis, late fusion, conservative): the detector on the raw scan, dropping
  only the detections whose every valid beam within ``fusion.GATE_RADIUS`` lies on a classifier group
  longer than ``fusion.VETO_EXTENT`` (walls, counters, long furniture: no person's legs).

Protocols:

- real, hand-annotated ``general_tracking_moving_1`` (:func:`evaluate_real_bag`): every scan is
  run in order (DR-SPAAM's memory), detections and ground truth are restricted to the annotated
  bearing window -80..+12 deg (:data:`.data.EVAL_FOV_DEG`; a scan without annotation there has
  nobody there);
- simulated episodes (:func:`sim_episodes`): consecutive 10 Hz scans of a world with seeds
  >= :data:`.sim_scans.EVAL_SEED_BASE` (never used for training); every ``eval_every``-th scan
  is scored. Ground truth = people within ``max_range`` (8 m) hit by at least ``min_beams`` (3)
  beams (:func:`.sim_scans.visible_people`); every other person is a *don't care*: detections
  within ``radius`` of one are dropped before matching.

Scores: AP at 0.3 / 0.5 m (:func:`.metrics.evaluate_ap`) and, as thesis Tables 4.1 / 4.2,
precision / recall / accuracy of the detections with confidence >= ``conf_thresh`` (0.35) matched
within 0.5 m, TN = 0 (:func:`.metrics.confusion`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from social_active_perception.perception.pipeline import PerceptionPipeline, PipelineConfig

from . import metrics

CONF_THRESH = 0.35
"""Thesis: detections published by the node need this confidence."""
TABLE_RADIUS = 0.5
"""Association radius (m) of the thesis-style tables."""
PIPELINE_KINDS = ("dr_spaam", "hybrid", "template", "gated", "veto")


def Pipeline(kind: str, detector: Any = None, classifier: str = "thesis") -> PerceptionPipeline:
    """The :class:`..pipeline.PerceptionPipeline` of a report pipeline kind (see the module docstring)
    around an already-built ``detector`` (shared between the kinds); ``kind`` in :data:`PIPELINE_KINDS`."""
    if kind not in PIPELINE_KINDS:
        raise ValueError("pipeline must be one of %s, got %r" % (", ".join(PIPELINE_KINDS), kind))
    if kind != "template" and detector is None:
        raise ValueError("pipeline %s needs a detector" % kind)
    name = "dr_spaam" if kind == "dr_spaam" else "%s_%s" % (kind, classifier)
    overrides = {"classifier": classifier} if kind == "dr_spaam" else None
    return PerceptionPipeline.from_config(name, overrides=overrides, detector=detector)


def StaticScenePipeline(inner: PerceptionPipeline, config: Any = None) -> PerceptionPipeline:
    """``inner`` with the static-scene stage on (same detector object), named ``<inner>+static``.

    Needs the scan frame's pose in a fixed frame before every call (``set_pose``): on a bag, from
    its ``/tf`` (:func:`.data.scan_poses`)."""
    scene = dict(vars(config)) if config is not None and not isinstance(config, dict) else dict(config or {})
    cfg = inner.config.as_dict()
    cfg.update(name=inner.name + "+static", static_scene=dict(scene, enabled=True))
    return PerceptionPipeline(PipelineConfig(**cfg), detector=inner.detector)


def apply_fov(xy: Any, conf: Any, fov_deg: Optional[Tuple[float, float]]) -> Tuple[np.ndarray, np.ndarray]:
    """Detections restricted to a bearing window (deg; None keeps all)."""
    p = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    c = np.asarray(conf, dtype=np.float64).reshape(-1)
    m = metrics.bearing_mask(p, fov_deg)
    return p[m], c[m]


def drop_dont_care(xy: np.ndarray, conf: np.ndarray, ignore_xy: Any, radius: float) -> Tuple[np.ndarray, np.ndarray]:
    """Remove detections within ``radius`` of a don't-care person."""
    ig = np.asarray(ignore_xy, dtype=np.float64).reshape(-1, 2)
    if len(ig) == 0 or len(xy) == 0:
        return xy, conf
    d = np.hypot(xy[:, None, 0] - ig[None, :, 0], xy[:, None, 1] - ig[None, :, 1]).min(axis=1)
    keep = d > radius
    return xy[keep], conf[keep]


@dataclass
class Scored:
    """Per-scored-scan detections and ground truth of one pipeline on one data set."""

    dets: List[np.ndarray] = field(default_factory=list)
    confs: List[np.ndarray] = field(default_factory=list)
    gts: List[np.ndarray] = field(default_factory=list)

    def select(self, first: int, last: int) -> Scored:
        """The scans ``first`` .. ``last`` (inclusive) only."""
        return Scored(self.dets[first:last + 1], self.confs[first:last + 1], self.gts[first:last + 1])

    def summary(self, conf_thresh: float = CONF_THRESH) -> Dict[str, Any]:
        out: Dict[str, Any] = {"scans": len(self.gts), "gt": int(sum(len(g) for g in self.gts))}
        if out["gt"]:
            ap = metrics.evaluate_ap(self.dets, self.confs, self.gts)
            out.update({"ap_0.3": ap["ap_0.3"], "ap_0.5": ap["ap_0.5"], "curve_0.5": ap["curve_0.5"],
                        "peak_f1_0.5": ap["peak_f1_0.5"], "voc_ap_0.3": ap["voc_ap_0.3"], "voc_ap_0.5": ap["voc_ap_0.5"]})
        else:
            out.update({"ap_0.3": float("nan"), "ap_0.5": float("nan"), "voc_ap_0.3": float("nan"),
                        "voc_ap_0.5": float("nan")})
        cm = metrics.confusion(self.dets, self.confs, self.gts, radius=TABLE_RADIUS, threshold=conf_thresh)
        out["table"] = cm.as_dict()
        out["fp_per_scan"] = cm.fp / max(1, len(self.gts))
        return out


# --------------------------------------------------------------------------- real bag
SPANS = ("whole", "annotated")
"""Real-bag protocols: every scan, or only the scans from the first to the last annotated one."""


def annotated_span(items: Sequence[Any], fov_deg: Optional[Tuple[float, float]] = None) -> Tuple[int, int]:
    """Indices of the first and last item with a ground-truth person inside ``fov_deg`` (the
    ``--span annotated`` protocol: outside it the bag has no annotation at all). ValueError if none."""
    has = [bool(metrics.bearing_mask(np.asarray(it.xy, dtype=np.float64).reshape(-1, 2), fov_deg).any()) for it in items]
    idx = np.flatnonzero(has)
    if idx.size == 0:
        raise ValueError("no annotated person in the bag (window %s)" % (fov_deg,))
    return int(idx[0]), int(idx[-1])


def evaluate_real_bag(pipelines: Sequence[Any], items: Sequence[Any],
                      fov_deg: Optional[Tuple[float, float]] = None,
                      poses: Optional[np.ndarray] = None) -> Dict[str, Scored]:
    """Run every pipeline over the labelled scans ``items`` (:class:`.data.LabelledScan`, in order).

    ``fov_deg``: restrict detections and ground truth to this bearing window (the benchmark's
    -80..+12 deg for general_tracking_moving_1). ``poses`` (T, 3): the scan frame's pose in a
    fixed frame per item, given to pipelines that need it (:class:`StaticScenePipeline`).
    """
    out: Dict[str, Scored] = {}
    for p in pipelines:
        if p.needs_pose and poses is None:
            raise ValueError("pipeline %s needs the scan poses" % p.name)
        p.reset()
        sc = Scored()
        for k, it in enumerate(items):  # loop over scans
            s = it.scan
            p.set_pose(None if poses is None else poses[k], s.stamp)
            xy, conf = p(s.ranges, s.angles, s.range_min, s.range_max)
            xy, conf = apply_fov(xy, conf, fov_deg)
            g = np.asarray(it.xy, dtype=np.float64).reshape(-1, 2)
            g = g[metrics.bearing_mask(g, fov_deg)]
            sc.dets.append(xy)
            sc.confs.append(conf)
            sc.gts.append(g)
        out[p.name] = sc
    return out


# --------------------------------------------------------------------------- simulated scenes
@dataclass
class Frame:
    ranges: np.ndarray
    scored: bool
    gt: np.ndarray
    ignore: np.ndarray
    stamp: float = 0.0
    pose: Optional[np.ndarray] = None  # laser pose [x, y, yaw] in map (the pipelines' fixed frame here)


@dataclass
class Episode:
    """Consecutive scans of one simulated scanner (10 Hz)."""

    world: str
    seed: int
    angles: np.ndarray
    range_min: float
    range_max: float
    frames: List[Frame]


def sim_episodes(
    world: str,
    seeds: Sequence[int],
    duration: float = 10.0,
    eval_every: int = 5,
    warmup: int = 5,
    pose: str = "start",
    rng: Optional[np.random.Generator] = None,
    layout: str = "tiago",
    min_beams: int = 3,
    max_range: float = 8.0,
    noise_model: Optional[str] = None,
    people_model: Optional[str] = None,
) -> List[Episode]:
    """One episode per seed: the robot stands at the world's start (``pose="start"``, as thesis
    4.4) or at a random free pose near a person (``"random"``); people move. Scans every 0.1 s;
    every ``eval_every``-th scan after ``warmup`` is scored."""
    from social_active_perception.sim.simulator import Simulator

    from . import sim_scans

    rng = rng or np.random.default_rng(0)
    out: List[Episode] = []
    for seed in seeds:
        sim = Simulator.from_world(world, config=sim_scans.sim_config(layout, noise_model=noise_model,
                                                                      people_model=people_model), seed=int(seed))
        cfg = sim.laser.config
        if pose == "random":
            for _ in range(int(rng.integers(0, 40))):
                sim.step()
            p = sim_scans.sample_robot_pose(sim, rng, near_person_prob=0.8)
            if p is not None:
                sim.teleport(*p)
        angles = cfg.angles()
        steps = max(1, int(round(cfg.scan_time / sim.config.dt)))
        frames: List[Frame] = []
        n_scans = int(round(duration / cfg.scan_time))
        for k in range(n_scans):
            if k:
                for _ in range(steps):
                    sim.step(cmd_v=0.0, cmd_w=0.0)
            r = sim.scan()
            scored = k >= warmup and (k - warmup) % eval_every == 0
            gt = ignore = np.zeros((0, 2))
            if scored:
                centres, legs, radii = sim_scans.people_in_laser_frame(sim)
                beams = sim_scans.visible_people(r, angles, legs, radii, bodies=sim_scans.bodies_in_laser_frame(sim))
                ok = (beams >= min_beams) & (np.hypot(centres[:, 0], centres[:, 1]) <= max_range)
                gt, ignore = centres[ok], centres[~ok]
            frames.append(Frame(r, scored, gt, ignore, float(sim.time), sim.laser_pose().copy()))
        out.append(Episode(world, int(seed), angles, float(cfg.range_min), float(cfg.range_max), frames))
    return out


def evaluate_episodes(pipelines: Sequence[PerceptionPipeline], episodes: Sequence[Episode],
                      dont_care_radius: float = TABLE_RADIUS) -> Dict[str, Scored]:
    """Run every pipeline over every episode (memory reset per episode), score the scored frames."""
    out: Dict[str, Scored] = {}
    for p in pipelines:
        sc = Scored()
        for ep in episodes:
            p.reset()
            for f in ep.frames:  # loop over scans
                p.set_pose(f.pose, f.stamp)
                xy, conf = p(f.ranges, ep.angles, ep.range_min, ep.range_max)
                if not f.scored:
                    continue
                xy, conf = drop_dont_care(np.asarray(xy).reshape(-1, 2), np.asarray(conf).reshape(-1),
                                          f.ignore, dont_care_radius)
                sc.dets.append(xy)
                sc.confs.append(conf)
                sc.gts.append(f.gt)
        out[p.name] = sc
    return out


def timing(p: PerceptionPipeline) -> Dict[str, float]:
    """Mean / median ms per scan of the detector and the classifier of a pipeline (so far)."""
    def stats(v: List[float]) -> Tuple[float, float]:
        v = [x for x in v if x > 0.0]  # a stage that did not run this scan measured ~0
        return (float(np.mean(v)), float(np.median(v))) if v else (math.nan, math.nan)

    dm, dmed = stats(p.ms["detector"])
    cm, cmed = stats(p.ms["classifier"])
    return {"detector_mean": dm, "detector_median": dmed, "classifier_mean": cm, "classifier_median": cmed}


# --------------------------------------------------------------------------- leg-like clutter
CLUTTER_CLASSES: Dict[str, Tuple[str, ...]] = {
    "cone": ("cone",),
    "table_leg": ("leg_table", "leg_desk", "round_table"),
    "bin": ("bin", "square_bin"),
    "chair_leg": ("leg_chair", "stool", "bar_stool", "office_chair", "leg_bench"),
    "pole": ("pole", "stanchion"),
}
"""Obstacle kinds (sim/world.py) grouped into the leg-like clutter classes the clutter protocol scores."""
CLUTTER_RADIUS = 0.3
"""m: a published detection this close to a clutter part (and not within 0.5 m of a person) is a false
person on that part."""


@dataclass
class ClutterFrame:
    ranges: np.ndarray
    stamp: float
    pose: np.ndarray
    parts: np.ndarray  # (Q, 2) visible clutter parts in the laser frame
    classes: List[str]  # (Q,) their clutter class
    people: np.ndarray  # (P, 2) every person (laser frame)
    scored: bool
    grid: Any = None  # the world's occupancy grid (map frame), for pipelines with the map prior


def clutter_episodes(worlds: Sequence[Any], rng: np.random.Generator, layout: str = "tiago", scans: int = 12,
                     warmup: int = 3, poses_per_world: int = 3, max_range: float = 6.0,
                     noise_model: Optional[str] = None, people_model: Optional[str] = None) -> List[List[ClutterFrame]]:
    """Per world and pose: ``scans`` 10 Hz scans of a robot standing 1-``max_range`` m from a random
    leg-like clutter part (in its field of view), the first ``warmup`` unscored. A part is visible in a
    scan when at least 2 beams end within 0.1 m of it (and it is <= 8 m away)."""
    from social_active_perception.sim.simulator import Simulator

    from . import sim_scans

    kinds = {k: c for c, ks in CLUTTER_CLASSES.items() for k in ks}
    out: List[List[ClutterFrame]] = []
    for w in worlds:
        parts, classes = [], []
        for o in getattr(w, "obstacles", []):
            if o.kind in kinds:
                for q in o.laser_parts():
                    parts.append(np.asarray(q.center, dtype=np.float64))
                    classes.append(kinds[o.kind])
        if not parts:
            continue
        parts_map = np.asarray(parts)
        sim = Simulator(w, sim_scans.sim_config(layout, noise_model=noise_model, people_model=people_model),
                        seed=int(rng.integers(0, 2 ** 31)))
        grid = sim.occupancy_grid()
        cfg = sim.laser.config
        angles = cfg.angles()
        fov = cfg.angle_max - cfg.angle_min
        for _ in range(poses_per_world):
            pose = None
            for _t in range(60):  # a free pose looking at a random part
                target = parts_map[int(rng.integers(len(parts_map)))]
                d, b = rng.uniform(1.0, max_range), rng.uniform(-math.pi, math.pi)
                p = target + d * np.array([math.cos(b), math.sin(b)])
                if w.clearance(p[None])[0] < 0.4 or not w.line_of_sight(p[None], target[None])[0]:
                    continue
                yaw = math.atan2(target[1] - p[1], target[0] - p[0]) + rng.uniform(-0.3, 0.3) * min(fov, math.pi)
                pose = np.array([p[0], p[1], yaw])
                break
            if pose is None:
                continue
            sim.teleport(*pose)
            frames: List[ClutterFrame] = []
            steps = max(1, int(round(cfg.scan_time / sim.config.dt)))
            for k in range(scans):
                if k:
                    for _s in range(steps):
                        sim.step(cmd_v=0.0, cmd_w=0.0)
                r = sim.scan()
                lp = sim.laser_pose()
                pl = sim_scans.to_laser_frame(parts_map, lp)
                ok = np.isfinite(r)
                pts = np.stack([r[ok] * np.cos(angles[ok]), r[ok] * np.sin(angles[ok])], 1)
                near = np.zeros(len(pl), dtype=int)
                if len(pts):
                    dd = np.hypot(pl[:, None, 0] - pts[None, :, 0], pl[:, None, 1] - pts[None, :, 1])
                    near = (dd < 0.1).sum(axis=1)
                vis = (near >= 2) & (np.hypot(pl[:, 0], pl[:, 1]) <= 8.0)
                centres, _, _ = sim_scans.people_in_laser_frame(sim)
                frames.append(ClutterFrame(r, float(sim.time), lp.copy(), pl[vis], [c for c, v in zip(classes, vis) if v],
                                           centres, k >= warmup, grid))
            out.append(frames)
    return out


def clutter_near(det: Any, f: ClutterFrame) -> Dict[str, np.ndarray]:
    """Per clutter class visible in scan ``f``: (K,) bool over the detections ``det`` (K, 2), laser
    frame, that lie within :data:`CLUTTER_RADIUS` of a visible part of the class and not within 0.5 m
    of a person (the rule of :func:`clutter_counts`)."""
    det = np.asarray(det, dtype=np.float64).reshape(-1, 2)
    free = np.ones(len(det), dtype=bool)
    if len(det) and len(f.people):
        dp = np.hypot(det[:, None, 0] - f.people[None, :, 0], det[:, None, 1] - f.people[None, :, 1])
        free = dp.min(axis=1) > 0.5
    out = {}
    for c in set(f.classes):
        q = f.parts[[k for k, cc in enumerate(f.classes) if cc == c]]
        d = np.hypot(q[:, None, 0] - det[None, :, 0], q[:, None, 1] - det[None, :, 1])
        out[c] = free & (d <= CLUTTER_RADIUS).any(axis=0)
    return out


def clutter_counts(people: Sequence[Sequence[np.ndarray]], episodes: Sequence[Sequence[ClutterFrame]]
                   ) -> Dict[str, Dict[str, Any]]:
    """Per clutter class: ``trials`` (scored scans in which a part of the class is visible) and ``false``
    (of those, scans with a published person -- ``people[i][k]`` (K, 2), laser frame, of episode ``i``,
    scan ``k`` -- within :data:`CLUTTER_RADIUS` of such a part and not within 0.5 m of a person):
    ``{class: {"trials", "false", "share"}}`` (share NaN without trials)."""
    counts = {c: [0, 0] for c in CLUTTER_CLASSES}
    for dets, ep in zip(people, episodes):
        for det, f in zip(dets, ep):
            if not f.scored or not f.classes:
                continue
            for c, near in clutter_near(det, f).items():
                counts[c][0] += 1
                counts[c][1] += int(near.any())
    return {c: {"trials": n, "false": k, "share": (k / n if n else float("nan"))} for c, (n, k) in counts.items()}


def evaluate_clutter(pipelines: Sequence[PerceptionPipeline], episodes: Sequence[Sequence[ClutterFrame]],
                     layout_angles: np.ndarray, range_min: float, range_max: float) -> Dict[str, Dict[str, Any]]:
    """:func:`clutter_counts` of each pipeline's published people (confidence >= its threshold; the map
    prior sees the episode's grid): ``{name: {class: {"trials", "false", "share"}}}``."""
    out: Dict[str, Dict[str, Any]] = {}
    for p in pipelines:
        people: List[List[np.ndarray]] = []
        for ep in episodes:
            p.reset()
            p.set_map(ep[0].grid if ep else None)
            people.append([p.process(f.ranges, layout_angles, range_min, range_max, f.stamp, f.pose, f.pose,
                                     points=False).people_xy for f in ep])  # loop over scans
        out[p.name] = clutter_counts(people, episodes)
    return out
