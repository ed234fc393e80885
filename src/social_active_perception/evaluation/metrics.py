"""Chapter 6 metrics over repeated runs of one test configuration (thesis 6.3, Eq 6.1-6.2)."""
from __future__ import annotations

import math
from typing import Any, Dict, List, Sequence

import numpy as np


def accuracy_eq_6_1(found_per_run: Sequence[int], n_true: int, false_people_per_run: Sequence[int]) -> float:
    """Eq 6.1 over ``len(found_per_run)`` runs (the thesis used 10).

    With people: A = sum over runs and people of a(test, p_i) / (runs * n_true), a = 1 when the
    person was found during the run (Eq 6.2). Without people the thesis scores "the error about
    false positive detection": A = 1 - (runs with at least one false person) / runs.
    """
    runs = len(found_per_run)
    if runs == 0:
        raise ValueError("no runs")
    if n_true > 0:
        return float(sum(min(int(f), n_true) for f in found_per_run)) / (runs * n_true)
    return 1.0 - sum(1 for fp in false_people_per_run if fp > 0) / float(runs)


def mean_std(values: Sequence[float]) -> Dict[str, float]:
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        return {"mean": float("nan"), "std": float("nan"), "min": float("nan"), "max": float("nan")}
    return {"mean": float(v.mean()), "std": float(v.std()), "min": float(v.min()), "max": float(v.max())}


# Result keys of each detection definition (evaluation/episode.py EpisodeResult):
# "any" = thesis Eq 6.2 (one detection >= 0.35), "tracked" = policy/confirmation.py.
RULE_KEYS: Dict[str, Dict[str, str]] = {
    "any": {"found": "found_ids", "first": "first_found_action", "false_people": "false_people",
            "objects": "false_people_objects"},
    "tracked": {"found": "confirmed_found_ids", "first": "first_confirmed_action",
                "false_people": "confirmed_false_people", "objects": "confirmed_false_people_objects"},
}


def _keys(rule: str) -> Dict[str, str]:
    if rule not in RULE_KEYS:
        raise ValueError("rule must be one of %s, got %r" % (tuple(RULE_KEYS), rule))
    return RULE_KEYS[rule]


def actions_to_first(result: Dict[str, Any], rule: str = "any") -> float:
    """Actions executed before the first person was found (0 = already from the start pose); nan if none.

    ``rule`` "tracked": before the first person was *confirmed* (policy/confirmation.py).
    """
    firsts = list(result[_keys(rule)["first"]].values())
    return float(min(firsts)) if firsts else float("nan")


def actions_to_max(result: Dict[str, Any], rule: str = "any") -> float:
    """Minimum number of actions needed to reach the run's maximum of people found (thesis 6.3)."""
    firsts = list(result[_keys(rule)["first"]].values())
    return float(max(firsts)) if firsts else float("nan")


def summarize_config(results: List[Dict[str, Any]], rule: str = "any") -> Dict[str, Any]:
    """Metrics of the runs of one (world, scenario, policy) under one detection definition."""
    if not results:
        raise ValueError("no results")
    keys = _keys(rule)
    n_true = int(results[0]["n_true_people"])
    found = [len(r[keys["found"]]) for r in results]
    fps = [int(r[keys["false_people"]]) for r in results]
    firsts = [actions_to_first(r, rule) for r in results]
    firsts = [f for f in firsts if not math.isnan(f)]
    maxes = [actions_to_max(r, rule) for r in results]
    maxes = [m for m in maxes if not math.isnan(m)]
    objects: Dict[str, int] = {}
    for r in results:
        for kind, n in (r.get(keys["objects"]) or {}).items():
            objects[kind] = objects.get(kind, 0) + int(n)
    return {
        "rule": rule,
        "runs": len(results),
        "n_true_people": n_true,
        "people_found": mean_std(found),
        "all_found_fraction": (sum(1 for f in found if f >= n_true) / len(found)) if n_true else float("nan"),
        "accuracy": accuracy_eq_6_1(found, n_true, fps),
        "false_people": mean_std(fps),
        "runs_with_false_people": sum(1 for f in fps if f > 0),
        "false_people_objects": objects,  # summed over the runs: obstacle kind next to each false person
        "fraction_found": mean_std([f / float(n_true) for f in found]) if n_true else mean_std([]),
        # per seed, for paired comparisons between policies run on the same seeds
        "fraction_found_by_seed": ({str(r["seed"]): f / float(n_true) for r, f in zip(results, found)}
                                   if n_true and all("seed" in r for r in results) else {}),
        "actions_total": mean_std([r["actions"] for r in results]),
        "actions_to_first_detection": mean_std(firsts),
        "actions_to_max_people": mean_std(maxes),
        "sim_time_s": mean_std([r["sim_time"] for r in results]),
        "wall_time_s": mean_std([r["wall_time"] for r in results]),
        "distance_m": mean_std([r["distance"] for r in results]),
        "collisions": mean_std([r["collisions"] for r in results]),
    }


def paired_difference(a: Dict[str, float], b: Dict[str, float], level: float = 0.95) -> Dict[str, float]:
    """Mean of ``a[k] - b[k]`` over the keys (seeds) both have, with a Student-t ``level`` interval.

    Returns ``{"n", "mean", "low", "high"}`` (NaN bounds with fewer than two pairs). Same seeds ->
    same world draws, so the pairing removes the seed-to-seed spread both policies share.
    """
    keys = sorted(set(a) & set(b))
    return mean_interval([float(a[k]) - float(b[k]) for k in keys], level)


def distance_confidence_correlation(pairs: Sequence[Sequence[float]]) -> Dict[str, float]:
    """Thesis 6.4.8: Pearson correlation and least-squares line of confidence vs robot-person distance."""
    a = np.asarray(pairs, dtype=float).reshape(-1, 2)
    out = {"n": int(a.shape[0]), "correlation": float("nan"), "slope": float("nan"), "intercept": float("nan")}
    if a.shape[0] >= 3 and np.std(a[:, 0]) > 0 and np.std(a[:, 1]) > 0:
        out["correlation"] = float(np.corrcoef(a[:, 0], a[:, 1])[0, 1])
        slope, intercept = np.polyfit(a[:, 0], a[:, 1], 1)
        out["slope"], out["intercept"] = float(slope), float(intercept)
    return out


def mean_interval(values: Sequence[float], level: float = 0.95) -> Dict[str, float]:
    """Mean of ``values`` with a Student-t ``level`` interval: ``{"n", "mean", "low", "high"}`` (NaN bounds
    with fewer than two values; a zero spread gives the mean as both bounds)."""
    v = np.asarray([float(x) for x in values], dtype=float)
    if v.size == 0:
        return {"n": 0, "mean": float("nan"), "low": float("nan"), "high": float("nan")}
    if v.size < 2:
        return {"n": 1, "mean": float(v[0]), "low": float("nan"), "high": float("nan")}
    from scipy import stats

    half = float(stats.t.ppf(0.5 + 0.5 * level, v.size - 1) * v.std(ddof=1) / math.sqrt(v.size))
    return {"n": int(v.size), "mean": float(v.mean()), "low": float(v.mean() - half), "high": float(v.mean() + half)}


def wilson_interval(k: int, n: int, level: float = 0.95) -> Dict[str, float]:
    """Share ``k / n`` with its Wilson score ``level`` interval (valid near 0 and 1, unlike the normal
    approximation): ``{"n", "k", "mean", "low", "high"}`` (NaN with ``n`` 0)."""
    if n <= 0:
        return {"n": 0, "k": 0, "mean": float("nan"), "low": float("nan"), "high": float("nan")}
    if not 0 <= k <= n:
        raise ValueError("need 0 <= k <= n, got k=%r n=%r" % (k, n))
    from scipy import stats

    z = float(stats.norm.ppf(0.5 + 0.5 * level))
    p = k / float(n)
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return {"n": int(n), "k": int(k), "mean": p, "low": max(0.0, centre - half), "high": min(1.0, centre + half)}
