"""Why the tracked rule misses people and keeps false ones: attribution from recorded snapshots (ROS-free).

Re-plays the perception windows a run recorded (``run_experiments --record-snapshots``,
:func:`~social_active_perception.evaluation.episode.snapshot_record`) through the tracked rule
(:class:`~social_active_perception.policy.confirmation.PersonTracker`, the same scoring as
:class:`~social_active_perception.evaluation.episode.RunScorer`) and says, per ground-truth person and
per false person, what happened:

* a person *found* (some window's detection within ``match_radius``, Hungarian per window, the thesis
  rule) but never *confirmed* gets the first reason of :data:`MISS_REASONS` that applies: matched in one
  window only; matched in several windows but by different tracks, none with ``min_snapshots`` hits
  (the association broke, e.g. a walker outran the gate); or the conditions of the track that matched
  them most often (:func:`failed_conditions`: windows, viewpoint baseline, median confidence, hit
  ratio, footprint veto; all met but never in the central field of view; confirmed, but none of its
  confirmed detections lay within ``match_radius`` of them). *alone*: that condition is the only one
  the track failed (switching it off would have confirmed the person, the margin aside).
* a false person (a confirmed detection that matched nobody, at a place not counted yet, as
  ``RunScorer``) gets the first class of :data:`FALSE_CLASSES` that applies, looked up in the window
  where it first appeared: within ``near`` m of a real person (walking or not; *duplicate* when that
  person was matched by another confirmed detection of the window, *offset* when not), a furniture
  piece within 0.5 m (:func:`~social_active_perception.evaluation.episode.nearest_object_kinds`), a wall
  within ``wall_radius`` m, else free space.
"""
from __future__ import annotations

from collections import Counter
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from social_active_perception.evaluation.episode import (
    RunScorer,
    match_to_truth,
    nearest_object_kinds,
    rewindow,
)
from social_active_perception.perception.window import WindowConfig
from social_active_perception.policy.confirmation import ConfirmationConfig, PersonTracker, Track

MISS_REASONS = ("one window", "split over tracks", "windows", "viewpoint baseline", "median confidence",
                "hit ratio", "footprint veto", "edge of the view", "confirmed elsewhere")
"""Why a found person stayed unconfirmed, in the order they are tried (module docstring)."""

FALSE_CLASSES = ("walker duplicate", "walker offset", "person duplicate", "person offset", "furniture", "wall",
                 "free space")
"""What a false person is, in the order tried (module docstring); ``furniture`` rows name the kind."""


def failed_conditions(tracker: PersonTracker, t: Track) -> List[str]:
    """The conditions of the tracked rule (:data:`MISS_REASONS` names) that ``t`` fails at the end of the
    run; the walker path (seen moving in ``min_moving_windows`` windows) needs only the confidence."""
    c = tracker.config
    median_ok = bool(t.confidences) and float(np.median(t.confidences)) >= c.min_median_confidence
    if c.min_moving_windows > 0 and t.moving_windows >= c.min_moving_windows:
        return [] if median_ok else ["median confidence"]
    out = []
    if t.hits < c.min_snapshots:
        out.append("windows")
    if t.baseline() < c.min_baseline:
        out.append("viewpoint baseline")
    if not median_ok:
        out.append("median confidence")
    if t.hit_ratio() < c.min_hit_ratio:
        out.append("hit ratio")
    if not tracker._footprint_ok(t):
        out.append("footprint veto")
    return out


def _wall_distance(world, p: np.ndarray) -> float:
    from social_active_perception.sim.geometry.raycast import point_segment_distance

    segs = [np.hstack([w[:-1], w[1:]]) for w in world.walls if len(w) >= 2]
    if not segs:
        return float("inf")
    return float(point_segment_distance(np.asarray(p, dtype=float).reshape(1, 2), np.vstack(segs)).min())


def attribute_run(snapshots: Sequence[Mapping[str, Any]], confirmation: ConfirmationConfig, walking_ids: Iterable[int],
                  world=None, match_radius: float = 0.5, near: float = 1.0, wall_radius: float = 0.3
                  ) -> Dict[str, Any]:
    """Attribution of one run (module docstring): ``{"people", "found", "confirmed", "missed": [(reason,
    walking, alone)], "false": [class], "false_people"}``; ``world`` (a sim World) names furniture and
    walls (None: they count as free space). ``false_people`` equals :class:`RunScorer`'s count."""
    walk = {int(i) for i in walking_ids}
    scorer = RunScorer(confirmation, match_radius)
    tracker = scorer.tracker
    person_tracks: Dict[int, Counter] = {}
    person_windows: Dict[int, set] = {}
    false: List[str] = []
    all_ids: set = set()
    for k, rec in enumerate(snapshots):
        n_fp = len(scorer.fp_places)
        ok = scorer.add(rec)
        assign = tracker.last_assignment
        people = np.asarray(rec["people"], dtype=float).reshape(-1, 2)
        truth = np.asarray(rec["truth"], dtype=float).reshape(-1, 2)
        ids = [int(v) for v in rec["truth_ids"]]
        all_ids.update(ids)
        det, tru, _ = match_to_truth(people, truth, match_radius)
        for d, t in zip(det.tolist(), tru.tolist()):
            person_windows.setdefault(ids[t], set()).add(k)
            person_tracks.setdefault(ids[t], Counter())[int(assign[d])] += 1
        if len(scorer.fp_places) == n_fp:
            continue
        conf_det, conf_tru, _ = match_to_truth(people[ok], truth, match_radius)
        matched = {ids[t] for t in conf_tru.tolist()}
        for p in scorer.fp_places[n_fp:]:
            false.append(_false_class(p, truth, ids, walk, matched, world, near, wall_radius))
    missed = []
    for pid, windows in sorted(person_windows.items()):
        if pid in scorer.found:
            continue
        w = pid in walk
        if len(windows) < 2:
            missed.append(("one window", w, True))
            continue
        j, _ = person_tracks[pid].most_common(1)[0]
        t = tracker.tracks[j]
        if t.hits < confirmation.min_snapshots:
            missed.append(("split over tracks", w, True))
            continue
        if t.confirmed_at is not None:
            missed.append(("confirmed elsewhere", w, True))
            continue
        failed = failed_conditions(tracker, t)
        if not failed:
            missed.append(("edge of the view", w, True))
        else:
            missed.append((failed[0], w, len(failed) == 1))
    return {"people": len(all_ids), "found": len(person_windows), "confirmed": len(scorer.found),
            "missed": missed, "false": false, "false_people": scorer.false_people}


def _false_class(p: np.ndarray, truth: np.ndarray, ids: List[int], walk: set, matched: set, world, near: float,
                 wall_radius: float) -> str:
    if len(truth):
        d = np.hypot(truth[:, 0] - p[0], truth[:, 1] - p[1])
        i = int(np.argmin(d))
        if d[i] <= near:
            who = "walker" if ids[i] in walk else "person"
            return "%s %s" % (who, "duplicate" if ids[i] in matched else "offset")
    if world is None:
        return "free space"
    kind = next(iter(nearest_object_kinds(world, [p])))
    if kind != "other":
        return "furniture: %s" % kind
    return "wall" if _wall_distance(world, p) <= wall_radius else "free space"


def attribute_records(records: Sequence[Mapping[str, Any]], confirmation: Mapping[str, Any],
                      overrides: Optional[Mapping[str, Any]] = None, load_world=None,
                      window: Optional[WindowConfig] = None, conf_thresh: float = 0.35,
                      policy: str = "deterministic") -> Dict[str, Any]:
    """:func:`attribute_run` over the generated runs of ``policy`` (the default; both scenarios, no
    baselines) with snapshots, pooled per family and ``all``:
    ``{family: {"runs", "people", "found", "confirmed", "missed": {reason: [standing, walking, alone]},
    "false": {class: n}, "false_people"}}``. ``load_world(name)`` gives each run's World (None: no
    furniture / wall names); ``window``: merge each window's recorded detections again
    (:func:`~social_active_perception.evaluation.episode.rewindow`, threshold ``conf_thresh``; None: as recorded)."""
    cfg = ConfirmationConfig(**dict(confirmation, **dict(overrides or {})))
    out: Dict[str, Any] = {}
    worlds: Dict[str, Any] = {}
    for r in records:
        if r.get("suite") != "gen" or not r.get("snapshots") or r.get("policy", policy) != policy:
            continue
        world = None
        if load_world is not None:
            world = worlds.get(r["world"])
            if world is None:
                world = worlds[r["world"]] = load_world(r["world"])
        snaps = r["snapshots"] if window is None else [rewindow(x, window, conf_thresh) for x in r["snapshots"]]
        a = attribute_run(snaps, cfg, r.get("walking_ids") or [], world)
        for fam in (r["family"], "all"):
            acc = out.setdefault(fam, {"runs": 0, "people": 0, "found": 0, "confirmed": 0, "missed": {},
                                       "false": {}, "false_people": 0})
            acc["runs"] += 1
            for key in ("people", "found", "confirmed", "false_people"):
                acc[key] += int(a[key])
            for reason, w, alone in a["missed"]:
                row = acc["missed"].setdefault(reason, [0, 0, 0])
                row[1 if w else 0] += 1
                row[2] += int(alone)
            for c in a["false"]:
                acc["false"][c] = acc["false"].get(c, 0) + 1
    return out


def _sort_key(order: Sequence[str], name: str) -> Tuple[int, str]:
    base = name.split(":")[0]
    return (list(order).index(base) if base in order else len(order), name)


def attribution_markdown(res: Mapping[str, Any], label: str, title: str = "Attribution") -> List[str]:
    """Two Markdown tables of :func:`attribute_records` (pooled over every family, ``all``): why found
    people stayed unconfirmed, and what the false people are."""
    a = res.get("all")
    if not a:
        return []
    lines = ["### %s: why found people stay unconfirmed and what the false people are (%s)" % (title, label), "",
             "The campaign's recorded perception windows re-played through the tracked rule "
             "(evaluation/attribution.py, `--record-snapshots`): %d runs, %d people, %d found by the thesis rule, "
             "%d confirmed, %d false people. *alone*: the only condition the person's track failed." % (
                 a["runs"], a["people"], a["found"], a["confirmed"], a["false_people"]), "",
             "| found but not confirmed: first reason | standing | walking | alone |", "|---|---:|---:|---:|"]
    for reason in sorted(a["missed"], key=lambda n: _sort_key(MISS_REASONS, n)):
        s, w, alone = a["missed"][reason]
        lines.append("| %s | %d | %d | %d |" % (reason, s, w, alone))
    lines += ["", "| false person | runs' count | per family (%s) |" % ", ".join(
        f for f in sorted(res) if f != "all"), "|---|---:|---|"]
    fams = [f for f in sorted(res) if f != "all"]
    for c in sorted(a["false"], key=lambda n: _sort_key(FALSE_CLASSES, n)):
        lines.append("| %s | %d | %s |" % (c, a["false"][c], ", ".join(str(res[f]["false"].get(c, 0)) for f in fams)))
    lines.append("")
    return lines


Step = Tuple[str, Mapping[str, Any], Optional[Mapping[str, Any]]]


def cumulative(records: Sequence[Mapping[str, Any]], confirmation: Mapping[str, Any], window: Mapping[str, Any],
               steps: Sequence[Step], conf_thresh: float, load_world=None) -> List[Tuple[str, Dict[str, Any]]]:
    """:func:`attribute_records` (family ``all``) after each of ``steps`` applied on top of the previous ones:
    (name, confirmation overrides, window overrides (None: none at this step)); the first result is the runs
    as recorded (``confirmation`` and ``window`` as they ran). Window overrides merge the recorded per-scan
    detections again (a step before any window override keeps the windows as recorded)."""
    conf, win = dict(confirmation), None
    out = [("as run", attribute_records(records, conf, load_world=load_world)["all"])]
    for name, c_over, w_over in steps:
        conf.update(c_over)
        if w_over is not None:
            win = dict(win or window, **w_over)
        res = attribute_records(records, conf, load_world=load_world, conf_thresh=conf_thresh,
                                window=None if win is None else WindowConfig.from_mapping(win))
        out.append((name, res["all"]))
    return out


def cumulative_markdown(rows: Sequence[Tuple[str, Mapping[str, Any]]]) -> List[str]:
    """One table of :func:`cumulative`: a column per step, rows = people found / confirmed, false people, and
    the count of each reason and false-person class."""
    if not rows:
        return []
    reasons = sorted({k for _, a in rows for k in a["missed"]}, key=lambda n: _sort_key(MISS_REASONS, n))
    classes = sorted({k for _, a in rows for k in a["false"]}, key=lambda n: _sort_key(FALSE_CLASSES, n))
    lines = ["| | " + " | ".join(name for name, _ in rows) + " |", "|---|" + "---:|" * len(rows)]

    def row(label: str, values: Iterable[Any]) -> None:
        lines.append("| %s | %s |" % (label, " | ".join(str(v) for v in values)))

    row("people found (thesis rule)", [a["found"] for _, a in rows])
    row("people confirmed", [a["confirmed"] for _, a in rows])
    for r in reasons:
        row("not confirmed: %s (walking)" % r, ["%d (%d)" % (sum(a["missed"].get(r, [0, 0])[:2]),
                                                             a["missed"].get(r, [0, 0])[1]) for _, a in rows])
    row("**false people**", ["**%d**" % a["false_people"] for _, a in rows])
    for c in classes:
        row("false: %s" % c, [a["false"].get(c, 0) for _, a in rows])
    lines.append("")
    return lines
