"""One active-perception run in-process (no ROS): simulator + perception + policy + navigation.

The same loop as ``policy_node`` (thesis Algorithm 15) but driving the simulator core directly,
many times faster than real time, so the chapter 6 experiments can be repeated over seeds:

  perceive for ``aggregation_window`` s (robot still; every laser period: scan -> leg classifier
  -> detector -> :class:`PerceptionWindow`) -> snapshot -> policy.observe (reward of the previous
  action) -> policy.decide -> plan (A* on the inflated map) and follow the path (pure pursuit with
  the scan's obstacle stop, TIAGo limits) until success / abort / timeout -> repeat until
  ``max_actions`` actions or ``max_time`` s of sim time.

Ground truth (``sim.people()``) is read only to score the run: a person counts as *found* when a
snapshot has a detection (confidence >= ``conf_thresh``) within ``match_radius`` of them
(Hungarian matching per snapshot); unmatched detections are false positives, and distinct false
positive places (merged within ``match_radius`` in ``map``) are the run's *false people*.
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from typing import Any, Callable, Dict, List, Optional

import numpy as np
from scipy.optimize import linear_sum_assignment

from social_active_perception.io_utils import load_yaml, package_path
from social_active_perception.navigation.executor import GoalExecution
from social_active_perception.navigation.follower import (
    TIAGO_LIMITS,
    FollowerConfig,
    VelocityLimiter,
    median_ranges,
)
from social_active_perception.navigation.planner import GlobalPlanner, PlannerConfig
from social_active_perception.perception.footprint import footprint_json, footprints_from_json
from social_active_perception.perception.pipeline import PerceptionPipeline
from social_active_perception.perception.window import (
    PerceptionWindow,
    Snapshot,
    WindowConfig,
    ranges_to_points,
)
from social_active_perception.policy.confirmation import RULES, THESIS, ConfirmationConfig, PersonTracker
from social_active_perception.sim.simulator import SimConfig, Simulator, sim_config_from_dict

DETECTION_MODES = ("template", "drspaam")
"""The experiments' legacy ``--detection`` choices (see :func:`legacy_pipeline_name`)."""


def legacy_pipeline_name(detection: str, classifier: str, hybrid: bool = True) -> str:
    """The config/perception.yaml pipeline of the legacy options: ``template`` = paired LIKELY legs
    (``leg_pairs``), ``drspaam`` = the network on ``scan_likely`` (``hybrid_<classifier>``) or on the raw
    scan (``dr_spaam``, its classifier overridden to ``classifier`` by the caller)."""
    if detection not in DETECTION_MODES:
        raise ValueError("detection mode must be one of %s, got %r" % (DETECTION_MODES, detection))
    if detection == "template":
        return "leg_pairs"
    return "hybrid_%s" % classifier if hybrid else "dr_spaam"


# ---------------------------------------------------------------------------- policies
class PolicyAdapter:
    """What the runner needs of a policy: ``reset()``, ``set_map(grid)``, ``decide(...) -> (goal|None, info)``,
    ``observe(people, succeeded) -> info``."""

    name = "base"

    def reset(self) -> None:
        pass

    def set_map(self, grid) -> None:
        pass

    def decide(self, robot_pose, snap: Snapshot):
        raise NotImplementedError

    def observe(self, snap: Snapshot, succeeded: bool) -> Dict[str, Any]:
        return {}


class DeterministicAdapter(PolicyAdapter):
    """The thesis policy (:class:`policy.DeterministicPolicy`)."""

    name = "deterministic"

    def __init__(self, policy, name: Optional[str] = None) -> None:
        self.policy = policy
        self.name = name or DeterministicAdapter.name
        self._time: Optional[float] = None

    def set_time(self, t: float) -> None:
        """Sim time of the next decision (the person tracker's clock)."""
        self._time = float(t)

    def reset(self) -> None:
        self.policy.reset()

    def set_map(self, grid) -> None:
        self.policy.set_map(grid)

    def decide(self, robot_pose, snap: Snapshot):
        d = self.policy.decide(robot_pose, snap.likely, snap.undefined, snap.people, snap.people_confidence,
                               self._time, footprint=snap.footprint(),
                               outline_radius=snap.outline_radius(), view=snap.view, moving=snap.moving())
        info = {"action": d.action.name, "weighted": [float(v) for v in d.weighted],
                "utilities": [float(v) for v in d.max_utilities], "target_cluster": d.target_cluster,
                "fallback": d.fallback}
        return (None if d.goal is None else np.asarray(d.goal, dtype=float)), info

    def observe(self, snap: Snapshot, succeeded: bool) -> Dict[str, Any]:
        t = self.policy.observe(snap.people, succeeded=succeeded)
        return {"reward": float(t.delta_reward), "cumulative_reward": float(t.cumulative_reward),
                "common": int(t.common), "new": int(t.new), "lost": int(t.lost)}


class StaticAdapter(PolicyAdapter):
    """Baseline: never moves (what a passive robot perceives from its start pose)."""

    name = "static"

    def decide(self, robot_pose, snap: Snapshot):
        return None, {"action": "STAY"}


class RandomGoalAdapter(PolicyAdapter):
    """Baseline: a uniformly random free, reachable goal within ``radius`` m (random exploration)."""

    name = "random"

    def __init__(self, seed: int = 0, radius: float = 4.0, tries: int = 200) -> None:
        self.seed, self.radius, self.tries = seed, radius, tries
        self.planner: Optional[GlobalPlanner] = None
        self.reset()

    def reset(self) -> None:
        self.rng = np.random.default_rng(self.seed + 7919)

    def set_map(self, grid) -> None:
        self.planner = GlobalPlanner(grid)

    def decide(self, robot_pose, snap: Snapshot):
        p = np.asarray(robot_pose, dtype=float)
        for _ in range(self.tries):
            a = self.rng.uniform(-math.pi, math.pi)
            r = self.radius * math.sqrt(self.rng.uniform(0.05, 1.0))
            g = p[:2] + r * np.array([math.cos(a), math.sin(a)])
            if self.planner is None or self.planner.check_goal(p[:2], g) == "OK":
                return np.array([g[0], g[1], self.rng.uniform(-math.pi, math.pi)]), {"action": "RANDOM"}
        return None, {"action": "RANDOM", "fallback": "no free goal"}


class NearestPointAdapter(PolicyAdapter):
    """Baseline: greedy - go to the nearest not-yet-approached LIKELY or UNDEFINED point, facing it."""

    name = "nearest"

    def __init__(self, approach: float = 1.2, visited_radius: float = 1.0) -> None:
        self.approach, self.visited_radius = approach, visited_radius
        self.reset()

    def reset(self) -> None:
        self.visited: List[np.ndarray] = []

    def decide(self, robot_pose, snap: Snapshot):
        p = np.asarray(robot_pose, dtype=float)
        pts = np.vstack([snap.likely, snap.undefined])
        if self.visited and len(pts):
            v = np.asarray(self.visited)
            near = np.hypot(pts[:, None, 0] - v[None, :, 0], pts[:, None, 1] - v[None, :, 1]).min(axis=1)
            pts = pts[near > self.visited_radius]
        if not len(pts):
            return None, {"action": "NONE"}
        d = np.hypot(pts[:, 0] - p[0], pts[:, 1] - p[1])
        target = pts[int(np.argmin(d))]
        self.visited.append(target)
        heading = math.atan2(target[1] - p[1], target[0] - p[0])
        dist = max(0.0, float(d.min()) - self.approach)
        goal = p[:2] + dist * np.array([math.cos(heading), math.sin(heading)])
        return np.array([goal[0], goal[1], heading]), {"action": "NEAREST"}


# ---------------------------------------------------------------------------- scoring
def match_to_truth(det_xy: np.ndarray, truth_xy: np.ndarray, radius: float):
    """Hungarian matching within ``radius``: -> (detection indices, truth indices, unmatched detection indices)."""
    det_xy = np.asarray(det_xy, dtype=float).reshape(-1, 2)
    truth_xy = np.asarray(truth_xy, dtype=float).reshape(-1, 2)
    none = np.zeros(0, dtype=np.int64)
    if not len(det_xy) or not len(truth_xy):
        return none, none, np.arange(len(det_xy), dtype=np.int64)
    d = np.hypot(det_xy[:, None, 0] - truth_xy[None, :, 0], det_xy[:, None, 1] - truth_xy[None, :, 1])
    cost = np.where(d <= radius, d, 1e6)
    rows, cols = linear_sum_assignment(cost)
    ok = cost[rows, cols] <= radius
    unmatched = np.setdiff1d(np.arange(len(det_xy)), rows[ok]).astype(np.int64)
    return rows[ok].astype(np.int64), cols[ok].astype(np.int64), unmatched


class RunScorer:
    """Scores the snapshots of one run under one confirmation rule (:class:`PersonTracker`).

    Per snapshot, only the people the rule confirms are matched to the ground truth one to one
    (Hungarian, :func:`match_to_truth`, within ``match_radius``). ``found`` maps a person id to
    the action index of its first match (0 = before the first action); unmatched confirmed
    detections are false positives and their distinct places (merged within ``match_radius``,
    ``map``) the run's false people. ``distance_confidence`` collects (robot-person distance,
    confidence) of the matches (thesis 6.4.8).
    """

    def __init__(self, confirmation: ConfirmationConfig, match_radius: float) -> None:
        self.tracker = PersonTracker(confirmation)
        self.match_radius = float(match_radius)
        self.found: Dict[int, int] = {}
        self.fp_places: List[np.ndarray] = []
        self.false_detections = 0
        self.distance_confidence: List[List[float]] = []

    @property
    def false_people(self) -> int:
        return len(self.fp_places)

    def add(self, rec: Dict[str, Any]) -> np.ndarray:
        """Score one :func:`snapshot_record`; returns which of its people are confirmed."""
        people = np.asarray(rec["people"], dtype=float).reshape(-1, 2)
        conf = np.asarray(rec["conf"], dtype=float).reshape(-1)
        robot = np.asarray(rec["robot"], dtype=float)
        ok = self.tracker.update(robot, people, conf, float(rec["sim_time"]), rec.get("footprint"),
                                 rec.get("outline_radius"), rec.get("view"), rec.get("moving"))
        people, conf = people[ok], conf[ok]
        truth = np.asarray(rec["truth"], dtype=float).reshape(-1, 2)
        ids = rec["truth_ids"]
        det_idx, truth_idx, unmatched = match_to_truth(people, truth, self.match_radius)
        for di, ti in zip(det_idx.tolist(), truth_idx.tolist()):
            self.found.setdefault(int(ids[ti]), int(rec["action_index"]))
            self.distance_confidence.append([float(np.hypot(*(truth[ti] - robot[:2]))), float(conf[di])])
        self.false_detections += len(unmatched)
        for p in people[unmatched]:
            if not self.fp_places or np.min(np.hypot(*(np.asarray(self.fp_places) - p).T)) > self.match_radius:
                self.fp_places.append(p)
        return ok


def nearest_object_kinds(world, places, radius: float = 0.5) -> Dict[str, int]:
    """How many of ``places`` (map) lie within ``radius`` of each obstacle kind of ``world`` (surface
    distance; the nearest obstacle wins); the others count as ``"other"`` (walls, free space)."""
    counts: Dict[str, int] = {}
    for p in np.asarray(places, dtype=float).reshape(-1, 2):
        best, kind = radius, "other"
        for ob in world.obstacles:
            if ob.shape == "circle":
                d = float(np.hypot(*(p - ob.center))) - ob.radius
            else:
                c, s_ = math.cos(ob.yaw), math.sin(ob.yaw)
                q = p - ob.center
                local = np.abs([c * q[0] + s_ * q[1], -s_ * q[0] + c * q[1]]) - 0.5 * np.asarray(ob.size)
                d = float(np.hypot(*np.maximum(local, 0.0)))
            if d <= best:
                best, kind = d, ob.kind
        counts[kind] = counts.get(kind, 0) + 1
    return counts


def score_snapshots(records: List[Dict[str, Any]], confirmation: ConfirmationConfig,
                    match_radius: float = 0.5) -> RunScorer:
    """Re-score recorded snapshots (``EpisodeResult.snapshots``) under another rule, offline."""
    scorer = RunScorer(confirmation, match_radius)
    for rec in records:
        scorer.add(rec)
    return scorer


def snapshot_record(action_index: int, sim_time: float, robot_pose, snap: Snapshot, truth_xy: np.ndarray,
                    truth_ids: np.ndarray) -> Dict[str, Any]:
    """JSON-ready record of one snapshot (``map`` frame): the robot pose, the detected people
    (confidence >= ``conf_thresh``) with confidence, window support, outline and the tracker's moving
    flag (``moving``, None without a tracker), the window's median scan (``view``, for occlusion) and
    the ground truth."""
    def r3(a) -> Any:
        return np.round(np.asarray(a, dtype=float), 3).tolist()

    return {"action_index": int(action_index), "sim_time": round(float(sim_time), 3), "robot": r3(robot_pose),
            "people": r3(snap.people), "conf": r3(snap.people_confidence),
            "support": [int(v) for v in snap.people_support], "n_scans": int(snap.n_scans),
            "footprint": [footprint_json(v) for v in snap.footprint()],
            "outline_radius": [footprint_json(v) for v in snap.outline_radius()],
            "view": None if snap.view is None else snap.view.to_json(),
            "moving": None if snap.people_moving is None else [bool(v) for v in snap.moving()],
            "truth": r3(truth_xy), "truth_ids": [int(v) for v in truth_ids]}


def detections_record(window: PerceptionWindow) -> Dict[str, Any]:
    """JSON-ready per-scan detections of a window (``map``; before the merge and the threshold):
    ``xy``, ``conf``, ``moving``, ``track`` (pipeline track id, -1: none) and ``scan`` (index in the window),
    so that :func:`rewindow` can merge them again under another :class:`WindowConfig` offline."""
    xy, conf, moving, track, scan = window.detections()
    return {"xy": np.round(xy, 3).tolist(), "conf": np.round(conf, 3).tolist(), "moving": moving.astype(int).tolist(),
            "track": track.tolist(), "scan": scan.tolist()}


def rewindow(rec: Dict[str, Any], config: WindowConfig, conf_thresh: float, min_support: int = 1,
             match: float = 0.3) -> Dict[str, Any]:
    """A :func:`snapshot_record` with its people merged again from its recorded ``detections`` under ``config``
    (:func:`~social_active_perception.perception.window.merge_window`, then ``conf_thresh`` / ``min_support``).
    The outline of a new person (``footprint``, ``outline_radius``) is that of the recorded person within
    ``match`` m (nan when none): the median scan is kept, its agreement is not. A record without
    ``detections`` comes back unchanged."""
    from social_active_perception.perception.window import merge_window

    det = rec.get("detections")
    if det is None:
        return rec
    xy = np.asarray(det["xy"], dtype=float).reshape(-1, 2)
    tracks = np.asarray(det["track"], dtype=np.int64)
    centres, best, support, moving = merge_window(xy, np.asarray(det["conf"], dtype=float),
                                                  np.asarray(det["moving"], dtype=bool),
                                                  tracks if rec.get("moving") is not None else None,
                                                  np.asarray(det["scan"], dtype=np.int64), config)
    keep = (best >= conf_thresh) & (support >= min_support)
    centres, best, support, moving = centres[keep], best[keep], support[keep], moving[keep]
    old = np.asarray(rec["people"], dtype=float).reshape(-1, 2)
    fp = np.full(len(centres), np.nan)
    rad = np.full(len(centres), np.nan)
    if len(old) and len(centres):
        d = np.hypot(centres[:, None, 0] - old[None, :, 0], centres[:, None, 1] - old[None, :, 1])
        j = np.argmin(d, axis=1)
        near = d[np.arange(len(centres)), j] <= match
        old_fp = footprints_from_json(rec.get("footprint"), len(old))
        old_rad = footprints_from_json(rec.get("outline_radius"), len(old))
        fp[near], rad[near] = old_fp[j[near]], old_rad[j[near]]
    out = dict(rec)
    out.update(people=np.round(centres, 3).tolist(), conf=np.round(best, 3).tolist(),
               support=[int(v) for v in support], footprint=[footprint_json(v) for v in fp],
               outline_radius=[footprint_json(v) for v in rad],
               moving=None if rec.get("moving") is None else [bool(v) for v in moving])
    return out


# ---------------------------------------------------------------------------- run
@dataclass
class EpisodeConfig:
    """One run. Times are sim seconds, distances metres."""

    world: str
    scenario: str = "DISCOVER"
    seed: int = 0
    max_actions: int = 15
    max_time: float = 240.0
    aggregation_window: float = 1.0
    nav_timeout: float = 45.0
    conf_thresh: float = 0.35
    match_radius: float = 0.5
    point_resolution: float = 0.15
    min_support: int = 1  # scans of the window a person must be detected in (1 = thesis: any detection)
    stop_when_all_found: bool = True  # end the run like the thesis: all people detected (a test-bench shortcut)
    # parameters of the tracked confirmation rule (None: ConfirmationConfig(rule="tracked") defaults);
    # every run is scored with the thesis rule and with this one
    confirmation: Optional[ConfirmationConfig] = None
    stop_rule: str = "any"  # whose "all found" ends the run: "any" (thesis Eq 6.2) | "tracked"
    # config/sim.yaml overrides (nested mapping, e.g. {"simulation": {"robot_social_force": "power_law"}}); None: as is
    sim: Optional[Dict[str, Any]] = None
    # how a window's detections become its people (perception/window.WindowConfig; config/policy.yaml `window`);
    # None: the thesis' radius merge within 0.5 m
    window: Optional[WindowConfig] = None

    def __post_init__(self) -> None:
        if self.stop_rule not in RULES:
            raise ValueError("stop_rule must be one of %s, got %r" % (RULES, self.stop_rule))


@dataclass
class EpisodeResult:
    world: str
    scenario: str
    policy: str
    seed: int
    n_true_people: int
    found_ids: List[int]
    first_found_action: Dict[int, int]  # person id -> 1-based action count when first found (0 = at start)
    false_people: int
    false_positive_detections: int
    # the same under the tracked confirmation rule (policy/confirmation.py): people confirmed and the
    # false people among confirmed detections; first_confirmed_action as first_found_action
    confirmed_found_ids: List[int]
    first_confirmed_action: Dict[int, int]
    confirmed_false_people: int
    confirmed_false_detections: int
    stop_rule: str
    walking_ids: List[int]  # ground-truth people of kind "walking" (the others stand, queue or form groups)
    action_names: List[str]  # every decision's action (Eq 5.18 names; "*" = people_first)
    # obstacle kind next to each false person (nearest_object_kinds), thesis rule and tracked rule
    false_people_objects: Dict[str, int]
    confirmed_false_people_objects: Dict[str, int]
    actions: int
    sim_time: float
    wall_time: float
    distance: float
    collisions: int
    nav_outcomes: Dict[str, int]
    cumulative_reward: float
    steps: List[Dict[str, Any]] = field(default_factory=list)
    # (distance robot-person, confidence) of every matched detection: chapter 6.4.8 correlation data
    distance_confidence: List[List[float]] = field(default_factory=list)
    # per snapshot (only with ``record_snapshots``): what the scoring rules need, see :func:`snapshot_record`
    snapshots: List[Dict[str, Any]] = field(default_factory=list)
    # collision events of the whole run by cause (Simulator.collision_events; "collisions" above counts
    # the navigation steps with the collision flag): robot drove into an object / a person, a person
    # walked into the stopped or slow robot
    collisions_robot_object: int = 0
    collisions_robot_person: int = 0
    collisions_person_robot: int = 0

    @property
    def people_found(self) -> int:
        return len(self.found_ids)

    def to_dict(self) -> Dict[str, Any]:
        d = asdict(self)
        d["people_found"] = self.people_found
        d["people_confirmed"] = len(self.confirmed_found_ids)
        d["first_found_action"] = {str(k): v for k, v in self.first_found_action.items()}
        d["first_confirmed_action"] = {str(k): v for k, v in self.first_confirmed_action.items()}
        return d


def navigate(sim: Simulator, planner: GlobalPlanner, goal: np.ndarray, follower_cfg: FollowerConfig,
             timeout: float, on_scan: Optional[Callable[[np.ndarray], None]] = None) -> Dict[str, Any]:
    """Drive the simulated robot to ``goal`` [x, y, yaw] (map): plan, follow, obstacle stop, limits."""
    execution = GoalExecution(planner, goal, follower_cfg, TIAGO_LIMITS)
    plan = execution.start(sim.robot_pose)
    if not plan.ok:
        return {"outcome": "ABORTED", "reason": plan.status, "duration": 0.0, "distance": 0.0, "collisions": 0,
                "replans": 0}
    limiter = VelocityLimiter(TIAGO_LIMITS)
    lc_cfg = sim.laser.config
    angles = lc_cfg.angles()
    t0, dist, collisions = sim.time, 0.0, 0
    next_scan, obstacles = sim.time, None
    cmd = (0.0, 0.0)
    outcome, reason = "ABORTED", "timeout"
    dt = sim.config.dt
    while sim.time - t0 < timeout:
        if sim.time + 1e-9 >= next_scan:
            next_scan += lc_cfg.scan_time
            ranges = sim.scan()
            pts = ranges_to_points(median_ranges(ranges, int(follower_cfg.scan_median_window)), angles)
            obstacles = pts + np.array([lc_cfg.mount_x, lc_cfg.mount_y])  # laser -> base_footprint (no yaw)
            if on_scan is not None:
                on_scan(ranges)
        pose = sim.robot_pose  # exact localisation (the default sim config)
        fc = execution.step(pose, sim.time, cmd, obstacles)
        if fc.done:
            outcome = "SUCCEEDED" if fc.status == "SUCCEEDED" else "ABORTED"
            reason = fc.status
            break
        cmd = limiter.limit(fc.v, fc.w, dt)
        before = pose[:2].copy()
        collisions += int(sim.step(dt, cmd[0], cmd[1]))
        dist += float(np.hypot(*(sim.robot_pose[:2] - before)))
    sim.set_cmd(0.0, 0.0)
    return {"outcome": outcome, "reason": reason, "duration": sim.time - t0, "distance": dist,
            "collisions": collisions, "replans": execution.replans}


def perceive(sim: Simulator, pipeline: PerceptionPipeline, window: PerceptionWindow, duration: float) -> None:
    """Stand still for ``duration`` s and feed every scan through the pipeline to the window (the
    laser pose is exact in ``map``, which is also the pipeline's fixed frame here)."""
    lc_cfg = sim.laser.config
    angles = lc_cfg.angles()
    n_scans = max(1, int(round(duration / lc_cfg.scan_time)))
    steps_per_scan = max(1, int(round(lc_cfg.scan_time / sim.config.dt)))
    for _ in range(n_scans):
        for _ in range(steps_per_scan):
            sim.step(sim.config.dt, 0.0, 0.0)
        ranges = sim.scan()
        pose = sim.laser_pose()
        res = pipeline.process(ranges, angles, lc_cfg.range_min, lc_cfg.range_max, stamp=sim.time,
                               laser_pose=pose, map_pose=pose)
        window.add_ranges(pose, ranges, angles)
        window.add_points(pose, res.likely, res.undefined)
        tracked = pipeline.tracker is not None
        window.add_detections(pose, res.people_xy, res.people_conf, res.people_moving if tracked else None,
                              res.people_track_id if tracked else None)


def sim_config_with(overrides: Optional[Dict[str, Any]]) -> Optional[SimConfig]:
    """config/sim.yaml with ``overrides`` merged section by section (None / empty: None = the file as is)."""
    if not overrides:
        return None
    data = dict(load_yaml(package_path("config", "sim.yaml")) or {})
    for section, values in overrides.items():
        data[section] = dict(data.get(section) or {}, **dict(values or {}))
    return sim_config_from_dict(data)


def run_episode(cfg: EpisodeConfig, pipeline: PerceptionPipeline, policy: PolicyAdapter,
                planner_cfg: Optional[PlannerConfig] = None, follower_cfg: Optional[FollowerConfig] = None,
                record_steps: bool = True, record_snapshots: bool = False) -> EpisodeResult:
    """One run of ``policy`` in ``cfg.world`` with ``cfg.seed`` (see module docstring)."""
    wall0 = time.time()
    sim = Simulator.from_world(cfg.world, config=sim_config_with(cfg.sim), seed=cfg.seed)
    grid = sim.occupancy_grid()
    planner = GlobalPlanner(grid, planner_cfg)
    follower_cfg = follower_cfg or FollowerConfig(timeout=cfg.nav_timeout)
    policy.reset()
    policy.set_map(grid)
    pipeline.reset()
    pipeline.set_map(grid)
    wcfg = cfg.window or WindowConfig()
    window = PerceptionWindow.from_config(wcfg, cfg.point_resolution, cfg.conf_thresh, cfg.min_support)
    truth0 = sim.people()
    n_true = len(truth0)
    walking = [int(i) for i, k in zip(truth0.ids, truth0.kinds) if k == "walking"]
    thesis = RunScorer(THESIS, cfg.match_radius)
    tracked = RunScorer(cfg.confirmation or ConfirmationConfig(rule="tracked"), cfg.match_radius)
    stopper = thesis if cfg.stop_rule == "any" else tracked
    outcomes: Dict[str, int] = {}
    steps: List[Dict[str, Any]] = []
    snapshots: List[Dict[str, Any]] = []
    action_names: List[str] = []
    distance, collisions, actions, cum_reward = 0.0, 0, 0, 0.0
    last_succeeded = True
    while True:
        window.clear()
        perceive(sim, pipeline, window, cfg.aggregation_window)
        snap = window.snapshot()
        truth = sim.people()
        robot = sim.robot_pose
        rec = snapshot_record(actions, sim.time, robot, snap, truth.positions, truth.ids)
        thesis.add(rec)
        tracked.add(rec)
        if record_snapshots:
            snapshots.append(dict(rec, detections=detections_record(window)))
        reward_info = policy.observe(snap, last_succeeded) if actions else {}
        cum_reward = float(reward_info.get("cumulative_reward", cum_reward))
        record = {"action_index": actions, "sim_time": round(sim.time, 3), "robot": robot.round(3).tolist(),
                  "n_likely": len(snap.likely), "n_undefined": len(snap.undefined), "n_people": len(snap.people),
                  "found": len(thesis.found), "confirmed": len(tracked.found), **reward_info}
        done = (actions >= cfg.max_actions or sim.time >= cfg.max_time
                or (cfg.stop_when_all_found and n_true > 0 and len(stopper.found) == n_true))
        if done:
            if record_steps:
                steps.append(record)
            break
        if hasattr(policy, "set_time"):
            policy.set_time(sim.time)
        goal, info = policy.decide(robot, snap)
        action_names.append(str(info.get("action")) + ("*" if info.get("fallback") == "people_first" else ""))
        record.update(info)
        actions += 1
        if goal is None:
            nav = {"outcome": "NO_GOAL", "duration": 0.0, "distance": 0.0, "collisions": 0}
        else:
            nav = navigate(sim, planner, goal, follower_cfg, cfg.nav_timeout)
            record["goal"] = np.round(goal, 3).tolist()
        last_succeeded = nav["outcome"] == "SUCCEEDED"
        outcomes[nav["outcome"]] = outcomes.get(nav["outcome"], 0) + 1
        distance += nav["distance"]
        collisions += nav["collisions"]
        record["nav"] = nav
        if record_steps:
            steps.append(record)
    return EpisodeResult(
        world=cfg.world, scenario=cfg.scenario, policy=policy.name, seed=cfg.seed, n_true_people=n_true,
        found_ids=sorted(thesis.found), first_found_action=dict(thesis.found), false_people=thesis.false_people,
        false_positive_detections=thesis.false_detections,
        confirmed_found_ids=sorted(tracked.found), first_confirmed_action=dict(tracked.found),
        confirmed_false_people=tracked.false_people, confirmed_false_detections=tracked.false_detections,
        stop_rule=cfg.stop_rule, action_names=action_names, walking_ids=walking,
        false_people_objects=nearest_object_kinds(sim.world, thesis.fp_places),
        confirmed_false_people_objects=nearest_object_kinds(sim.world, tracked.fp_places),
        actions=actions, sim_time=round(sim.time, 3),
        wall_time=round(time.time() - wall0, 3), distance=round(distance, 3), collisions=collisions,
        nav_outcomes=outcomes, cumulative_reward=cum_reward, steps=steps,
        distance_confidence=thesis.distance_confidence, snapshots=snapshots,
        **{"collisions_" + k: v for k, v in sim.collision_counts().items()},
    )

