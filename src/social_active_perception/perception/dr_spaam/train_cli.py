"""``train_detector``: train a DROW3 / DR-SPAAM checkpoint (see :mod:`.training`), no ROS needed.

Example (the shipped fast DROW3, then DR-SPAAM fine-tuned from it; models/README.md)::

    scripts/train_detector --preset fast_drow3 --steps 3000 --out models/drow3_w0125_s4.safetensors
    scripts/train_detector --preset fast --init models/drow3_w0125_s4.safetensors --seq-len 3 --steps 800 \\
        --out models/dr_spaam_w0125_s4.safetensors
"""
from __future__ import annotations

import argparse
import os
import shlex
import sys
import time
from typing import Any, Dict, List, Optional

import numpy as np
import torch

from social_active_perception.cli_io import check_input_file, check_output_path, run_cli
from social_active_perception.config_checks import ConfigError, error_line
from social_active_perception.io_utils import load_yaml
from social_active_perception.perception import leg_classifier as lc

from . import real_sets, sim_scans, training
from .data import training_bags
from .detector import DEFAULT_CONFIG_PATH, load_checkpoint, save_checkpoint


def _preset(name: str) -> Dict[str, Any]:
    cfg = load_yaml(DEFAULT_CONFIG_PATH)
    presets = cfg.get("presets") or {}
    if name not in presets:
        raise SystemExit("unknown preset %r (have %s)" % (name, sorted(presets)))
    p = presets[name]
    return {"model": p.get("model", cfg.get("model", "dr_spaam")),
            "width": float((p.get("network") or {}).get("width", 1.0)),
            "stride": int(p.get("stride", 1) or 1)}


def parse_args(argv: Optional[List[str]] = None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="train_detector", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--preset", default="fast", help="config/detector.yaml preset giving model/width/stride")
    ap.add_argument("--model", choices=("drow3", "dr_spaam"), help="override the preset's model")
    ap.add_argument("--width", type=float, help="override the preset's width multiplier")
    ap.add_argument("--stride", type=int, help="override the preset's stride")
    ap.add_argument("--out", required=True, help="checkpoint path (.safetensors), written atomically")
    ap.add_argument("--init", default=None, help="initialise matching tensors from this checkpoint")
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--seq-len", type=int, default=1, help="scans per sample (DR-SPAAM memory)")
    ap.add_argument("--batch", type=int, default=16)
    ap.add_argument("--chunk", type=int, default=32, help="cutouts per example")
    ap.add_argument("--lr", type=float, default=1e-3)
    ap.add_argument("--lr-end", type=float, default=1e-5)
    ap.add_argument("--dropout", type=float, default=0.1)
    ap.add_argument("--focus-prob", type=float, default=0.8)
    ap.add_argument("--likely-prob", type=float, default=0.3, help="share of samples seen as scan_likely")
    ap.add_argument("--likely-presets", default="thesis,adaptive",
                    help="leg classifier presets drawn for the scan_likely samples (comma separated)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--random-worlds", type=int, default=40, help="procedural rooms in the sim data")
    ap.add_argument("--samples-per-world", type=int, default=60)
    ap.add_argument("--distractors", type=float, default=0.0,
                    help="share of the random rooms' obstacles drawn from the leg-like kinds (cone, bin, pole, "
                         "cylinder, plant) as hard negatives; 0 = uniform over all kinds")
    ap.add_argument("--noise-model", default=None,
                    help="laser noise of the simulated scans: each layout's own (default) or a config/sim.yaml "
                         "laser/noise_models preset; 'fitted' = the model fitted to the real bags (sim/lidar.py)")
    ap.add_argument("--people-model", default=None, choices=("two_circles", "realistic"),
                    help="body model of the simulated people: config/sim.yaml's (default, two_circles) or realistic "
                         "(gait, stance, clothes, bags; sim/bodies.py) at each layout's scan height")
    ap.add_argument("--rooms", choices=sim_scans.ROOM_SOURCES, default="random",
                    help="procedural rooms: random (original draw) or generated (sim/worldgen.py furnished worlds, "
                         "train seed range of config/worldgen.yaml)")
    ap.add_argument("--weights", default="sim=0.6,positive=0.25,negative=0.15",
                    help="sampling weights of the pools sim / positive / negative")
    ap.add_argument("--no-real", action="store_true", help="simulated data only")
    ap.add_argument("--real-split", choices=("all", "train"), default="all",
                    help="all = every training bag (the shipped v1 models); train = only the TRAIN part of "
                         "perception/dr_spaam/real_sets.py (positive_1-4, the first 70%% of negative_2), so that the "
                         "real tune protocol stays held out")
    ap.add_argument("--composite-targets", default="",
                    help="comma list of negative,sim: real people of the (split's) positive bags pasted into real "
                         "negative_2 scans and/or simulated 768-beam scans (pool 'composite' of --weights)")
    ap.add_argument("--composite-far", type=float, default=0.0,
                    help="share (0-1) of the composites' pasted people seen 2-3 times farther, within 8 m "
                         "(composites.farther: every k-th beam; the positive bags' people stand within 5 m)")
    ap.add_argument("--real-background", action="store_true",
                    help="static background of the stationary real bags as negatives everywhere, and the "
                         "unlabelled bag's background as pool 'background' (data.static_background)")
    ap.add_argument("--data-root", default=None, help="shared data root (default ../shared/data)")
    ap.add_argument("--max-minutes", type=float, default=None, help="stop early after this wall time")
    ap.add_argument("--threads", type=int, default=1, help="torch threads (1: shared machine)")
    ap.add_argument("--no-progress", action="store_true")
    return ap.parse_args(argv)


def main(argv: Optional[List[str]] = None) -> None:
    """``train_detector``; a bad input (``--init`` checkpoint, unwritable ``--out``, ``--weights``)
    ends in one line naming it, exit 2, checked before the (long) run."""
    run_cli("train_detector", _main, argv)


def _main(argv: Optional[List[str]] = None) -> None:
    args = parse_args(argv)
    check_output_path(args.out)
    init_state = None
    if args.init:
        check_input_file(args.init, "--init")
        try:
            init_state = load_checkpoint(args.init)[0].state_dict()
        except Exception as e:  # not a checkpoint: torch's unpickling errors, a wrong format
            raise ConfigError("--init %s: cannot load: %s" % (args.init, error_line(e))) from e
    if not 0.0 <= args.composite_far <= 1.0:
        raise ConfigError("--composite-far must be in [0, 1], got %r" % args.composite_far)
    try:
        weights = {k: float(v) for k, v in (kv.split("=") for kv in args.weights.split(","))}
    except ValueError:
        raise ConfigError("--weights must be NAME=NUMBER,... (e.g. sim=0.6,positive=0.4), got %r" % args.weights) from None
    torch.set_num_threads(int(args.threads))
    arch = _preset(args.preset)
    for k in ("model", "width", "stride"):
        if getattr(args, k) is not None:
            arch[k] = getattr(args, k)
    cfg = training.TrainConfig(model=arch["model"], width=arch["width"], stride=arch["stride"],
                               dropout=args.dropout, seq_len=args.seq_len, steps=args.steps, batch=args.batch,
                               chunk=args.chunk, lr=args.lr, lr_end=args.lr_end, focus_prob=args.focus_prob,
                               likely_prob=args.likely_prob, seed=args.seed,
                               likely_presets=tuple(p.strip() for p in args.likely_presets.split(",") if p.strip()))
    unknown = [p for p in cfg.likely_presets if p not in lc.PRESETS]
    if unknown or not cfg.likely_presets:
        raise SystemExit("--likely-presets: unknown %s (have %s)" % (unknown, sorted(lc.PRESETS)))
    t0 = time.monotonic()
    rng = np.random.default_rng(np.random.SeedSequence([args.seed, 1]))
    sim = sim_scans.generate_training_sim(rng, n_random_worlds=args.random_worlds,
                                          samples_per_world=args.samples_per_world, seq_len=args.seq_len,
                                          progress=not args.no_progress, distractor_share=args.distractors,
                                          rooms=args.rooms, noise_model=args.noise_model,
                                          people_model=args.people_model)
    pools: Dict[str, Any] = {"sim": training.samples_from_sim(sim)}
    real_info: Dict[str, Any] = {}
    if not args.no_real:
        bags = training_bags(args.data_root)
        if not bags["positive"] and not bags["negative"]:
            print("warning: no real training bags found; training on simulated data only", file=sys.stderr)
        positive = bags["positive"]
        if args.real_split == "train":
            positive = [p for p in positive if os.path.basename(p) in real_sets.TRAIN_POSITIVE]
        real = training.samples_from_real({"positive": positive, "negative": bags["negative"],
                                           "unlabelled": bags["unlabelled"]},
                                          seq_len=args.seq_len, background=args.real_background,
                                          negative_part=args.real_split)
        pools["positive"] = [s for s in real if "negative" not in s.source and "background" not in s.source]
        pools["negative"] = [s for s in real if "negative" in s.source]
        pools["background"] = [s for s in real if "background" in s.source]
        real_info = {"positive_bags": [os.path.basename(p) for p in positive],
                     "negative_bags": [os.path.basename(p) for p in bags["negative"]],
                     "real_split": args.real_split}
        targets = [t.strip() for t in args.composite_targets.split(",") if t.strip()]
        bad = sorted(set(targets) - {"negative", "sim"})
        if bad:
            raise SystemExit("--composite-targets: unknown %s (have negative, sim)" % bad)
        if targets:
            parts = ["train"] if args.real_split == "train" else ["train", "tune"]
            sources = [q for part in parts for q in real_sets.positive_sequences(part, args.data_root)]
            tgts: List[Any] = []
            if "negative" in targets:
                tgts += [q for part in parts for q in real_sets.negative_sequences(part, args.data_root)]
            if "sim" in targets:
                tgts += training.sim_targets([s for s in sim if len(s.angles) == 768])
            pools["composite"] = training.CompositePool(sources, tgts, seq_len=args.seq_len, seed=args.seed,
                                                        far_share=args.composite_far)
            real_info["composite_targets"] = targets
            real_info["composite_far"] = args.composite_far
            real_info["composite_target_sequences"] = len(tgts)
    sampler = training.MixedSampler(pools, weights)
    t_data = time.monotonic() - t0
    print("data: %s (%.1f s)" % (", ".join("%s %d" % (k, len(v)) for k, v in sorted(pools.items())), t_data))
    net, hist = training.train(cfg, sampler, init_state=init_state, progress=not args.no_progress,
                               max_seconds=None if args.max_minutes is None else 60.0 * args.max_minutes,
                               log=print if args.no_progress else None)
    command = "scripts/train_detector " + " ".join(shlex.quote(a) for a in (argv if argv is not None else sys.argv[1:]))
    meta = {
        "command": command,
        "train": training.config_dict(cfg),
        "data": {
            "sim_samples": len(pools["sim"]),
            "sim_worlds": list(sim_scans.TRAIN_WORLDS) + ["%d %s rooms" % (args.random_worlds, args.rooms)],
            "sim_held_out_worlds": list(sim_scans.HELD_OUT_WORLDS),
            "sim_laser_layouts": sorted(sim_scans.LASER_LAYOUTS),
            "sim_noise_model": args.noise_model,
            "sim_people_model": args.people_model,
            "real_positive_samples": len(pools.get("positive", [])),
            "real_negative_samples": len(pools.get("negative", [])),
            "real_background_samples": len(pools.get("background", [])),
            "composite_pool": len(pools["composite"]) if "composite" in pools else 0,
            "real_background": bool(args.real_background),
            "weights": weights,
            **real_info,
            "never_trained_on": "general_tracking_moving_1 (evaluation bag)",
        },
        "init": os.path.basename(args.init) if args.init else None,
        "history": {"loss": hist["loss"], "cls": hist["cls"], "reg": hist["reg"]},
        "steps_done": int(hist["steps"]),
        "stopped_early": bool(hist["stopped_early"]),
        "train_seconds": round(float(hist["seconds"]), 1),
        "data_seconds": round(t_data, 1),
        "torch": str(torch.__version__),
    }
    out = args.out if os.path.isabs(args.out) else os.path.abspath(args.out)
    save_checkpoint(out, net, cutout=None, stride=cfg.stride, meta=meta)
    print("wrote %s (%.0f kB): %d steps in %.0f s, loss %.4f -> %.4f"
          % (out, os.path.getsize(out) / 1024.0, hist["steps"], hist["seconds"], hist["loss"][0], hist["loss"][-1]))


if __name__ == "__main__":  # pragma: no cover
    main()
