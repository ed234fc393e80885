"""Static-scene suppression for ``dr_spaam_node`` (issue #4): the node-side helpers, pure.

No rospy calls here (only message classes via :mod:`.grid_msgs`), so everything is unit-testable
without a master. The node looks up ``fixed_frame <- scan frame`` in tf at the scan stamp and calls

- :func:`laser_pose_from_transform`: geometry_msgs/Transform -> ``[x, y, yaw]`` of the scan frame
  in the fixed frame;
- :meth:`StaticSceneFilter.rescore`: restart after a gap, then
  :meth:`..perception.static_scene.StaticScene.rescore_scan` (the same code as the offline
  ``evaluation.StaticScenePipeline``): update the occupancy-age grid with the scan and scale the
  detections' confidences by ``1 - static share``.

:func:`read_settings` turns the ``static_scene:`` section of config/detector.yaml and the node's
private parameters into :class:`StaticSceneSettings`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any, Callable, Dict, Mapping, Optional

import numpy as np

from social_active_perception.perception.static_scene import StaticScene, StaticSceneConfig
from social_active_perception.ros.grid_msgs import pose2d_from_transform

NODE_KEYS = ("enabled", "fixed_frame", "tf_timeout")
"""Keys of the ``static_scene:`` section that are the node's, not StaticSceneConfig fields."""
SCENE_KEYS = tuple(f.name for f in fields(StaticSceneConfig))
PARAM_PREFIX = "static_scene_"
"""Node parameter of a StaticSceneConfig field: ``~static_scene_<field>`` (e.g. ``~static_scene_min_age``)."""


def laser_pose_from_transform(transform: Any) -> np.ndarray:
    """``[x, y, yaw]`` of a geometry_msgs/Transform (``lookup_transform(fixed, scan_frame, t).transform``).

    z, roll and pitch are dropped (a planar laser). Raises ValueError (GridMsgError) on a
    non-finite translation or a zero / non-finite quaternion.
    """
    pose = pose2d_from_transform(transform)
    if not np.all(np.isfinite(pose)):
        raise ValueError("non-finite transform (%r, %r, %r)" % tuple(pose))
    return pose


class StaticSceneFilter:
    """One :class:`StaticScene` fed scan by scan; :meth:`rescore` once per scan, in time order.

    Unlike the offline pipeline (a bag has no gaps) the node skips scans (nobody listening, no tf):
    after a gap longer than ``min_age`` the grid starts again, so that a cell that was occupied
    before the gap (and not seen free since) does not make a newcomer static at once.
    """

    def __init__(self, config: Any = None):
        self.scene = StaticScene(config)
        self.last_stamp: Optional[float] = None

    def reset(self) -> None:
        self.scene.reset()
        self.last_stamp = None

    def rescore(self, ranges: Any, angles: Any, range_min: float, range_max: float,
                det_xy: Any, conf: Any, laser_pose: Any, stamp: float) -> np.ndarray:
        """Confidences of the detections ``det_xy`` (K, 2, *scan frame*) after adding this scan.

        ``conf * (1 - share of the scan points within support_radius on static scene)``; the
        detections themselves are not moved (the node publishes them in the scan frame).
        """
        stamp = float(stamp)
        if self.last_stamp is not None and stamp - self.last_stamp > self.scene.cfg.min_age:
            self.scene.reset()
        self.last_stamp = stamp
        return self.scene.rescore_scan(ranges, angles, range_min, range_max, det_xy, conf, laser_pose, stamp)


@dataclass(frozen=True)
class StaticSceneSettings:
    """The node's static-scene configuration (``enabled`` false: no tf, no grid)."""

    enabled: bool = False
    fixed_frame: str = "odom"
    tf_timeout: float = 0.1
    """s, how long one scan's tf lookup may wait."""
    scene: StaticSceneConfig = field(default_factory=StaticSceneConfig)

    def as_dict(self) -> Dict[str, Any]:
        out: Dict[str, Any] = {"enabled": self.enabled, "fixed_frame": self.fixed_frame, "tf_timeout": self.tf_timeout}
        out.update({k: getattr(self.scene, k) for k in SCENE_KEYS})
        return out


def _as_bool(name: str, value: Any) -> bool:
    if isinstance(value, bool):
        return value
    if isinstance(value, (int, float)) and value in (0, 1):
        return bool(value)
    if isinstance(value, str) and value.strip().lower() in ("true", "false", "1", "0"):
        return value.strip().lower() in ("true", "1")
    raise ValueError("%s must be a bool (got %r)" % (name, value))


def _as_float(name: str, value: Any, positive: bool = True) -> float:
    if isinstance(value, bool):
        raise ValueError("%s must be a number (got %r)" % (name, value))
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError("%s must be a number (got %r)" % (name, value)) from None
    if not math.isfinite(v) or (v <= 0.0 if positive else v < 0.0):
        raise ValueError("%s must be a finite number %s 0 (got %r)" % (name, ">" if positive else ">=", value))
    return v


def read_settings(section: Optional[Mapping[str, Any]], get: Callable[[str, Any], Any]) -> StaticSceneSettings:
    """Settings from the YAML ``static_scene:`` section, overridden by the node's parameters.

    ``get(name, default)`` reads a node parameter (``ParamReader.get``): ``static_scene`` (bool,
    the section's ``enabled``), ``fixed_frame``, ``tf_timeout`` and ``static_scene_<field>`` for
    every StaticSceneConfig field. Raises ValueError on an unknown section key or a bad value.
    """
    sec = dict(section or {})
    unknown = sorted(set(sec) - set(NODE_KEYS) - set(SCENE_KEYS))
    if unknown:
        raise ValueError("static_scene: unknown keys %s (have %s)" % (unknown, sorted(NODE_KEYS + SCENE_KEYS)))
    d = StaticSceneSettings()
    enabled = _as_bool("static_scene", get("static_scene", sec.get("enabled", d.enabled)))
    fixed_frame = str(get("fixed_frame", sec.get("fixed_frame", d.fixed_frame)) or "").strip().lstrip("/")
    if not fixed_frame:
        raise ValueError("fixed_frame must not be empty")
    tf_timeout = _as_float("tf_timeout", get("tf_timeout", sec.get("tf_timeout", d.tf_timeout)), positive=False)
    values = {}
    for k in SCENE_KEYS:
        default = sec.get(k, getattr(d.scene, k))
        values[k] = _as_float(PARAM_PREFIX + k, get(PARAM_PREFIX + k, default), positive=k != "free_margin")
    scene = StaticSceneConfig(**values)
    StaticScene(scene)  # validates the grid geometry (resolution, size) now, not at the first scan
    return StaticSceneSettings(enabled=enabled, fixed_frame=fixed_frame, tf_timeout=tf_timeout, scene=scene)
