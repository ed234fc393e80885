"""The deterministic active-perception policy of the thesis (5.4.1, 5.6, Algorithm 15), ROS-free.

One iteration of Algorithm 15 is two calls:

1. :meth:`DeterministicPolicy.decide` (lines 2-12): the people detected now are saved (line 3),
   the LIKELY and UNDEFINED points get their IDs (line 4), each set is clustered (line 6), every
   group is scored with Eq 5.12 (lines 7-10), SCANNING with Eq 5.14 (line 11) and the action is
   the argmax of the weighted utilities (line 12, Eq 5.18). The returned :class:`Decision`
   carries the goal pose of the action and the per-group tables of the thesis (Tables 5.5-5.13).
2. The caller executes the goal (line 13, move_base) and calls
   :meth:`DeterministicPolicy.observe` with the new detections (lines 15-17): the step reward
   (Eq 5.20) and the cumulative reward (Eq 5.10) are returned.

Memory interpretation (thesis 5.6.1-5.6.2 leave it implicit): the "visited" points are the
points of the group the robot went to (GO LIKELY / GO UNDEFINED); they enter the memory list
when the action has been executed, i.e. in :meth:`observe` - the same as line 4 of the next
iteration, before that iteration's clustering. SCANNING visits nothing. ``x`` of a group is the
number of its points whose ID is not in the memory list. A failed navigation also marks the
group visited unless ``mark_visited_on_failure`` is false (an unreachable group would otherwise
be chosen again and again). IDs and the memory are shared by the LIKELY and UNDEFINED points.

Beyond the thesis (``people_first``, preset ``social_confirm``): the policy keeps a
:class:`~social_active_perception.policy.confirmation.PersonTracker` of the people it detected;
in the scenarios of ``people_first_scenarios`` (DANGER) a detected person not yet confirmed by
the tracked rule, detected now with confidence >= ``people_first_min_confidence`` and approached
fewer than ``people_first_attempts`` times, is approached first (most confident first, then
nearest; a feasible pose ``people_approach_distance`` from it, from a new viewing direction)
instead of the Eq 5.18 argmax. The decision then has ``target_kind`` ``"PERSON"``, ``action`` GO LIKELY, the plain
argmax in ``thesis_action`` and ``fallback`` "people_first"; the LIKELY points within
``match_radius`` of the person enter the memory list like a chosen group's.

All positions are in the global frame (``map``; ``odom`` works as long as every input uses it).
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, Dict, List, Optional

import numpy as np

from social_active_perception.navigation.grid import NavigableMap, OccupancyGrid
from social_active_perception.policy import goals as goals_mod
from social_active_perception.policy.clustering import cluster_points
from social_active_perception.policy.config import PRESETS, PolicyConfig
from social_active_perception.policy.confirmation import ConfirmationConfig, PersonTracker
from social_active_perception.policy.memory import PointMemory, as_points
from social_active_perception.policy.reward import RewardTerms, RewardTracker
from social_active_perception.policy.utility import (
    Action,
    choose_action,
    group_utility_piecewise,
    group_utility_saturating,
    group_utility_terms,
    max_utility,
    scanning_utility,
)

LIKELY = "LIKELY"
UNDEFINED = "UNDEFINED"
PERSON = "PERSON"


def _list(a: Optional[np.ndarray]) -> Any:
    return None if a is None else np.asarray(a).tolist()


@dataclass(frozen=True)
class ClusterTable:
    """The groups of one point class with their utility terms (one thesis table, e.g. Table 5.5).

    Arrays over the N points: ``points`` (N, 2), ``ids``, ``labels``; over the K groups:
    ``centroids`` (K, 2), ``sizes``, ``x`` (not-yet-visited points), ``d`` (robot-centroid
    distance after the ``min_group_distance`` clamp), ``exp_term`` = e^x/d^2, ``log_term`` =
    ln(x + eps), ``utility`` = U (Eq 5.12, or Eq 5.11 with ``utility_form: piecewise``).
    ``best`` is the index of the group with maximum utility (None without groups).
    """

    kind: str
    points: np.ndarray
    ids: np.ndarray
    labels: np.ndarray
    centroids: np.ndarray
    sizes: np.ndarray
    x: np.ndarray
    d: np.ndarray
    exp_term: np.ndarray
    log_term: np.ndarray
    utility: np.ndarray
    best: Optional[int]

    @property
    def n_clusters(self) -> int:
        return int(len(self.sizes))

    @property
    def max_utility(self) -> float:
        """Eq 5.15 / 5.16 (-inf without groups)."""
        return max_utility(self.utility)

    def member_ids(self, cluster: int) -> np.ndarray:
        return self.ids[self.labels == cluster]

    def rows(self) -> List[Dict[str, float]]:
        """The thesis table: one row per group (``cluster`` numbered from 1 as in the thesis)."""
        return [{"cluster": i + 1, "x": int(self.x[i]), "d": float(self.d[i]), "exp_term": float(self.exp_term[i]),
                 "log_term": float(self.log_term[i]), "utility": float(self.utility[i])}
                for i in range(self.n_clusters)]

    def to_dict(self) -> Dict[str, Any]:
        return {"kind": self.kind, "n_points": int(len(self.points)), "ids": _list(self.ids),
                "labels": _list(self.labels), "centroids": _list(self.centroids), "sizes": _list(self.sizes),
                "rows": self.rows(), "best": self.best}


@dataclass(frozen=True)
class Decision:
    """Output of one decision (Algorithm 15 lines 2-12) and the goal to execute.

    ``max_utilities`` = [max_L, max_U, max_S] before weighting, ``weighted`` after (Eq 5.18,
    Tables 5.7 / 5.10 / 5.13), ``priorities`` the a_P used. ``thesis_action`` is the plain argmax;
    ``action`` differs from it only with ``feasible_goals`` when the argmax had no feasible goal
    (``fallback`` says why). ``target_kind`` / ``target_cluster`` index into ``likely`` or
    ``undefined`` (None for SCANNING); ``target_ids`` are the IDs that will enter the memory list.
    ``goal`` = [x, y, yaw] in the global frame, or None when no feasible goal exists.
    """

    scenario: str
    action: Action
    thesis_action: Action
    priorities: np.ndarray
    max_utilities: np.ndarray
    weighted: np.ndarray
    n_likely: int
    n_undefined: int
    n_people: int
    likely: ClusterTable
    undefined: ClusterTable
    robot_pose: np.ndarray
    target_kind: Optional[str]
    target_cluster: Optional[int]
    target_centroid: Optional[np.ndarray]
    target_distance: Optional[float]
    target_ids: np.ndarray
    goal: Optional[np.ndarray]
    fallback: str = ""

    def action_table(self) -> List[Dict[str, Any]]:
        """The thesis action table (Tables 5.7, 5.10, 5.13)."""
        return [{"action": a.label, "max_utility": float(self.max_utilities[a]), "weight": float(self.priorities[a]),
                 "final_utility": float(self.weighted[a])} for a in Action]

    def to_dict(self) -> Dict[str, Any]:
        """JSON-ready (lists and floats; -inf stays a float, use allow_nan JSON or map it)."""
        return {"scenario": self.scenario, "action": int(self.action), "action_name": self.action.name,
                "thesis_action": int(self.thesis_action), "priorities": _list(self.priorities),
                "max_utilities": _list(self.max_utilities), "weighted": _list(self.weighted),
                "n_likely": self.n_likely, "n_undefined": self.n_undefined, "n_people": self.n_people,
                "likely": self.likely.to_dict(), "undefined": self.undefined.to_dict(),
                "robot_pose": _list(self.robot_pose), "target_kind": self.target_kind,
                "target_cluster": self.target_cluster, "target_centroid": _list(self.target_centroid),
                "target_distance": self.target_distance, "target_ids": _list(self.target_ids),
                "goal": _list(self.goal), "fallback": self.fallback}


class DeterministicPolicy:
    """Algorithm 15 without ROS: ``decide`` -> execute ``Decision.goal`` -> ``observe``.

    ``scenario`` ("DANGER" / "DISCOVER") overrides ``config.scenario``; ``config`` defaults to the
    ``thesis_examples`` preset (see :func:`~social_active_perception.policy.config.load_policy_config`).
    ``rng`` drives SCANNING; by default ``numpy.random.default_rng(config.seed)``. ``confirmation``
    is the tracked rule used by ``people_first`` (default: :class:`ConfirmationConfig` ``tracked``).
    """

    def __init__(self, scenario: Optional[str] = None, config: Optional[PolicyConfig] = None,
                 rng: Optional[np.random.Generator] = None,
                 confirmation: Optional[ConfirmationConfig] = None) -> None:
        cfg = config if config is not None else PRESETS["thesis_examples"]
        if scenario is not None:
            cfg = replace(cfg, scenario=scenario)
        self.config = cfg
        self.rng = rng if rng is not None else np.random.default_rng(cfg.seed)
        self.priorities = np.asarray(cfg.scenario_priorities, dtype=float)
        self.memory = PointMemory(cfg.association_radius, cfg.first_id, cfg.update_positions)
        self.reward = RewardTracker(cfg.scenario_reward_weights, cfg.match_radius)
        self.nav: Optional[NavigableMap] = None
        self._previous_detections = np.empty((0, 2))
        self._pending: Optional[Decision] = None
        self.confirmation = (replace(confirmation, rule="tracked") if confirmation
                             else ConfirmationConfig(rule="tracked"))
        self.tracker = PersonTracker(self.confirmation)
        self._attempts: Dict[int, int] = {}
        self._steps = 0
        self._confidences = np.zeros(0)

    @property
    def scenario(self) -> str:
        return self.config.scenario

    @property
    def pending(self) -> Optional[Decision]:
        """The last decision not yet followed by :meth:`observe`."""
        return self._pending

    def set_map(self, grid: Optional[OccupancyGrid]) -> None:
        """Use ``grid`` (map frame) for feasible goals; inflation and flood fill are done once here."""
        self.nav = None if grid is None else NavigableMap(grid, self.config.robot_radius,
                                                          self.config.unknown_is_occupied)

    def reset(self) -> None:
        """Forget IDs, memory, reward and the last detections (a new run)."""
        cfg = self.config
        self.memory = PointMemory(cfg.association_radius, cfg.first_id, cfg.update_positions)
        self.reward.reset()
        self._previous_detections = np.empty((0, 2))
        self._pending = None
        self.tracker.reset()
        self._attempts = {}
        self._steps = 0
        self._confidences = np.zeros(0)

    # ------------------------------------------------------------------ decision
    def _table(self, kind: str, points: np.ndarray, ids: np.ndarray, robot_xy: np.ndarray) -> ClusterTable:
        cfg = self.config
        res = cluster_points(points, cfg.distance_threshold, cfg.clustering_backend)
        x = self.memory.count_unvisited(ids, res.labels, res.n_clusters)
        d = np.hypot(res.centroids[:, 0] - robot_xy[0], res.centroids[:, 1] - robot_xy[1])
        d = np.maximum(d, cfg.min_group_distance)
        exp_term, log_term, u = group_utility_terms(x, d, cfg.epsilon)
        if cfg.utility_form == "piecewise":
            u = group_utility_piecewise(x, d, cfg.epsilon, cfg.piecewise_threshold)
        elif cfg.utility_form == "saturating":
            u = group_utility_saturating(x, d, cfg.saturation_points, cfg.epsilon)
        best = int(np.argmax(u)) if len(u) else None
        return ClusterTable(kind, points, ids, res.labels, res.centroids, res.sizes, x, d, exp_term, log_term,
                            np.asarray(u, dtype=float), best)

    def decide(self, robot_pose, likely_points, undefined_points, detections=None, confidences=None,
               time: Optional[float] = None, footprint=None, outline_radius=None, view=None) -> Decision:
        """Choose the next action (Algorithm 15 lines 2-12).

        ``robot_pose`` [x, y, yaw]; ``likely_points`` (N_L, 2) and ``undefined_points`` (N_U, 2)
        the classified laser points; ``detections`` (P, 2) the people detected now (the count
        before the action for the reward; None keeps the detections of the last :meth:`observe`).
        All in the global frame. ``confidences`` (P,) of the detections (None: 1.0) and ``time``
        (s, None: the decision count) and ``footprint`` (P,) (outline RMS in m, nan = unknown; None: not
        measured) and ``outline_radius`` (P,) (that outline's fitted circle radius, m) and ``view``
        (the window's median scan, a LaserView; None: occlusion unknown) feed the person tracker of
        ``people_first``. Raises
        ValueError on malformed or non-finite input.
        """
        cfg = self.config
        robot = goals_mod.as_pose(robot_pose)
        likely = as_points(likely_points)
        undefined = as_points(undefined_points)
        if detections is not None:
            self._previous_detections = as_points(detections)
        people = self._previous_detections
        confirmed = self._track(robot, detections, confidences, time, footprint, outline_radius, view)

        ids = self.memory.assign_ids(np.concatenate([likely, undefined], axis=0))
        t_l = self._table(LIKELY, likely, ids[:len(likely)], robot[:2])
        t_u = self._table(UNDEFINED, undefined, ids[len(likely):], robot[:2])
        maxima = np.array([t_l.max_utility, t_u.max_utility,
                           scanning_utility(len(likely), len(undefined), cfg.epsilon)])
        thesis_action, weighted = choose_action(maxima[0], maxima[1], maxima[2], self.priorities)

        person = self._people_first_goal(robot, confirmed) if cfg.people_first_active else None
        if person is not None:
            centroid, goal = person
            action, kind, cluster, fallback = Action.GO_LIKELY, PERSON, None, "people_first"
            distance = float(np.hypot(*(centroid - robot[:2])))
            near = np.hypot(likely[:, 0] - centroid[0], likely[:, 1] - centroid[1]) <= cfg.match_radius
            target_ids = ids[:len(likely)][near]
        else:
            action, kind, cluster, goal, fallback = self._execute_geometry(thesis_action, t_l, t_u, weighted,
                                                                          robot, people)
            table = t_l if kind == LIKELY else t_u if kind == UNDEFINED else None
            if table is not None and cluster is not None:
                centroid = table.centroids[cluster].copy()
                distance = float(np.hypot(*(centroid - robot[:2])))
                target_ids = table.member_ids(cluster)
            else:
                centroid, distance, target_ids = None, None, np.empty(0, dtype=np.int64)
        decision = Decision(cfg.scenario, action, thesis_action, self.priorities.copy(), maxima, weighted,
                            len(likely), len(undefined), len(people), t_l, t_u, robot, kind, cluster, centroid,
                            distance, target_ids, goal, fallback)
        self._pending = decision
        return decision

    def _track(self, robot: np.ndarray, detections, confidences, time: Optional[float], footprint=None,
               outline_radius=None, view=None) -> np.ndarray:
        """Update the person tracker with this decision's detections -> (P,) confirmed flags."""
        t = float(self._steps if time is None else time)
        self._steps += 1
        if detections is None:
            self.tracker.last_assignment = np.zeros(0, dtype=np.int64)
            return np.zeros(0, dtype=bool)
        xy = as_points(detections)
        conf = np.ones(len(xy)) if confidences is None else np.asarray(confidences, dtype=float).reshape(-1)
        self._confidences = conf
        return self.tracker.update(robot, xy, conf, t, footprint, outline_radius, view)

    def _people_first_goal(self, robot: np.ndarray, confirmed: np.ndarray):
        """(person xy, goal) of the most confident detected, unconfirmed, not over-attempted person; else None.

        ``people_first_mode`` "view": (centroid of the people counted, goal) of :meth:`_view_goal`;
        "crowd": that with at least ``crowd_size`` such people, else one person in the
        ``single_scenarios`` and None (the thesis' choice) in the others."""
        cfg = self.config
        tracks = self.tracker.last_assignment
        if len(confirmed) == 0 or len(tracks) != len(confirmed):
            return None
        people = self._previous_detections
        conf = self._confidences if len(self._confidences) == len(people) else np.ones(len(people))
        if cfg.people_first_mode == "view":
            return self._view_goal(robot, people, conf, confirmed, tracks)
        if cfg.people_first_mode == "crowd":
            if self._wanted(conf, confirmed, tracks).sum() >= cfg.crowd_size:
                return self._view_goal(robot, people, conf, confirmed, tracks)
            if cfg.scenario not in [x.strip().upper() for x in cfg.single_scenarios.split(",")]:
                return None
        dist = np.hypot(people[:, 0] - robot[0], people[:, 1] - robot[1])
        order = np.lexsort((dist, -conf))  # most confident first, then nearest
        for i in order.tolist():
            tid = int(tracks[i])
            if (confirmed[i] or conf[i] < cfg.people_first_min_confidence
                    or self._attempts.get(tid, 0) >= cfg.people_first_attempts):
                continue
            target = people[i]
            others = np.delete(people, i, axis=0)
            if cfg.feasible_goals:
                goal = self._new_viewpoint_goal(robot, target, others)
            else:
                goal = goals_mod.approach_goal(robot, target, cfg.people_approach_distance)
            self._attempts[tid] = self._attempts.get(tid, 0) + 1  # an infeasible person counts as attempted
            if goal is not None:
                return target.copy(), goal
        return None

    def _wanted(self, conf: np.ndarray, confirmed: np.ndarray, tracks: np.ndarray) -> np.ndarray:
        """(P,) the detected people people_first works on: unconfirmed, confidence >=
        ``people_first_min_confidence``, fewer than ``people_first_attempts`` attempts."""
        cfg = self.config
        return np.array([not confirmed[i] and conf[i] >= cfg.people_first_min_confidence
                         and self._attempts.get(int(tracks[i]), 0) < cfg.people_first_attempts
                         for i in range(len(conf))], dtype=bool)

    def _view_goal(self, robot: np.ndarray, people: np.ndarray, conf: np.ndarray, confirmed: np.ndarray,
                   tracks: np.ndarray):
        """A hop of ``view_step`` m to the feasible pose that sees the most unconfirmed people again.

        Candidates: ``n_angles`` poses on a circle of ``view_step`` around the robot, each facing the
        centroid of the detected, unconfirmed, not over-attempted people (confidence >=
        ``people_first_min_confidence``). A person counts as seen from a pose within ``view_range`` and
        ``view_half_fov``. Each counted person's attempts go up by one. None when nobody qualifies or
        no candidate sees anybody.
        """
        cfg = self.config
        want = self._wanted(conf, confirmed, tracks)
        if not want.any():
            return None
        targets = people[want]
        centroid = targets.mean(axis=0)
        theta = robot[2] + 2.0 * np.pi * np.arange(max(cfg.n_angles, 1)) / max(cfg.n_angles, 1)
        xy = robot[:2] + cfg.view_step * np.stack([np.cos(theta), np.sin(theta)], axis=1)
        yaw = np.arctan2(centroid[1] - xy[:, 1], centroid[0] - xy[:, 0])
        cand = np.column_stack([xy, yaw])
        ok = goals_mod.feasible_mask(cand, robot[:2], self.nav if cfg.feasible_goals else None, people,
                                     cfg.personal_space_radius, cfg.goal_clearance)
        dx = targets[None, :, 0] - xy[:, None, 0]
        dy = targets[None, :, 1] - xy[:, None, 1]
        bearing = np.abs(goals_mod.wrap_angle(np.arctan2(dy, dx) - yaw[:, None]))
        seen = ((np.hypot(dx, dy) <= cfg.view_range) & (bearing <= cfg.view_half_fov)).sum(axis=1)
        seen = np.where(ok, seen, -1)
        best = int(np.argmax(seen))
        if seen[best] <= 0:
            return None
        for i in np.flatnonzero(want).tolist():
            tid = int(tracks[i])
            self._attempts[tid] = self._attempts.get(tid, 0) + 1
        return centroid, cand[best]

    def _new_viewpoint_goal(self, robot: np.ndarray, target: np.ndarray, others: np.ndarray) -> Optional[np.ndarray]:
        """A feasible pose on the rings around ``target`` (facing it) that sees it from a new viewpoint.

        Candidates at least the rule's ``min_baseline`` from the robot, and, when some are, reachable
        without passing a detected person (the target too) closer than ``people_pass_clearance``
        (on a map; the way round a person in a corridor goes through their personal space, and
        the path follower stops in front of them); among them the nearest to the robot whose
        bearing from the target differs from the robot's by at least ``people_view_change`` rad
        (an occluder on the current line of sight is not in the way from there), else the nearest.
        """
        cfg = self.config
        radii = cfg.people_approach_distance + cfg.ring_step * np.arange(max(cfg.n_rings, 1))
        cand = goals_mod.ring_candidates(robot, target, radii, cfg.n_angles)
        ok = goals_mod.feasible_mask(cand, robot[:2], self.nav, others, cfg.personal_space_radius, cfg.goal_clearance)
        dist = np.hypot(cand[:, 0] - robot[0], cand[:, 1] - robot[1])
        ok &= dist >= self.confirmation.min_baseline
        if not ok.any():
            return None
        if cfg.people_pass_clearance > 0 and self.nav is not None:
            # prefer poses the robot reaches without passing anyone (the target too) closer than the clearance
            social = ok & self.nav.reachable_avoiding(robot[:2], cand[:, :2], np.vstack([others, target[None, :]]),
                                                      cfg.people_pass_clearance)
            if social.any():
                ok = social
        now = np.arctan2(robot[1] - target[1], robot[0] - target[0])
        bearing = np.arctan2(cand[:, 1] - target[1], cand[:, 0] - target[0])
        change = np.abs(goals_mod.wrap_angle(bearing - now))
        pool = ok & (change >= cfg.people_view_change)
        if not pool.any():
            pool = ok
        idx = np.flatnonzero(pool)
        return cand[idx[np.argmin(dist[idx])]].copy()

    def _execute_geometry(self, action: Action, t_l: ClusterTable, t_u: ClusterTable, weighted: np.ndarray,
                          robot: np.ndarray, people: np.ndarray):
        """Goal of the chosen action; with ``feasible_goals`` the best action that has a feasible goal."""
        cfg = self.config
        if not cfg.feasible_goals:
            if action == Action.SCANNING:
                return action, None, None, goals_mod.scanning_goal(robot, cfg.scan_distance, self.rng,
                                                                   cfg.scan_mode), ""
            table = t_l if action == Action.GO_LIKELY else t_u
            goal = goals_mod.approach_goal(robot, table.centroids[table.best], cfg.approach_distance)
            return action, table.kind, table.best, goal, ""

        # Options in order of weighted utility (ties: GO LIKELY, GO UNDEFINED, SCANNING, then group order).
        options = []
        for a, table in ((Action.GO_LIKELY, t_l), (Action.GO_UNDEFINED, t_u)):
            w = self.priorities[a]
            for k in range(table.n_clusters):
                options.append((float(w * table.utility[k]), int(a), k, a, table))
        options.append((float(weighted[Action.SCANNING]), int(Action.SCANNING), 0, Action.SCANNING, None))
        options.sort(key=lambda o: (-o[0], o[1], o[2]))
        for _, _, k, a, table in options:
            if a == Action.SCANNING:
                goal = goals_mod.feasible_scanning_goal(robot, cfg.scan_distance, self.rng, self.nav, people,
                                                        cfg.personal_space_radius, cfg.scan_mode, cfg.scan_samples,
                                                        cfg.goal_clearance)
                if goal is not None:
                    return a, None, None, goal, "" if a == action else "no feasible goal for %s" % action.name
                continue
            ppl = people
            if cfg.personal_space_includes_group:
                ppl = np.concatenate([people, table.points[table.labels == k]], axis=0)
            goal = goals_mod.feasible_approach_goal(robot, table.centroids[k], cfg.approach_distance, self.nav, ppl,
                                                    cfg.personal_space_radius, cfg.n_angles, cfg.ring_step,
                                                    cfg.n_rings, cfg.goal_clearance)
            if goal is not None:
                reason = "" if (a == action and k == table.best) else "no feasible goal for the argmax group"
                return a, table.kind, k, goal, reason
        kind = LIKELY if action == Action.GO_LIKELY else UNDEFINED if action == Action.GO_UNDEFINED else None
        table = t_l if kind == LIKELY else t_u if kind == UNDEFINED else None
        return action, kind, None if table is None else table.best, None, "no feasible goal for any action"

    # ------------------------------------------------------------------ after the action
    def observe(self, detections, succeeded: bool = True) -> RewardTerms:
        """Detections after the action (Algorithm 15 lines 15-17): step and cumulative reward.

        Also commits the chosen group's points to the memory list (see module docstring).
        ``succeeded`` is the navigation outcome of the action.
        """
        current = as_points(detections)
        terms = self.reward.step(self._previous_detections, current)
        self._previous_detections = current
        pending = self._pending
        if pending is not None and pending.target_ids.size and (succeeded or self.config.mark_visited_on_failure):
            self.memory.mark_visited(pending.target_ids)
        self._pending = None
        return terms
