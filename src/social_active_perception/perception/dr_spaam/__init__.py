"""DR-SPAAM / DROW3 person detector on 2D LiDAR scans (ROS-free core).

- :mod:`.cutouts`     scan sanitising and metric cutouts (network input)
- :mod:`.networks`    DROW3 / DR-SPAAM in torch, loss
- :mod:`.postprocess` votes -> detections (canonical offsets, NMS)
- :mod:`.targets`     per-beam training targets
- :mod:`.detector`    :class:`Detector` (checkpoint -> ``detect(ranges, angles)``), checkpoints
- :mod:`.data`        readers of the real leg_tracker bags (rosbags)
- :mod:`.metrics`     AP at 0.3 / 0.5 m, precision / recall / accuracy

The package itself imports nothing heavy: ``networks``/``detector``/``targets`` need torch or
numpy, ``data`` needs rosbags, ``metrics`` needs scipy; import the submodule you use, e.g.
``from social_active_perception.perception.dr_spaam.detector import Detector``.
"""
from __future__ import annotations

__all__ = ["cutouts", "data", "detector", "metrics", "networks", "postprocess", "targets"]
