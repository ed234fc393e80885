"""What a decision sees, and the interface of the extensions beside the thesis policy (ROS-free).

:class:`Observation` is one perception window as the policy reads it (``map`` frame, SI units),
validated once when it is built. A :class:`Strategy` may replace the thesis' Eq 5.18 argmax of
:class:`~social_active_perception.policy.deterministic.DeterministicPolicy` with a goal of its own
(a :class:`Proposal`); returning None keeps the thesis decision. The thesis core never depends on
a strategy: without one it is Algorithm 15 as written. The one strategy so far is
:class:`~social_active_perception.policy.people_first.PeopleFirstStrategy` (``people_first``).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from social_active_perception.navigation.grid import NavigableMap
from social_active_perception.perception.footprint import footprints_from_json
from social_active_perception.perception.window import LaserView
from social_active_perception.policy import goals as goals_mod
from social_active_perception.policy.confirmation import moving_flags
from social_active_perception.policy.memory import as_points

PERSON = "PERSON"
"""``Decision.target_kind`` of a goal at a detected person (a strategy's :class:`Proposal`)."""


@dataclass(frozen=True)
class Observation:
    """The inputs of one decision, all in the global frame (``map``).

    ``robot_pose`` [x, y, yaw]; ``likely`` (N_L, 2) and ``undefined`` (N_U, 2) the classified laser
    points; ``people`` (P, 2) the people detected in this window, or None when the caller gave none
    (the reward then counts the detections of the last ``observe``); per person ``confidences`` (P,),
    ``footprint`` (P,) (outline circle-fit RMS, m, nan = not measured) and ``outline_radius`` (P,)
    (that circle's radius, m, nan = unknown) - all three empty when ``people`` is None; ``time`` (s)
    the person tracker's clock; ``view`` the window's median scan (None: occlusion unknown); ``moving``
    (P,) bool the perception tracker's flag per person (all False when unknown or ``people`` is None).
    Build it with :meth:`from_inputs`, which validates.
    """

    robot_pose: np.ndarray
    likely: np.ndarray
    undefined: np.ndarray
    people: Optional[np.ndarray]
    confidences: np.ndarray
    footprint: np.ndarray
    outline_radius: np.ndarray
    time: float
    view: Optional[LaserView] = None
    moving: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))

    @classmethod
    def from_inputs(cls, robot_pose, likely_points, undefined_points, detections=None, confidences=None,
                    time: float = 0.0, footprint=None, outline_radius=None, view=None, moving=None) -> Observation:
        """Validate and convert (array-likes, ``footprint_json`` lists, a LaserView or its JSON).

        ``confidences`` None: 1.0 each; ``footprint`` / ``outline_radius`` None: not measured (nan);
        ``moving`` None or empty: unknown (all False).
        Raises ValueError on malformed or non-finite poses and points and on per-person arrays whose
        length is not the number of people.
        """
        robot = goals_mod.as_pose(robot_pose)
        likely = as_points(likely_points)
        undefined = as_points(undefined_points)
        empty = np.zeros(0)
        if detections is None:
            return cls(robot, likely, undefined, None, empty, empty, empty, float(time), LaserView.from_json(view))
        people = as_points(detections)
        conf = np.ones(len(people)) if confidences is None else np.asarray(confidences, dtype=float).reshape(-1)
        if len(conf) != len(people):
            raise ValueError("%d people but %d confidences" % (len(people), len(conf)))
        return cls(robot, likely, undefined, people, conf, footprints_from_json(footprint, len(people)),
                   footprints_from_json(outline_radius, len(people)), float(time), LaserView.from_json(view),
                   moving_flags(moving, len(people)))


@dataclass(frozen=True)
class Proposal:
    """A strategy's choice: drive to ``goal`` [x, y, yaw] (map) to look at ``target`` [x, y] (map).

    The decision reports it as action GO LIKELY on a target of kind ``kind``; the LIKELY points
    within ``match_radius`` of ``target`` enter the memory list like a chosen group's.
    """

    target: np.ndarray
    goal: np.ndarray
    kind: str = PERSON


class Strategy:
    """An extension that may override the thesis' choice; ``name`` becomes ``Decision.fallback``.

    The policy calls :meth:`propose` once per decision (after the thesis' tables and argmax, before
    the thesis goal is drawn), :meth:`set_map` with every new map and :meth:`reset` at a new run.
    """

    name = "strategy"

    def reset(self) -> None:
        pass

    def set_map(self, nav: Optional[NavigableMap]) -> None:
        pass

    def propose(self, obs: Observation) -> Optional[Proposal]:
        raise NotImplementedError
