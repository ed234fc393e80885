"""End-to-end person detector on one 2D scan: sanitise -> cutouts -> network -> votes -> NMS.

:class:`Detector` wraps a DROW3 or DR-SPAAM network. ``detect(ranges, angles)`` takes one scan
(ranges in metres, beam angles in radians, both in the scan frame, e.g. ``base_laser_link``) and
returns ``(xy (K, 2), confidences (K,))`` in that frame, by decreasing confidence. DR-SPAAM's
temporal memory is kept across calls; :meth:`Detector.reset` clears it, and it is cleared
automatically when the beam layout (count / angles) changes.

Bad input never raises: an empty scan, ranges and angles of different lengths, non-finite or
non-monotonic angles, or a scan without a single physical return give empty detections (and
leave the memory untouched); :attr:`Detector.last_error` then holds a one-line reason (None after
a good scan) for the caller to log. A scan of more than ``max_beams`` beams (4096,
``config/detector.yaml``) is refused the same way ("scan has N beams > max_beams M: skipped"):
the work per scan is bounded (:mod:`.cutouts`). Non-physical ranges inside a good scan (inf, NaN, 0, outside
``[range_min, range_max]``) are replaced by the far padding (29.99 m, see
:func:`.cutouts.sanitize_ranges`) and such beams cast no vote.

Checkpoints (:func:`save_checkpoint` / :func:`load_checkpoint`) are safetensors files
(``models/*.safetensors``, :mod:`social_active_perception.weights`, no pickle) holding the tree
``{"format", "network", "cutout", "stride", "meta", "state_dict"}``; a file that cannot be used
raises :class:`~social_active_perception.weights.WeightsError`, one line naming it.
"""
from __future__ import annotations

import copy
import os
from typing import Any, Dict, Optional, Tuple, Union

import numpy as np
import torch
from torch import nn

from social_active_perception import weights
from social_active_perception.config_checks import (
    BOOL,
    NAME,
    POSITIVE,
    PROBABILITY,
    ConfigError,
    Rule,
    choice,
    integer,
    number,
)
from social_active_perception.io_utils import load_yaml, package_path

from .cutouts import (
    MAX_BEAMS,
    MAX_WINDOW_SAMPLES,
    PUBLISHED_CUTOUT,
    CutoutConfig,
    center_indices,
    check_scan_size,
    check_work_limits,
    sanitize_ranges,
    scan_cutouts,
    valid_mask,
)
from .networks import DRSPAAM, NetworkConfig, build_network, run_network
from .postprocess import NMS_RADIUS, empty_detections, nms, votes_to_xy

CHECKPOINT_FORMAT = "social_active_perception.dr_spaam.v1"
DEFAULT_CONFIG_PATH = package_path("config", "detector.yaml")
DETECTOR_RULES = {
    "model": choice("dr_spaam", "drow3"), "checkpoint": Rule("str", allow_none=True), "device": NAME,
    "stride": integer(ge=1, le=1024, allow_none=True), "nms_radius": number(ge=0), "min_confidence": PROBABILITY,
    "conf_thresh": PROBABILITY, "veto_preset": Rule("str", allow_none=True), "veto_extent": POSITIVE,
    "threads": integer(ge=0, le=1024), "fuse_batchnorm": BOOL, "seed": integer(),
    "max_beams": integer(ge=1), "max_window_samples": integer(ge=2, allow_none=True),
    "preset": Rule("str", allow_none=True),
}
"""Ranges of the top-level keys of ``config/detector.yaml`` (checked by :meth:`Detector.from_config`)."""


def _check_primitive(obj: Any, where: str = "meta") -> None:
    """Raise TypeError unless ``obj`` is made of None/bool/int/float/str/list/tuple/dict[str, ...]."""
    if obj is None or isinstance(obj, (bool, int, float, str)):
        return
    if isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            _check_primitive(v, "%s[%d]" % (where, i))
        return
    if isinstance(obj, dict):
        for k, v in obj.items():
            if not isinstance(k, str):
                raise TypeError("%s: keys must be str, got %r" % (where, k))
            _check_primitive(v, "%s.%s" % (where, k))
        return
    raise TypeError("%s: %s is not a primitive type (JSON checkpoint metadata)" % (where, type(obj).__name__))


def save_checkpoint(
    path: str,
    net: nn.Module,
    cutout: Optional[CutoutConfig] = None,
    stride: int = 1,
    meta: Optional[Dict[str, Any]] = None,
) -> None:
    """Write ``net``'s weights + configuration atomically to ``path`` (a ``.safetensors`` file).

    ``meta`` (data, epochs, metrics, seed ...) must hold primitive types only (JSON in the header).
    """
    cfg = getattr(net, "cfg", None)
    if not isinstance(cfg, NetworkConfig):
        raise TypeError("net must be a DROW3 or DRSPAAM built by networks.build_network")
    meta = dict(meta or {})
    _check_primitive(meta)
    state = {k: v.detach().cpu().clone() for k, v in net.state_dict().items()}
    blob = {
        "format": CHECKPOINT_FORMAT,
        "network": cfg.to_dict(),
        "cutout": (cutout or PUBLISHED_CUTOUT).to_dict(),
        "stride": int(stride),
        "meta": meta,
        "state_dict": state,
    }
    weights.save(path, blob)


def load_checkpoint(path: str, device: Union[str, torch.device] = "cpu") -> Tuple[nn.Module, Dict[str, Any]]:
    """Load ``(network in eval mode on device, info)``; ``info`` has network/cutout/stride/meta.

    Raises :class:`~social_active_perception.weights.WeightsError` (one line naming ``path``) for a
    missing, unreadable, truncated or foreign file, or one whose tensors do not fit its architecture.
    """
    blob = weights.load(path, kind=CHECKPOINT_FORMAT)
    try:
        net = build_network(NetworkConfig.from_dict(blob["network"]))
        CutoutConfig.from_dict(blob["cutout"])
        info = {k: blob[k] for k in ("network", "cutout", "stride", "meta")}
        info["stride"] = int(info["stride"])
    except (KeyError, TypeError, ValueError) as e:
        weights.config_error(path, "detector configuration", e)
    weights.load_module_state(net, blob.get("state_dict"), path)
    net.to(torch.device(device)).eval()
    return net, info


def fuse_batchnorm(net: nn.Module) -> nn.Module:
    """Eval-mode copy of ``net`` with every Conv1d + BatchNorm1d pair folded into one Conv1d.

    Same outputs up to float rounding, fewer kernels per layer (inference only).
    """
    from torch.nn.utils.fusion import fuse_conv_bn_eval

    fused = copy.deepcopy(net).eval()
    for module in fused.modules():
        if isinstance(module, nn.Sequential):
            children = list(module.children())
            for i in range(len(children) - 1):
                conv, bn = children[i], children[i + 1]
                if isinstance(conv, nn.Conv1d) and isinstance(bn, nn.BatchNorm1d):
                    module[i] = fuse_conv_bn_eval(conv, bn)
                    module[i + 1] = nn.Identity()
    return fused


def _as_config(obj: Any, cls: Any) -> Any:
    if obj is None or isinstance(obj, cls):
        return obj
    return cls.from_dict(obj)


class Detector:
    """DROW3 / DR-SPAAM person detector on single 2D scans (see the module docstring).

    Args:
        checkpoint: path of a checkpoint (:func:`save_checkpoint`); None builds an *untrained*
            network from ``network`` (useful for tests and speed measurements), seeded by ``seed``.
        network: architecture (``NetworkConfig`` or dict) when no checkpoint is given.
        cutout: cutout geometry override (default: the checkpoint's, else published).
        stride: run the network on every ``stride``-th beam (default: the checkpoint's, else 1).
        device: torch device, default CPU.
        nms_radius: NMS distance (m), 0.5 published.
        min_confidence: votes below it are dropped before NMS (0 = keep all, published).
        fuse_bn: fold BatchNorm into the convolutions for inference (same outputs, faster).
        seed: seed of the random initialisation of an untrained network (ignored with a checkpoint).
        max_beams: scans with more beams are refused (empty detections, :attr:`last_error`).
        max_window_samples: cap of the area-mode samples per cutout window (:mod:`.cutouts`).
    """

    def __init__(
        self,
        checkpoint: Optional[str] = None,
        network: Any = None,
        cutout: Any = None,
        stride: Optional[int] = None,
        device: Union[str, torch.device] = "cpu",
        nms_radius: float = NMS_RADIUS,
        min_confidence: float = 0.0,
        fuse_bn: bool = True,
        seed: int = 0,
        max_beams: int = MAX_BEAMS,
        max_window_samples: Optional[int] = MAX_WINDOW_SAMPLES,
    ):
        nms_radius = DETECTOR_RULES["nms_radius"].check("nms_radius", nms_radius)
        min_confidence = DETECTOR_RULES["min_confidence"].check("min_confidence", min_confidence)
        self.device = torch.device(device)
        self.meta: Dict[str, Any] = {}
        if checkpoint:
            net, info = load_checkpoint(checkpoint, self.device)
            ck_cut = CutoutConfig.from_dict(info["cutout"])
            ck_stride = int(info["stride"])
            self.meta = dict(info["meta"])
        else:
            cfg = _as_config(network, NetworkConfig) or NetworkConfig()
            with torch.random.fork_rng(devices=[]):
                torch.manual_seed(int(seed))
                net = build_network(cfg)
            net.to(self.device).eval()
            ck_cut, ck_stride = PUBLISHED_CUTOUT, 1
        self.network_config: NetworkConfig = net.cfg
        self.cutout_config: CutoutConfig = _as_config(cutout, CutoutConfig) or ck_cut
        if self.cutout_config.num_points != self.network_config.num_points:
            raise ValueError(
                "cutout num_points %d != network num_points %d"
                % (self.cutout_config.num_points, self.network_config.num_points)
            )
        self.stride = int(stride) if stride is not None else ck_stride
        if self.stride < 1:
            raise ValueError("stride must be >= 1")
        check_work_limits(max_beams, max_window_samples, self.cutout_config.num_points)
        self.max_beams = int(max_beams)
        self.max_window_samples = None if max_window_samples is None else int(max_window_samples)
        self.nms_radius = float(nms_radius)
        self.min_confidence = float(min_confidence)
        self.net = fuse_batchnorm(net) if fuse_bn else net.eval()
        self.is_temporal = isinstance(self.net, DRSPAAM)
        self.last_error: Optional[str] = None
        self._layout: Optional[Tuple[int, float, float]] = None

    @classmethod
    def from_config(cls, config: Any = None, **overrides: Any) -> Detector:
        """Build from ``config/detector.yaml`` (path or already-loaded dict), ``overrides`` win.

        Recognised keys: ``checkpoint`` (relative paths are resolved against the package root),
        ``network``, ``cutout``, ``stride``, ``device``, ``nms_radius``, ``min_confidence``,
        ``fuse_batchnorm``, ``seed``, ``max_beams``, ``max_window_samples``, and ``preset`` (a name under ``presets``, merged first).
        """
        cfg = load_yaml(config or DEFAULT_CONFIG_PATH) if not isinstance(config, dict) else dict(config)
        preset = DETECTOR_RULES["preset"].check("detector config preset", overrides.pop("preset", cfg.get("preset")))
        if preset:
            presets = cfg.get("presets") or {}
            if preset not in presets:
                raise ValueError("unknown detector preset %r (have %s)" % (preset, sorted(presets)))
            for k, v in presets[preset].items():
                cfg[k] = {**cfg.get(k, {}), **v} if isinstance(v, dict) and isinstance(cfg.get(k), dict) else v
        cfg.update(overrides)
        for key, rule in DETECTOR_RULES.items():
            if key in cfg:
                rule.check("detector config %s" % key, cfg[key])
        for key in ("network", "cutout"):
            if not isinstance(cfg.get(key) or {}, dict):
                raise ConfigError("detector config %s must be a mapping, got %r" % (key, cfg[key]))
        ckpt = cfg.get("checkpoint") or None
        if ckpt and not os.path.isabs(ckpt):
            ckpt = package_path(ckpt)
        network = dict(cfg.get("network") or {})
        if "model" in cfg:
            network["model"] = cfg["model"]
        return cls(
            checkpoint=ckpt,
            network=network,
            cutout=None if ckpt else cfg.get("cutout"),
            stride=cfg.get("stride"),
            device=cfg.get("device", "cpu"),
            nms_radius=float(cfg.get("nms_radius", NMS_RADIUS)),
            min_confidence=float(cfg.get("min_confidence", 0.0)),
            fuse_bn=bool(cfg.get("fuse_batchnorm", True)),
            seed=int(cfg.get("seed", 0)),
            max_beams=cfg.get("max_beams", MAX_BEAMS),
            max_window_samples=cfg.get("max_window_samples", MAX_WINDOW_SAMPLES),
        )

    @property
    def model_name(self) -> str:
        return self.network_config.model

    def reset(self) -> None:
        """Forget DR-SPAAM's temporal memory (no-op for DROW3)."""
        if isinstance(self.net, DRSPAAM):
            self.net.reset()
        self._layout = None

    def _fail(self, reason: str) -> Tuple[np.ndarray, np.ndarray]:
        self.last_error = reason
        return empty_detections()

    def predict(
        self, ranges: np.ndarray, angles: np.ndarray, centers: Optional[np.ndarray] = None
    ) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Raw per-centre output on a *sanitised* scan: (centre indices, confidences, offsets (C, 2)).

        ``centers`` (beam indices) defaults to every ``stride``-th beam; DR-SPAAM needs the same
        centres at every call (its memory is aligned by cutout). Updates the DR-SPAAM memory.
        No input checking (see :meth:`detect`).
        """
        idx = center_indices(len(ranges), self.stride) if centers is None else np.asarray(centers, dtype=np.int64)
        if idx.size == 0:
            return idx, np.zeros(0), np.zeros((0, 2))
        ct = scan_cutouts(ranges, angles, cfg=self.cutout_config, centers=idx, max_window_samples=self.max_window_samples)
        x = torch.from_numpy(ct).to(self.device).reshape(1, ct.shape[0], 1, ct.shape[1])
        with torch.no_grad():
            logit, reg = run_network(self.net, x, inference=True)
        conf = torch.sigmoid(logit[0]).cpu().numpy().astype(np.float64)
        return idx, conf, reg[0].cpu().numpy().astype(np.float64)

    def detect(
        self,
        ranges: Any,
        angles: Any,
        range_min: Optional[float] = None,
        range_max: Optional[float] = None,
    ) -> Tuple[np.ndarray, np.ndarray]:
        """Detect people in one scan; returns ``(xy (K, 2) float64 in the scan frame, conf (K,))``."""
        try:
            r = np.asarray(ranges if ranges is not None else [], dtype=np.float64).reshape(-1)
            a = np.asarray(angles if angles is not None else [], dtype=np.float64).reshape(-1)
        except (TypeError, ValueError) as exc:
            return self._fail("ranges/angles are not numeric arrays: %s" % exc)
        if r.size == 0:
            return self._fail("empty scan")
        too_large = check_scan_size(r.size, self.max_beams)
        if too_large:
            return self._fail(too_large)
        if a.size != r.size:
            return self._fail("wrong length: %d ranges but %d angles" % (r.size, a.size))
        if not np.all(np.isfinite(a)):
            return self._fail("non-finite beam angles")
        if a.size > 1:
            da = np.diff(a)
            if not (np.all(da > 0) or np.all(da < 0)):
                return self._fail("beam angles are not strictly monotonic")
        ok = valid_mask(r, range_min, range_max)
        if not np.any(ok):
            return self._fail("no physical range in the scan")
        self.last_error = None
        layout = (int(r.size), float(a[0]), float(a[-1]))
        if self._layout is not None and layout != self._layout:
            self.reset()
        self._layout = layout
        rs = sanitize_ranges(r, range_min, range_max).astype(np.float64)
        idx = center_indices(r.size, self.stride)
        if not self.is_temporal:
            # DROW3 classifies every cutout independently: skip the beams that cannot vote
            idx = idx[ok[idx]]
        idx, conf, reg = self.predict(rs, a, idx)
        voters = ok[idx]
        if self.min_confidence > 0:
            voters &= conf >= self.min_confidence
        sel = np.flatnonzero(voters)
        if sel.size == 0:
            return empty_detections()
        votes = votes_to_xy(rs[idx[sel]], a[idx[sel]], reg[sel])
        keep = nms(votes, conf[sel], self.nms_radius)
        return votes[keep], conf[sel][keep]

    def __call__(self, ranges: Any, angles: Any) -> Tuple[np.ndarray, np.ndarray]:
        return self.detect(ranges, angles)
