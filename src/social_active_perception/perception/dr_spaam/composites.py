"""Real composites: people cut from the positive training bags, pasted into other scans (ROS-free).

The positive leg_tracker bags show one person walking in front of a stationary scanner, labelled by
their leg clusters; negative_2 shows rooms full of real clutter and nobody. A composite pastes the
real beams of a real person into a real (or simulated) scan of the same beam layout, at another
bearing, so that the detector sees real people among real clutter with complete labels:

- **cut** (:func:`cut_people`): a person = the labelled legs of one scan grouped in pairs within 0.6 m
  (:func:`..leg_classifier.pair_indices`); its beams = the beams whose point lies within ``radius``
  of one of its legs; the cut keeps the contiguous span of beams from the first to the last of them,
  with ``inf`` on the span's other beams (they show what is behind, i.e. the target's own ranges);
- **paste** (:func:`paste`): the cut is rotated by a whole number of beams at the same range, so the
  real beam pattern (angular spacing, range noise, mixed pixels) is kept exactly; a pasted beam
  replaces the target's beam only where the person is nearer (the person occludes what lies behind,
  and what lies in front occludes the person); a placement is refused where the target has a return
  inside the person's disc (the person would stand inside furniture or a wall) or where fewer than
  ``min_visible`` of the person's beams stay in front;
- **sequences** (:func:`cut_sequence`): the same person in consecutive scans of a bag, pasted with the
  same shift into consecutive target scans, for DR-SPAAM's temporal memory;
- **farther** (:func:`farther`, beyond the plain rotation): the positive bags' people stand 0.2-5 m
  from the scanner; a cut moved ``k`` times farther keeps every ``k``-th beam (the same lateral
  spacing on the person at ``k`` times the range) and adds ``(k - 1)`` times the person's range to
  each of them (the same depth profile), so the real outline is seen by as many beams as it would be
  from there; the per-beam noise stays that of the nearer scan.

Frames: each scan's own laser frame (x forward, y left, metres); beams in increasing angle. Source and
target must share the angular increment (all 768-beam / 270 deg scanners of ../shared/data do).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, List, Optional, Sequence, Tuple

import numpy as np

from social_active_perception.perception.leg_classifier import pair_indices, valid_mask

CUT_RADIUS = 0.2
"""m: beams within this distance of a labelled leg position belong to the person (a leg is <= 0.2 m wide)."""
CLEARANCE = 0.25
"""m: a target return this close to the pasted person's centre means the person would stand inside it."""
INCREMENT_TOLERANCE = 5e-3
"""Relative difference of angular increments accepted as one beam layout (the simulator's 270 deg / 768-beam
laser spaces its beams over n - 1 gaps, the real one over n: 0.13 %, < 0.05 beams over a person's cut)."""
MIN_VISIBLE = 3
"""A pasted person needs this many beams in front of the target (the benchmark's annotation rule)."""


@dataclass
class PersonCut:
    """One person's beams in one source scan: ``ranges`` (M,) of the contiguous beams ``first_beam``
    .. ``first_beam + M - 1`` (inf where the beam is not the person's), the person's centre (2,) and
    legs (L, 2) in the source laser frame, the source's angle increment (rad) and a tag."""

    first_beam: int
    ranges: np.ndarray
    center: np.ndarray
    legs: np.ndarray
    increment: float
    source: str = ""

    @property
    def n_points(self) -> int:
        return int(np.isfinite(self.ranges).sum())


def _points(ranges: np.ndarray, angles: np.ndarray) -> np.ndarray:
    r = np.asarray(ranges, dtype=np.float64)
    return np.stack([r * np.cos(angles), r * np.sin(angles)], axis=1)


def cut_people(ranges: Any, angles: Any, range_min: float, range_max: float, legs_xy: Any,
               radius: float = CUT_RADIUS, max_leg_distance: float = 0.6, min_points: int = MIN_VISIBLE,
               source: str = "") -> List[PersonCut]:
    """The people of one labelled scan (``legs_xy`` (L, 2) leg positions in the laser frame) as cuts."""
    r = np.asarray(ranges, dtype=np.float64).reshape(-1)
    a = np.asarray(angles, dtype=np.float64).reshape(-1)
    legs = np.asarray(legs_xy, dtype=np.float64).reshape(-1, 2)
    if r.size < 2 or legs.shape[0] == 0:
        return []
    ok = valid_mask(r, range_min, range_max)
    pts = _points(np.where(ok, r, np.nan), a)
    inc = float((a[-1] - a[0]) / (a.size - 1))
    pairs, singles = pair_indices(legs, max_leg_distance)
    groups = [list(p) for p in pairs] + [[int(s)] for s in singles]
    out: List[PersonCut] = []
    for g in groups:  # a person or two per scan
        d = np.min(np.hypot(pts[:, None, 0] - legs[None, g, 0], pts[:, None, 1] - legs[None, g, 1]), axis=1)
        mine = ok & (d <= radius)
        idx = np.flatnonzero(mine)
        if idx.size < min_points:
            continue
        span = np.arange(idx[0], idx[-1] + 1)
        cut = np.where(mine[span], r[span], np.inf)
        out.append(PersonCut(int(idx[0]), cut, legs[g].mean(axis=0), legs[g].copy(), inc, source))
    return out


def farther(cut: PersonCut, k: int, phase: int = 0) -> PersonCut:
    """``cut`` seen from ``k`` (>= 1) times its range (module docstring): every ``k``-th beam from
    ``phase``, ranges + (k - 1) * the centre's range, centre and legs moved out along their bearing."""
    k = int(k)
    if k < 1:
        raise ValueError("farther: k must be >= 1, got %r" % k)
    if k == 1:
        return cut
    r0 = float(np.hypot(*cut.center))
    sel = cut.ranges[int(phase) % k::k]
    shift = (k - 1) * r0

    def out(p: np.ndarray) -> np.ndarray:
        p = np.asarray(p, dtype=np.float64).reshape(-1, 2)
        b = np.arctan2(p[:, 1], p[:, 0])
        return p + shift * np.stack([np.cos(b), np.sin(b)], axis=1)

    # at k times the range the person spans 1/k of the beams, centred on the same bearing
    first = int(round(cut.first_beam + 0.5 * (cut.ranges.size - 1) - 0.5 * (sel.size - 1)))
    return PersonCut(first, sel + shift, out(cut.center[None])[0], out(cut.legs), cut.increment,
                     cut.source + "@x%d" % k)


def rotate(xy: Any, angle: float) -> np.ndarray:
    """(K, 2) points rotated by ``angle`` (rad) about the laser origin."""
    p = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    c, s = math.cos(angle), math.sin(angle)
    return np.stack([c * p[:, 0] - s * p[:, 1], s * p[:, 0] + c * p[:, 1]], axis=1)


def paste(target: Any, angles: Any, range_min: float, range_max: float, cut: PersonCut, shift: int,
          clearance: float = CLEARANCE, min_visible: int = MIN_VISIBLE
          ) -> Optional[Tuple[np.ndarray, np.ndarray, int]]:
    """``target`` (N,) with ``cut`` rotated by ``shift`` beams: (new ranges (N,) float32, the person's
    centre (2,) in the target frame, visible beams), or None when the placement is refused (out of
    the scan, inside the target's geometry, hidden, or another angular increment)."""
    t = np.asarray(target, dtype=np.float64).reshape(-1)
    a = np.asarray(angles, dtype=np.float64).reshape(-1)
    n = t.size
    inc = float((a[-1] - a[0]) / (n - 1)) if n > 1 else 0.0
    if n < 2 or not math.isclose(inc, cut.increment, rel_tol=INCREMENT_TOLERANCE):
        return None
    first = cut.first_beam + int(shift)
    m = cut.ranges.size
    if first < 0 or first + m > n:
        return None
    center = rotate(cut.center[None, :], shift * inc)[0]
    t_ok = valid_mask(t, range_min, range_max)
    far = np.where(t_ok, t, np.inf)  # no return = nothing in front
    # the target must be free around the person: no target point inside the person's disc
    pts = _points(np.where(t_ok, t, np.nan), a)
    with np.errstate(invalid="ignore"):
        inside = np.hypot(pts[:, 0] - center[0], pts[:, 1] - center[1]) < clearance
    if inside.any():
        return None
    seg = slice(first, first + m)
    mine = np.isfinite(cut.ranges)
    front = mine & (cut.ranges < far[seg])
    visible = int(front.sum())
    if visible < min_visible:
        return None
    out = t.copy()
    out[seg] = np.where(front, cut.ranges, t[seg])
    return out.astype(np.float32), center, visible


def cut_sequence(scans: Sequence[Any], labels: Sequence[Any], end: int, seq_len: int, person: int = 0,
                 max_step: float = 0.5, **cut_kw: Any) -> Optional[List[PersonCut]]:
    """The same person in the ``seq_len`` scans ending at ``end`` (oldest first): the ``person``-th cut
    of the last scan, followed back through the scans by its nearest cut within ``max_step`` m.
    ``scans`` have ``ranges``, ``angles``, ``range_min``, ``range_max``; ``labels`` are (L, 2) legs."""
    if end - seq_len + 1 < 0:
        return None

    def cuts(k: int) -> List[PersonCut]:
        s = scans[k]
        return cut_people(s.ranges, s.angles, s.range_min, s.range_max, labels[k], **cut_kw)

    last = cuts(end)
    if person >= len(last):
        return None
    chain = [last[person]]
    for k in range(end - 1, end - seq_len, -1):
        cand = cuts(k)
        if not cand:
            return None
        d = [float(np.hypot(*(c.center - chain[0].center))) for c in cand]
        j = int(np.argmin(d))
        if d[j] > max_step:
            return None
        chain.insert(0, cand[j])
    return chain


def paste_sequence(targets: np.ndarray, angles: Any, range_min: float, range_max: float,
                   chain: Sequence[PersonCut], shift: int, **paste_kw: Any
                   ) -> Optional[Tuple[np.ndarray, np.ndarray]]:
    """Paste ``chain`` (one cut per scan, oldest first) into ``targets`` (T, N) with one ``shift``:
    (new targets (T, N) float32, the person's centre in the last scan), or None if a scan refuses."""
    out = np.array(targets, dtype=np.float32, copy=True)
    center = None
    for k, cut in enumerate(chain):
        res = paste(out[k], angles, range_min, range_max, cut, shift, **paste_kw)
        if res is None:
            return None
        out[k], center = res[0], res[1]
    return out, center


# --------------------------------------------------------------------------- data sets
@dataclass
class LabelledSequence:
    """Consecutive scans of one scanner with their people: ``scans`` have ``ranges``, ``angles``,
    ``range_min``, ``range_max``; ``people[k]`` (P, 2) are the centres in scan ``k``; for a source
    bag ``legs[k]`` (L, 2) are the labelled legs (empty list for targets)."""

    scans: List[Any]
    people: List[np.ndarray]
    name: str
    legs: Optional[List[np.ndarray]] = None


def _shift_range(cut: PersonCut, n_beams: int) -> Tuple[int, int]:
    """Shifts (beams) that keep the whole cut inside an ``n_beams`` scan."""
    return -cut.first_beam, n_beams - cut.first_beam - cut.ranges.size


MAX_FAR_RANGE = 8.0
"""m: a cut moved farther (:func:`farther`) stays within this range (the policy's ``view_range``)."""


def far_factor(rng: np.random.Generator, cut: PersonCut, far: Tuple[int, int],
               max_range: float = MAX_FAR_RANGE) -> int:
    """A factor ``k`` in ``far`` (lo, hi) for :func:`farther` that keeps the cut within ``max_range``
    (1 when even ``lo`` would not)."""
    r0 = max(float(np.hypot(*cut.center)), 1e-6)
    hi = min(int(far[1]), int(math.floor(max_range / r0)))
    lo = int(far[0])
    return int(rng.integers(lo, hi + 1)) if hi >= lo else 1


def _overlaps(center: np.ndarray, others: Sequence[np.ndarray], min_distance: float) -> bool:
    return any(float(np.hypot(*(center - o))) < min_distance for o in others)


def composite_sample(rng: np.random.Generator, sources: Sequence[LabelledSequence], targets: Sequence[LabelledSequence],
                     seq_len: int = 1, max_people: int = 2, tries: int = 12, min_distance: float = 0.8,
                     max_bearing_deg: Optional[float] = None, far_share: float = 0.0,
                     far: Tuple[int, int] = (2, 3)) -> Tuple[np.ndarray, Any, np.ndarray, str]:
    """One composite: ``seq_len`` consecutive target scans with 1..``max_people`` real people pasted in:
    (ranges (T, N) float32, the last target scan (geometry), people (P, 2) of the last scan incl. the
    target's own, tag). ``max_bearing_deg``: pasted centres within +- this bearing (None: anywhere).
    ``far_share``: the share of pasted people moved :func:`farther` by a factor in ``far`` (within
    :data:`MAX_FAR_RANGE`; the source bags' people stand within 5 m)."""
    tgt = targets[int(rng.integers(len(targets)))]
    end = int(rng.integers(seq_len - 1, len(tgt.scans)))
    window = tgt.scans[end - seq_len + 1:end + 1]
    last = window[-1]
    stack = np.stack([np.asarray(s.ranges, dtype=np.float32) for s in window])
    people = [np.asarray(p, dtype=np.float64) for p in np.asarray(tgt.people[end]).reshape(-1, 2)]
    want = int(rng.integers(1, max_people + 1))
    tags = []
    added = 0
    for _ in range(tries):  # a few placements per composite
        if added >= want:
            break
        src = sources[int(rng.integers(len(sources)))]
        k = int(rng.integers(seq_len - 1, len(src.scans)))
        chain = cut_sequence(src.scans, src.legs, k, seq_len, person=int(rng.integers(2)))
        if chain is None:
            continue
        if far_share > 0 and rng.random() < far_share:
            kf = far_factor(rng, chain[-1], far)
            phase = int(rng.integers(kf))
            chain = [farther(c, kf, phase) for c in chain]
        lo, hi = _shift_range(chain[-1], stack.shape[1])
        if max_bearing_deg is not None:
            b0 = math.atan2(chain[-1].center[1], chain[-1].center[0])
            inc = chain[-1].increment
            lo = max(lo, int(math.ceil((math.radians(-max_bearing_deg) - b0) / inc)))
            hi = min(hi, int(math.floor((math.radians(max_bearing_deg) - b0) / inc)))
        if hi <= lo:
            continue
        shift = int(rng.integers(lo, hi + 1))
        center = rotate(chain[-1].center[None, :], shift * chain[-1].increment)[0]
        if _overlaps(center, people, min_distance):
            continue
        res = paste_sequence(stack, last.angles, last.range_min, last.range_max, chain, shift)
        if res is None:
            continue
        stack, center = res
        people.append(center)
        tags.append("%s@%d%+d" % (src.name, k, shift))
        added += 1
    tag = "composite:%s@%d:%s" % (tgt.name, end, ",".join(tags))
    return stack, last, np.asarray(people, dtype=np.float64).reshape(-1, 2), tag


def composite_episode(rng: np.random.Generator, sources: Sequence[LabelledSequence], target: LabelledSequence,
                      start: int, length: int, n_people: int = 2, min_distance: float = 0.8,
                      far: Optional[Tuple[int, int]] = None
                      ) -> Tuple[List[np.ndarray], List[np.ndarray], str]:
    """``length`` consecutive target scans from ``start`` with ``n_people`` real people walking through
    them (each follows its source bag scan by scan with one fixed shift; where its source scan has no
    cut or the placement is refused, the person is absent there and unlabelled): (ranges per scan,
    people (P, 2) per scan, tag). For evaluation sequences (the tracker, DR-SPAAM's memory).
    ``far`` (lo, hi): each person is seen :func:`farther` by one factor in that range for the whole
    episode (within :data:`MAX_FAR_RANGE` at its first scan; None: as recorded)."""
    scans = target.scans[start:start + length]
    out = [np.asarray(s.ranges, dtype=np.float32).copy() for s in scans]
    people: List[List[np.ndarray]] = [[np.asarray(p, dtype=np.float64) for p in np.asarray(target.people[start + k]).reshape(-1, 2)]
                                      for k in range(len(scans))]
    tags = []
    for _ in range(n_people):
        src = sources[int(rng.integers(len(sources)))]
        if len(src.scans) < length:
            continue
        k0 = int(rng.integers(0, len(src.scans) - length + 1))
        first = cut_people(**_cut_args(src, k0))
        if not first:
            continue
        cut0 = first[int(rng.integers(len(first)))]
        kf = far_factor(rng, cut0, far) if far is not None else 1
        phase = int(rng.integers(kf)) if kf > 1 else 0  # no draw as recorded: the same episodes as before
        lo, hi = _shift_range(farther(cut0, kf, phase), out[0].size)
        if hi <= lo:
            continue
        shift = int(rng.integers(lo, hi + 1))
        prev = cut0.center
        for k in range(len(scans)):
            cuts = cut_people(**_cut_args(src, k0 + k))
            if not cuts:
                continue
            d = [float(np.hypot(*(c.center - prev))) for c in cuts]
            j = int(np.argmin(d))
            if d[j] > 0.5:
                continue
            prev = cuts[j].center
            cut = farther(cuts[j], kf, phase)
            center = rotate(cut.center[None, :], shift * cut.increment)[0]
            if _overlaps(center, people[k], min_distance):
                continue
            s = scans[k]
            res = paste(out[k], s.angles, s.range_min, s.range_max, cut, shift)
            if res is None:
                continue
            out[k] = res[0]
            people[k].append(res[1])
        tags.append("%s@%d%+d%s" % (src.name, k0, shift, "x%d" % kf if kf > 1 else ""))
    tag = "episode:%s@%d:%s" % (target.name, start, ",".join(tags))
    return out, [np.asarray(p, dtype=np.float64).reshape(-1, 2) for p in people], tag


def _cut_args(src: LabelledSequence, k: int) -> dict:
    s = src.scans[k]
    return {"ranges": s.ranges, "angles": s.angles, "range_min": s.range_min, "range_max": s.range_max,
            "legs_xy": src.legs[k] if src.legs is not None else np.zeros((0, 2)), "source": "%s:%d" % (src.name, k)}
