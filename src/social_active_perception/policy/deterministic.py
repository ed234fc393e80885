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

Beyond the thesis: a :class:`~social_active_perception.policy.strategy.Strategy` may replace the
Eq 5.18 argmax with a goal of its own (:meth:`DeterministicPolicy.choose` asks it after the thesis'
tables and argmax, before the thesis goal is drawn). With ``people_first`` on for the config's
scenario the policy uses :class:`~social_active_perception.policy.people_first.PeopleFirstStrategy`
(presets ``social_confirm*``); without a strategy the policy is the thesis' Algorithm 15 alone.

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
from social_active_perception.policy.confirmation import ConfirmationConfig
from social_active_perception.policy.memory import PointMemory, as_points
from social_active_perception.policy.people_first import PeopleFirstStrategy
from social_active_perception.policy.reward import RewardTerms, RewardTracker
from social_active_perception.policy.strategy import Observation, Strategy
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
    """Algorithm 15 without ROS: ``decide`` (or ``choose``) -> execute ``Decision.goal`` -> ``observe``.

    ``scenario`` ("DANGER" / "DISCOVER") overrides ``config.scenario``; ``config`` defaults to the
    ``thesis_examples`` preset (see :func:`~social_active_perception.policy.config.load_policy_config`).
    ``rng`` drives SCANNING; by default ``numpy.random.default_rng(config.seed)``. ``confirmation``
    is the tracked rule of the ``people_first`` strategy (default: :class:`ConfirmationConfig`
    ``tracked``). ``strategy`` replaces the one the config selects (:func:`default_strategy`).
    """

    def __init__(self, scenario: Optional[str] = None, config: Optional[PolicyConfig] = None,
                 rng: Optional[np.random.Generator] = None,
                 confirmation: Optional[ConfirmationConfig] = None, strategy: Optional[Strategy] = None) -> None:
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
        self._decisions = 0
        self.confirmation = (replace(confirmation, rule="tracked") if confirmation
                             else ConfirmationConfig(rule="tracked"))
        self.strategy = strategy if strategy is not None else default_strategy(cfg, self.confirmation)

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
        if self.strategy is not None:
            self.strategy.set_map(self.nav)

    def reset(self) -> None:
        """Forget IDs, memory, reward, the last detections and the strategy's state (a new run)."""
        cfg = self.config
        self.memory = PointMemory(cfg.association_radius, cfg.first_id, cfg.update_positions)
        self.reward.reset()
        self._previous_detections = np.empty((0, 2))
        self._pending = None
        self._decisions = 0
        if self.strategy is not None:
            self.strategy.reset()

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
        return ClusterTable(kind=kind, points=points, ids=ids, labels=res.labels, centroids=res.centroids,
                            sizes=res.sizes, x=x, d=d, exp_term=exp_term, log_term=log_term,
                            utility=np.asarray(u, dtype=float), best=best)

    def decide(self, robot_pose, likely_points, undefined_points, detections=None, confidences=None,
               time: Optional[float] = None, footprint=None, outline_radius=None, view=None,
               moving=None) -> Decision:
        """Choose the next action (Algorithm 15 lines 2-12) from loose arrays: :meth:`choose` of an
        :class:`~social_active_perception.policy.strategy.Observation` built from them.

        ``robot_pose`` [x, y, yaw]; ``likely_points`` (N_L, 2) and ``undefined_points`` (N_U, 2)
        the classified laser points; ``detections`` (P, 2) the people detected now (the count
        before the action for the reward; None keeps the detections of the last :meth:`observe`).
        All in the global frame. ``confidences`` (P,) of the detections (None: 1.0), ``time``
        (s, None: the decision count), ``footprint`` (P,) (outline RMS in m, nan = unknown; None: not
        measured), ``outline_radius`` (P,) (that outline's fitted circle radius, m), ``view`` (the
        window's median scan, a LaserView; None: occlusion unknown) and ``moving`` (P,) (the perception
        tracker's flag; None: unknown) feed the strategy (the person tracker of ``people_first``).
        Raises ValueError on malformed or non-finite input.
        """
        obs = Observation.from_inputs(robot_pose, likely_points, undefined_points, detections, confidences,
                                      float(self._decisions if time is None else time), footprint, outline_radius,
                                      view, moving)
        return self.choose(obs)

    def choose(self, obs: Observation) -> Decision:
        """Choose the next action (Algorithm 15 lines 2-12) for ``obs`` (see the module docstring)."""
        cfg = self.config
        self._decisions += 1
        robot, likely, undefined = obs.robot_pose, obs.likely, obs.undefined
        if obs.people is not None:
            self._previous_detections = obs.people
        people = self._previous_detections

        ids = self.memory.assign_ids(np.concatenate([likely, undefined], axis=0))
        t_l = self._table(LIKELY, likely, ids[:len(likely)], robot[:2])
        t_u = self._table(UNDEFINED, undefined, ids[len(likely):], robot[:2])
        maxima = np.array([t_l.max_utility, t_u.max_utility,
                           scanning_utility(len(likely), len(undefined), cfg.epsilon)])
        thesis_action, weighted = choose_action(maxima[0], maxima[1], maxima[2], self.priorities)

        proposal = self.strategy.propose(obs) if self.strategy is not None else None
        if proposal is not None:
            action, kind, cluster, goal = Action.GO_LIKELY, proposal.kind, None, proposal.goal
            fallback = self.strategy.name
            centroid = proposal.target
            distance: Optional[float] = float(np.hypot(*(centroid - robot[:2])))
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
        decision = Decision(scenario=cfg.scenario, action=action, thesis_action=thesis_action,
                            priorities=self.priorities.copy(), max_utilities=maxima, weighted=weighted,
                            n_likely=len(likely), n_undefined=len(undefined), n_people=len(people), likely=t_l,
                            undefined=t_u, robot_pose=robot, target_kind=kind, target_cluster=cluster,
                            target_centroid=centroid, target_distance=distance, target_ids=target_ids, goal=goal,
                            fallback=fallback)
        self._pending = decision
        return decision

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


def default_strategy(config: PolicyConfig, confirmation: ConfirmationConfig) -> Optional[Strategy]:
    """The strategy ``config`` selects: :class:`PeopleFirstStrategy` when ``people_first`` applies to its
    scenario (:attr:`PolicyConfig.people_first_active`), else None (the thesis policy alone)."""
    return PeopleFirstStrategy(config, confirmation) if config.people_first_active else None
