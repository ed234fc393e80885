"""social_active_perception: 2D-LiDAR people detection and active perception for TIAGo.

The subpackages are ROS-free (numpy/torch in, numpy out) except ``ros``, which holds the pure
message-conversion functions used by the thin nodes in ``scripts/``.
"""
from __future__ import annotations

__version__ = "0.1.0"
