"""The real-data TRAIN / TUNE split of the training bags, and the real tune protocol (ROS-free).

Every choice about the detector (training data mix, pipeline, thresholds, tracker) is made on the
TUNE part below; the hand-annotated ``general_tracking_moving_1`` is only ever scored once, at the end
(``evaluate_detector``), and is never read here.

- positive bags (one person walking in front of a stationary scanner, legs labelled by bearing):
  :data:`TRAIN_POSITIVE` for training, :data:`TUNE_POSITIVE` held out;
- negative_2 (three scanners driving through empty rooms): per scanner the first
  ``1 - NEGATIVE_TUNE_SHARE`` of the scans for training, the rest held out (a time split, so the
  held-out rooms are not seen at the same instant by another scanner of the training part);
- the tune protocol (:func:`tune_sequences`):
  * ``composite``: held-out real people (:data:`TUNE_POSITIVE`) walking through held-out real clutter
    (the tune part of negative_2), :func:`.composites.composite_episode`, fully labelled, scored in
    the bearing window +-90 deg;
  * ``positive``: the held-out positive bags as recorded, scored inside their labelled window
    (+-15 deg, 5 m, :data:`.training.POSITIVE_WINDOW`);
  * ``negative``: the held-out negative_2 scans as recorded (nobody), scored in +-90 deg;
  * ``composite_far``: as ``composite``, each person seen 2-3 times farther
    (:func:`.composites.farther`, within 8 m: the policy's ``view_range``), because the positive bags'
    people stand within 5 m and a robot looks farther (only with ``far=True``).

Frames: each scan's laser frame (metres).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from . import data
from .composites import LabelledSequence, composite_episode

TRAIN_POSITIVE = tuple("positive_%d_extracted.bag" % i for i in (1, 2, 3, 4))
TUNE_POSITIVE = tuple("positive_%d_extracted.bag" % i for i in (6, 7))
NEGATIVE_TUNE_SHARE = 0.3
TUNE_WINDOW = (-90.0, 90.0, 30.0)
"""Bearing window (deg) and range (m) scored in the composite and negative tune sequences."""
POSITIVE_WINDOW = (-15.0, 15.0, 5.0)
"""The labelled window of the positive bags (bearing deg, range m)."""
SPLITS = ("train", "tune")


@dataclass
class ScoredSequence:
    """Consecutive scans scored in ``window`` (bearing_min_deg, bearing_max_deg, max_range_m):
    ``gts[k]`` (P, 2) people of scan ``k`` (laser frame)."""

    scans: List[data.Scan]
    gts: List[np.ndarray]
    window: Tuple[float, float, float]
    name: str


def _training_dir(root: Optional[str]) -> str:
    return data.real_path(data.TRAINING_DIR, root=root)


def positive_sequences(split: str, root: Optional[str] = None) -> List[LabelledSequence]:
    """The positive bags of ``split`` (TRAIN_POSITIVE / TUNE_POSITIVE) with their legs and people."""
    if split not in SPLITS:
        raise ValueError("split must be one of %s, got %r" % (SPLITS, split))
    out = []
    for name in TRAIN_POSITIVE if split == "train" else TUNE_POSITIVE:
        items = data.read_positive(data.real_path(data.TRAINING_DIR, name, root=root))
        out.append(LabelledSequence([it.scan for it in items], [data.legs_to_people(it.xy) for it in items],
                                    name.replace("_extracted.bag", ""), [np.asarray(it.xy) for it in items]))
    return out


def negative_sequences(split: str, root: Optional[str] = None) -> List[LabelledSequence]:
    """negative_2 per scanner, the ``split`` part of its scans (time split, :data:`NEGATIVE_TUNE_SHARE`)."""
    if split not in SPLITS:
        raise ValueError("split must be one of %s, got %r" % (SPLITS, split))
    path = data.real_path(data.TRAINING_DIR, data.NEGATIVE_BAG, root=root)
    out = []
    for topic in data.NEGATIVE_SCAN_TOPICS:
        scans = [ls.scan for ls in data.read_negative(path, [topic])]
        cut = int(round(len(scans) * (1.0 - NEGATIVE_TUNE_SHARE)))
        part = scans[:cut] if split == "train" else scans[cut:]
        out.append(LabelledSequence(part, [np.zeros((0, 2))] * len(part), "negative_2%s" % topic))
    return out


FAR_FACTORS = (2, 3)
"""``composite_far``: each pasted person seen this many times farther (lo, hi)."""
FAR_SEED_OFFSET = 1
"""``composite_far`` draws from ``seed + this`` (its own episodes; ``composite`` stays as it was)."""


def composite_sequences(sources: Sequence[LabelledSequence], negatives: Sequence[LabelledSequence],
                        rng: np.random.Generator, episodes_per_scanner: int, length: int, n_people: int,
                        far: Optional[Tuple[int, int]] = None) -> List[ScoredSequence]:
    """Composite episodes (:func:`.composites.composite_episode`) spread over each target scanner."""
    comp: List[ScoredSequence] = []
    for tgt in negatives:
        starts = np.linspace(0, max(0, len(tgt.scans) - length), episodes_per_scanner).astype(int)
        for s in starts:
            ranges, people, tag = composite_episode(rng, sources, tgt, int(s), length, n_people, far=far)
            scans = [_with_ranges(sc, r) for sc, r in zip(tgt.scans[s:s + length], ranges)]
            comp.append(ScoredSequence(scans, people, TUNE_WINDOW, tag))
    return comp


def tune_sequences(root: Optional[str] = None, episodes_per_scanner: int = 12, length: int = 20,
                   n_people: int = 2, seed: int = 2026, far: bool = False) -> Dict[str, List[ScoredSequence]]:
    """The real tune protocol (module docstring): ``{"composite": [...], "positive": [...], "negative": [...]}``
    (and ``"composite_far"`` with ``far``)."""
    sources = positive_sequences("tune", root)
    negatives = negative_sequences("tune", root)
    comp = composite_sequences(sources, negatives, np.random.default_rng(seed), episodes_per_scanner, length,
                               n_people)
    pos = [ScoredSequence(list(src.scans), [np.asarray(p) for p in src.people], POSITIVE_WINDOW, src.name)
           for src in sources]
    neg = [ScoredSequence(list(t.scans), list(t.people), TUNE_WINDOW, t.name) for t in negatives]
    out = {"composite": comp, "positive": pos, "negative": neg}
    if far:
        out["composite_far"] = composite_sequences(sources, negatives, np.random.default_rng(seed + FAR_SEED_OFFSET),
                                                   episodes_per_scanner, length, n_people, far=FAR_FACTORS)
    return out


def pooled_composites(sets: Dict[str, List[ScoredSequence]], limit: Optional[int] = None) -> List[ScoredSequence]:
    """The composite tune sequences the choices are made on: ``composite`` then ``composite_far`` (of
    :func:`tune_sequences` with ``far=True``), each cut to its first ``limit`` sequences (None: all)."""
    return [q for k in ("composite", "composite_far") for q in sets.get(k, [])[:limit]]


def _with_ranges(scan: data.Scan, ranges: np.ndarray) -> data.Scan:
    return data.Scan(scan.stamp, scan.bag_time, scan.frame_id, scan.angle_min, scan.angle_increment,
                     scan.range_min, scan.range_max, np.asarray(ranges, dtype=np.float32), scan.topic)


def window_mask(xy: np.ndarray, window: Tuple[float, float, float]) -> np.ndarray:
    """(K,) bool: points inside the bearing window (deg) and within its range (m)."""
    p = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    b = np.degrees(np.arctan2(p[:, 1], p[:, 0]))
    return (b >= window[0]) & (b <= window[1]) & (np.hypot(p[:, 0], p[:, 1]) <= window[2])


def score_sequences(pipeline, sequences: Sequence[ScoredSequence], poses: Optional[Sequence[np.ndarray]] = None):
    """Run ``pipeline`` over each sequence (state reset per sequence) and collect the scored scans
    (an :class:`.evaluation.Scored`); detections and truth restricted to each sequence's window.
    ``poses[i]`` (T, 3): laser poses of sequence ``i`` in a fixed frame (None: the identity)."""
    from .evaluation import Scored

    sc = Scored()
    for i, seq in enumerate(sequences):
        pipeline.reset()
        for k, s in enumerate(seq.scans):  # loop over scans
            pipeline.set_pose(None if poses is None else poses[i][k], s.stamp)
            xy, conf = pipeline(s.ranges, s.angles, s.range_min, s.range_max)
            xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
            keep = window_mask(xy, seq.window)
            g = np.asarray(seq.gts[k], dtype=np.float64).reshape(-1, 2)
            sc.dets.append(xy[keep])
            sc.confs.append(np.asarray(conf, dtype=np.float64).reshape(-1)[keep])
            sc.gts.append(g[window_mask(g, seq.window)])
    return sc
