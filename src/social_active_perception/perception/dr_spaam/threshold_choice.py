"""Confidence threshold of a pipeline chosen on the tune sets only (issue 15).

The rule: among thresholds ``0.30, 0.35, ..., 0.90`` keep those at which no goal clutter class (cone,
table leg, bin) is confidently detected in more than ``max_clutter_share`` of the generated *tune*
worlds' scans, and take the one with the highest mean of two F1 scores (0.5 m matching): the real
tune composites (people from positive_6 / positive_7 pasted into the held-out part of negative_2,
perception/dr_spaam/real_sets.py) and the simulated generated *tune* worlds (TIAGo layout). Neither
the evaluation bag nor the held-out / test worlds are looked at.
"""
from __future__ import annotations

from typing import Any, Dict, List, Optional, Sequence

import numpy as np

from . import metrics

THRESHOLDS = tuple(round(0.30 + 0.05 * k, 2) for k in range(13))
GOAL_CLUTTER = ("cone", "table_leg", "bin")


def f1_rows(scored: Any, thresholds: Sequence[float] = THRESHOLDS) -> Dict[float, Dict[str, float]]:
    """Precision / recall / F1 at 0.5 m per threshold of an :class:`.evaluation.Scored`."""
    out = {}
    for t in thresholds:
        c = metrics.confusion(scored.dets, scored.confs, scored.gts, radius=0.5, threshold=t).as_dict()
        out[float(t)] = {"precision": c["precision"], "recall": c["recall"], "f1": c["f1"]}
    return out


def clutter_shares(best_conf: Dict[str, Sequence[float]], thresholds: Sequence[float] = THRESHOLDS
                   ) -> Dict[float, Dict[str, float]]:
    """Per threshold and clutter class: share of scans whose most confident detection near a visible
    part of the class reaches the threshold (``best_conf[class]``: one value per scan, 0 = none)."""
    return {float(t): {c: float(np.mean(np.asarray(v, dtype=np.float64) >= t)) for c, v in best_conf.items() if len(v)}
            for t in thresholds}


def choose(real: Dict[float, Dict[str, float]], sim: Dict[float, Dict[str, float]],
           clutter: Dict[float, Dict[str, float]], max_clutter_share: float = 0.05,
           classes: Sequence[str] = GOAL_CLUTTER) -> Optional[float]:
    """The threshold of the rule (module docstring); None when no threshold meets the clutter bound.
    Ties go to the lower threshold (more recall)."""
    best: Optional[float] = None
    best_score = -1.0
    for t in sorted(real):
        if any(clutter.get(t, {}).get(c, 0.0) > max_clutter_share for c in classes):
            continue
        score = 0.5 * (real[t]["f1"] + sim[t]["f1"])
        if score > best_score + 1e-12:
            best, best_score = t, score
    return best


def table(real: Dict[float, Dict[str, float]], sim: Dict[float, Dict[str, float]],
          clutter: Dict[float, Dict[str, float]], negative_fp: Dict[float, float], chosen: Optional[float]) -> List[str]:
    """Markdown rows: threshold, real composite P / R / F1, real negative FP per scan, sim P / R / F1,
    the goal clutter classes' shares, mean F1; the chosen row in bold."""
    cls = [c for c in GOAL_CLUTTER if any(c in v for v in clutter.values())]
    head = ("| threshold | real composite P / R / F1 | real negative FP / scan | sim tune P / R / F1 | "
            + " | ".join("%s share" % c.replace("_", " ") for c in cls) + " | mean F1 |")
    lines = [head, "|" + "---|" * (5 + len(cls))]
    for t in sorted(real):
        r, s = real[t], sim[t]
        cells = ["%.2f" % t, "%.3f / %.3f / %.3f" % (r["precision"], r["recall"], r["f1"]), "%.2f" % negative_fp[t],
                 "%.3f / %.3f / %.3f" % (s["precision"], s["recall"], s["f1"])]
        cells += ["%.3f" % clutter[t].get(c, float("nan")) for c in cls]
        cells.append("%.3f" % (0.5 * (r["f1"] + s["f1"])))
        if chosen is not None and abs(t - chosen) < 1e-9:
            cells = ["**%s**" % x for x in cells]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def clutter_best_confidences(pipeline: Any, episodes: Sequence[Sequence[Any]], angles: np.ndarray, range_min: float,
                             range_max: float) -> Dict[str, List[float]]:
    """Per clutter class, one value per scored scan in which a part of the class is visible: the
    highest pre-threshold confidence of a detection on it (:func:`.evaluation.clutter_near`; 0 when
    none), so that :func:`.evaluation.clutter_counts`' share is known for every threshold at once."""
    from .evaluation import CLUTTER_CLASSES, clutter_near

    best: Dict[str, List[float]] = {c: [] for c in CLUTTER_CLASSES}
    for ep in episodes:
        pipeline.reset()
        pipeline.set_map(ep[0].grid if ep else None)
        for f in ep:  # loop over scans
            res = pipeline.process(f.ranges, angles, range_min, range_max, f.stamp, f.pose, f.pose, points=False)
            if not f.scored or not f.classes:
                continue
            conf = np.asarray(res.candidates_conf, dtype=np.float64)
            for c, near in clutter_near(res.candidates_xy, f).items():
                best[c].append(float(conf[near].max()) if near.any() else 0.0)
    return best
