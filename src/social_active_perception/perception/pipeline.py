"""One perception pipeline: leg classifier -> detector -> fusion -> static scene -> map prior ->
tracker -> threshold (ROS-free).

The same :class:`PerceptionPipeline` runs in ``dr_spaam_node``, the in-process experiments
(``evaluation/episode.py``), the learning task env and the offline commands ``detect_bag`` /
``evaluate_detector``; it is configured by name from ``config/perception.yaml`` (``defaults`` merged
with the named entry), so a number measured offline or in the simulator is a number about the code
that runs on the robot.

Stages (each optional, see config/perception.yaml):

1. leg classifier (``classifier``: a :data:`leg_classifier.PRESETS` name): LIKELY / UNDEFINED points
   (for the policy and RViz), the hybrid's ``scan_likely`` and the groups the fusion looks at;
2. detector (``detector/kind``): ``dr_spaam`` (a DR-SPAAM / DROW3 checkpoint, on the raw scan or on
   ``scan_likely`` = the thesis' hybrid), ``geometric`` (:mod:`.geometric`, the floor), ``template``
   (LIKELY groups with their Eq 4.5 score), ``none``;
3. fusion (``fusion/kind``): ``gate`` / ``veto`` (:mod:`.fusion`);
4. static scene (``static_scene/enabled``): :class:`.static_scene.StaticScene` in the fixed frame;
5. map prior (``map_prior/enabled``): confidence scaled down on occupied cells of the robot's map;
6. tracker (``tracker/enabled``): multi-person tracker in the fixed frame;
7. threshold (``conf_thresh``) on the output (``output``: per-scan detections or tracks).

Frames: scans and per-scan detections in the laser frame; ``laser_pose`` = the laser frame's
``[x, y, yaw]`` in the fixed frame (``odom`` on the robot, ``map`` in the simulator), ``map_pose``
in ``map`` (m, rad). Times in s.

Named pipelines besides the YAML entries (any leg classifier preset ``<p>``): ``hybrid_<p>`` (the
network on ``scan_likely`` of ``<p>``), ``gated_<p>`` / ``veto_<p>`` (the network on the raw scan,
late fusion with ``<p>``), ``template_<p>`` (the LIKELY groups of ``<p>`` alone). Any name may end in
modifiers: ``+static`` (static scene on), ``+map`` (map prior on), ``+fuse`` (tracker on, every detection's
confidence averaged with its track's), ``+track`` (tracker on, output =
tracks), e.g. ``dr_spaam+static``.
"""
from __future__ import annotations

import copy
import math
import os
import time
from dataclasses import dataclass, field, fields
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

from social_active_perception.io_utils import load_yaml, package_path
from social_active_perception.perception import leg_classifier as lc
from social_active_perception.perception.fusion import fuse_with_geometric, gate_on_legs, veto_long_groups
from social_active_perception.perception.geometric import GeometricParams
from social_active_perception.perception.geometric import detect_people as geometric_people
from social_active_perception.perception.window import laser_to_map, ranges_to_points

DEFAULT_CONFIG_PATH = package_path("config", "perception.yaml")
DETECTOR_KINDS = ("dr_spaam", "geometric", "template", "leg_pairs", "none")
DETECTOR_INPUTS = ("raw", "likely")
FUSION_KINDS = ("none", "gate", "veto", "geometric")
OUTPUTS = ("detections", "tracks", "fused")
COMPOSED_KINDS = ("hybrid", "gated", "veto", "template")
"""Prefixes of the pipelines built for any leg classifier preset (``<kind>_<preset>``)."""
MODIFIERS: Dict[str, Dict[str, Any]] = {
    "static": {"static_scene": {"enabled": True}},
    "map": {"map_prior": {"enabled": True}},
    "track": {"tracker": {"enabled": True}, "output": "tracks"},
    "fuse": {"tracker": {"enabled": True}, "output": "fused"},
}
"""``<name>+<modifier>``: the overrides each modifier adds (applied in the order written)."""

_TOP_KEYS = ("classifier", "conf_thresh", "output", "detector", "fusion", "static_scene", "map_prior", "tracker")


class PipelineConfigError(ValueError):
    """A pipeline name or configuration is invalid; the message names the key."""


def _merge(base: Dict[str, Any], over: Optional[Dict[str, Any]]) -> Dict[str, Any]:
    """Recursive dict merge (``over`` wins; nested mappings merge key by key)."""
    out = copy.deepcopy(base)
    for k, v in (over or {}).items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def composed_spec(name: str) -> Optional[Dict[str, Any]]:
    """Overrides of a ``<kind>_<preset>`` pipeline name (None when the name is not of that form)."""
    kind, _, preset = name.partition("_")
    if kind not in COMPOSED_KINDS or preset not in lc.PRESETS:
        return None
    if kind == "hybrid":
        return {"classifier": preset, "detector": {"input": "likely"}}
    if kind == "template":
        return {"classifier": preset, "detector": {"kind": "template"}}
    return {"classifier": preset, "fusion": {"kind": "gate" if kind == "gated" else "veto"}}


def pipeline_names(config: Any = None) -> List[str]:
    """The YAML pipeline names followed by the composed ``<kind>_<preset>`` names."""
    cfg = _load(config)
    return sorted(cfg.get("pipelines") or {}) + ["%s_%s" % (k, p) for k in COMPOSED_KINDS for p in sorted(lc.PRESETS)]


def default_pipeline_name(config: Any = None) -> str:
    """The ``default:`` pipeline of ``config`` (default config/perception.yaml)."""
    return str(_load(config).get("default") or "")


def _load(config: Any) -> Dict[str, Any]:
    if isinstance(config, dict):
        return config
    path = config or DEFAULT_CONFIG_PATH
    if not os.path.isfile(path):
        raise PipelineConfigError("perception config %s does not exist" % path)
    return load_yaml(path)


@dataclass
class PipelineConfig:
    """A resolved pipeline (see config/perception.yaml for every key)."""

    name: str
    classifier: str
    conf_thresh: float
    output: str
    detector: Dict[str, Any]
    fusion: Dict[str, Any]
    static_scene: Dict[str, Any]
    map_prior: Dict[str, Any]
    tracker: Dict[str, Any]

    @classmethod
    def from_config(cls, name: Optional[str] = None, config: Any = None,
                    overrides: Optional[Dict[str, Any]] = None) -> PipelineConfig:
        """The pipeline ``name`` (default: the YAML's ``default``) of ``config`` (path or dict,
        default config/perception.yaml) with ``overrides`` (nested dict) merged last."""
        cfg = _load(config)
        name = name or cfg.get("default")
        if not name:
            raise PipelineConfigError("no pipeline named and no `default` in the perception config")
        base, *mods = str(name).split("+")
        named = cfg.get("pipelines") or {}
        spec = named.get(base)
        if spec is None:
            spec = composed_spec(base)
        if spec is None:
            raise PipelineConfigError("unknown perception pipeline %r (have %s; modifiers %s)" % (
                base, ", ".join(pipeline_names(cfg)), ", ".join("+" + m for m in MODIFIERS)))
        d = _merge(cfg.get("defaults") or {}, spec)
        for m in mods:
            if m not in MODIFIERS:
                raise PipelineConfigError("unknown pipeline modifier +%s in %r (have %s)" % (
                    m, name, ", ".join("+" + k for k in MODIFIERS)))
            d = _merge(d, MODIFIERS[m])
        d = _merge(d, overrides)
        bad = sorted(set(d) - set(_TOP_KEYS))
        if bad:
            raise PipelineConfigError("pipeline %s: unknown key(s) %s (allowed: %s)" % (name, bad, list(_TOP_KEYS)))
        for k in ("detector", "fusion", "static_scene", "map_prior", "tracker"):
            if not isinstance(d.get(k) or {}, dict):
                raise PipelineConfigError("pipeline %s: %s must be a mapping" % (name, k))
        out = cls(name=str(name), classifier=str(d.get("classifier", "denoised")),
                  conf_thresh=float(d.get("conf_thresh", 0.35)), output=str(d.get("output", "detections")),
                  detector=dict(d.get("detector") or {}), fusion=dict(d.get("fusion") or {}),
                  static_scene=dict(d.get("static_scene") or {}), map_prior=dict(d.get("map_prior") or {}),
                  tracker=dict(d.get("tracker") or {}))
        out.validate()
        return out

    def validate(self) -> None:
        """Raise :class:`PipelineConfigError` naming the first bad key."""
        def bad(key: str, why: str) -> None:
            raise PipelineConfigError("pipeline %s: %s %s" % (self.name, key, why))

        if self.classifier not in lc.PRESETS:
            bad("classifier", "must be one of %s, got %r" % (sorted(lc.PRESETS), self.classifier))
        if not (math.isfinite(self.conf_thresh) and 0.0 <= self.conf_thresh <= 1.0):
            bad("conf_thresh", "must be in [0, 1], got %r" % self.conf_thresh)
        if self.output not in OUTPUTS:
            bad("output", "must be one of %s, got %r" % (OUTPUTS, self.output))
        if self.output in ("tracks", "fused") and not self.tracker.get("enabled"):
            bad("output", "%s needs tracker/enabled: true" % self.output)
        kind = self.detector.get("kind", "dr_spaam")
        if kind not in DETECTOR_KINDS:
            bad("detector/kind", "must be one of %s, got %r" % (DETECTOR_KINDS, kind))
        if self.detector.get("input", "raw") not in DETECTOR_INPUTS:
            bad("detector/input", "must be one of %s, got %r" % (DETECTOR_INPUTS, self.detector.get("input")))
        if kind == "dr_spaam" and not self.detector.get("checkpoint"):
            bad("detector/checkpoint", "is required for kind dr_spaam")
        nms = self.detector.get("nms_radius", 0.5)
        if not (isinstance(nms, (int, float)) and math.isfinite(nms) and nms > 0):
            bad("detector/nms_radius", "must be > 0 m, got %r" % (nms,))
        stride = self.detector.get("stride")
        if stride is not None and not (isinstance(stride, int) and stride >= 1):
            bad("detector/stride", "must be an integer >= 1 or null, got %r" % (stride,))
        try:
            GeometricParams.from_dict(self.detector.get("geometric"))
        except (ValueError, TypeError) as e:
            bad("detector/geometric", str(e))
        fk = self.fusion.get("kind", "none")
        if fk not in FUSION_KINDS:
            bad("fusion/kind", "must be one of %s, got %r" % (FUSION_KINDS, fk))
        for key in ("radius", "extent"):
            v = self.fusion.get(key, 1.0)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                bad("fusion/" + key, "must be > 0 m, got %r" % (v,))
        gw = self.fusion.get("weight", 0.5)
        if not (isinstance(gw, (int, float)) and 0.0 <= gw <= 1.0):
            bad("fusion/weight", "must be in [0, 1], got %r" % (gw,))
        for key, lo in (("radius", 0.0), ("weight", 0.0)):
            v = self.map_prior.get(key, 0.15 if key == "radius" else 1.0)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= lo):
                bad("map_prior/" + key, "must be a number >= %g, got %r" % (lo, v))
        if float(self.map_prior.get("weight", 1.0)) > 1.0:
            bad("map_prior/weight", "must be <= 1")
        self._validate_static_scene(bad)
        for section in ("map_prior", "tracker"):
            on = getattr(self, section).get("enabled", False)
            if not isinstance(on, bool):
                bad(section + "/enabled", "must be true or false, got %r" % (on,))

    def _validate_static_scene(self, bad: Any) -> None:
        from social_active_perception.perception.static_scene import StaticScene, StaticSceneConfig

        names = {f.name for f in fields(StaticSceneConfig)}
        sec = self.static_scene
        unknown = sorted(set(sec) - names - {"enabled"})
        if unknown:
            bad("static_scene", "has unknown key(s) %s (allowed: enabled, %s)" % (unknown, ", ".join(sorted(names))))
        if not isinstance(sec.get("enabled", False), bool):
            bad("static_scene/enabled", "must be true or false, got %r" % (sec.get("enabled"),))
        for k in names & set(sec):
            v = sec[k]
            ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            if not ok or (v < 0 if k == "free_margin" else v <= 0):
                bad("static_scene/" + k, "must be a finite number %s 0, got %r" % (">=" if k == "free_margin" else ">", v))
        try:
            StaticScene(StaticSceneConfig(**{k: float(v) for k, v in sec.items() if k in names}))
        except ValueError as e:
            bad("static_scene", str(e))

    @property
    def detector_kind(self) -> str:
        return str(self.detector.get("kind", "dr_spaam"))

    @property
    def needs_pose(self) -> bool:
        """Whether a stage needs the laser pose in the fixed frame."""
        return bool(self.static_scene.get("enabled") or self.tracker.get("enabled"))

    def as_dict(self) -> Dict[str, Any]:
        return {"name": self.name, "classifier": self.classifier, "conf_thresh": self.conf_thresh,
                "output": self.output, "detector": dict(self.detector), "fusion": dict(self.fusion),
                "static_scene": dict(self.static_scene), "map_prior": dict(self.map_prior),
                "tracker": dict(self.tracker)}


def resolve_package_file(path: str) -> str:
    """Absolute path: absolute stays, an existing relative path stays, else relative to the package root."""
    if os.path.isabs(path) or os.path.exists(path):
        return os.path.abspath(path)
    return package_path(path)


@dataclass
class PerceptionResult:
    """What one scan gives (laser frame unless said otherwise).

    ``likely`` / ``undefined``: (N, 2) points of the classifier's LIKELY / UNDEFINED beams;
    ``candidates_xy`` / ``candidates_conf``: the output before the threshold (every per-scan
    detection, or every track of ``output: tracks``), for AP; ``people_xy`` / ``people_conf``: after
    ``conf_thresh`` (what the node publishes on ``detections``); ``detections_xy`` /
    ``detections_conf``: the per-scan detections after fusion / static scene / map prior (before the
    tracker and the threshold); ``tracks``: the tracker's output (None without it); ``people_moving``:
    (P,) bool per published person, the tracker's ``moving`` flag (consistent motion at walking speed)
    of its track (all False without the tracker); ``people_track_id``: (P,) int, the id of that track
    (-1: no track, and all -1 without the tracker); ``error``: why the scan gave nothing (None when it
    was fine; an all-inf ``scan_likely`` is not an error).
    """

    likely: np.ndarray
    undefined: np.ndarray
    detections_xy: np.ndarray
    detections_conf: np.ndarray
    candidates_xy: np.ndarray
    candidates_conf: np.ndarray
    people_xy: np.ndarray
    people_conf: np.ndarray
    classified: Any = None
    tracks: Any = None
    error: Optional[str] = None
    ms: Dict[str, float] = field(default_factory=dict)
    people_moving: Optional[np.ndarray] = None
    people_track_id: Optional[np.ndarray] = None

    def __post_init__(self) -> None:
        if self.people_moving is None:
            self.people_moving = np.zeros(len(self.people_conf), dtype=bool)
        if self.people_track_id is None:
            self.people_track_id = np.full(len(self.people_conf), -1, dtype=np.int64)


def _empty_xy() -> np.ndarray:
    return np.zeros((0, 2))


@dataclass
class ScanStage:
    """One scan after the leg classifier (:meth:`PerceptionPipeline.begin`): the sanitised arrays,
    the classified scan (None when skipped), LIKELY / UNDEFINED points (laser frame), the network's
    input (None when the detector is no network), an error (bad scan) and the classifier's ms."""

    ranges: np.ndarray
    angles: np.ndarray
    range_min: float
    range_max: float
    classified: Any
    likely: np.ndarray
    undefined: np.ndarray
    detector_input: Optional[np.ndarray]
    error: Optional[str]
    ms: float


class PerceptionPipeline:
    """The perception pipeline of one :class:`PipelineConfig` (see the module docstring).

    ``detector``: an already-built :class:`.dr_spaam.detector.Detector` to use (shared between
    pipelines that differ only after the detector); default: built from ``config.detector``.
    """

    def __init__(self, config: PipelineConfig, detector: Any = None) -> None:
        config.validate()
        self.config = config
        self.classifier = lc.PRESETS[config.classifier]
        self.geometric = GeometricParams.from_dict(config.detector.get("geometric"))
        self.detector = detector
        if self.detector is None and config.detector_kind == "dr_spaam":
            self.detector = self._build_detector()
        self.static_scene = None
        self._static_last: Optional[float] = None
        if config.static_scene.get("enabled"):
            from social_active_perception.perception.static_scene import StaticScene

            self.static_scene = StaticScene({k: float(v) for k, v in config.static_scene.items() if k != "enabled"})
        self.tracker = None
        if config.tracker.get("enabled"):
            self.tracker = self._build_tracker()
        self._map_occupied: Optional[np.ndarray] = None
        self._map = None
        self.ms: Dict[str, List[float]] = {"classifier": [], "detector": [], "post": []}

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_config(cls, name: Optional[str] = None, config: Any = None, overrides: Optional[Dict[str, Any]] = None,
                    detector: Any = None) -> PerceptionPipeline:
        return cls(PipelineConfig.from_config(name, config, overrides), detector=detector)

    def _build_detector(self) -> Any:
        from social_active_perception.perception.dr_spaam.detector import Detector

        d = self.config.detector
        path = resolve_package_file(str(d["checkpoint"]))
        try:  # the weights loader's one-line errors (missing, garbage, truncated, old .pt, wrong kind)
            return Detector(checkpoint=path, stride=d.get("stride"), nms_radius=float(d.get("nms_radius", 0.5)))
        except ValueError as e:
            raise PipelineConfigError("pipeline %s: detector/checkpoint: %s" % (self.config.name, e)) from None

    def _build_tracker(self) -> Any:
        from social_active_perception.perception import tracker as tr

        opts = {k: v for k, v in self.config.tracker.items() if k != "enabled"}
        return tr.MultiPersonTracker(tr.TrackerConfig.from_dict(opts))

    @property
    def name(self) -> str:
        return self.config.name

    @property
    def needs_pose(self) -> bool:
        return self.config.needs_pose

    @property
    def needs_classifier(self) -> bool:
        """Whether the detections depend on the leg classifier (hybrid input, template, fusion)."""
        d = self.config.detector
        return (d.get("input", "raw") == "likely" or self.config.detector_kind in ("template", "leg_pairs")
                or self.config.fusion.get("kind", "none") not in ("none", "geometric"))

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Forget every temporal state (DR-SPAAM memory, static scene, tracks)."""
        if self.detector is not None:
            self.detector.reset()
        if self.static_scene is not None:
            self.static_scene.reset()
            self._static_last = None
        if self.tracker is not None:
            self.tracker.reset()

    def set_map(self, grid: Any) -> None:
        """The robot's map (:class:`..navigation.grid.OccupancyGrid`, ``map`` frame) for the map prior;
        ignored unless ``map_prior/enabled`` (callers may hand every pipeline the map)."""
        self._map = grid
        use = grid is not None and bool(self.config.map_prior.get("enabled"))
        self._map_occupied = grid.occupied_mask(unknown_is_occupied=False) if use else None

    # ------------------------------------------------------------------ one scan
    def process(self, ranges: Any, angles: Any, range_min: float, range_max: float, stamp: float = 0.0,
                laser_pose: Any = None, map_pose: Any = None, points: bool = True) -> PerceptionResult:
        """Run every stage on one scan (never raises on bad ranges: ``error`` says why it gave nothing).

        ``points=False``: skip the leg classifier when no stage needs it (``likely`` / ``undefined``
        then stay empty), as in ``dr_spaam_node``, whose points come from ``leg_classifier_node``."""
        return self.finish(self.begin(ranges, angles, range_min, range_max, points), None, stamp, laser_pose, map_pose)

    def begin(self, ranges: Any, angles: Any, range_min: float, range_max: float, points: bool = True) -> ScanStage:
        """First half of :meth:`process`: the leg classifier. Its ``detector_input`` is what the
        network sees (None when the detector is no network), so callers can batch the network over
        several scans (``learning/envs.py``) and hand the result to :meth:`finish`."""
        r = np.asarray(ranges, dtype=np.float64).reshape(-1)
        a = np.asarray(angles, dtype=np.float64).reshape(-1)
        if r.size < 2 or a.size != r.size:
            return ScanStage(r, a, float(range_min), float(range_max), None, _empty_xy(), _empty_xy(), None,
                             "scan has %d ranges and %d angles" % (r.size, a.size), 0.0)
        t0 = time.perf_counter()
        cs, likely, undefined = None, _empty_xy(), _empty_xy()
        if points or self.needs_classifier:
            inc = float((a[-1] - a[0]) / (a.size - 1))
            cs = lc.classify_scan(r, float(a[0]), inc, range_min, range_max, self.classifier)
            likely = ranges_to_points(cs.likely_ranges, a)
            undefined = ranges_to_points(cs.undefined_ranges, a)
        source = None
        if self.config.detector_kind == "dr_spaam":
            source = cs.likely_ranges if self.config.detector.get("input", "raw") == "likely" else r
        return ScanStage(r, a, float(range_min), float(range_max), cs, likely, undefined, source, None,
                         1e3 * (time.perf_counter() - t0))

    def finish(self, stage: ScanStage, raw: Optional[Tuple[Any, Any]] = None, stamp: float = 0.0,
               laser_pose: Any = None, map_pose: Any = None) -> PerceptionResult:
        """Second half of :meth:`process`: detector (unless ``raw`` = its (xy, conf) output is given),
        fusion, static scene, map prior, tracker, threshold."""
        cfg = self.config
        if stage.error is not None:
            return self._empty(stage.error)
        r, a, range_min, range_max, cs = stage.ranges, stage.angles, stage.range_min, stage.range_max, stage.classified
        ms: Dict[str, float] = {"classifier": stage.ms}
        t0 = time.perf_counter()
        if raw is not None:
            xy = np.asarray(raw[0], dtype=np.float64).reshape(-1, 2)
            conf, error = np.asarray(raw[1], dtype=np.float64).reshape(-1), None
        else:
            xy, conf, error = self._detect(stage)
        ms["detector"] = 1e3 * (time.perf_counter() - t0)
        t0 = time.perf_counter()
        fusion_kind = cfg.fusion.get("kind", "none")
        if fusion_kind != "none" and (len(xy) or fusion_kind == "geometric"):
            radius = float(cfg.fusion.get("radius", 0.3))
            if fusion_kind == "gate":
                xy, conf = gate_on_legs(xy, conf, cs, radius=radius)
            elif fusion_kind == "geometric":
                gxy, gconf = geometric_people(r, a, range_min, range_max, self.geometric)
                xy, conf = fuse_with_geometric(xy, conf, gxy, gconf, radius, float(cfg.fusion.get("weight", 0.5)))
            else:
                xy, conf = veto_long_groups(xy, conf, cs, radius=radius, max_extent=float(cfg.fusion.get("extent", 1.0)))
        pose = None if laser_pose is None else np.asarray(laser_pose, dtype=np.float64).reshape(3)
        if self.static_scene is not None and pose is not None:
            conf = self._rescore_static(r, a, range_min, range_max, xy, conf, pose, float(stamp))
        if self._map_occupied is not None and map_pose is not None and len(xy):
            conf = conf * (1.0 - float(cfg.map_prior.get("weight", 1.0)) * self.map_share(xy, map_pose))
        tracks = None
        cand_xy, cand_conf = xy, conf
        moving = np.zeros(len(cand_conf), dtype=bool)
        track_id = np.full(len(cand_conf), -1, dtype=np.int64)
        if self.tracker is not None:
            tracks = self.tracker.update(float(stamp), np.zeros(3) if pose is None else pose, xy, conf,
                                         scan=(r, a, range_min, range_max))
            if cfg.output == "tracks":
                cand_xy, cand_conf, moving = self._track_output(tracks)
                track_id = np.asarray(tracks.ids, dtype=np.int64)[np.asarray(tracks.detected, dtype=bool)]
            else:  # each detection takes the moving flag (and for "fused" the confidence) of its track
                det = np.asarray(tracks.detected, dtype=bool)
                idx = np.asarray(tracks.detection_index)[det]
                ok = (idx >= 0) & (idx < len(moving))
                moving[idx[ok]] = np.asarray(tracks.moving, dtype=bool)[det][ok]
                track_id[idx[ok]] = np.asarray(tracks.ids, dtype=np.int64)[det][ok]
                if cfg.output == "fused":
                    cand_conf = self._fused_confidence(conf, idx[ok], np.asarray(tracks.confidence)[det][ok])
        keep = cand_conf >= cfg.conf_thresh
        ms["post"] = 1e3 * (time.perf_counter() - t0)
        for k, v in ms.items():
            self.ms[k].append(v)
        return PerceptionResult(stage.likely, stage.undefined, xy, conf, cand_xy, cand_conf, cand_xy[keep],
                                cand_conf[keep], classified=cs, tracks=tracks, error=error, ms=ms,
                                people_moving=moving[keep], people_track_id=track_id[keep])

    def _rescore_static(self, r: np.ndarray, a: np.ndarray, range_min: float, range_max: float, xy: np.ndarray,
                        conf: np.ndarray, pose: np.ndarray, stamp: float) -> np.ndarray:
        """The static-scene stage. After a gap longer than ``min_age`` without scans (the node skips
        scans while nobody listens or tf is missing) the grid starts again, so that a cell occupied
        before the gap (and not seen free since) does not make a newcomer static at once."""
        scene = self.static_scene
        if self._static_last is not None and not 0.0 <= stamp - self._static_last <= scene.cfg.min_age:
            scene.reset()
        self._static_last = stamp
        return scene.rescore_scan(r, a, range_min, range_max, xy, conf, pose, stamp)

    def _empty(self, error: str) -> PerceptionResult:
        e = _empty_xy()
        return PerceptionResult(e, e, e, np.zeros(0), e, np.zeros(0), e, np.zeros(0), error=error)

    def _detect(self, stage: ScanStage) -> Tuple[np.ndarray, np.ndarray, Optional[str]]:
        r, a, range_min, range_max, cs = stage.ranges, stage.angles, stage.range_min, stage.range_max, stage.classified
        kind = self.config.detector_kind
        if kind == "none":
            return _empty_xy(), np.zeros(0), None
        if kind == "geometric":
            xy, conf = geometric_people(r, a, range_min, range_max, self.geometric)
            return xy, conf, None
        if kind == "template":
            sel = cs.group_labels == lc.LABEL_LIKELY
            peak = lc.template_score(np.array([self.classifier.template.mu_r]), self.classifier.template)[0]
            return cs.centers[sel].astype(np.float64).reshape(-1, 2), (cs.scores[sel] / peak).astype(np.float64), None
        if kind == "leg_pairs":
            legs = cs.group_labels == lc.LABEL_LIKELY
            xy, conf = lc.pair_legs(cs.centers[legs], cs.scores[legs], self.classifier.template)
            return np.asarray(xy, dtype=np.float64).reshape(-1, 2), np.asarray(conf, dtype=np.float64).reshape(-1), None
        xy, conf = self.detector.detect(stage.detector_input, a, range_min, range_max)
        err = getattr(self.detector, "last_error", None)
        if err and err.startswith("no physical range") and self.config.detector.get("input") == "likely":
            err = None  # an all-inf scan_likely (nobody there) is normal for the hybrid
        return np.asarray(xy, dtype=np.float64).reshape(-1, 2), np.asarray(conf, dtype=np.float64).reshape(-1), err

    def map_share(self, xy: Any, map_pose: Any) -> np.ndarray:
        """(K,) share of the map cells within ``map_prior/radius`` of each detection (laser frame)
        that are occupied; 0 off the map or without one."""
        p = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        if self._map_occupied is None or p.shape[0] == 0:
            return np.zeros(p.shape[0])
        grid, occ = self._map, self._map_occupied
        radius = float(self.config.map_prior.get("radius", 0.15))
        k = int(math.ceil(radius / grid.resolution))
        off = np.arange(-k, k + 1)
        dr, dc = np.meshgrid(off, off, indexing="ij")
        disc = (dr * dr + dc * dc) * grid.resolution ** 2 <= radius * radius + 1e-12
        dr, dc = dr[disc], dc[disc]
        rows, cols = grid.world_to_cell(laser_to_map(p, map_pose))
        rr, cc = rows[:, None] + dr[None, :], cols[:, None] + dc[None, :]
        inside = grid.in_bounds(rr, cc)
        hit = np.zeros(rr.shape, dtype=bool)
        hit[inside] = occ[rr[inside], cc[inside]]
        return hit.sum(axis=1) / float(disc.sum())

    @staticmethod
    def _fused_confidence(conf: np.ndarray, det_index: np.ndarray, track_conf: np.ndarray) -> np.ndarray:
        """``output: fused``: every per-scan detection stays (so the tracker costs no recall), its
        confidence the mean of its own and its track's (a detection no track took keeps its own)."""
        out = np.asarray(conf, dtype=np.float64).copy()
        out[det_index] = 0.5 * (out[det_index] + np.asarray(track_conf, dtype=np.float64))
        return out

    @staticmethod
    def _track_output(tracks: Any) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per-scan output of the tracker: the tracks a detection was associated with in this scan (laser
        frame), with the track's confidence and moving flag (a predicted or hidden track is not a
        detection of this scan)."""
        xy = np.asarray(tracks.xy_laser, dtype=np.float64).reshape(-1, 2)
        conf = np.asarray(tracks.confidence, dtype=np.float64).reshape(-1)
        sel = np.asarray(tracks.detected, dtype=bool).reshape(-1)
        return xy[sel], conf[sel], np.asarray(tracks.moving, dtype=bool).reshape(-1)[sel]

    # ------------------------------------------------------------------ scan-only use (offline commands)
    def set_pose(self, laser_pose: Any, stamp: float, map_pose: Any = None) -> None:
        """Pose and stamp of the next :meth:`__call__` (the fixed-frame laser pose the temporal stages need)."""
        self._pose = None if laser_pose is None else np.asarray(laser_pose, dtype=np.float64).reshape(3)
        self._stamp = float(stamp)
        self._map_pose = map_pose

    def __call__(self, ranges: Any, angles: Any, range_min: float, range_max: float) -> Tuple[np.ndarray, np.ndarray]:
        """``(xy, conf)`` of one scan before the threshold (for AP); pose from :meth:`set_pose`."""
        res = self.process(ranges, angles, range_min, range_max, getattr(self, "_stamp", 0.0),
                           getattr(self, "_pose", None), getattr(self, "_map_pose", None), points=False)
        self.last_result = res
        return res.candidates_xy, res.candidates_conf

    def timing(self) -> Dict[str, float]:
        """Mean ms per scan of each stage so far (nan before the first scan)."""
        return {k: (float(np.mean(v)) if v else float("nan")) for k, v in self.ms.items()}
