"""Utilities, priorities and action choice of the deterministic policy (thesis 5.6.1-5.6.2).

* Group utility, Eq 5.12: ``U(x, d, eps) = e^x / d^2 + ln(x + eps)``, ``x`` = not-yet-visited
  points of the group, ``d`` = robot-group distance [m], ``eps = 1e-15``; the piecewise first
  version Eq 5.11 (``ln(x + eps)`` for ``0 <= x <= 0.5``, ``e^x / d^2`` above) as an option.
* Not in the thesis, an option (``utility_form: saturating``): ``e^{x_s} (1 - e^{-x/x_s}) / d^2 +
  ln(x + eps)`` with ``x_s = saturation_points``. Eq 5.12's ``e^x`` makes a group of 56 wall points
  ~10^20 times more urgent than a 9-point pair of legs, so the factor-2 scenario priorities of
  Eq 5.8 can never change the choice (measured: DANGER and DISCOVER pick the same first action
  in 57 of 60 lab runs). Saturating, the count stops mattering beyond ~``x_s`` points (one leg's
  worth) while the scale near ``x_s`` stays that of Eq 5.12 (so SCANNING is as rare as before).
* Scanning utility, Eq 5.14: ``|N|^2 / ((|L| + eps)(|U| + eps))`` with ``|N| = |L| + |U|``.
* Priorities, Eq 5.8: DANGER ``[1.0, 0.5, 0.1]``, DISCOVER ``[0.5, 1.0, 0.1]``.
* Action, Eq 5.15-5.18: ``argmax [a_P[0] max_L, a_P[1] max_U, a_P[2] max_S]``.

Edge cases the thesis leaves open, decided here:

* The maximum over no groups (no LIKELY or no UNDEFINED points) is ``-inf`` (the identity of
  max), and ``w * -inf`` stays ``-inf`` even for a weight of 0, so an action without a group can
  never win; with no points at all ``max_S = 0 / eps^2 = 0`` and SCANNING is chosen.
* Ties go to the first action in the order GO LIKELY, GO UNDEFINED, SCANNING (``numpy.argmax``).
* ``e^x`` overflows to ``inf`` above x ~ 709 points (not reachable with 106 + 106 points).
* ``d = 0`` gives ``inf`` as written; callers clamp ``d`` with ``min_distance`` (policy config).
"""
from __future__ import annotations

import math
from enum import IntEnum
from typing import Dict, Sequence, Tuple

import numpy as np

EPSILON = 1e-15
"""Thesis footnote 9."""

PIECEWISE_THRESHOLD = 0.5
"""Threshold t of Eq 5.11, eps < t < 1 (thesis footnote 10)."""

PRIORITIES: Dict[str, Tuple[float, float, float]] = {
    "DANGER": (1.0, 0.5, 0.1),
    "DISCOVER": (0.5, 1.0, 0.1),
}
"""Action priorities a_P = [alpha, beta, gamma] per scenario, Eq 5.8."""

SCENARIOS = tuple(PRIORITIES)


class Action(IntEnum):
    """The action set, coded {0, 1, 2} as in the thesis (5.6.1)."""

    GO_LIKELY = 0
    GO_UNDEFINED = 1
    SCANNING = 2

    @property
    def label(self) -> str:
        return self.name.replace("_", " ")


def priorities_for(scenario: str) -> Tuple[float, float, float]:
    """Eq 5.8: the priority weights of ``"DANGER"`` or ``"DISCOVER"`` (case-insensitive)."""
    key = str(scenario).upper()
    if key not in PRIORITIES:
        raise ValueError("unknown scenario %r (expected one of %s)" % (scenario, SCENARIOS))
    return PRIORITIES[key]


def group_utility_terms(x, d, eps: float = EPSILON) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The two terms of Eq 5.12 and their sum: ``(e^x / d^2, ln(x + eps), U)`` (the table columns)."""
    x = np.asarray(x, dtype=float)
    d = np.asarray(d, dtype=float)
    with np.errstate(over="ignore", divide="ignore"):
        exp_term = np.exp(x) / (d * d)
        log_term = np.log(x + eps)
    return exp_term, log_term, exp_term + log_term


def group_utility(x, d, eps: float = EPSILON) -> np.ndarray:
    """Eq 5.12: ``e^x / d^2 + ln(x + eps)`` (vectorised over groups)."""
    return group_utility_terms(x, d, eps)[2]


def group_utility_saturating(x, d, saturation_points: float, eps: float = EPSILON) -> np.ndarray:
    """``e^{x_s} (1 - e^{-x / x_s}) / d^2 + ln(x + eps)`` (option beside Eq 5.12, see the module doc)."""
    x = np.asarray(x, dtype=float)
    d = np.asarray(d, dtype=float)
    xs = float(saturation_points)
    if not xs > 0:
        raise ValueError("saturation_points must be > 0")
    with np.errstate(divide="ignore"):
        return math.exp(xs) * -np.expm1(-x / xs) / (d * d) + np.log(x + eps)


def group_utility_piecewise(x, d, eps: float = EPSILON, threshold: float = PIECEWISE_THRESHOLD) -> np.ndarray:
    """Eq 5.11: ``ln(x + eps)`` if ``0 <= x <= threshold`` else ``e^x / d^2``."""
    exp_term, log_term, _ = group_utility_terms(x, d, eps)
    return np.where(np.asarray(x, dtype=float) <= threshold, log_term, exp_term)


def scanning_utility(n_likely, n_undefined, eps: float = EPSILON) -> float:
    """Eq 5.14: ``(|L| + |U|)^2 / ((|L| + eps)(|U| + eps))``."""
    n_l = float(n_likely)
    n_u = float(n_undefined)
    if n_l < 0 or n_u < 0:
        raise ValueError("set sizes must be >= 0")
    return (n_l + n_u) ** 2 / ((n_l + eps) * (n_u + eps))


def max_utility(utilities) -> float:
    """Eq 5.15 / 5.16: the maximum group utility; ``-inf`` when there is no group."""
    u = np.asarray(utilities, dtype=float).reshape(-1)
    return float(u.max()) if u.size else float("-inf")


def weighted_utilities(maxima: Sequence[float], priorities: Sequence[float]) -> np.ndarray:
    """``a_P * [max_L, max_U, max_S]``, keeping ``-inf`` as ``-inf`` (no ``0 * -inf = nan``)."""
    m = np.asarray(maxima, dtype=float).reshape(3)
    w = np.asarray(priorities, dtype=float).reshape(3)
    with np.errstate(invalid="ignore"):
        return np.where(np.isneginf(m), -np.inf, w * m)


def choose_action(max_likely: float, max_undefined: float, max_scanning: float,
                  priorities: Sequence[float]) -> Tuple[Action, np.ndarray]:
    """Eq 5.18: the action with the largest weighted utility and the weighted utilities."""
    weighted = weighted_utilities([max_likely, max_undefined, max_scanning], priorities)
    if np.isnan(weighted).any():
        raise ValueError("utilities must not be NaN: %s" % (weighted,))
    return Action(int(np.argmax(weighted))), weighted
