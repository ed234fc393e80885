"""``people_first`` (presets ``social_confirm``, ``social_confirm_view``, ``social_confirm_auto``): beyond the thesis.

The strategy keeps a :class:`~social_active_perception.policy.confirmation.PersonTracker` (the
tracked rule) of the people detected at each decision. In the scenarios of ``people_first_scenarios``
a detected person not yet confirmed, detected now with confidence >= ``people_first_min_confidence``
and approached fewer than ``people_first_attempts`` times, is approached first instead of the
thesis' Eq 5.18 argmax (``people_first_mode``):

* ``single``: the most confident such person, then the nearest, from a feasible pose
  ``people_approach_distance`` from it and a new viewing direction (:meth:`PeopleFirstStrategy._new_viewpoint_goal`);
  an infeasible person counts as attempted;
* ``view``: a hop of ``view_step`` m to the feasible pose that sees the most such people again
  (:meth:`PeopleFirstStrategy._view_goal`); every person counted is attempted once more;
* ``crowd``: ``view`` with at least ``crowd_size`` such people, else ``single`` in the
  ``single_scenarios`` and the thesis' choice in the others.

The decision then has ``target_kind`` ``"PERSON"``, action GO LIKELY, the plain argmax in
``thesis_action`` and ``fallback`` ``"people_first"``. All positions in ``map``.
"""
from __future__ import annotations

from typing import Dict, Optional, Tuple

import numpy as np

from social_active_perception.navigation.grid import NavigableMap
from social_active_perception.policy import goals as goals_mod
from social_active_perception.policy.config import PolicyConfig
from social_active_perception.policy.confirmation import ConfirmationConfig, PersonTracker
from social_active_perception.policy.strategy import Observation, Proposal, Strategy

PEOPLE_FIRST = "people_first"


class PeopleFirstStrategy(Strategy):
    """Approach detected, unconfirmed people before the thesis' choice (module docstring).

    ``config`` supplies the ``people_*``, ``view_*``, ``crowd_size`` and goal-feasibility keys;
    ``confirmation`` is the tracked rule (its ``min_baseline`` is also the least distance of a new
    viewpoint from the robot).
    """

    name = PEOPLE_FIRST

    def __init__(self, config: PolicyConfig, confirmation: ConfirmationConfig) -> None:
        self.config = config
        self.confirmation = confirmation
        self.tracker = PersonTracker(confirmation)
        self.nav: Optional[NavigableMap] = None
        self._attempts: Dict[int, int] = {}

    def reset(self) -> None:
        self.tracker.reset()
        self._attempts = {}

    def set_map(self, nav: Optional[NavigableMap]) -> None:
        self.nav = nav

    def propose(self, obs: Observation) -> Optional[Proposal]:
        """Track ``obs.people``, then the goal of the module docstring (None: keep the thesis' choice)."""
        if obs.people is None:
            self.tracker.last_assignment = np.zeros(0, dtype=np.int64)
            return None
        confirmed = self.tracker.update(obs.robot_pose, obs.people, obs.confidences, obs.time, obs.footprint,
                                        obs.outline_radius, obs.view, obs.moving)
        if not len(confirmed):
            return None
        found = self._goal(obs.robot_pose, obs.people, obs.confidences, confirmed, self.tracker.last_assignment)
        return None if found is None else Proposal(target=found[0], goal=found[1])

    def _goal(self, robot: np.ndarray, people: np.ndarray, conf: np.ndarray, confirmed: np.ndarray,
              tracks: np.ndarray) -> Optional[Tuple[np.ndarray, np.ndarray]]:
        """(person xy or the centroid of the people counted, goal) by ``people_first_mode``; else None."""
        cfg = self.config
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
                   tracks: np.ndarray) -> Optional[Tuple[np.ndarray, np.ndarray]]:
        """A hop of ``view_step`` m to the feasible pose that sees the most unconfirmed people again.

        Candidates: ``n_angles`` poses on a circle of ``view_step`` around the robot, each facing the
        centroid of the detected, unconfirmed, not over-attempted people (confidence >=
        ``people_first_min_confidence``). A person counts as seen from a pose within ``view_range`` and
        ``view_half_fov`` and, with ``people_need_sight`` (and a map), with a clear line of sight on the map. Each counted person's attempts go up by one. None when nobody qualifies or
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
        in_view = (np.hypot(dx, dy) <= cfg.view_range) & (bearing <= cfg.view_half_fov)
        if cfg.people_need_sight and self.nav is not None:  # a person behind a wall of the map is not seen
            for j in range(len(targets)):
                in_view[:, j] &= self.nav.sight(xy, targets[j])
        seen = in_view.sum(axis=1)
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
        With ``people_need_sight`` (and a map), poses that see the target past the map's walls are
        preferred (:meth:`NavigableMap.sight`).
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
        if cfg.people_need_sight and self.nav is not None:
            # prefer poses with a clear line of sight to the target on the map: a ring pose in the next
            # room or behind a partition is near the person but does not see them
            clear = ok & self.nav.sight(cand[:, :2], target)
            if clear.any():
                ok = clear
        now = np.arctan2(robot[1] - target[1], robot[0] - target[0])
        bearing = np.arctan2(cand[:, 1] - target[1], cand[:, 0] - target[0])
        change = np.abs(goals_mod.wrap_angle(bearing - now))
        pool = ok & (change >= cfg.people_view_change)
        if not pool.any():
            pool = ok
        idx = np.flatnonzero(pool)
        return cand[idx[np.argmin(dist[idx])]].copy()
