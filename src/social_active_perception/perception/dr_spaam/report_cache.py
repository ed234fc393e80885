"""Running perception pipelines over scan sequences with an on-disk cache of their outputs (ROS-free).

``evaluate_detector``'s full report (:mod:`.report`) runs several pipelines over the same data sets;
this module makes a rerun cheap and lets pipelines that share a network share its forward passes:

- :class:`RunSequence`: consecutive scans of one scanner (laser frame) with stamps (s), the laser's
  pose in a fixed frame (``[x, y, yaw]``, m / rad; the tracker and static scene need it), the pose in
  ``map`` and the map's occupancy grid (the map prior needs them);
- :func:`run_pipeline`: the pipeline's per-scan output before the threshold (``candidates_xy`` /
  ``candidates_conf`` of :class:`..pipeline.PerceptionResult`: detections, or tracks with ``+track``),
  state reset per sequence;
- two cache levels under ``cache_dir`` (``.npz`` files, written atomically): the whole pipeline's
  output, keyed by :func:`pipeline_key` (the resolved pipeline config, the checkpoint's *content*
  hash instead of its path, the code of the perception stages) and :func:`data_key` (the scans'
  content); and the network's own output (before fusion / static scene / map prior / tracker), keyed
  by :func:`network_key`, so ``dr_spaam``, ``dr_spaam+track`` and ``veto_denoised`` run the network
  once per data set and checkpoint.

A changed checkpoint, scan, pose, grid, pipeline setting or perception source file changes the key
(a stale entry is never read); an entry that does not load is recomputed.
"""
from __future__ import annotations

import hashlib
import io
import json
import os
from dataclasses import dataclass
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from social_active_perception.io_utils import atomic_write_bytes, package_path
from social_active_perception.perception.pipeline import PerceptionPipeline, resolve_package_file

Output = Tuple[np.ndarray, np.ndarray]
"""One scan's output: ``(xy (K, 2) laser frame, confidence (K,))``."""

CODE_FILES = ("perception/pipeline.py", "perception/geometric.py", "perception/fusion.py",
              "perception/leg_classifier.py", "perception/tracker.py", "perception/static_scene.py",
              "perception/window.py", "perception/dr_spaam/detector.py", "perception/dr_spaam/networks.py",
              "perception/dr_spaam/postprocess.py", "perception/dr_spaam/report_cache.py")
"""Sources (under src/social_active_perception/) whose content is part of every cache key."""


@dataclass
class RunSequence:
    """Consecutive scans of one scanner: ``scans[k] = (ranges (N,), angles (N,), range_min, range_max)``
    (laser frame), ``stamps`` (T,) s, ``poses`` (T, 3) laser in a fixed frame (None: not known),
    ``map_poses`` (T, 3) laser in ``map`` and ``grid`` the map (None: no map prior possible)."""

    name: str
    scans: List[Tuple[np.ndarray, np.ndarray, float, float]]
    stamps: np.ndarray
    poses: Optional[np.ndarray] = None
    map_poses: Optional[np.ndarray] = None
    grid: Any = None

    def __len__(self) -> int:
        return len(self.scans)


_FILE_SHA: Dict[Tuple[str, int, int], str] = {}


def file_sha(path: str) -> str:
    """SHA-256 (hex) of a file's content (memoised per path, size and mtime)."""
    st = os.stat(path)
    key = (os.path.abspath(path), st.st_size, st.st_mtime_ns)
    if key not in _FILE_SHA:
        h = hashlib.sha256()
        with open(path, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
        _FILE_SHA[key] = h.hexdigest()
    return _FILE_SHA[key]


def code_version() -> str:
    """Hash of :data:`CODE_FILES` (a missing file hashes as its name)."""
    h = hashlib.sha256()
    for rel in CODE_FILES:
        path = package_path("src", "social_active_perception", rel)
        h.update(rel.encode())
        h.update(file_sha(path).encode() if os.path.isfile(path) else b"missing")
    return h.hexdigest()


def _digest(obj: Any) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()


def checkpoint_sha(p: PerceptionPipeline) -> Optional[str]:
    """Content hash of the pipeline's network checkpoint (None without a network)."""
    if p.config.detector_kind != "dr_spaam":
        return None
    return file_sha(resolve_package_file(str(p.config.detector["checkpoint"])))


def pipeline_key(p: PerceptionPipeline, code: Optional[str] = None) -> str:
    """Key of everything that decides a pipeline's output besides the data: the resolved config
    without its name (so two names of one pipeline share a key), the checkpoint by content, the code."""
    cfg = p.config.as_dict()
    cfg.pop("name")
    cfg["detector"] = dict(cfg["detector"])
    if p.config.detector_kind == "dr_spaam":
        cfg["detector"]["checkpoint"] = checkpoint_sha(p)
    else:  # the settings of the other detector kinds do not change what they output
        cfg["detector"].pop("checkpoint", None)
    return _digest({"pipeline": cfg, "code": code or code_version()})


def network_key(p: PerceptionPipeline, code: Optional[str] = None) -> Optional[str]:
    """Key of the network's own output (None without a network): checkpoint content, stride, NMS
    radius and its input (the raw scan, or the scan_likely of a classifier preset)."""
    if p.config.detector_kind != "dr_spaam":
        return None
    d = p.config.detector
    inp = str(d.get("input", "raw"))
    return _digest({"checkpoint": checkpoint_sha(p), "stride": d.get("stride"),
                    "nms_radius": float(d.get("nms_radius", 0.5)), "input": inp,
                    "classifier": p.config.classifier if inp == "likely" else None, "code": code or code_version()})


def data_key(seqs: Sequence[RunSequence], with_map: bool = False) -> str:
    """Hash of the sequences' content (ranges, angles, range limits, stamps, poses; the grid with ``with_map``)."""
    h = hashlib.sha256()
    for s in seqs:
        h.update(b"seq%d" % len(s.scans))
        for r, a, lo, hi in s.scans:
            h.update(np.ascontiguousarray(r, dtype=np.float32).tobytes())
            a = np.asarray(a, dtype=np.float64)
            h.update(np.array([a.size, a[0] if a.size else 0.0, a[-1] if a.size else 0.0, lo, hi]).tobytes())
        h.update(np.asarray(s.stamps, dtype=np.float64).tobytes())
        for poses in (s.poses, s.map_poses):
            h.update(b"none" if poses is None else np.asarray(poses, dtype=np.float64).tobytes())
        if with_map:
            h.update(b"nogrid" if s.grid is None else np.ascontiguousarray(s.grid.data).tobytes())
            if s.grid is not None:
                h.update(np.array([s.grid.resolution, *np.asarray(s.grid.origin, dtype=np.float64).ravel()]).tobytes())
    return h.hexdigest()


def pack(outputs: Sequence[Sequence[Output]]) -> bytes:
    """Per-sequence per-scan outputs -> ``.npz`` bytes (``xy``, ``conf``, ``counts`` per scan, ``lengths`` per sequence)."""
    flat = [o for seq in outputs for o in seq]
    xy = np.concatenate([np.asarray(o[0], dtype=np.float64).reshape(-1, 2) for o in flat]) if flat else np.zeros((0, 2))
    conf = np.concatenate([np.asarray(o[1], dtype=np.float64).reshape(-1) for o in flat]) if flat else np.zeros(0)
    buf = io.BytesIO()
    np.savez(buf, xy=xy, conf=conf, counts=np.array([len(o[1]) for o in flat], dtype=np.int64),
             lengths=np.array([len(s) for s in outputs], dtype=np.int64))
    return buf.getvalue()


def unpack(blob: Any) -> List[List[Output]]:
    """Inverse of :func:`pack` (``blob``: bytes or a path)."""
    src = io.BytesIO(blob) if isinstance(blob, bytes) else blob
    with np.load(src) as z:
        xy, conf, counts, lengths = z["xy"], z["conf"], z["counts"], z["lengths"]
    if int(counts.sum()) != len(conf) or len(xy) != len(conf) or int(lengths.sum()) != len(counts):
        raise ValueError("inconsistent cache entry")
    ends = np.cumsum(counts)
    flat = [(xy[e - n:e], conf[e - n:e]) for e, n in zip(ends, counts)]
    out, k = [], 0
    for n in lengths:
        out.append(flat[k:k + int(n)])
        k += int(n)
    return out


class OutputCache:
    """``.npz`` entries in ``root`` (None: no cache); ``counts[kind] = [hits, misses]``, ``hits`` /
    ``misses`` those of the whole-pipeline entries."""

    def __init__(self, root: Optional[str]) -> None:
        self.root = root
        self.counts: Dict[str, List[int]] = {"pipeline": [0, 0], "network": [0, 0]}
        if root:
            os.makedirs(root, exist_ok=True)

    @property
    def hits(self) -> int:
        return self.counts["pipeline"][0]

    @property
    def misses(self) -> int:
        return self.counts["pipeline"][1]

    def path(self, kind: str, key: str) -> Optional[str]:
        return os.path.join(self.root, "%s_%s.npz" % (kind, key[:32])) if self.root else None

    def get(self, kind: str, key: str, lengths: Sequence[int]) -> Optional[List[List[Output]]]:
        path = self.path(kind, key)
        count = self.counts.setdefault(kind, [0, 0])
        if path is None or not os.path.isfile(path):
            count[1] += 1
            return None
        try:
            out = unpack(path)
        except (OSError, ValueError, KeyError):  # a truncated / foreign file: recompute
            out = None
        if out is None or [len(s) for s in out] != list(lengths):
            count[1] += 1
            return None
        count[0] += 1
        return out

    def put(self, kind: str, key: str, outputs: Sequence[Sequence[Output]]) -> None:
        path = self.path(kind, key)
        if path is not None:
            atomic_write_bytes(path, pack(outputs))


def run_pipeline(p: PerceptionPipeline, seqs: Sequence[RunSequence], cache: Optional[OutputCache] = None,
                 progress: Optional[Callable[[int], None]] = None) -> List[List[Output]]:
    """Per sequence and scan, the pipeline's output before the threshold (module docstring); state
    reset and the sequence's map set before each sequence. ``progress(n)`` is called per scan done."""
    cache = cache or OutputCache(None)
    lengths = [len(s) for s in seqs]
    uses_map = bool(p.config.map_prior.get("enabled"))
    code = code_version()
    dkey = data_key(seqs, with_map=uses_map)
    pkey = _digest([pipeline_key(p, code), dkey])
    hit = cache.get("pipeline", pkey, lengths)
    if hit is not None:
        if progress:
            progress(sum(lengths))
        return hit
    nkey = network_key(p, code)
    nkey = None if nkey is None else _digest([nkey, data_key(seqs)])
    net = cache.get("network", nkey, lengths) if nkey else None
    net_out: List[List[Output]] = []
    out: List[List[Output]] = []
    for i, s in enumerate(seqs):
        p.reset()
        p.set_map(s.grid if uses_map else None)
        row: List[Output] = []
        nrow: List[Output] = []
        for k, (r, a, lo, hi) in enumerate(s.scans):  # loop over scans
            stage = p.begin(r, a, lo, hi, points=False)
            raw = None
            if nkey is not None:
                if net is not None:
                    raw = net[i][k]
                elif stage.error is None and stage.detector_input is not None:
                    xy, conf = p.detector.detect(stage.detector_input, stage.angles, stage.range_min, stage.range_max)
                    raw = (np.asarray(xy, dtype=np.float64).reshape(-1, 2), np.asarray(conf, dtype=np.float64).reshape(-1))
                else:
                    raw = (np.zeros((0, 2)), np.zeros(0))
                nrow.append(raw)
            res = p.finish(stage, raw, float(s.stamps[k]), None if s.poses is None else s.poses[k],
                           None if s.map_poses is None else s.map_poses[k])
            row.append((np.asarray(res.candidates_xy, dtype=np.float64).reshape(-1, 2),
                        np.asarray(res.candidates_conf, dtype=np.float64).reshape(-1)))
            if progress:
                progress(1)
        out.append(row)
        net_out.append(nrow)
    if nkey is not None and net is None:
        cache.put("network", nkey, net_out)
    cache.put("pipeline", pkey, out)
    return out
