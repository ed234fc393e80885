"""``evaluate_detector`` and ``detect_bag``: offline detector commands (no ROS master, rosbags).

``evaluate_detector`` without a bag runs the detection report of :mod:`.report` (the ONE perception
pipeline: real evaluation bag whole / annotated span beside the geometric floor, held-out simulated
worlds, leg-like clutter on generated test worlds, the real tune composites, an ``--ablation`` table of
checkpoints; outputs cached per pipeline / checkpoint content / data under ``runs/detection_cache``) and
rewrites the ``## Detection`` section of docs/RESULTS.md (other sections are kept), its numbers
(docs/results/detection.json) and the real-span PR curves (docs/img/detection_pr_real.png); ``--quick``
or ``--bag`` (a smoke test on another bag) only print unless ``--results`` is given. With a bag as first
argument it scores one pipeline on that bag and prints the numbers (``--json`` / ``--png`` to save them).
``--tune``: the real tune protocol; ``--variants``: real-bag AP of unshipped checkpoints.

``detect_bag BAG --scan-topic T --pipeline P --out FILE.jsonl`` writes one JSON line per scan:
``{"stamp": <header stamp, s>, "frame_id": ..., "detections": [[x, y, confidence], ...]}``
(x, y in metres in the scan's frame; detections with confidence >= ``--conf-thresh``, default 0),
as it goes: ``--chunk`` scans at a time (complete lines, fsync) into ``FILE.jsonl.part``, renamed
to ``FILE.jsonl`` at the end or when the run stops (an error, Ctrl-C), with a progress bar.

Bad inputs (a missing / garbage / truncated bag or a directory, a topic not in the bag, a missing or
garbage checkpoint, an unwritable ``--out`` / ``--json`` / ``--png``) end in one line naming the
file or topic and exit status 2, checked before the run (``cli_io.run_cli``).
"""
from __future__ import annotations

import argparse
import glob
import math
import os
import shlex
import sys
import time
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from social_active_perception.cli_io import ChunkedJsonlWriter, check_output_path, run_cli
from social_active_perception.config_checks import PROBABILITY, ConfigError, error_line, integer, number
from social_active_perception.io_utils import atomic_write_text, package_path, replace_markdown_section
from social_active_perception.perception import leg_classifier as lc
from social_active_perception.perception.pipeline import PerceptionPipeline, pipeline_names

from . import data, evaluation, metrics
from .detector import Detector

DEFAULT_CHECKPOINT = "models/dr_spaam_w0125_s4.safetensors"
RESULTS = package_path("docs", "RESULTS.md")
SECTION = "## Detection"
BARE_KINDS = ("hybrid", "gated", "veto", "template")
"""Pipeline names that take their leg classifier preset from ``--classifier`` (``<kind>_<preset>``)."""


def make_pipeline(name: str, checkpoint: Optional[str] = None, classifier: str = "thesis",
                  device: str = "cpu") -> PerceptionPipeline:
    """Pipeline by CLI name: any config/perception.yaml pipeline (``perception/pipeline.py``: YAML names,
    ``<kind>_<preset>``, ``+static`` / ``+map`` / ``+track``); a bare ``hybrid`` / ``gated`` / ``veto`` /
    ``template`` takes ``classifier``; ``checkpoint`` replaces the pipeline's network."""
    base, plus, mods = name.partition("+")
    if base in BARE_KINDS:
        name = "%s_%s%s%s" % (base, classifier, plus, mods)
    overrides = {"detector": {"checkpoint": checkpoint}} if checkpoint else None
    return PerceptionPipeline.from_config(name, overrides=overrides)


def _fmt(v: Any, nd: int = 3) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "n/a"
    if isinstance(v, float):
        return ("%%.%df" % nd) % v
    return str(v)


def replace_section(text: str, section: str, body: str) -> str:
    """Replace (or append) the markdown section starting with ``section`` up to the next ``## ``."""
    return replace_markdown_section(text, section, body, "# Results\n")


def _gt_reader(bag: str, scan_topic: str, gt_topic: str, assign: str) -> List[data.LabelledScan]:
    with data.bag_file(bag) as path:  # a .zip is unzipped to a temporary folder
        data.check_topics(path, [scan_topic, gt_topic])  # the bag and both topics
        return data.read_labelled(path, scan_topic, gt_topic, assign=assign)


def evaluate_one(argv: Sequence[str]) -> None:
    """``evaluate_detector BAG``: one pipeline on one labelled bag; bad inputs (bag, topics,
    checkpoint, output files) give one line naming them, exit 2, checked before the run."""
    run_cli("evaluate_detector", _evaluate_one, argv)


def _evaluate_one(argv: Sequence[str]) -> None:
    ap = argparse.ArgumentParser(prog="evaluate_detector BAG")
    ap.add_argument("bag")
    ap.add_argument("--scan-topic", default=data.EVAL_SCAN_TOPIC)
    ap.add_argument("--gt-topic", default=data.EVAL_GT_TOPIC,
                    help="geometry_msgs/PoseArray or leg_tracker/Person (definition read from the bag)")
    ap.add_argument("--assign", default="latest_before", choices=("latest_before", "order", "nearest_stamp"))
    ap.add_argument("--fov-min", type=float, default=None, help="deg; with --fov-max restricts dets and GT")
    ap.add_argument("--fov-max", type=float, default=None)
    ap.add_argument("--pipeline", default="hybrid", metavar="NAME",
                    help="config/perception.yaml pipeline (%s; bare hybrid/gated/veto/template take --classifier; "
                         "modifiers +static, +map, +track)" % ", ".join(pipeline_names()))
    ap.add_argument("--classifier", default="thesis", choices=sorted(lc.PRESETS), help="leg classifier preset")
    ap.add_argument("--checkpoint", default=None)
    ap.add_argument("--conf-thresh", type=float, default=evaluation.CONF_THRESH)
    ap.add_argument("--span", default="whole", choices=evaluation.SPANS,
                    help="whole = every scan; annotated = only the scans from the first to the last annotated one "
                         "(the scans outside have no annotation at all)")
    ap.add_argument("--json", default=None, help="write the numbers to this JSON file")
    ap.add_argument("--png", default=None, help="write the PR curve (0.5 m) to this PNG")
    args = ap.parse_args(list(argv))
    PROBABILITY.check("--conf-thresh", args.conf_thresh)
    for flag, value in (("--fov-min", args.fov_min), ("--fov-max", args.fov_max)):
        number(ge=-360, le=360, allow_none=True).check(flag, value)
    import torch

    torch.set_num_threads(1)
    for flag, path in (("--json", args.json), ("--png", args.png)):
        if path:
            check_output_path(path, flag)
    fov = (args.fov_min, args.fov_max) if args.fov_min is not None and args.fov_max is not None else None
    p = load_pipeline(args.pipeline, args.checkpoint, args.classifier)
    items = _gt_reader(args.bag, args.scan_topic, args.gt_topic, args.assign)
    poses = None
    if p.needs_pose:
        with data.bag_file(args.bag) as path:
            poses = data.scan_poses(path, [it.scan for it in items])
    scored = evaluation.evaluate_real_bag([p], items, fov, poses)[p.name]
    span = "all scans"
    if args.span == "annotated":
        first, last = evaluation.annotated_span(items, fov)
        scored = scored.select(first, last)
        span = "scans %d-%d (annotated span)" % (first, last)
    res = scored.summary(args.conf_thresh)
    res["span"] = args.span
    t = res["table"]
    print("%s on %s (%s: %d scans, %d GT, window %s)" % (p.name, os.path.basename(args.bag), span, res["scans"],
                                                        res["gt"], fov))
    print("AP0.3 %s  AP0.5 %s  (VOC: AP0.3 %s  AP0.5 %s)" % (_fmt(res["ap_0.3"]), _fmt(res["ap_0.5"]),
                                                           _fmt(res["voc_ap_0.3"]), _fmt(res["voc_ap_0.5"])))
    print("at conf >= %.2f, 0.5 m: precision %s recall %s accuracy %s" % (
        args.conf_thresh, _fmt(t["precision"]), _fmt(t["recall"]), _fmt(t["accuracy"])))
    print("confusion [[TN, FP], [FN, TP]] = [[%d, %d], [%d, %d]]" % (t["tn"], t["fp"], t["fn"], t["tp"]))
    print("ms/scan detector %s classifier %s" % (_fmt(evaluation.timing(p)["detector_mean"], 2),
                                                  _fmt(evaluation.timing(p)["classifier_mean"], 2)))
    if args.png and "curve_0.5" in res:
        plot_pr({p.name: res["curve_0.5"]}, args.png, "PR curve (0.5 m): %s" % os.path.basename(args.bag))
    if args.json:
        from social_active_perception.io_utils import atomic_write_json

        atomic_write_json(args.json, {k: v for k, v in res.items() if not k.startswith("curve")})


def plot_pr(curves: Dict[str, Dict[str, np.ndarray]], path: str, title: str) -> None:
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from social_active_perception.io_utils import atomic_write_bytes

    fig, ax = plt.subplots(figsize=(6.4, 4.8), dpi=90)
    for name, c in curves.items():
        ax.plot(c["recalls"], c["precisions"], label=name, lw=1.3)
    ax.set_xlabel("recall")
    ax.set_ylabel("precision")
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, loc="lower left")
    buf = io.BytesIO()
    fig.tight_layout()
    fig.savefig(buf, format="png")
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())


# --------------------------------------------------------------------------- full report
def shipped_models() -> List[str]:
    return sorted(glob.glob(package_path("models", "*.safetensors")))


def parse_ablation(specs: Sequence[str]) -> List[Tuple[str, str]]:
    """``LABEL=PATH`` arguments -> ``[(label, path)]``; a bad one is a ConfigError naming it."""
    out = []
    for spec in specs:
        label, eq, path = spec.partition("=")
        if not eq or not label or not path:
            raise ConfigError("--ablation %s: expected LABEL=PATH" % spec)
        if not os.path.isfile(path):
            raise ConfigError("--ablation %s: no such checkpoint %s" % (spec, path))
        out.append((label, path))
    return out


def full_report(argv: Sequence[str]) -> None:
    """``evaluate_detector`` (no bag): the detection report of :mod:`.report` -> the ``## Detection``
    section of docs/RESULTS.md, its JSON and the real-span PR curves (docs/img/detection_pr_real.png)."""
    from social_active_perception.io_utils import atomic_write_json

    from . import report

    ap = argparse.ArgumentParser(prog="evaluate_detector", description="the detection report -> docs/RESULTS.md")
    ap.add_argument("--pipelines", nargs="+", default=None, metavar="NAME",
                    help="config/perception.yaml pipelines (default: the config's default, default+track, geometric, "
                         "geometric+track, veto_denoised)")
    ap.add_argument("--checkpoint", "--checkpoints", dest="checkpoint", default=None,
                    help="network checkpoint replacing the pipelines' own")
    ap.add_argument("--ablation", nargs="+", default=[], metavar="LABEL=PATH",
                    help="checkpoints of the ablation table (run in the default pipeline)")
    ap.add_argument("--parts", nargs="+", default=list(report.PARTS), choices=report.PARTS)
    ap.add_argument("--quick", action="store_true", help="smoke size on a training bag (positive_6, unless --bag): "
                    "never the evaluation bag; prints, writes docs only with --results")
    ap.add_argument("--bag", default=None, help="labelled bag instead of the evaluation bag (smoke tests: a training "
                    "bag); docs are then written only with --results")
    ap.add_argument("--scan-topic", default=data.EVAL_SCAN_TOPIC)
    ap.add_argument("--gt-topic", default=data.EVAL_GT_TOPIC)
    ap.add_argument("--fov-min", type=float, default=None, help="deg (with --fov-max); default: the bag's protocol")
    ap.add_argument("--fov-max", type=float, default=None)
    ap.add_argument("--goal-pipeline", default=None, help="pipeline the goals are checked on (default: the config's default)")
    ap.add_argument("--cache", default=package_path("runs", "detection_cache"), help="cache folder ('' = none)")
    ap.add_argument("--results", default=None, help="Markdown file whose ## Detection section is rewritten "
                    "(default docs/RESULTS.md on the full evaluation-bag run)")
    ap.add_argument("--json", default=None, help="numbers as JSON (default docs/results/detection.json on the full "
                    "evaluation-bag run, runs/detection_report.json otherwise)")
    ap.add_argument("--png", default=None, help="PR curves of the real span (default docs/img/detection_pr_real.png "
                    "with the docs)")
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(list(argv))
    for flag, value in (("--fov-min", args.fov_min), ("--fov-max", args.fov_max)):
        number(ge=-360, le=360, allow_none=True).check(flag, value)
    import torch

    torch.set_num_threads(1)
    t_start = time.monotonic()
    official = not args.quick and args.bag is None and set(args.parts) >= {"real", "sim", "clutter"}
    results = args.results or (RESULTS if official else None)
    json_path = args.json or (package_path("docs", "results", "detection.json") if official
                              else package_path("runs", "detection_report.json"))
    png = args.png or (package_path("docs", "img", "detection_pr_real.png") if results else None)
    for flag, path in (("--results", results), ("--json", json_path), ("--png", png)):
        if path:
            check_output_path(path, flag)
    if args.checkpoint:
        load_detector(args.checkpoint, "--checkpoint")
    ablation = parse_ablation(args.ablation)
    if args.quick and not args.bag:  # a smoke test never looks at the evaluation bag
        args.bag = data.real_path(data.TRAINING_DIR, "positive_6_extracted.bag")
    if args.bag:
        data.check_bag_path(args.bag)
    names = args.pipelines or report.default_pipelines(report.default_name())
    for n in names:
        load_pipeline(n, args.checkpoint)  # unknown names / bad checkpoints: one line before the run
    fov = (args.fov_min, args.fov_max) if args.fov_min is not None and args.fov_max is not None else None
    sizes = report.Sizes.quick() if args.quick else report.Sizes()
    numbers, curves = report.run_report(names, checkpoint=args.checkpoint, ablation=ablation, sizes=sizes,
                                        bag=args.bag, scan_topic=args.scan_topic, gt_topic=args.gt_topic, fov=fov,
                                        parts=args.parts, cache_dir=args.cache or None, progress=not args.no_progress,
                                        goal_pipeline=args.goal_pipeline)
    cmd = " ".join(["scripts/evaluate_detector"] + [shlex.quote(a) for a in argv])
    numbers.update(command=cmd, date=time.strftime("%Y-%m-%d"), seconds=round(time.monotonic() - t_start, 1),
                   torch=torch.__version__)
    atomic_write_json(json_path, numbers)
    if png and curves:
        real = numbers["real"]
        labelled = {"%s (VOC AP0.5 %s)" % (n, _fmt(real["pipelines"][n]["span"]["voc_ap_0.5"])): c for n, c in curves.items()}
        plot_pr(labelled, png, "%s, annotated span (scans %d-%d), bearing %s deg, 0.5 m" % (
            real["bag"], real["span"][0], real["span"][1], " .. ".join("%g" % v for v in real["fov_deg"])))
    rel_png = os.path.relpath(png, os.path.dirname(os.path.abspath(results))) if png and results and curves else None
    lines = report.section_lines(numbers, cmd, rel_png)
    if results:
        old = open(results, encoding="utf-8").read() if os.path.isfile(results) else ""
        atomic_write_text(results, replace_section(old, SECTION, "\n".join(lines)))
        print("wrote %s (section %s)" % (results, SECTION))
    else:
        print("\n".join(lines))
    print("wrote %s in %.0f s (cache hits %d, misses %d)" % (json_path, time.monotonic() - t_start,
                                                             numbers["cache"]["hits"], numbers["cache"]["misses"]))


VARIANTS_SECTION = "## Detection: training variants"


def variants_report(argv: Sequence[str]) -> None:
    """``evaluate_detector --variants A.safetensors B.safetensors ...``: real-bag AP of checkpoints that were tried and not
    shipped (their training command is read from the checkpoint), -> docs/RESULTS.md ``VARIANTS_SECTION``."""
    ap = argparse.ArgumentParser(prog="evaluate_detector --variants")
    ap.add_argument("--variants", nargs="+", required=True, help="checkpoints to compare")
    ap.add_argument("--baseline", nargs="*", default=None, help="reference checkpoints (default models/*.safetensors)")
    ap.add_argument("--results", default=RESULTS)
    args = ap.parse_args(list(argv))
    import torch

    torch.set_num_threads(1)
    if not os.path.isfile(data.real_path(data.EVAL_BAG)):
        raise SystemExit("the evaluation bag is missing: %s" % data.real_path(data.EVAL_BAG))
    check_output_path(args.results, "--results")
    dets = [(tag, path, load_detector(path, "--variants" if tag == "variant" else "--baseline"))
            for tag, paths in (("shipped", args.baseline or shipped_models()), ("variant", args.variants))
            for path in paths]
    t0 = time.monotonic()
    items = data.read_evaluation()
    unannotated = np.array([not metrics.bearing_mask(it.xy, data.EVAL_FOV_DEG).any() for it in items])
    rows = []
    for tag, path, det in dets:
        p = evaluation.Pipeline("dr_spaam", det)
        res = evaluation.evaluate_real_bag([p], items, data.EVAL_FOV_DEG)[p.name]
        s = res.summary()
        t = s["table"]
        fp_empty = np.mean([int(np.sum(c >= 0.5)) for c, e in zip(res.confs, unannotated) if e])
        cmd = str(det.meta.get("command", "?")).replace("|", "\\|")
        rows.append("| %s | `%s` | %s | %s | %s | %s | %s | `%s` |" % (
            tag, os.path.basename(path), _fmt(s["ap_0.3"]), _fmt(s["ap_0.5"]), _fmt(t["precision"], 2),
            _fmt(t["recall"], 2), _fmt(float(fp_empty), 2), cmd))
    lines = [VARIANTS_SECTION, "",
             "Measured by `scripts/evaluate_detector %s` (%.0f s, %s). DR-SPAAM-only pipeline on "
             "general_tracking_moving_1 (protocol of `## Detection`). Variants are checkpoints trained while trying to "
             "close the sim-to-real gap and not shipped (none beat the shipped default); each row gives the exact "
             "training command stored in the checkpoint (`--real-background`: the static background of the stationary "
             "real recordings as negatives everywhere, `data.static_background`). `FP/scan empty`: detections with "
             "confidence >= 0.5 per scan in the scans without any annotated person."
             % (" ".join(shlex.quote(a) for a in argv), time.monotonic() - t0, time.strftime("%Y-%m-%d")), "",
             "| kind | checkpoint | AP0.3 | AP0.5 | P@0.35 | R@0.35 | FP/scan empty | training command |",
             "|---|---|---|---|---|---|---|---|"] + rows + [""]
    old = open(args.results, encoding="utf-8").read() if os.path.isfile(args.results) else ""
    atomic_write_text(args.results, replace_section(old, VARIANTS_SECTION, "\n".join(lines)))
    print("\n".join(lines))


TUNE_SECTION = "## Detection: real tune protocol (training bags, held out)"
TUNE_PIPELINES = ("geometric", "dr_spaam", "veto_denoised")


def tune_rows(pipelines: Sequence[PerceptionPipeline], sets: Dict[str, Any], conf_thresh: float = evaluation.CONF_THRESH
              ) -> List[Dict[str, Any]]:
    """Scores of each pipeline on the real tune protocol (:func:`.real_sets.tune_sequences`)."""
    from . import real_sets

    rows = []
    for p in pipelines:
        comp = real_sets.score_sequences(p, sets["composite"]).summary(conf_thresh)
        pos = real_sets.score_sequences(p, sets["positive"]).summary(conf_thresh)
        neg = real_sets.score_sequences(p, sets["negative"])
        rows.append({"pipeline": p.name, "composite_ap_0.3": comp["ap_0.3"], "composite_ap_0.5": comp["ap_0.5"],
                     "composite_voc_ap_0.5": comp["voc_ap_0.5"], "positive_voc_ap_0.5": pos["voc_ap_0.5"],
                     "composite_p": comp["table"]["precision"], "composite_r": comp["table"]["recall"],
                     "positive_ap_0.5": pos["ap_0.5"],
                     "negative_fp_per_scan": float(np.mean([np.sum(c >= conf_thresh) for c in neg.confs]))})
    return rows


def tune_report(argv: Sequence[str]) -> None:
    """``evaluate_detector --tune``: every checkpoint x pipeline on the real tune protocol (never the
    evaluation bag) -> printed, and with ``--results`` the section :data:`TUNE_SECTION`."""
    from . import real_sets

    ap = argparse.ArgumentParser(prog="evaluate_detector --tune")
    ap.add_argument("--tune", action="store_true")
    ap.add_argument("--models", nargs="*", default=None, help="checkpoints (default models/*)")
    ap.add_argument("--pipelines", nargs="*", default=list(TUNE_PIPELINES), metavar="NAME",
                    help="config/perception.yaml pipelines (network ones are run with every model)")
    ap.add_argument("--json", default=None, help="write the rows to this JSON file")
    ap.add_argument("--results", default=None, help="Markdown file whose tune section is rewritten")
    args = ap.parse_args(list(argv))
    import torch

    torch.set_num_threads(1)
    t0 = time.monotonic()
    sets = real_sets.tune_sequences()
    models = args.models if args.models is not None else shipped_models()
    rows: List[Dict[str, Any]] = []
    for name in args.pipelines:
        base = make_pipeline(name)
        if base.detector is None:
            r = tune_rows([base], sets)[0]
            r["model"] = "-"
            rows.append(r)
            print(_tune_line(r), flush=True)
            continue
        for m in models:
            r = tune_rows([make_pipeline(name, m)], sets)[0]
            r["model"] = os.path.basename(m)
            rows.append(r)
            print(_tune_line(r), flush=True)
    if args.json:
        from social_active_perception.io_utils import atomic_write_json

        atomic_write_json(args.json, rows)
    if args.results:
        n = {k: (len(v), sum(len(q.scans) for q in v), sum(len(g) for q in v for g in q.gts)) for k, v in sets.items()}
        lines = [TUNE_SECTION, "",
                 "Measured by `scripts/evaluate_detector %s` (%.0f s, %s). The set every detector choice is made on "
                 "(perception/dr_spaam/real_sets.py): `composite` = held-out real people (positive_6, positive_7) "
                 "walking through held-out real clutter (the last 30%% of negative_2's scans), %d sequences, %d scans, "
                 "%d people, scored in +-90 deg; `positive` = positive_6/7 as recorded (%d scans, inside their labelled "
                 "window +-15 deg / 5 m); `negative` = the held-out negative_2 scans (%d scans, nobody): detections "
                 "with confidence >= 0.35 per scan. Models trained with `--real-split all` (the v1 models) have seen "
                 "these bags: their rows are training-set numbers."
                 % (" ".join(shlex.quote(a) for a in argv), time.monotonic() - t0, time.strftime("%Y-%m-%d"),
                    n["composite"][0], n["composite"][1], n["composite"][2], n["positive"][1], n["negative"][1]), "",
                 "| model | pipeline | composite AP0.3 | composite AP0.5 | composite VOC AP0.5 | P@0.35 | R@0.35 | positive AP0.5 | negative FP/scan |",
                 "|---|---|---|---|---|---|---|---|---|"]
        for r in rows:
            lines.append("| %s | %s | %s | %s | %s | %s | %s | %s | %s |" % (
                r["model"], r["pipeline"], _fmt(r["composite_ap_0.3"]), _fmt(r["composite_ap_0.5"]),
                _fmt(r["composite_voc_ap_0.5"]),
                _fmt(r["composite_p"], 2), _fmt(r["composite_r"], 2), _fmt(r["positive_ap_0.5"]),
                _fmt(r["negative_fp_per_scan"], 2)))
        old = open(args.results, encoding="utf-8").read() if os.path.isfile(args.results) else ""
        atomic_write_text(args.results, replace_section(old, TUNE_SECTION, "\n".join(lines) + "\n"))


def _tune_line(r: Dict[str, Any]) -> str:
    return "%-28s %-22s composite AP0.5 %s VOC %s (P %s R %s) | positive AP0.5 %s | negative FP/scan %s" % (
        r["model"], r["pipeline"], _fmt(r["composite_ap_0.5"]), _fmt(r["composite_voc_ap_0.5"]),
        _fmt(r["composite_p"], 2), _fmt(r["composite_r"], 2),
        _fmt(r["positive_ap_0.5"]), _fmt(r["negative_fp_per_scan"], 2))


def evaluate_main(argv: Optional[List[str]] = None) -> None:
    """``evaluate_detector``: one bag (``BAG ...``), ``--variants`` or the full report; bad inputs end in
    one line naming them, exit 2 (``cli_io.run_cli``)."""
    run_cli("evaluate_detector", _evaluate_dispatch, argv)


def _evaluate_dispatch(argv: Optional[List[str]] = None) -> None:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and not argv[0].startswith("-"):
        _evaluate_one(argv)
    elif "--variants" in argv:
        variants_report(argv)
    elif "--tune" in argv:
        tune_report(argv)
    else:
        full_report(argv)


# --------------------------------------------------------------------------- detect_bag
def load_detector(path: str, flag: str = "--checkpoint") -> Detector:
    """``Detector(checkpoint=path)``; a checkpoint that does not load is a ConfigError naming it."""
    try:
        return Detector(checkpoint=path)
    except Exception as e:  # missing file, not a checkpoint, torch unpickling errors, ...
        raise ConfigError("%s %s: cannot load: %s" % (flag, path, error_line(e))) from e


def load_pipeline(name: str, checkpoint: Optional[str], classifier: str = "thesis") -> PerceptionPipeline:
    """:func:`make_pipeline`; what does not load is a ConfigError naming ``--checkpoint`` (a checkpoint
    that does not load) or ``--pipeline`` (an unknown name, a bad pipeline config)."""
    from social_active_perception.weights import WeightsError

    try:
        return make_pipeline(name, checkpoint, classifier)
    except Exception as e:  # missing file, not a checkpoint, unknown pipeline, ...
        if checkpoint and (isinstance(e, (WeightsError, OSError)) or os.path.basename(checkpoint) in str(e)):
            raise ConfigError("--checkpoint %s: cannot load: %s" % (checkpoint, error_line(e))) from e
        raise ConfigError("--pipeline %s: %s" % (name, error_line(e))) from e


def detect_main(argv: Optional[List[str]] = None) -> None:
    """``detect_bag``: one-line errors (exit 2) for bad inputs, see :func:`detect_bag`."""
    run_cli("detect_bag", detect_bag, argv)


def detect_bag(argv: Optional[List[str]] = None) -> None:
    """Detections of every scan of a bag -> JSON lines, written in chunks as the run goes
    (:class:`...cli_io.ChunkedJsonlWriter`). The bag, its topic, the checkpoint and ``--out`` are
    checked before the first scan."""
    ap = argparse.ArgumentParser(prog="detect_bag", description="detections of every scan of a bag -> JSONL")
    ap.add_argument("bag")
    ap.add_argument("--scan-topic", required=True)
    ap.add_argument("--pipeline", default="hybrid", metavar="NAME",
                    help="config/perception.yaml pipeline (%s; bare hybrid/gated/veto/template take --classifier; "
                         "modifiers +static, +map, +track)" % ", ".join(pipeline_names()))
    ap.add_argument("--classifier", default="thesis", choices=sorted(lc.PRESETS), help="leg classifier preset")
    ap.add_argument("--checkpoint", default=None)
    ap.add_argument("--conf-thresh", type=float, default=0.0)
    ap.add_argument("--out", required=True)
    ap.add_argument("--chunk", type=int, default=100, help="scans per chunk written to --out")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = ap.parse_args(argv)
    PROBABILITY.check("--conf-thresh", args.conf_thresh)
    integer(ge=1).check("--chunk", args.chunk)
    import torch

    torch.set_num_threads(1)
    check_output_path(args.out)
    with data.bag_file(args.bag) as bag:  # a .zip is unzipped to a temporary folder
        total = data.check_topics(bag, [args.scan_topic])[args.scan_topic]  # bag and topic errors now
        p = load_pipeline(args.pipeline, args.checkpoint, args.classifier)
        written = _detect_scans(p, bag, args, total)
    print("%s: %d scans -> %s" % (args.bag, written, args.out))


def _detect_scans(p: Any, bag: str, args: Any, total: int) -> int:
    """detect_bag's loop over the scans of ``bag``; returns the scans written."""
    from tqdm import tqdm

    with ChunkedJsonlWriter(args.out, chunk_lines=args.chunk) as out:
        bar = tqdm(total=total, unit="scan", desc="detect_bag", disable=True if args.no_progress else None,
                   mininterval=1.0, file=sys.stderr)
        try:
            for s in data.iter_scans(bag, args.scan_topic):  # loop over scans
                xy, conf = p(s.ranges, s.angles, s.range_min, s.range_max)
                keep = np.asarray(conf) >= args.conf_thresh
                dets = [[round(float(x), 4), round(float(y), 4), round(float(c), 4)]
                        for (x, y), c in zip(np.asarray(xy)[keep], np.asarray(conf)[keep])]
                out.write({"stamp": s.stamp, "frame_id": s.frame_id, "detections": dets})
                bar.update(1)
        except BaseException:
            out.flush()
            sys.stderr.write("detect_bag: stopped: %s holds the %d scans done\n" % (args.out, out.written))
            raise
        finally:
            bar.close()
    return out.written
