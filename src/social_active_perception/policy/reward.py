"""Step and cumulative reward of the deterministic policy (thesis 5.6.4, Eq 5.10, 5.19-5.25).

Step reward, Eq 5.20::

    dR = a11 dp + b12 p_common + g13 p_new    if dp > 0
    dR = a21 dp + b22 p_common + g23 p_lost   if dp <= 0

with ``dp = p_t - p_{t-1}`` (people detected after minus before the action), ``p_common`` the
people detected at both steps, ``p_new`` those only at ``t``, ``p_lost`` those only at ``t-1``.
Weight matrices: DISCOVER Eq 5.23 ``[[1, 0.5, 2], [1, 0.5, -0.5]]``, DANGER Eq 5.24
``[[1, 1, 2], [1, 1, -2]]``; Eq 5.19 is the unweighted ``[[1, 1, 1], [1, 1, -1]]``.

Note on Eq 5.25: it multiplies both rows by the same detection array ``[dp, p_common, p_new]``
(Eq 5.21). Taken literally the loss row would weight ``p_new``; Table 5.16 (dp = -2, common 3,
new 1, lost 3 -> -2) is only reproduced with ``p_lost`` in the second row, as Eq 5.19/5.20 say.
This module follows Eq 5.20 (see :func:`reward_rows`, and the tests of Tables 5.15 and 5.16).

Common / new / lost are obtained by matching the detections of the two steps (global frame) one
to one within ``match_radius`` metres (Hungarian algorithm; thesis Fig 5.28: "dots close enough
to crosses are tracked to be the same person"; the radius is not given in the thesis).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Dict, Tuple

import numpy as np

from social_active_perception.policy.memory import as_points, gated_assignment

REWARD_WEIGHTS: Dict[str, Tuple[Tuple[float, float, float], Tuple[float, float, float]]] = {
    "DISCOVER": ((1.0, 0.5, 2.0), (1.0, 0.5, -0.5)),  # Eq 5.23
    "DANGER": ((1.0, 1.0, 2.0), (1.0, 1.0, -2.0)),  # Eq 5.24
    "UNWEIGHTED": ((1.0, 1.0, 1.0), (1.0, 1.0, -1.0)),  # Eq 5.19
}
"""Reward weight matrices (Eq 5.22): row 0 for a gain (dp > 0), row 1 otherwise."""

DEFAULT_MATCH_RADIUS = 0.5
"""Metres; a person is the same person at both steps when found again this close (not in the thesis)."""


def reward_weights_for(scenario: str) -> np.ndarray:
    key = str(scenario).upper()
    if key not in REWARD_WEIGHTS:
        raise ValueError("unknown scenario %r (expected one of %s)" % (scenario, tuple(REWARD_WEIGHTS)))
    return np.asarray(REWARD_WEIGHTS[key], dtype=float)


@dataclass(frozen=True)
class DetectionChange:
    """People counts of two consecutive detections (Tables 5.15 / 5.16 components)."""

    previous: int
    current: int
    common: int
    new: int
    lost: int

    @property
    def delta(self) -> int:
        """``dp = p_t - p_{t-1}`` (= new - lost)."""
        return self.current - self.previous


def match_detections(previous, current, match_radius: float = DEFAULT_MATCH_RADIUS) -> DetectionChange:
    """Count common / new / lost people between detections ``previous`` (N, 2) and ``current`` (M, 2)."""
    prev = as_points(previous)
    curr = as_points(current)
    ia, _ = gated_assignment(prev, curr, match_radius)
    common = int(len(ia))
    return DetectionChange(len(prev), len(curr), common, len(curr) - common, len(prev) - common)


def step_reward(delta_p: float, common: float, new: float, lost: float, weights) -> float:
    """Eq 5.20 with a 2x3 weight matrix (Eq 5.22-5.24)."""
    w = np.asarray(weights, dtype=float).reshape(2, 3)
    if delta_p > 0:
        return float(w[0] @ np.array([delta_p, common, new], dtype=float))
    return float(w[1] @ np.array([delta_p, common, lost], dtype=float))


def reward_rows(delta_p: float, common: float, new: float, lost: float, weights) -> np.ndarray:
    """Eq 5.25 made consistent with Eq 5.20: ``[reward_gain, reward_loss]``.

    The gain row multiplies ``[dp, common, new]`` and the loss row ``[dp, common, lost]``; the
    step reward is the first when ``dp > 0``, else the second.
    """
    w = np.asarray(weights, dtype=float).reshape(2, 3)
    return np.array([w[0] @ np.array([delta_p, common, new], dtype=float),
                     w[1] @ np.array([delta_p, common, lost], dtype=float)])


@dataclass(frozen=True)
class RewardTerms:
    """One step of Algorithm 15 lines 15-17: counts, step reward and cumulative reward (Eq 5.10)."""

    previous: int
    current: int
    delta_p: int
    common: int
    new: int
    lost: int
    delta_reward: float
    cumulative_reward: float

    def to_dict(self) -> dict:
        return asdict(self)


class RewardTracker:
    """Eq 5.10: ``R_t = R_{t-1} + dR_{t,t-1}``, starting from ``R_0 = 0``."""

    def __init__(self, weights, match_radius: float = DEFAULT_MATCH_RADIUS) -> None:
        self.weights = np.asarray(weights, dtype=float).reshape(2, 3)
        self.match_radius = float(match_radius)
        self.total = 0.0
        self.steps = 0

    def step(self, previous, current) -> RewardTerms:
        change = match_detections(previous, current, self.match_radius)
        return self.add(change)

    def add(self, change: DetectionChange) -> RewardTerms:
        dr = step_reward(change.delta, change.common, change.new, change.lost, self.weights)
        self.total += dr
        self.steps += 1
        return RewardTerms(change.previous, change.current, change.delta, change.common, change.new,
                           change.lost, dr, self.total)

    def reset(self) -> None:
        self.total = 0.0
        self.steps = 0
