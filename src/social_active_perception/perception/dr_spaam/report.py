"""``evaluate_detector`` (no bag): the full detection report of the ONE perception pipeline (ROS-free core).

For a list of pipelines of config/perception.yaml (default :func:`default_pipelines`: the config's
``default``, ``default+track``, ``geometric``, ``geometric+track`` and the old shipped best
``veto_denoised``), each run through :func:`.report_cache.run_pipeline` (cached on disk):

(a) ``real``: the hand-annotated evaluation bag ``general_tracking_moving_1`` (bearing window -80..+12
    deg), whole bag and annotated span (scans from the first to the last annotated one); headline VOC
    AP0.5 (greedy matching in confidence order within 0.5 m, interpolated: the issue's independent
    scorer, :func:`.metrics.voc_average_precision`), beside it the DR-SPAAM protocol AP0.5, precision /
    recall at the pipeline's own ``conf_thresh`` and the ratio to the geometric floor on the same scans;
(b) ``sim``: the held-out shipped worlds (:data:`.sim_scans.HELD_OUT_WORLDS`, never trained on) with
    evaluation seeds (>= :data:`.sim_scans.EVAL_SEED_BASE`), the TIAGo layout and the 768-beam layout,
    each in the ``plain`` simulator (config/sim.yaml, what the experiments run) and the ``realistic`` one
    (laser noise fitted to the real scanners, realistic bodies);
(c) ``clutter``: generated worlds of the ``test`` seed range (config/worldgen.yaml), TIAGo layout: per
    leg-like clutter class the share of scans with a published detection on it
    (:func:`.evaluation.clutter_counts`), for every pipeline and its ``+map`` variant (the worlds' grid);
(d) ``ablation``: checkpoints given as ``LABEL=PATH`` in the default pipeline (only the checkpoint
    changes): real whole / span VOC AP0.5, sim TIAGo AP0.5, tune composite VOC AP0.5;
(e) ``tune``: the real tune protocol (:func:`.real_sets.tune_sequences`: training bags, held out);
(f) ``thesis``: the chapter-4 scenes of the thesis (Tables 4.1 / 4.2: precision / recall / accuracy).

Everything goes into one JSON (:func:`numbers_json` layout, see :data:`JSON_KEYS`) from which the
Markdown tables (:func:`real_table`, ...) and the goals (:func:`goal_rows`) are built, so both are pure
functions of the numbers.
"""
from __future__ import annotations

import math
import os
import sys
import time
from dataclasses import dataclass
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from social_active_perception.io_utils import load_yaml
from social_active_perception.perception.pipeline import (
    DEFAULT_CONFIG_PATH,
    PerceptionPipeline,
    PipelineConfig,
    resolve_package_file,
)

from . import data, evaluation, metrics, real_sets, sim_scans
from .report_cache import OutputCache, RunSequence, checkpoint_sha, file_sha, run_pipeline

FLOOR = "geometric"
"""The floor every detector row is compared with (issue 15: a leg_detector-style segmenter, no learning)."""
OLD_BEST = "veto_denoised"
"""The shipped best pipeline before the pipeline work (issue 15's table)."""
OLD_BEST_CHECKPOINT = "models/dr_spaam_w0125_s4.safetensors"
"""Its network: the report runs :data:`OLD_BEST` (and its ``+map`` variant) with this checkpoint whatever
``--checkpoint`` says, so the row stays the old shipped best (when the file exists)."""
GOAL_METRIC = "voc_ap_0.5"
"""The metric every goal is checked on (the issue's independent scorer)."""
SIM_VARIANTS: Dict[str, Tuple[Optional[str], Optional[str]]] = {
    "plain": (None, None),  # config/sim.yaml: the layout's own noise, two-circle legs (the experiments' simulator)
    "realistic": ("fitted", "realistic"),  # noise fitted to the real scanners, bodies with gait / skirts / bags
}
"""Simulator variants: (``noise_model``, ``people_model``) of :func:`.evaluation.sim_episodes`."""
SIM_LAYOUTS = ("tiago", "leg_tracker")
LAYOUT_LABEL = {"tiago": "TIAGo 626 beams", "leg_tracker": "270 deg 768 beams"}
PARTS = ("real", "sim", "clutter", "tune", "thesis", "ablation")
"""The report's parts (``--parts``)."""
GOAL_CLUTTER_CLASSES = ("cone", "table_leg", "bin")
GOALS = {"real_span_ratio": 1.5, "real_span_stretch": 0.75, "real_whole_ratio": 1.0, "sim": 0.90, "clutter": 0.05}
"""Issue 15's goals: span >= 1.5 x floor (stretch AP 0.75), whole > floor, sim >= 0.90, clutter share <= 5 %."""


@dataclass
class Sizes:
    """How much data each part uses (``--quick``: :meth:`quick`)."""

    real_scans: Optional[int] = None  # None = every scan of the bag
    sim_seeds: int = 5  # episodes per held-out world, simulator variant and laser
    sim_duration: float = 4.0
    sim_eval_every: int = 2
    sim_warmup: int = 8
    clutter_count: int = 5  # test seeds per family
    clutter_poses: int = 3
    clutter_scans: int = 12
    tune_sequences: Optional[int] = None  # None = all composite sequences
    thesis_seeds: int = 3  # chapter-4 scenes: episodes per scene (simple_office: 2 from the start + this many random)
    thesis_duration: float = 8.0

    @classmethod
    def quick(cls) -> Sizes:
        return cls(real_scans=120, sim_seeds=1, sim_duration=2.0, sim_eval_every=2, sim_warmup=4, clutter_count=1,
                   clutter_poses=1, clutter_scans=6, tune_sequences=4, thesis_seeds=1, thesis_duration=2.0)


# --------------------------------------------------------------------------- pipelines
def default_name(config: Any = None) -> str:
    cfg = config if isinstance(config, dict) else load_yaml(config or DEFAULT_CONFIG_PATH)
    return str(cfg.get("default") or "dr_spaam")


def with_modifier(name: str, mod: str) -> str:
    """``name`` with ``+mod`` (before a ``+track``, so ``a+track`` + map = ``a+map+track``); unchanged if present."""
    base, *mods = name.split("+")
    if mod in mods:
        return name
    mods = [m for m in mods if m != "track"] + [mod] + (["track"] if "track" in mods else [])
    return "+".join([base] + mods)


def default_pipelines(default: str) -> List[str]:
    """The report's pipelines: the default, it with the tracker, the floor with and without, the old best."""
    return unique([default, with_modifier(default, "track"), FLOOR, with_modifier(FLOOR, "track"), OLD_BEST])


def unique(names: Sequence[str]) -> List[str]:
    out: List[str] = []
    for n in names:
        if n not in out:
            out.append(n)
    return out


def report_checkpoint(name: str, checkpoint: Optional[str]) -> Optional[str]:
    """The checkpoint the report runs pipeline ``name`` with: :data:`OLD_BEST_CHECKPOINT` for the old best
    (:data:`OLD_BEST`, with or without ``+map``), else ``checkpoint`` (None: the pipeline's own)."""
    if name.replace("+map", "") == OLD_BEST:
        path = resolve_package_file(OLD_BEST_CHECKPOINT)
        if os.path.isfile(path):
            return path
    return checkpoint


def build(name: str, checkpoint: Optional[str] = None) -> PerceptionPipeline:
    """The pipeline ``name``; ``checkpoint`` replaces its network (no effect on a pipeline without one)."""
    cfg = PipelineConfig.from_config(name)
    if checkpoint and cfg.detector_kind == "dr_spaam":
        cfg = PipelineConfig.from_config(name, overrides={"detector": {"checkpoint": os.path.abspath(checkpoint)}})
    return PerceptionPipeline(cfg)


# --------------------------------------------------------------------------- data sets
@dataclass
class RealSet:
    name: str
    items: List[Any]
    fov: Optional[Tuple[float, float]]
    seqs: List[RunSequence]
    span: Tuple[int, int]
    evaluation_bag: bool
    poses: str = ""


def real_set(bag: Optional[str] = None, scan_topic: str = data.EVAL_SCAN_TOPIC, gt_topic: str = data.EVAL_GT_TOPIC,
             fov: Optional[Tuple[float, float]] = None, max_scans: Optional[int] = None) -> RealSet:
    """The evaluation bag (``bag`` None), or another labelled bag for a smoke test: a positive training
    bag (its leg labels paired into people, window +-15 deg unless ``fov``) or any bag with ``gt_topic``.
    Poses for the tracker: the bag's odom tf, else scan-matching odometry (:func:`.data.laser_poses`)."""
    path = bag or data.real_path(data.EVAL_BAG)
    is_eval = os.path.basename(path) == os.path.basename(data.EVAL_BAG) or bag is None
    with data.bag_file(path) as p:
        topics = data.bag_topics(p)
        if not is_eval and data.POSITIVE_LABEL_TOPIC in topics:
            items = data.read_positive(p)
            items = [data.LabelledScan(it.scan, data.legs_to_people(it.xy)) for it in items]
            fov = fov or (real_sets.POSITIVE_WINDOW[0], real_sets.POSITIVE_WINDOW[1])
        else:
            data.check_topics(p, [scan_topic, gt_topic])
            items = data.read_labelled(p, scan_topic, gt_topic, assign="latest_before")
            fov = fov or (data.EVAL_FOV_DEG if is_eval else None)
        items = items[:max_scans] if max_scans else items
        scans = [it.scan for it in items]
        poses, pose_source = data.laser_poses(p, scans)
    seq = RunSequence(os.path.basename(path), [(s.ranges, s.angles, s.range_min, s.range_max) for s in scans],
                      np.array([s.stamp for s in scans]), poses)
    return RealSet(os.path.basename(path).split(".")[0], items, fov, [seq], evaluation.annotated_span(items, fov), is_eval,
                   pose_source)


def episode_sequences(episodes: Sequence[evaluation.Episode]) -> List[RunSequence]:
    return [RunSequence("%s/%d" % (ep.world, ep.seed), [(f.ranges, ep.angles, ep.range_min, ep.range_max) for f in ep.frames],
                        np.array([f.stamp for f in ep.frames]), np.array([f.pose for f in ep.frames]))
            for ep in episodes]


def sim_set(variant: str, layout: str, sizes: Sizes, worlds: Sequence[str] = sim_scans.HELD_OUT_WORLDS
            ) -> List[evaluation.Episode]:
    """Held-out worlds, evaluation seeds, robot at random free poses near people (standing still)."""
    noise, people = SIM_VARIANTS[variant]
    rng = np.random.default_rng([7, sorted(SIM_VARIANTS).index(variant), SIM_LAYOUTS.index(layout)])
    base = sim_scans.EVAL_SEED_BASE + 1000 * SIM_LAYOUTS.index(layout)
    out: List[evaluation.Episode] = []
    for wi, w in enumerate(worlds):
        seeds = [base + 100 * wi + s for s in range(sizes.sim_seeds)]
        out += evaluation.sim_episodes(w, seeds, duration=sizes.sim_duration, eval_every=sizes.sim_eval_every,
                                       warmup=sizes.sim_warmup, pose="random", rng=rng, layout=layout,
                                       noise_model=noise, people_model=people)
    return out


THESIS_SCENES = {
    "crowded_people_only": ("Table 4.1 (crowded)", "P 1.00 / R 0.70 / A 0.70", "P 1.00 / R 0.35 / A 0.35"),
    "simple_office": ("Table 4.2 (simple office)", "P 0.67 / R 0.82 / A 0.58", "P 1.00 / R 0.68 / A 0.68"),
    "no_people": ("4.4.2 (no people)", "over-detects (no table)", "no detection"),
}
"""The scenes of thesis 4.4 with the thesis' own numbers (DR-SPAAM only; pre-processing + DR-SPAAM)."""


def thesis_set(world: str, sizes: Sizes) -> List[evaluation.Episode]:
    """Thesis 4.4: the robot at the world's start pose, people moving, evaluation seeds; simple_office
    also from random poses (the thesis summed several configurations). TIAGo layout, plain simulator."""
    rng = np.random.default_rng([4, sorted(THESIS_SCENES).index(world)])
    seeds = list(range(sim_scans.EVAL_SEED_BASE + 500, sim_scans.EVAL_SEED_BASE + 500 + sizes.thesis_seeds))
    kw = dict(duration=sizes.thesis_duration, eval_every=5, warmup=5, rng=rng)
    if world != "simple_office":
        return evaluation.sim_episodes(world, seeds, pose="start", **kw)
    return (evaluation.sim_episodes(world, seeds[:2], pose="start", **kw)
            + evaluation.sim_episodes(world, [s + 20 for s in seeds], pose="random", **kw))


def clutter_set(sizes: Sizes, layout: str = "tiago") -> Tuple[List[str], List[List[evaluation.ClutterFrame]]]:
    """Generated worlds of the ``test`` split (every family, the first ``clutter_count`` seeds), plain simulator."""
    from social_active_perception.sim import worldgen

    worlds = worldgen.split_worlds("test", count=sizes.clutter_count)
    eps = evaluation.clutter_episodes(worlds, np.random.default_rng(11), layout=layout, scans=sizes.clutter_scans,
                                      warmup=min(3, sizes.clutter_scans - 1), poses_per_world=sizes.clutter_poses)
    return [w.name for w in worlds], eps


def clutter_sequences(episodes: Sequence[Sequence[evaluation.ClutterFrame]], angles: np.ndarray, range_min: float,
                      range_max: float) -> List[RunSequence]:
    return [RunSequence("clutter%d" % i, [(f.ranges, angles, range_min, range_max) for f in ep],
                        np.array([f.stamp for f in ep]), np.array([f.pose for f in ep]), np.array([f.pose for f in ep]),
                        ep[0].grid if ep else None) for i, ep in enumerate(episodes)]


def tune_set(sizes: Sizes) -> Tuple[List[real_sets.ScoredSequence], List[RunSequence]]:
    """The composite part of the real tune protocol (held-out people in held-out negative_2 clutter):
    the people as recorded and, as many sequences again, seen 2-3 times farther (``composite_far``),
    pooled as in tools/choose_threshold.py; laser poses by scan matching (negative_2's scanners drive)."""
    from social_active_perception.perception.scan_odometry import odometry_poses

    comp = real_sets.pooled_composites(real_sets.tune_sequences(far=True), sizes.tune_sequences or None)
    seqs = [RunSequence(q.name, [(s.ranges, s.angles, s.range_min, s.range_max) for s in q.scans],
                        np.array([s.stamp for s in q.scans]), odometry_poses(q.scans)[0]) for q in comp]
    return comp, seqs


# --------------------------------------------------------------------------- scoring (pure)
def score_real(outputs: Sequence[Tuple[np.ndarray, np.ndarray]], items: Sequence[Any],
               fov: Optional[Tuple[float, float]]) -> evaluation.Scored:
    """Per-scan outputs of the real bag -> :class:`.evaluation.Scored` (detections and truth in ``fov``)."""
    sc = evaluation.Scored()
    for (xy, conf), it in zip(outputs, items):
        xy, conf = evaluation.apply_fov(xy, conf, fov)
        g = np.asarray(it.xy, dtype=np.float64).reshape(-1, 2)
        sc.dets.append(xy)
        sc.confs.append(conf)
        sc.gts.append(g[metrics.bearing_mask(g, fov)])
    return sc


def score_episodes(outputs: Sequence[Sequence[Tuple[np.ndarray, np.ndarray]]], episodes: Sequence[evaluation.Episode],
                   dont_care_radius: float = evaluation.TABLE_RADIUS) -> evaluation.Scored:
    """Outputs of simulated episodes -> the scored frames (detections near a don't-care person dropped)."""
    sc = evaluation.Scored()
    for outs, ep in zip(outputs, episodes):
        for (xy, conf), f in zip(outs, ep.frames):
            if not f.scored:
                continue
            xy, conf = evaluation.drop_dont_care(xy, conf, f.ignore, dont_care_radius)
            sc.dets.append(xy)
            sc.confs.append(conf)
            sc.gts.append(f.gt)
    return sc


def score_windows(outputs: Sequence[Sequence[Tuple[np.ndarray, np.ndarray]]],
                  seqs: Sequence[real_sets.ScoredSequence]) -> evaluation.Scored:
    """Outputs of tune sequences -> detections and truth inside each sequence's window."""
    sc = evaluation.Scored()
    for outs, q in zip(outputs, seqs):
        for (xy, conf), g in zip(outs, q.gts):
            keep = real_sets.window_mask(xy, q.window)
            g = np.asarray(g, dtype=np.float64).reshape(-1, 2)
            sc.dets.append(xy[keep])
            sc.confs.append(conf[keep])
            sc.gts.append(g[real_sets.window_mask(g, q.window)])
    return sc


def metric_row(scored: evaluation.Scored, conf_thresh: float) -> Dict[str, Any]:
    """The report's numbers of one scored set (without the PR curve)."""
    s = scored.summary(conf_thresh)
    t = s["table"]
    return {"voc_ap_0.5": s["voc_ap_0.5"], "voc_ap_0.3": s["voc_ap_0.3"], "ap_0.5": s["ap_0.5"], "ap_0.3": s["ap_0.3"],
            "precision": t["precision"], "recall": t["recall"], "accuracy": t["accuracy"], "tp": t["tp"], "fp": t["fp"],
            "fn": t["fn"],
            "fp_per_scan": s["fp_per_scan"], "conf_thresh": conf_thresh, "scans": s["scans"], "gt": s["gt"]}


def ratio(value: Any, floor: Any) -> float:
    """``value / floor``; NaN when either is missing / NaN or the floor is not > 0."""
    try:
        v, f = float(value), float(floor)
    except (TypeError, ValueError):
        return float("nan")
    if not (math.isfinite(v) and math.isfinite(f)) or f <= 0:
        return float("nan")
    return v / f


def add_floor_ratios(real: Dict[str, Dict[str, Dict[str, Any]]], floor: str = FLOOR, metric: str = GOAL_METRIC) -> None:
    """``ratio_to_floor`` (``metric`` / the floor's on the same span) into every row of ``real`` (in place)."""
    base = real.get(floor, {})
    for spans in real.values():
        for span, row in spans.items():
            row["ratio_to_floor"] = ratio(row.get(metric), base.get(span, {}).get(metric))


def _val(d: Any, *keys: str) -> float:
    for k in keys:
        if not isinstance(d, dict) or k not in d:
            return float("nan")
        d = d[k]
    try:
        return float(d)
    except (TypeError, ValueError):
        return float("nan")


def _met(value: float, target: float, op: str) -> Optional[bool]:
    if not math.isfinite(value):
        return None
    return bool(value >= target) if op == ">=" else bool(value > target) if op == ">" else bool(value <= target)


def goal_rows(numbers: Dict[str, Any], pipeline: str) -> List[Dict[str, Any]]:
    """Issue 15's goals for ``pipeline`` from the report's numbers: ``{id, text, value, target, op, met}``
    (``met`` None when the number is missing). Clutter: the goal classes with at least one trial."""
    rows: List[Dict[str, Any]] = []

    def add(gid: str, text: str, value: float, target: float, op: str) -> None:
        rows.append({"id": gid, "text": text, "pipeline": pipeline, "value": value, "target": target, "op": op,
                     "met": _met(value, target, op)})

    real = numbers.get("real", {}).get("pipelines", {}).get(pipeline, {})
    if real:
        add("real_span_vs_floor", "real bag, annotated span: VOC AP0.5 / geometric floor", _val(real, "span", "ratio_to_floor"),
            GOALS["real_span_ratio"], ">=")
        add("real_span_stretch", "real bag, annotated span: VOC AP0.5 (stretch)", _val(real, "span", GOAL_METRIC),
            GOALS["real_span_stretch"], ">=")
        add("real_whole_vs_floor", "real bag, whole: VOC AP0.5 / geometric floor", _val(real, "whole", "ratio_to_floor"),
            GOALS["real_whole_ratio"], ">")
    for key, sim in sorted(numbers.get("sim", {}).items()):
        if pipeline in sim.get("pipelines", {}):
            add("sim_%s" % key.replace("/", "_"), "simulated held-out worlds (%s): VOC AP0.5" % key,
                _val(sim, "pipelines", pipeline, GOAL_METRIC), GOALS["sim"], ">=")
    clutter = numbers.get("clutter", {}).get("pipelines", {}).get(pipeline, {})
    for c in GOAL_CLUTTER_CLASSES:
        if c in clutter and clutter[c].get("trials", 0):
            add("clutter_%s" % c, "test worlds: share of scans with a detection on a %s" % c.replace("_", " "),
                _val(clutter, c, "share"), GOALS["clutter"], "<=")
    return rows


# --------------------------------------------------------------------------- Markdown tables (pure)
def fmt(v: Any, nd: int = 3) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    try:
        f = float(v)
    except (TypeError, ValueError):
        return str(v)
    return "n/a" if math.isnan(f) else ("%%.%df" % nd) % f


def real_table(real: Dict[str, Any]) -> List[str]:
    """Real-bag rows: per pipeline, whole and span side by side."""
    lines = ["| pipeline | span | **VOC AP0.5** | x floor | protocol AP0.5 | VOC AP0.3 | threshold | P@thr | R@thr | FP/scan |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for name, spans in real.get("pipelines", {}).items():
        for span in ("whole", "span"):
            r = spans.get(span)
            if r is None:
                continue
            lines.append("| %s | %s | **%s** | %s | %s | %s | %s | %s | %s | %s |" % (
                name, "whole bag" if span == "whole" else "annotated span", fmt(r.get("voc_ap_0.5")),
                fmt(r.get("ratio_to_floor"), 2), fmt(r.get("ap_0.5")), fmt(r.get("voc_ap_0.3")), fmt(r.get("conf_thresh"), 2),
                fmt(r.get("precision"), 2), fmt(r.get("recall"), 2), fmt(r.get("fp_per_scan"), 2)))
    return lines


def sim_table(sim: Dict[str, Any]) -> List[str]:
    lines = ["| simulator | laser | pipeline | **VOC AP0.5** | protocol AP0.5 | VOC AP0.3 | P@thr | R@thr | scored scans | people |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for key, s in sim.items():
        variant, _, layout = key.partition("/")
        for name, r in s.get("pipelines", {}).items():
            lines.append("| %s | %s | %s | **%s** | %s | %s | %s | %s | %s | %s |" % (
                variant, LAYOUT_LABEL.get(layout, layout), name, fmt(r.get("voc_ap_0.5")), fmt(r.get("ap_0.5")),
                fmt(r.get("voc_ap_0.3")), fmt(r.get("precision"), 2), fmt(r.get("recall"), 2), fmt(r.get("scans")),
                fmt(r.get("gt"))))
    return lines


def clutter_table(clutter: Dict[str, Any]) -> List[str]:
    classes = list(evaluation.CLUTTER_CLASSES)
    lines = ["| pipeline | " + " | ".join(c.replace("_", " ") for c in classes) + " |",
             "|---|" + "---|" * len(classes)]
    for name, per in clutter.get("pipelines", {}).items():
        cells = []
        for c in classes:
            r = per.get(c, {})
            cells.append("%s (%s/%s)" % (fmt(100.0 * r["share"], 1) + " %" if r.get("trials") else "n/a",
                                         fmt(r.get("false", 0)), fmt(r.get("trials", 0))))
        lines.append("| %s | %s |" % (name, " | ".join(cells)))
    return lines


ABLATION_COLUMNS = ("real_whole_voc_ap_0.5", "real_span_voc_ap_0.5", "real_span_x_floor", "sim_plain_tiago_voc_ap_0.5",
                    "sim_realistic_tiago_voc_ap_0.5", "tune_composite_voc_ap_0.5")
ABLATION_HEADERS = ("real whole VOC AP0.5", "real span VOC AP0.5", "span x floor", "sim plain TIAGo VOC AP0.5",
                    "sim realistic TIAGo VOC AP0.5", "tune composite VOC AP0.5")


def ablation_table(ablation: Dict[str, Any]) -> List[str]:
    """One row per checkpoint (and the floor) in the default pipeline; a column per :data:`ABLATION_COLUMNS`
    key present in any row."""
    rows = ablation.get("rows", [])
    cols = [(k, h) for k, h in zip(ABLATION_COLUMNS, ABLATION_HEADERS) if any(k in r for r in rows)]
    lines = ["| step | checkpoint | " + " | ".join(h for _, h in cols) + " |", "|---|---|" + "---|" * len(cols)]
    for r in rows:
        ck = "`%s` (%s)" % (os.path.basename(r["checkpoint"]), r["sha256"][:8]) if r.get("checkpoint") else "-"
        lines.append("| %s | %s | %s |" % (r["label"], ck, " | ".join(fmt(r.get(k)) for k, _ in cols)))
    return lines


def tune_table(tune: Dict[str, Any]) -> List[str]:
    lines = ["| pipeline | composite VOC AP0.5 | composite protocol AP0.5 | P@thr | R@thr |", "|---|---|---|---|---|"]
    for name, r in tune.get("pipelines", {}).items():
        lines.append("| %s | %s | %s | %s | %s |" % (name, fmt(r.get("voc_ap_0.5")), fmt(r.get("ap_0.5")),
                                                     fmt(r.get("precision"), 2), fmt(r.get("recall"), 2)))
    return lines


def thesis_table(scene: Dict[str, Any]) -> List[str]:
    lines = ["| pipeline | TP | FP | FN | precision | recall | accuracy | FP/scan | VOC AP0.5 |",
             "|---|---|---|---|---|---|---|---|---|"]
    for name, r in scene.get("pipelines", {}).items():
        lines.append("| %s | %s | %s | %s | %s | %s | %s | %s | %s |" % (
            name, fmt(r.get("tp")), fmt(r.get("fp")), fmt(r.get("fn")), fmt(r.get("precision"), 2), fmt(r.get("recall"), 2),
            fmt(r.get("accuracy"), 2), fmt(r.get("fp_per_scan"), 2), fmt(r.get("voc_ap_0.5"))))
    return lines


def goals_table(goals: Sequence[Dict[str, Any]]) -> List[str]:
    lines = ["| goal | pipeline | value | target | met |", "|---|---|---|---|---|"]
    for g in goals:
        pct = g["id"].startswith("clutter")
        val = fmt(100.0 * g["value"], 1) + " %" if pct and math.isfinite(g["value"]) else fmt(g["value"])
        tgt = fmt(100.0 * g["target"], 0) + " %" if pct else fmt(g["target"], 2)
        lines.append("| %s | %s | %s | %s %s | %s |" % (g["text"], g["pipeline"], val, g["op"], tgt,
                                                      "n/a" if g["met"] is None else ("**yes**" if g["met"] else "no")))
    return lines


# --------------------------------------------------------------------------- the run
class Progress:
    """A tqdm bar over the scans of one (data set, pipeline) run (stderr; off with ``enabled=False``)."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled

    def __call__(self, desc: str, total: int, unit: str = "scan") -> Any:
        from tqdm import tqdm

        return tqdm(total=total, desc=desc[:40], unit=unit, disable=not self.enabled, mininterval=2.0,
                    file=sys.stderr, leave=False)


def _run(p: PerceptionPipeline, seqs: Sequence[RunSequence], cache: OutputCache, bar: Progress, desc: str) -> Any:
    with bar("%s %s" % (desc, p.name), sum(len(s) for s in seqs)) as b:
        return run_pipeline(p, seqs, cache, progress=b.update)


def run_report(pipelines: Sequence[str], *, checkpoint: Optional[str] = None,
               ablation: Sequence[Tuple[str, str]] = (), sizes: Optional[Sizes] = None, bag: Optional[str] = None,
               scan_topic: str = data.EVAL_SCAN_TOPIC, gt_topic: str = data.EVAL_GT_TOPIC,
               fov: Optional[Tuple[float, float]] = None, parts: Sequence[str] = PARTS,
               cache_dir: Optional[str] = None, progress: bool = True, goal_pipeline: Optional[str] = None,
               log: Any = None) -> Tuple[Dict[str, Any], Dict[str, Any]]:
    """Run the report's parts; returns ``(numbers, curves)``: the JSON-able numbers and the real-span
    PR curves (DR-SPAAM protocol) per pipeline."""
    sizes = sizes or Sizes()
    log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
    cache = OutputCache(cache_dir)
    bar = Progress(progress)
    default = default_name()
    goal_pipeline = goal_pipeline or default
    names = unique(list(pipelines) + [goal_pipeline, FLOOR])  # the floor is always measured (the ratios)
    pipes = {n: build(n, report_checkpoint(n, checkpoint)) for n in names}
    numbers: Dict[str, Any] = {"default_pipeline": default, "goal_pipeline": goal_pipeline, "floor": FLOOR,
                               "goal_metric": GOAL_METRIC, "pipelines": names, "sizes": dict(vars(sizes))}
    ck = next((p for n, p in pipes.items() if p.config.detector_kind == "dr_spaam" and n.replace("+map", "") != OLD_BEST),
              None)
    if ck is not None:
        numbers["checkpoint"] = {"path": str(ck.config.detector["checkpoint"]), "sha256": checkpoint_sha(ck)}
    curves: Dict[str, Any] = {}
    t0 = time.monotonic()
    real: Optional[RealSet] = None
    if "real" in parts or "ablation" in parts:
        real = real_set(bag, scan_topic, gt_topic, fov, sizes.real_scans)
        first, last = real.span
        numbers["real"] = {"bag": real.name, "evaluation_bag": real.evaluation_bag, "fov_deg": list(real.fov or []),
                           "span": [first, last], "scans": {"whole": len(real.items), "span": last - first + 1},
                           "poses": real.poses, "pipelines": {}}
    if "real" in parts and real is not None:
        for n in names:
            p = pipes[n]
            sc = score_real(_run(p, real.seqs, cache, bar, real.name)[0], real.items, real.fov)
            span_sc = sc.select(*real.span)
            numbers["real"]["pipelines"][n] = {"whole": metric_row(sc, p.config.conf_thresh),
                                               "span": metric_row(span_sc, p.config.conf_thresh)}
            s = span_sc.summary(p.config.conf_thresh)
            if "curve_0.5" in s:
                curves[n] = s["curve_0.5"]
            log("real %-24s whole VOC AP0.5 %s span %s" % (n, fmt(numbers["real"]["pipelines"][n]["whole"]["voc_ap_0.5"]),
                                                         fmt(numbers["real"]["pipelines"][n]["span"]["voc_ap_0.5"])))
        add_floor_ratios(numbers["real"]["pipelines"])
    log("real part: %.0f s" % (time.monotonic() - t0))
    sims: Dict[str, List[evaluation.Episode]] = {}
    if "sim" in parts or "ablation" in parts:
        t1 = time.monotonic()
        keys = [(v, lay) for v in SIM_VARIANTS for lay in SIM_LAYOUTS if "sim" in parts or lay == "tiago"]
        with bar("simulate", len(keys), unit="set") as b:
            for v, lay in keys:
                sims["%s/%s" % (v, lay)] = sim_set(v, lay, sizes)
                b.update(1)
        log("simulated %d episodes in %.0f s" % (sum(len(e) for e in sims.values()), time.monotonic() - t1))
    if "sim" in parts:
        numbers["sim"] = {}
        for key, eps in sims.items():
            ent = {"worlds": list(sim_scans.HELD_OUT_WORLDS), "episodes": len(eps),
                   "seeds": sorted({ep.seed for ep in eps}), "pipelines": {}}
            seqs = episode_sequences(eps)
            for n in names:
                p = pipes[n]
                ent["pipelines"][n] = metric_row(score_episodes(_run(p, seqs, cache, bar, key), eps), p.config.conf_thresh)
            numbers["sim"][key] = ent
            log("sim %s: %s" % (key, ", ".join("%s %s" % (n, fmt(r["voc_ap_0.5"])) for n, r in ent["pipelines"].items())))
    if "clutter" in parts:
        t1 = time.monotonic()
        worlds, ceps = clutter_set(sizes)
        cfg = sim_scans.sim_config("tiago").laser
        seqs = clutter_sequences(ceps, cfg.angles(), float(cfg.range_min), float(cfg.range_max))
        numbers["clutter"] = {"worlds": worlds, "episodes": len(ceps), "pipelines": {}}
        for n in unique([m for b in names for m in (b, with_modifier(b, "map"))]):
            p = pipes.get(n) or build(n, report_checkpoint(n, checkpoint))
            outs = _run(p, seqs, cache, bar, "clutter")
            people = [[xy[conf >= p.config.conf_thresh] for xy, conf in o] for o in outs]
            numbers["clutter"]["pipelines"][n] = evaluation.clutter_counts(people, ceps)
        log("clutter part: %d worlds, %.0f s" % (len(worlds), time.monotonic() - t1))
    if "thesis" in parts:
        numbers["thesis"] = {}
        for w in THESIS_SCENES:
            eps = thesis_set(w, sizes)
            seqs = episode_sequences(eps)
            numbers["thesis"][w] = {"episodes": len(eps), "pipelines": {
                n: metric_row(score_episodes(_run(pipes[n], seqs, cache, bar, w), eps), pipes[n].config.conf_thresh)
                for n in names}}
    comp: List[Any] = []
    tseqs: List[RunSequence] = []
    if "tune" in parts or "ablation" in parts:
        comp, tseqs = tune_set(sizes)
    if "tune" in parts:
        numbers["tune"] = {"composite_sequences": len(comp), "scans": sum(len(q.scans) for q in comp), "pipelines": {}}
        for n in names:
            p = pipes[n]
            numbers["tune"]["pipelines"][n] = metric_row(score_windows(_run(p, tseqs, cache, bar, "tune"), comp),
                                                         p.config.conf_thresh)
        log("tune composites: %s" % ", ".join("%s %s" % (n, fmt(r["voc_ap_0.5"]))
                                              for n, r in numbers["tune"]["pipelines"].items()))
    if "ablation" in parts and ablation:
        numbers["ablation"] = ablation_rows(default, ablation, real, sims, comp, tseqs, cache, bar, log)
    numbers["goals"] = goal_rows(numbers, goal_pipeline)
    numbers["cache"] = {"hits": cache.hits, "misses": cache.misses, "network_hits": cache.counts["network"][0],
                        "network_misses": cache.counts["network"][1]}
    numbers["keys"] = JSON_KEYS
    return numbers, curves


def ablation_rows(default: str, ablation: Sequence[Tuple[str, str]], real: Optional[RealSet],
                  sims: Dict[str, List[evaluation.Episode]], comp: Sequence[Any], tseqs: Sequence[RunSequence],
                  cache: OutputCache, bar: Progress, log: Any) -> Dict[str, Any]:
    """The default pipeline with each checkpoint (plus the floor as a reference row)."""
    rows = []
    for label, path in list(ablation) + [("floor (%s)" % FLOOR, "")]:
        p = build(default, path or None) if path else build(FLOOR)
        row: Dict[str, Any] = {"label": label, "checkpoint": path, "sha256": file_sha(path) if path else "",
                               "pipeline": p.name, "training_command": str(getattr(p.detector, "meta", {}).get("command", ""))}
        if real is not None:
            sc = score_real(_run(p, real.seqs, cache, bar, "abl %s real" % label)[0], real.items, real.fov)
            row["real_whole_voc_ap_0.5"] = metric_row(sc, p.config.conf_thresh)["voc_ap_0.5"]
            row["real_span_voc_ap_0.5"] = metric_row(sc.select(*real.span), p.config.conf_thresh)["voc_ap_0.5"]
        for key, eps in sims.items():
            if key.endswith("/tiago"):
                sc = score_episodes(_run(p, episode_sequences(eps), cache, bar, "abl %s %s" % (label, key)), eps)
                row["sim_%s_voc_ap_0.5" % key.replace("/", "_")] = metric_row(sc, p.config.conf_thresh)["voc_ap_0.5"]
        if comp:
            sc = score_windows(_run(p, tseqs, cache, bar, "abl %s tune" % label), comp)
            row["tune_composite_voc_ap_0.5"] = metric_row(sc, p.config.conf_thresh)["voc_ap_0.5"]
        log("ablation %-12s %s" % (label, ", ".join("%s %s" % (k, fmt(row.get(k))) for k in ABLATION_COLUMNS if k in row)))
        rows.append(row)
    floor = rows[-1]
    for row in rows:
        if "real_span_voc_ap_0.5" in row:
            row["real_span_x_floor"] = ratio(row["real_span_voc_ap_0.5"], floor["real_span_voc_ap_0.5"])
    return {"pipeline": default, "rows": rows}


# --------------------------------------------------------------------------- the section
SECTION = "## Detection"
PNG_NAME = "detection_pr_real.png"


def section_lines(numbers: Dict[str, Any], command: str, png_rel: Optional[str] = "img/" + PNG_NAME) -> List[str]:
    """The ``## Detection`` section of docs/RESULTS.md from the report's numbers (pure)."""
    ck = numbers.get("checkpoint", {})
    lines = [SECTION, "",
             "Measured by `%s` (%s s, one CPU thread, %s; %s of %s pipeline runs read from the output cache). Every row is one pipeline of config/perception.yaml run "
             "through `perception/pipeline.PerceptionPipeline` (the object `dr_spaam_node`, the experiments, the task "
             "env and `detect_bag` run). Default pipeline (`default:` in config/perception.yaml): `%s`; network "
             "checkpoint `%s` (sha256 %s). `+track` = the multi-person tracker's output (tracks associated in the "
             "scan, with the track confidence); `%s` = the floor (jump segmentation, leg width / point count, leg "
             "pairing; no learning); `%s` = the shipped best before the pipeline work (veto fusion with the leg "
             "classifier, always with its own network `%s`). **Headline: VOC AP0.5** "
             "(greedy matching in confidence order within 0.5 m, interpolated precision: the issue's independent "
             "scorer); beside it the DR-SPAAM protocol AP0.5 (Hungarian matching per scan, area under the PR curve). "
             "P / R at each pipeline's own threshold (`conf_thresh`), matched within 0.5 m."
             % (command, fmt(numbers.get("seconds"), 0), numbers.get("date", "?"), numbers.get("cache", {}).get("hits", 0),
                sum(numbers.get("cache", {}).get(k, 0) for k in ("hits", "misses")) or "?", numbers.get("default_pipeline"),
                ck.get("path", "-"), str(ck.get("sha256", "-"))[:12], FLOOR, OLD_BEST, OLD_BEST_CHECKPOINT), ""]
    goals = numbers.get("goals") or []
    if goals:
        lines += ["### Goals of issue 15 (pipeline `%s`, %s)" % (numbers.get("goal_pipeline"), GOAL_METRIC), ""]
        lines += goals_table(goals) + [""]
    real_info = numbers.get("real", {})
    real_line = ("- **real** (`%s`): the hand-annotated evaluation bag, **evaluation only** - never trained on, never "
                 "used to choose a threshold, preset or design; scored once for this report." % real_info.get("bag", "-")
                 if real_info.get("evaluation_bag", True) else
                 "- **real** (`%s`): NOT the evaluation bag - a smoke test of the report on another labelled bag."
                 % real_info.get("bag", "-"))
    lines += ["### Which set every number comes from", "", real_line,
              "- **tune**: the real tune protocol of the training bags, *held out* from training "
              "(perception/dr_spaam/real_sets.py): held-out people (positive_6, positive_7) composited into held-out "
              "negative_2 clutter (the last 30 % of its scans), as recorded (within 5 m) and as many sequences again "
              "with the people seen 2-3 times farther (within 8 m, `composite_far`), pooled, scored in +-90 deg: the set "
              "the detector choices are made on (with the generated tune-range worlds).",
              "- **sim**: the shipped worlds held out from training (%s), evaluation seeds (>= %d; training seeds are "
              "smaller), never used to choose anything." % (", ".join(sim_scans.HELD_OUT_WORLDS), sim_scans.EVAL_SEED_BASE),
              "- **thesis**: the chapter-4 scenes of the thesis, evaluation seeds (crowded_people_only and no_people are "
              "training worlds with other seeds; simple_office is held out).",
              "- **clutter**: generated worlds of the `test` seed range of config/worldgen.yaml (never used to choose "
              "anything; the detector trains on the `train` range).", ""]
    real = numbers.get("real")
    if real and real.get("pipelines"):
        lines += ["### Real data: %s (bearing window %s deg)" % (real["bag"], " .. ".join(fmt(v, 0) for v in real["fov_deg"])), "",
                  "%d scans; the annotated span is scans %d-%d (%d scans: from the first to the last scan with an "
                  "annotated person; outside it the bag has no annotation at all). Detections and ground truth are "
                  "both restricted to the bearing window. `x floor` = VOC AP0.5 / the floor's on the same scans "
                  "(goals: span >= %.1f x, stretch AP %.2f; whole > 1 x). Laser poses for `+track`: %s."
                  % (real["scans"]["whole"], real["span"][0], real["span"][1], real["scans"]["span"],
                     GOALS["real_span_ratio"], GOALS["real_span_stretch"], real.get("poses", "?")), ""]
        lines += real_table(real) + [""]
        if png_rel:
            lines += ["![PR curves, annotated span](%s)" % png_rel, "",
                      "PR curves on the annotated span (DR-SPAAM protocol matching, 0.5 m).", ""]
    sim = numbers.get("sim")
    if sim:
        any_key = next(iter(sim.values()))
        lines += ["### Simulated, held-out worlds", "",
                  "Worlds %s, %d episodes per simulator and laser (seeds %s..), robot at a random free pose near people, "
                  "standing still, 10 Hz, %s s each; one scan in %s scored after the first %s. Ground truth: people within 8 m hit by >= 3 "
                  "beams; other people are don't-care (detections within 0.5 m of them dropped). `plain` = "
                  "config/sim.yaml (the simulator of the experiments: Gazebo-like noise, two-circle legs); `realistic` = "
                  "the laser noise fitted to the real scanners (`## Sensor realism`) and bodies with gait, skirts, coats "
                  "and bags. Lasers: the TIAGo (626 beams, 207 deg) and a 768-beam 270 deg scanner like the real bags "
                  "(goal: VOC AP0.5 >= %.2f on both)."
                  % (", ".join(any_key["worlds"]), any_key["episodes"], min(any_key["seeds"]) if any_key["seeds"] else "-",
                     numbers.get("sizes", {}).get("sim_duration", "?"), numbers.get("sizes", {}).get("sim_eval_every", "?"),
                     numbers.get("sizes", {}).get("sim_warmup", "?"),
                     GOALS["sim"]), ""]
        lines += sim_table(sim) + [""]
    clutter = numbers.get("clutter")
    if clutter:
        lines += ["### Leg-like clutter on generated test worlds", "",
                  "%d generated worlds of the `test` range (%s ...), TIAGo laser, plain simulator, %d robot poses in "
                  "all, each looking at a random clutter part from 1-6 m for %s scans (the first 3 unscored). Per class: share of the scored scans with the class "
                  "visible (>= 2 beams within 0.1 m of a part) in which a published detection (confidence >= the "
                  "pipeline's threshold) lies within 0.3 m of such a part and not within 0.5 m of a person (false / "
                  "trials). `+map` = the map prior on the world's occupancy grid. Goal: no cone / table leg / bin above "
                  "%d %%." % (len(clutter["worlds"]), ", ".join(clutter["worlds"][:3]), clutter["episodes"],
                              numbers.get("sizes", {}).get("clutter_scans", "?"), round(100 * GOALS["clutter"])), ""]
        lines += clutter_table(clutter) + [""]
    thesis = numbers.get("thesis")
    if thesis:
        lines += ["### Thesis Tables 4.1 / 4.2 in the simulator (chapter-4 scenes)", "",
                  "TIAGo laser, plain simulator, robot at the world's start pose (thesis 4.4), people moving; simple_office "
                  "also from random poses; %s s per episode, one scan in 5 scored after 0.5 s; ground truth and don't-care "
                  "as above. "
                  "Confidence >= the pipeline's threshold, matched within 0.5 m, TN = 0, so accuracy = TP / (TP + FP + "
                  "FN) as in the thesis tables." % numbers.get("sizes", {}).get("thesis_duration", "?"), ""]
        for w, ent in thesis.items():
            title, t_only, t_hyb = THESIS_SCENES.get(w, (w, "-", "-"))
            lines += ["#### %s: `%s`, %d episodes" % (title, w, ent["episodes"]), "",
                      "Thesis: DR-SPAAM only %s; pre-processing + DR-SPAAM %s." % (t_only, t_hyb), ""]
            lines += thesis_table(ent) + [""]
    tune = numbers.get("tune")
    if tune:
        lines += ["### Real tune protocol, composites (training bags, held out)", "",
                  "%d composite sequences (half as recorded, half seen 2-3 times farther), %d scans (full protocol "
                  "with the positive and negative parts: "
                  "`## Detection: real tune protocol`)." % (tune["composite_sequences"], tune["scans"]), ""]
        lines += tune_table(tune) + [""]
    abl = numbers.get("ablation")
    if abl:
        lines += ["### Ablation: which training change moved which number", "",
                  "Pipeline `%s` for every row, only the network checkpoint changes (the steps of the training recipe, "
                  "each adding one change to the one before; every checkpoint stores its training command); the last "
                  "row is the floor. Real = `%s` (above), sim = the held-out worlds (TIAGo), tune = the composites above (a "
                  "checkpoint trained without `--real-split train`, e.g. the v1 models, has seen the tune bags: its tune "
                  "column is a training-set number; the training commands are in the JSON)."
                  % (abl["pipeline"], real_info.get("bag", "-")), ""]
        lines += ablation_table(abl) + [""]
    return lines


JSON_KEYS = {
    "goals": "list of {id, text, pipeline, value, target, op, met}; ids real_span_vs_floor, real_span_stretch, "
             "real_whole_vs_floor, sim_<variant>_<layout>, clutter_<class>",
    "real.pipelines.<name>.<whole|span>": "voc_ap_0.5, voc_ap_0.3, ap_0.5, ap_0.3, precision, recall, tp, fp, fn, "
                                          "fp_per_scan, conf_thresh, scans, gt, ratio_to_floor",
    "sim.<plain|realistic>/<tiago|leg_tracker>.pipelines.<name>": "the same row (no ratio)",
    "clutter.pipelines.<name>.<class>": "trials, false, share",
    "tune.pipelines.<name>": "the same row on the composites",
    "thesis.<world>.pipelines.<name>": "the same row (accuracy = thesis Tables 4.1 / 4.2)",
    "ablation.rows[]": "label, checkpoint, sha256, pipeline, training_command, " + ", ".join(ABLATION_COLUMNS),
}
"""Where the numbers live in the report's JSON (for the goals table)."""
