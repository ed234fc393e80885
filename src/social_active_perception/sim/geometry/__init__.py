"""2D geometry for the simulator: ray casting, distances, intersections (numpy, vectorised)."""
from __future__ import annotations
