"""Training of DROW3 / DR-SPAAM on simulated scans and the real leg_tracker training bags.

Data (all kept as raw scans; cutouts and targets are made per batch):

- simulated samples (:mod:`.sim_scans`): shipped training worlds + random rooms, several laser
  layouts, person centres in the laser frame;
- ``positive_*_extracted.bag``: leg positions -> person centres (:func:`.data.legs_to_people`).
  The authors labelled only legs within +-15 deg and 5 m (see ``../shared/data/README.md``), so
  beams outside that window are *ignored* (target -2), not negatives;
- ``negative_2.bag``: three scanners, nobody present: every beam is a negative.

The evaluation bag (general_tracking_moving_1) is never read here.

Per sample: ``seq_len`` consecutive scans of one scanner (oldest first), the people of the last
scan. A training example is a contiguous *chunk* of ``chunk`` cutouts (centres every ``stride``
beams from a random offset; the chunk is placed over a person with probability ``focus_prob``),
so that scans of every beam count / FoV batch together and DR-SPAAM's attention (a local window of
cutouts) sees real neighbourhoods. Augmentation: left-right mirroring; with probability
``likely_prob`` the scans are replaced by the leg classifier's ``scan_likely`` (a preset drawn from
``likely_presets``, default ``thesis`` / ``adaptive``), the input of the thesis' hybrid pipeline, with a relaxed support rule (a person
is foreground with >= 2 likely beams instead of > 5 beams). Targets: :func:`.targets.point_targets`.

Optimisation: Adam, learning rate decayed exponentially from ``lr`` to ``lr_end``, the published
loss (:func:`.networks.detection_loss`). Deterministic for a seed on one thread: every random draw
goes through ``numpy.random.Generator(seed)`` and ``torch.manual_seed(seed)``.
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np
import torch

from social_active_perception.perception import leg_classifier as lc

from .cutouts import PUBLISHED_CUTOUT, CutoutConfig, sanitize_ranges, scan_cutouts, valid_mask
from .networks import NetworkConfig, build_network, detection_loss, run_network
from .targets import MIN_CLOSE_POINTS, point_targets

IGNORE = -2
"""Target of a beam that is not supervised at all (outside the labelled window of a real bag)."""


@dataclass
class Sample:
    """``seq_len`` raw scans (T, N) of one scanner, oldest first, and the people of the last scan.

    ``window``: ``(bearing_min_deg, bearing_max_deg, max_range)`` outside which beams are ignored
    (None: the whole scan is labelled). ``known_negative``: (N,) beams of the last scan that are
    certainly not a person (static background of a stationary scanner,
    :func:`.data.static_background`); they are negatives even outside ``window``.
    """

    ranges: np.ndarray
    angles: np.ndarray
    range_min: float
    range_max: float
    people: np.ndarray
    window: Optional[Tuple[float, float, float]] = None
    source: str = ""
    known_negative: Optional[np.ndarray] = None


@dataclass
class TrainConfig:
    model: str = "dr_spaam"
    width: float = 0.125
    stride: int = 4
    dropout: float = 0.1
    seq_len: int = 1
    steps: int = 1000
    batch: int = 16
    chunk: int = 48
    lr: float = 1e-3
    lr_end: float = 1e-5
    weight_decay: float = 0.0
    focus_prob: float = 0.6
    mirror_prob: float = 0.5
    likely_prob: float = 0.3
    likely_presets: Tuple[str, ...] = ("thesis", "adaptive")
    seed: int = 0
    cutout: Dict[str, Any] = field(default_factory=lambda: PUBLISHED_CUTOUT.to_dict())

    def network_config(self) -> NetworkConfig:
        return NetworkConfig(model=self.model, width=self.width, dropout=self.dropout)


# --------------------------------------------------------------------------- data sources
def samples_from_sim(sim_samples: Sequence[Any]) -> List[Sample]:
    """:class:`.sim_scans.SimSample` -> :class:`Sample`."""
    return [Sample(s.ranges, s.angles, s.range_min, s.range_max, s.people, None, s.source) for s in sim_samples]


def _sequences(scans: Sequence[Any], seq_len: int) -> List[Tuple[np.ndarray, int]]:
    """(T, N) stacks of consecutive scans with the same layout, and the index of the last one."""
    out = []
    for i in range(seq_len - 1, len(scans)):
        grp = scans[i - seq_len + 1 : i + 1]
        if len({len(s.ranges) for s in grp}) != 1:
            continue
        out.append((np.stack([s.ranges for s in grp]).astype(np.float32), i))
    return out


POSITIVE_WINDOW = (-15.0, 15.0, 5.0)
"""Bearing window (deg) and range (m) labelled in the positive leg_tracker bags."""
NOTHING_LABELLED = (0.0, 0.0, 0.0)
"""Window of an unlabelled recording: only its ``known_negative`` beams are supervised."""


def _background(scans: Sequence[Any], path: str) -> Optional[np.ndarray]:
    from . import data

    try:
        return data.static_background(scans)
    except ValueError:
        return None


def samples_from_real(bags: Dict[str, List[str]], seq_len: int = 1, every: int = 1,
                      background: bool = False, negative_part: str = "all") -> List[Sample]:
    """Samples of the real training bags (:func:`.data.training_bags`): positives and negatives.

    Positive bags: person centres from the legs, supervised only inside :data:`POSITIVE_WINDOW`;
    with ``background`` the static scene of these stationary recordings is a negative everywhere
    (:func:`.data.static_background`), and the ``unlabelled`` bags (people walking by a
    stationary scanner, no labels) add samples whose only targets are their static background
    (source ``real:background...``). Negative bag: each scanner's scans as sequences, no person;
    ``negative_part`` ``train`` keeps only the training part of each scanner's scans (the time split
    of :mod:`.real_sets`), ``all`` every scan. ``every``: keep every k-th sample.
    """
    from . import data

    out: List[Sample] = []
    for path in bags.get("positive", []):
        if "general_tracking" in path:
            raise ValueError("the evaluation bag must never be used for training")
        labelled = data.read_positive(path)
        scans = [ls.scan for ls in labelled]
        bg = _background(scans, path) if background else None
        for k, (stack, i) in enumerate(_sequences(scans, seq_len)):
            if k % every:
                continue
            s = scans[i]
            out.append(Sample(stack, s.angles, s.range_min, s.range_max, data.legs_to_people(labelled[i].xy),
                              POSITIVE_WINDOW, "real:" + path.rsplit("/", 1)[-1],
                              None if bg is None else bg[i]))
    for path in bags.get("unlabelled", []) if background else []:
        if "general_tracking" in path:
            raise ValueError("the evaluation bag must never be used for training")
        scans = data.read_scans(path, data.UNLABELLED_SCAN_TOPIC)
        bg = _background(scans, path)
        if bg is None:
            continue
        for k, (stack, i) in enumerate(_sequences(scans, seq_len)):
            if k % every:
                continue
            s = scans[i]
            out.append(Sample(stack, s.angles, s.range_min, s.range_max, np.zeros((0, 2)), NOTHING_LABELLED,
                              "real:background:" + path.rsplit("/", 1)[-1], bg[i]))
    if negative_part not in ("all", "train"):
        raise ValueError("negative_part must be all or train, got %r" % negative_part)
    for path in bags.get("negative", []):
        for topic in data.NEGATIVE_SCAN_TOPICS:
            scans = [ls.scan for ls in data.read_negative(path, [topic])]
            if negative_part == "train":
                from .real_sets import NEGATIVE_TUNE_SHARE

                scans = scans[:int(round(len(scans) * (1.0 - NEGATIVE_TUNE_SHARE)))]
            for k, (stack, i) in enumerate(_sequences(scans, seq_len)):
                if k % every:
                    continue
                s = scans[i]
                out.append(Sample(stack, s.angles, s.range_min, s.range_max, np.zeros((0, 2)), None,
                                  "real:negative%s" % topic))
    return out


class CompositePool:
    """A virtual pool of real composites (:mod:`.composites`): item ``i`` pastes 1..``max_people`` real
    people of ``sources`` into a scan sequence of ``targets``, drawn from its own seed ``(seed, i)``, so
    a training run is reproducible and sees ``length`` different composites. Fully labelled."""

    def __init__(self, sources: Sequence[Any], targets: Sequence[Any], seq_len: int = 1, seed: int = 0,
                 length: int = 100000, max_people: int = 2, name: str = "composite", far_share: float = 0.0) -> None:
        if not sources or not targets:
            raise ValueError("composites need source people and target scans")
        if not 0.0 <= far_share <= 1.0:
            raise ValueError("far_share must be in [0, 1], got %r" % far_share)
        self.sources, self.targets = list(sources), [t for t in targets if len(t.scans) >= seq_len]
        self.seq_len, self.seed, self.length, self.max_people, self.name = int(seq_len), int(seed), int(length), \
            int(max_people), name
        self.far_share = float(far_share)  # share of pasted people seen 2-3 times farther (composites.farther)

    def __len__(self) -> int:
        return self.length

    def __getitem__(self, i: int) -> Sample:
        from .composites import composite_sample

        rng = np.random.default_rng([self.seed, int(i)])
        stack, last, people, tag = composite_sample(rng, self.sources, self.targets, self.seq_len, self.max_people,
                                                    far_share=self.far_share)
        return Sample(stack, last.angles, last.range_min, last.range_max, people, None, "%s:%s" % (self.name, tag))


def sim_targets(sim_samples: Sequence[Any]) -> List[Any]:
    """Simulated samples as composite targets (their scans, the last one's people)."""
    from types import SimpleNamespace

    from .composites import LabelledSequence

    out = []
    for s in sim_samples:
        stack = np.asarray(s.ranges).reshape(-1, len(s.angles))
        scans = [SimpleNamespace(ranges=r, angles=s.angles, range_min=s.range_min, range_max=s.range_max) for r in stack]
        people = [np.zeros((0, 2))] * (len(scans) - 1) + [np.asarray(s.people).reshape(-1, 2)]
        out.append(LabelledSequence(scans, people, s.source))
    return out


# --------------------------------------------------------------------------- examples
def likely_ranges(ranges: np.ndarray, angles: np.ndarray, range_min: float, range_max: float,
                  params: lc.ClassifierParams) -> np.ndarray:
    """The leg classifier's ``scan_likely`` ranges of one scan (inf elsewhere)."""
    inc = float((angles[-1] - angles[0]) / (len(angles) - 1)) if len(angles) > 1 else 0.0
    return lc.classify_scan(ranges, float(angles[0]), inc, range_min, range_max, params).likely_ranges


def make_example(
    sample: Sample,
    rng: np.random.Generator,
    stride: int,
    chunk: int,
    cutout: CutoutConfig = PUBLISHED_CUTOUT,
    focus_prob: float = 0.6,
    mirror_prob: float = 0.5,
    likely_prob: float = 0.0,
    likely_presets: Sequence[str] = ("thesis", "adaptive"),
) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One training example: ``(cutouts (chunk, T, P) f32, target_cls (chunk,) i64, target_reg (chunk, 2) f32)``.

    Scans with fewer than ``chunk`` centres are padded with ignored all-far cutouts.
    """
    seq = np.asarray(sample.ranges, dtype=np.float32)
    if seq.ndim == 1:
        seq = seq[None]
    angles = np.asarray(sample.angles, dtype=np.float64)
    people = np.asarray(sample.people, dtype=np.float64).reshape(-1, 2)
    known_neg = None if sample.known_negative is None else np.asarray(sample.known_negative, dtype=bool)
    min_close = MIN_CLOSE_POINTS
    if likely_prob > 0 and rng.random() < likely_prob:
        if tuple(likely_presets) == ("thesis", "adaptive"):  # the draw the shipped checkpoints were trained with
            params = lc.PRESETS["thesis" if rng.random() < 0.5 else "adaptive"]
        else:
            params = lc.PRESETS[likely_presets[int(rng.integers(len(likely_presets)))]]
        seq = np.stack([likely_ranges(s, angles, sample.range_min, sample.range_max, params) for s in seq])
        min_close = 1
    if mirror_prob > 0 and rng.random() < mirror_prob:
        seq = seq[:, ::-1]
        angles = -angles[::-1]
        people = people * np.array([1.0, -1.0])
        if known_neg is not None:
            known_neg = known_neg[::-1]
    n = seq.shape[1]
    valid_last = valid_mask(seq[-1], sample.range_min, sample.range_max)
    clean = np.stack([sanitize_ranges(s, sample.range_min, sample.range_max, fill=cutout.padding) for s in seq])
    offset = int(rng.integers(stride))
    centres_all = np.arange(offset, n, stride, dtype=np.int64)
    n_c = centres_all.size
    # choose the chunk: over a person (focus) or anywhere
    if n_c <= chunk:
        k0 = 0
    else:
        k0 = int(rng.integers(0, n_c - chunk + 1))
        if people.shape[0] and rng.random() < focus_prob:
            p = people[int(rng.integers(people.shape[0]))]
            b = math.atan2(p[1], p[0])
            beam = int(np.argmin(np.abs(angles - b)))
            kc = int(np.clip((beam - offset) // stride, 0, n_c - 1))
            k0 = int(np.clip(kc - int(rng.integers(chunk)), 0, n_c - chunk))
    centres = centres_all[k0 : k0 + chunk]
    x = np.stack([scan_cutouts(s, angles, cfg=cutout, centers=centres) for s in clean], axis=1)  # (C, T, P)
    # targets on the full last scan, taken at the chunk's centres
    cls_full, reg_full, _ = point_targets(clean[-1], angles, people, stride=1, valid=valid_last,
                                          min_close_points=min_close)
    cls = cls_full[centres].copy()
    reg = reg_full[centres].copy()
    if sample.window is not None:
        bmin, bmax, rmax = sample.window
        bear = np.degrees(angles[centres])
        inside = (bear >= bmin) & (bear <= bmax) & (clean[-1][centres] <= rmax)
        cls[~inside] = IGNORE
    if known_neg is not None:
        cls[(cls == IGNORE) & known_neg[centres]] = 0
    if centres.size < chunk:
        pad = chunk - centres.size
        x = np.concatenate([x, np.ones((pad,) + x.shape[1:], dtype=np.float32)], axis=0)
        cls = np.concatenate([cls, np.full(pad, IGNORE, dtype=np.int64)])
        reg = np.concatenate([reg, np.zeros((pad, 2), dtype=np.float32)])
    return x.astype(np.float32), cls.astype(np.int64), reg.astype(np.float32)


def make_batch(samples: Sequence[Sample], rng: np.random.Generator, cfg: TrainConfig) -> Tuple[torch.Tensor, ...]:
    """Stacked examples: x (B, chunk, T, P), cls (B, chunk), reg (B, chunk, 2)."""
    cut = CutoutConfig.from_dict(cfg.cutout)
    exs = [make_example(s, rng, cfg.stride, cfg.chunk, cut, cfg.focus_prob, cfg.mirror_prob, cfg.likely_prob,
                        tuple(cfg.likely_presets)) for s in samples]
    x = torch.from_numpy(np.stack([e[0] for e in exs]))
    c = torch.from_numpy(np.stack([e[1] for e in exs]))
    r = torch.from_numpy(np.stack([e[2] for e in exs]))
    return x, c, r


class MixedSampler:
    """Draws samples from named pools with fixed probabilities (e.g. sim 0.6, positive 0.25, negative 0.15)."""

    def __init__(self, pools: Dict[str, Sequence[Sample]], weights: Dict[str, float]):
        self.names = [k for k in sorted(pools) if len(pools[k]) and weights.get(k, 0) > 0]
        if not self.names:
            raise ValueError("no training samples")
        w = np.array([weights[k] for k in self.names], dtype=np.float64)
        self.p = w / w.sum()
        self.pools = pools

    def draw(self, rng: np.random.Generator, n: int) -> List[Sample]:
        which = rng.choice(len(self.names), size=n, p=self.p)
        out = []
        for k in which:
            pool = self.pools[self.names[int(k)]]
            out.append(pool[int(rng.integers(len(pool)))])
        return out


# --------------------------------------------------------------------------- training loop
def init_from(net: torch.nn.Module, state: Dict[str, torch.Tensor]) -> List[str]:
    """Copy every tensor of ``state`` whose name and shape match ``net``'s (e.g. a DROW3 backbone
    into a DR-SPAAM); returns the names copied."""
    own = net.state_dict()
    copied = [k for k, v in state.items() if k in own and own[k].shape == v.shape]
    own.update({k: state[k] for k in copied})
    net.load_state_dict(own)
    return copied


def train(
    cfg: TrainConfig,
    sampler: MixedSampler,
    init_state: Optional[Dict[str, torch.Tensor]] = None,
    progress: bool = True,
    max_seconds: Optional[float] = None,
    log: Optional[Callable[[str], None]] = None,
) -> Tuple[torch.nn.Module, Dict[str, Any]]:
    """Train a network from scratch (or from ``init_state``); returns ``(net in eval mode, history)``.

    ``history``: ``loss`` / ``cls`` / ``reg`` means per 5 % of the steps, ``steps`` done, ``seconds``.
    ``max_seconds`` stops early (the history says so); with it unset the run is deterministic.
    """
    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    net = build_network(cfg.network_config())
    copied: List[str] = []
    if init_state is not None:
        copied = init_from(net, init_state)
    net.train()
    opt = torch.optim.Adam(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    gamma = (cfg.lr_end / cfg.lr) ** (1.0 / max(1, cfg.steps))
    sched = torch.optim.lr_scheduler.ExponentialLR(opt, gamma=gamma)
    bar: Any = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=cfg.steps, desc="train %s x%g s%d T%d" % (cfg.model, cfg.width, cfg.stride, cfg.seq_len),
                   unit="step", dynamic_ncols=True)
    hist: Dict[str, Any] = {"loss": [], "cls": [], "reg": [], "initialised": len(copied)}
    every = max(1, cfg.steps // 20)
    acc = np.zeros(3)
    n_acc = 0
    t0 = time.monotonic()
    step = 0
    stopped = False
    for step in range(1, cfg.steps + 1):
        x, c, r = make_batch(sampler.draw(rng, cfg.batch), rng, cfg)
        logit, reg = run_network(net, x)
        loss, parts = detection_loss(logit, reg, c, r)
        opt.zero_grad()
        loss.backward()
        opt.step()
        sched.step()
        acc += (float(loss.detach()), parts["cls"], parts["reg"])
        n_acc += 1
        if bar is not None:
            bar.update(1)
            if step % 10 == 0:
                bar.set_postfix(loss="%.3f" % (acc[0] / n_acc), lr="%.1e" % sched.get_last_lr()[0])
        if step % every == 0 or step == cfg.steps:
            m = acc / max(1, n_acc)
            hist["loss"].append(float(m[0]))
            hist["cls"].append(float(m[1]))
            hist["reg"].append(float(m[2]))
            if log is not None:
                log("step %d/%d loss %.4f (cls %.4f reg %.4f)" % (step, cfg.steps, m[0], m[1], m[2]))
            acc[:] = 0
            n_acc = 0
        if max_seconds is not None and time.monotonic() - t0 > max_seconds:
            stopped = True
            break
    if bar is not None:
        bar.close()
    hist["steps"] = step
    hist["stopped_early"] = stopped
    hist["seconds"] = time.monotonic() - t0
    net.eval()
    return net, hist


def config_dict(cfg: TrainConfig) -> Dict[str, Any]:
    out = asdict(cfg)
    out["likely_presets"] = list(cfg.likely_presets)
    return out
